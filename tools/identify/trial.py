"""A trial of the identification: a seeded bike nobody told us about, ridden on the
emulated board as a user would ride it, identified, and scored against its truth.

The bike is the shipped ``g-zero`` with every parameter a ride may pin (IDENTIFIED) and
the tyre's rate (which the axle inputs hide) each scaled by a factor drawn uniformly
from 1 ± SPREAD; the rest of the bike (geometry, unsprung masses, the fork's damping)
and of the damper (the Spencer model's current-independent terms c1, k0, k1, γ, β, A,
which a dyno fixes once for the damper's type) are the shipped ones. It is ridden as
docs/identify.md's walkthrough does: a short first ride on ``passive-soft`` makes the
board's folder and its calibration at rest, ``mrs param set`` sets the log to the tick
rate and the ``identify`` strategy's current, and two rides on ``tarmac-4`` with the
coil excited (fitted, held out) are downloaded with ``mrs logs download``. The fit is
``grey_box.fit`` from the shipped bike, every IDENTIFIED parameter free, the method
``mrs identify grey`` runs, with each one's bounds ±BOUND about the shipped value (as
``--bound`` gives them: a user who knows the parts to ±25 %).

``benchmarks/identify.py`` runs many trials (the coverage of the 95 % intervals over
seeded bikes); the suite runs a handful.
"""
import contextlib
import io
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from emulator.plant import dyno
from emulator.plant.params import bike_damper, load_bike
from tools import cli
from tools.bench import scenarios, suite
from tools.field import param_files
from tools.identify import grey_box
from tools.logs import ridefile

IDENTIFIED = ("mass.sprung_kg", "mass.pitch_inertia_kgm2", "fork.rate_n_per_m", "rear.wheel_rate_n_per_m",
              "model.alpha_a", "model.alpha_b", "model.c0a", "model.c0b")
HIDDEN = ("tyre.rate_n_per_m",)
GRID_AMPLITUDE_M = 0.01
GRID_VELOCITIES = (0.05, 0.10, 0.20)
GRID_VOLTS = (0.0, 1.25, 2.5, 5.0)              # the W-Box's 0.4 A/V: 0, 0.5, 1, 2 A
SPREAD = 0.2
BOUND = 0.25                   # the fit's bounds about the shipped values, as a user gives them


@dataclass
class Outcome:
    seed: int
    revision: int
    names: list
    truth: np.ndarray
    value: np.ndarray
    ci95: np.ndarray
    pinned: np.ndarray
    vaf_held: float
    fit_s: float
    bike: Path                     # the true bike file
    fit: object
    damper_error: float            # the identified damper against the true one on the dyno's grid
    design: dict = None            # design_check's, where it was run

    @property
    def inside(self):
        return np.abs(self.value - self.truth) <= self.ci95

    @property
    def error(self):
        return self.value / self.truth - 1


def make_bike(seed, folder):
    """The seeded bike's file (and its damper's) in ``folder``; returns (path, truth)."""
    rng = np.random.default_rng([seed, 0x4944])
    bike = load_bike("g-zero")
    damper = bike_damper(bike)
    truth = {}
    for name in IDENTIFIED + HIDDEN:
        shipped = (bike if name in bike.values else damper)[name]
        truth[name] = float(shipped * rng.uniform(1 - SPREAD, 1 + SPREAD))
    source = f"trial bike, seed {seed}"
    folder.mkdir(parents=True, exist_ok=True)
    param_files.write(damper.path, folder / "true-damper.toml",
                      {k: (v, source) for k, v in truth.items() if k.startswith("model.")})
    path = param_files.write(bike.path, folder / "true.toml",
                             {k: (v, source) for k, v in truth.items() if not k.startswith("model.")},
                             {"rear.damper": "true-damper.toml"})
    (folder / "truth.json").write_text(json.dumps(truth, indent=1))
    return path, truth


def _mrs(*argv):
    with contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([str(a) for a in argv])
    if code != 0:
        raise RuntimeError(f"mrs {' '.join(map(str, argv))}: exit {code}")


def ride(bike, revision, folder, seconds=(60.0, 30.0), seed=1, scenario="tarmac-4", mean_ma=200, amp_ma=200):
    """The identification rides of ``bike`` on a board of ``revision``: their files."""
    board = folder / "board"
    run = ["run", "--bike", bike, "--scenario", scenario, "--board-dir", board, "--json",
           "--board", f"rev{revision}", "--seed", seed]
    _mrs(*run, "--strategy", "passive-soft", "--duration", 1)
    _mrs("param", "set", "--board-dir", board, "log_hz", 1000, "id_mean_ma", mean_ma, "id_amp_ma", amp_ma)
    for s in seconds:
        _mrs(*run, "--strategy", "identify", "--duration", s)
    _mrs("logs", "download", "--board-dir", board, "--all", "--out", folder / "rides")
    return sorted((folder / "rides").glob("ride-*.bin"))[1:]


def run(seed, revision, folder, seconds=(60.0, 30.0), free=IDENTIFIED, scenario="tarmac-4", current=(200, 200)):
    """One trial: the bike of ``seed`` on a board of ``revision``, identified and scored.
    ``current``: the identify strategy's mean and amplitude (mA)."""
    folder = Path(folder)
    bike, truth = make_bike(seed, folder)
    fitted, held = ride(bike, revision, folder, seconds, seed=seed, scenario=scenario,
                        mean_ma=current[0], amp_ma=current[1])
    shipped = load_bike("g-zero")
    model = grey_box.Model(shipped, bike_damper(shipped), list(free))
    start = model.start()
    bounds = {n: (s * (1 - BOUND), s * (1 + BOUND)) for n, s in zip(free, start)}
    t0 = time.perf_counter()
    data = grey_box.data_of([ridefile.load(fitted)])
    fit = grey_box.fit(model, data, bounds)
    fit_s = time.perf_counter() - t0
    check = grey_box.data_of([ridefile.load(held)])
    vaf_held = float(grey_box.vaf(np.array([model.row(fit.value)]), check, [fit.gains])[0])
    identified = model.sets(fit.value)[1]
    return Outcome(seed, revision, list(free), np.array([truth[n] for n in free]), fit.value, fit.ci95,
                   fit.pinned, vaf_held, fit_s, bike, fit, damper_error(identified, bike_damper(load_bike(bike))))


def damper_error(identified, true):
    """RMS of the identified damper's force minus the true one's over the dyno's grid —
    a 10 mm stroke at the RD-1005-3 datasheet's 5, 10 and 20 cm/s peak velocities, at 0,
    0.5, 1 and 2 A — relative to the true force's RMS there (the last of three cycles)."""
    num = den = 0.0
    for v in GRID_VELOCITIES:
        f = v / (2 * np.pi * GRID_AMPLITUDE_M)
        a = dyno.run(identified, f, GRID_AMPLITUDE_M, GRID_VOLTS)
        b = dyno.run(true, f, GRID_AMPLITUDE_M, GRID_VOLTS)
        num += float(np.sum((a.force[a.last] - b.force[b.last]) ** 2))
        den += float(np.sum(b.force[b.last] ** 2))
    return float(np.sqrt(num / den))


DESIGN_SCENARIOS = ("iso-c-5", "iso-d-5")
BENCH_SEED = 1                     # the bench's own board (mrs bench's default --seed)


def design_check(outcome, folder, revision=2):
    """``mrs design lqr`` on the identified bike and on the true one, each design ridden
    on the bench on the true bike: {scenario: (Wk RMS ratio identified/true, bottom-outs
    identified, bottom-outs true)}."""
    from tools.identify.identify import write_files
    folder = Path(folder)
    shipped = load_bike("g-zero")
    model = grey_box.Model(shipped, bike_damper(shipped), list(outcome.names))
    identified = folder / "identified.toml"
    write_files(identified, shipped, model, outcome.fit, "trial", {})
    chosen = scenarios.pick(list(DESIGN_SCENARIOS))
    runs = {}
    for name, bike in (("identified", identified), ("true", outcome.bike)):
        params = folder / f"lqr-{name}.toml"
        _mrs("design", "lqr", bike, "--out", params)
        results = suite.suite(chosen, ["clipped-optimal"], BENCH_SEED, progress=False, bike=str(outcome.bike),
                              values=suite.user_values(params, []), revision=revision)
        runs[name] = {r.scenario: r.metrics for r in results}
    return {s: (runs["identified"][s]["wk_rms_saddle_ms2"] / runs["true"][s]["wk_rms_saddle_ms2"],
                runs["identified"][s]["bottom_outs"], runs["true"][s]["bottom_outs"]) for s in DESIGN_SCENARIOS}
