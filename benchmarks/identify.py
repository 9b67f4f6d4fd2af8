"""Do the identification's 95 % intervals hold? Coverage over seeded bikes, rev 1 and 2.

    .venv/bin/python benchmarks/identify.py [--bikes 20] [--revisions 1 2] [--seconds 60 30]

Each trial (``tools.identify.trial``) is a bike of its own seed, every identified
parameter scaled within ±20 % of g-zero's, ridden on the emulated board of a revision:
the README's identification ride (the ``identify`` strategy at 200 ± 200 mA on
``tarmac-4``, logged at 1 kHz, a fitted ride and a held-out one) and fitted by
``mrs identify grey``'s method with every identified parameter free. Printed per board
revision and parameter: how often it was pinned (not refused as beyond the data), the
coverage of its interval among the pinned (the truth inside, bike by bike), the median
and worst error, the median interval half-width; the fits' time and held-out VAF; and
the identified damper against the true one on the dyno's grid (``trial.damper_error``).
``--scenario`` and ``--current`` change the ride.
The seeds start at 1000, beyond any the suite uses.

``--true-inputs`` (rev 2) asks where the errors come from: the same bikes and ride, but
the fit is given the plant's own axle motion (positions and velocities, read from its
state every tick) and the true saddle, bars and stroke (each tick's mean acceleration,
through the saddle sensor's lag the model applies): no sensor, no integration and no
high-pass. ``--high-pass HZ`` high-passes those true axle positions and velocities, each
once, with the pipeline's filter (``--edges pad``, the default; the pipeline itself
filters its velocity, then the position integrated from it); ``--edges gust`` and
``detrend`` start and end the filter other ways (``highpassed``).
"""
import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import hal  # noqa: E402
from emulator.plant import bicycle, layout as L  # noqa: E402
from emulator.plant.params import bike_damper, load_bike  # noqa: E402
from firmware.app import main as firmware  # noqa: E402
from tools.bench import recording, scenarios  # noqa: E402
from tools.identify import grey_box, trial  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bikes", type=int, default=20)
    ap.add_argument("--revisions", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seconds", type=float, nargs=2, default=[60.0, 30.0], metavar=("FIT", "HELD"))
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--scenario", default="tarmac-4")
    ap.add_argument("--current", type=int, nargs=2, default=[200, 200], metavar=("MEAN_MA", "AMP_MA"))
    ap.add_argument("--true-inputs", action="store_true",
                    help="fit on the plant's own axle motion and outputs instead of the log (rev 2)")
    ap.add_argument("--high-pass", type=float, default=None, metavar="HZ",
                    help="with --true-inputs: high-pass the true axle motion at HZ first")
    ap.add_argument("--edges", choices=("pad", "gust", "detrend"), default="pad",
                    help="with --high-pass: the zero-phase filter's start and end (default: the pipeline's)")
    ap.add_argument("--design", action="store_true",
                    help="also design clipped-optimal by mrs design lqr on the identified and the true "
                         "bike and ride both on the true one (iso-c-5, iso-d-5)")
    a = ap.parse_args(argv)
    if a.true_inputs:
        return true_inputs(a)
    for revision in a.revisions:
        outcomes = []
        for seed in range(a.first_seed, a.first_seed + a.bikes):
            with tempfile.TemporaryDirectory() as folder:
                o = trial.run(seed, revision, Path(folder), tuple(a.seconds), scenario=a.scenario,
                              current=tuple(a.current))
                if a.design:
                    o.design = trial.design_check(o, Path(folder), revision)
                    print(f"rev {revision} bike {seed}: LQR designed on the identified bike, ridden on the "
                          "true one: " + ", ".join(f"{s} Wk {r - 1:+.2%} ({b} bottom-outs, true design {bt})"
                                                   for s, (r, b, bt) in o.design.items()), flush=True)
            outcomes.append(o)
            print(f"rev {revision} bike {seed}: fit {o.fit_s:.1f} s, held-out VAF {o.vaf_held:.2f} %, "
                  f"damper {o.damper_error:.1%} rms off; "
                  + ", ".join(f"{n.split('.')[-1]} {e:+.1%}{'' if p else ' (kept)'}"
                              for n, e, p in zip(o.names, o.error, o.pinned)), flush=True)
        report(revision, outcomes)
    return 0


def true_inputs(a):
    """The fit on the plant's own motion, bike by bike: each parameter's error."""
    for seed in range(a.first_seed, a.first_seed + a.bikes):
        with tempfile.TemporaryDirectory() as folder:
            folder = Path(folder)
            bike, truth = trial.make_bike(seed, folder)
            data = plant_data(bike, seed, a.seconds[0], folder / "board", a.scenario, a.current, a.high_pass,
                              a.edges)
        shipped = load_bike("g-zero")
        model = grey_box.Model(shipped, bike_damper(shipped), list(trial.IDENTIFIED))
        bounds = {n: (v * (1 - trial.BOUND), v * (1 + trial.BOUND)) for n, v in zip(model.free, model.start())}
        t0 = time.perf_counter()
        fit = grey_box.fit(model, data, bounds)
        at_truth = grey_box.vaf(np.array([model.row([truth[n] for n in model.free])]), data)[0]
        print(f"bike {seed}: fit {time.perf_counter() - t0:.1f} s, VAF {fit.vaf_fit:.3f} % (at the truth "
              f"{at_truth:.4f} %); " + ", ".join(f"{n.split('.')[-1]} {v / truth[n] - 1:+.1%}{'' if p else ' (kept)'}"
                                                  for n, v, p in zip(fit.names, fit.value, fit.pinned)), flush=True)
    return 0


def plant_data(bike, seed, seconds, folder, scenario, current, high_pass=None, edges="pad", skip_s=0.5):
    """``grey_box.Data`` of the identify strategy's ride on a rev-2 board, from the plant:
    record k is the state when tick k starts (as the ADC reads it), its accelerations the
    mean over the tick before, its command the DAC code tick k writes."""
    folder.mkdir(parents=True)
    sc = scenarios.SCENARIOS[scenario]
    block = recording.user_block(seed, "identify", bike=str(bike), revision=2, log_hz=1000,
                                 id_mean_ma=current[0], id_amp_ma=current[1])
    board = recording.board_for(folder, sc, seed, block, bike=str(bike), revision=2)
    board.boot(firmware)
    app = board.main_loop.__self__
    p = board.plant.P[0]
    n = int(round(seconds * 1000))
    states, sites, stroke, codes = np.empty((n, L.NSTATE)), np.zeros((n, 4)), np.empty(n), np.empty(n)
    for k in range(n):
        s = board.plant.S[0]
        states[k] = s
        bicycle.site_velocities(s, p, sites[k])
        stroke[k] = bicycle.rear_stroke(s, p)[0]
        board.frame()
        codes[k] = app.code
    board.close()
    fs = 1000.0
    acc = np.zeros((n, 4))
    acc[1:] = np.diff(sites, axis=0) * fs
    alpha = 1.0 - np.exp(-2 * np.pi * grey_box.BANDWIDTH_HZ[hal.BOARDS[2].parts[hal.CH_SADDLE_Z].name] / fs)
    a = int(skip_s * fs)

    def lagged(x):
        return grey_box._scoring(signal.lfilter([alpha], [1, -(1 - alpha)], x), fs)

    def axle(z, v):
        if high_pass is None:
            return z[a:], v[a:]
        return tuple(highpassed(x[a:], fs, high_pass, edges) for x in (z, v))
    scored = np.ones(n - a - 1, dtype=bool)
    scored[:int(grey_box.SETTLE_S * fs)] = False
    seg = grey_box.Segment(0.0, axle(states[:, L.Z2], states[:, L.VZ2]), axle(states[:, L.Z3], states[:, L.VZ3]),
                           codes[a:] * hal.DAC_VREF_V / hal.DAC_FULL_SCALE, lagged(acc[a:, 2]), lagged(acc[a:, 1]),
                           scored, grey_box._scoring(stroke[a:], fs))
    return grey_box.Data(fs, [seg], n - a, 0, 2)


def highpassed(x, fs, hz, edges):
    """``x`` high-passed at ``hz``, zero phase (2nd-order Butterworth), its ends treated as
    ``edges`` says: "pad", the pipeline's (``grey_box.highpassed``); "gust",
    Gustafsson's initial conditions (no padding); "detrend", the least-squares line taken
    out first, then Gustafsson's."""
    if edges == "pad":
        return grey_box.highpassed(x, fs, hz)
    if edges == "detrend":
        x = signal.detrend(x, type="linear")
    b, a = signal.butter(2, hz, "highpass", fs=fs)
    return signal.filtfilt(b, a, x, method="gust")


def report(revision, outcomes):
    names = outcomes[0].names
    pinned = np.array([o.pinned for o in outcomes])
    inside = np.array([o.inside for o in outcomes])
    error = np.abs(np.array([o.error for o in outcomes]))
    width = np.array([o.ci95 / np.abs(o.value) for o in outcomes])
    print(f"\nrevision {revision}: {len(outcomes)} bikes, {tuple(outcomes[0].names)} free")
    print(f"{'parameter':<28} {'pinned':>7} {'coverage':>9} {'|err| med':>10} {'|err| max':>10} {'±95 % med':>10}")
    for i, name in enumerate(names):
        p = pinned[:, i]
        cov = f"{inside[p, i].sum()}/{p.sum()}" if p.any() else "-"
        med = f"{np.median(error[p, i]):.1%}" if p.any() else "-"
        top = f"{error[p, i].max():.1%}" if p.any() else "-"
        wid = f"{np.median(width[p, i]):.1%}" if p.any() else "-"
        print(f"{name:<28} {p.sum():>4}/{len(p):<2} {cov:>9} {med:>10} {top:>10} {wid:>10}")
    print(f"all pinned pairs: coverage {inside[pinned].mean():.1%} ({inside[pinned].sum()}/{pinned.sum()})")
    print(f"fit time median {np.median([o.fit_s for o in outcomes]):.1f} s, max {max(o.fit_s for o in outcomes):.1f} s; "
          f"held-out VAF median {np.median([o.vaf_held for o in outcomes]):.2f} %, "
          f"min {min(o.vaf_held for o in outcomes):.2f} %; damper on the dyno's grid "
          f"{np.median([o.damper_error for o in outcomes]):.1%} rms off (median), "
          f"{max(o.damper_error for o in outcomes):.1%} (worst)", flush=True)
    if outcomes[0].design is not None:
        worst = max(abs(r - 1) for o in outcomes for r, _, _ in o.design.values())
        extra = sum(max(0, b - bt) for o in outcomes for _, b, bt in o.design.values())
        print(f"LQR on the identified bike against the true bike's design: Wk RMS worst {worst:.2%} off, "
              f"{extra} more bottom-outs in all", flush=True)
    print(flush=True)


if __name__ == "__main__":
    sys.exit(main())
