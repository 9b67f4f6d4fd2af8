"""``mrs logs advise``: the ride ridden again by every strategy, and the rider's own tuned
a little further, on its replay — so the tuner is told what would have been better.

On the replay's road (``tools.replay.replay``) the bench rides, with the firmware itself
on the emulated board of the log's revision:
- the rider's setting: the log's strategy with the log's setup (its setup page);
- every strategy of the bench at its shipped parameters;
- a short optimisation of the strategy in use over its knobs (KNOBS), from the
  rider's values, by ``mrs sweep --optimize``'s differential evolution
  (``tools.sweep.sweep_optimize``) on the sweep's local processes.

They are ranked by Wk RMS with bottom-outs as a constraint: a setting that bottoms out
more often than the rider's comes after every one that does not. A long ride is ridden
on WINDOWS evenly spaced windows of WINDOW_S (its Wk RMS the windows' RMS, its
bottom-outs their sum); one up to WHOLE_S is ridden whole.
"""
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from firmware import params as table
from tools.bench import scenarios, suite
from tools.replay import replay
from tools.field import parameters
from tools.sweep import sweep_backends, sweep_plan
from tools.sweep.sweep_optimize import Optimisation
from tools.sweep.sweep_plan import Axis, Ride
from tools.errors import UserError

WHOLE_S = 120.0
WINDOWS = 8
WINDOW_S = 30.0
LEAD_M = 2.0                 # road kept before a window's start: the rear wheel's and the settling's
INDEX = "wk_rms_saddle_ms2"
# the parameters each strategy's law reads beyond the soft setting (firmware.control)
KNOBS = {
    "passive-soft": ("soft_ma",), "passive-medium": ("medium_ma",), "passive-firm": ("firm_ma",),
    "onoff": ("onoff_on_mg", "firm_ma"), "skyhook": ("firm_ma",), "skyhook-cont": ("sky_gain", "firm_ma"),
    "groundhook": ("ground_gain", "firm_ma"), "hybrid": ("sky_gain", "ground_gain", "hybrid_alpha"),
    "preview": ("preview_mg", "firm_ma"), "antibob": ("bob_mg", "bob_gain"),
    "clipped-optimal": ("co_v_saddle", "co_v_rel", "co_a_saddle", "co_a_rear"),
    "observer": ("obs_k_x", "obs_k_v", "obs_k_s", "obs_k_w"),
    "whole-bike": ("wb_k_x", "wb_k_v", "wb_k_s", "wb_k_w", "wb_k_p", "wb_k_f", "wb_dead_ma"),
}


@dataclass
class Setting:
    label: str                   # "yours", "shipped", "tuned"
    strategy: str
    values: tuple                # ((name, raw), ...) over the firmware's defaults
    wk: float = math.nan
    bottom_outs: int = 0

    def shown(self):
        """Its knobs in physical units (a knob it leaves at the default, the default's)."""
        values = dict(self.values)
        return ", ".join(f"{n} = {parameters.shown(n, values.get(n, table.BY_NAME[n].default))}"
                         for n in KNOBS.get(self.strategy, ()))


def windows(rp):
    """(start_m, duration_s) of the stretches ridden: the whole ride, or WINDOWS of a long one."""
    if rp.duration_s <= WHOLE_S:
        return [(0.0, float(rp.x[-1] / rp.speed_ms))]       # as mrs bench --road rides the file
    starts = np.linspace(0.0, rp.duration_s - WINDOW_S, WINDOWS)
    return [(float(s * rp.speed_ms), WINDOW_S) for s in starts]


def write_windows(rp, folder):
    """Each window as a road file of its own (its start at height 0, LEAD_M before it
    kept for the rear wheel, ending where the window does): the scenario names a sweep's
    rides carry."""
    names = []
    for k, (start, seconds) in enumerate(windows(rp)):
        keep = (rp.x >= start - LEAD_M) & (rp.x <= start + seconds * rp.speed_ms)
        x, z = rp.x[keep], rp.z[keep]
        z = z - np.interp(start, x, z)
        path = Path(folder) / f"window-{k:02d}.csv"
        scenarios.write_csv(path, x, z, [f"{rp.name}, window {k + 1}"], rp.speed_ms, start)
        names.append(scenarios.ROAD_PREFIX + str(path))
    return names


def yours(rf):
    """The rider's setting: the log's strategy and every setup value unlike the
    defaults (``replay.setup``)."""
    strategy, values = replay.setup(rf)
    return Setting("yours", strategy, tuple(values.items()))


def _axes(strategy, values):
    """The optimisation's axes and bounds (raw): each knob from half to twice the rider's
    value (in magnitude, its sign kept), a knob at 0 within a tenth of its range either
    side; within the parameter's range."""
    rows = {r.name: r for r in sweep_plan.rows()}
    mine = dict(values)
    axes, bounds = [], []
    for name in KNOBS.get(strategy, ()):
        row = rows[name]
        v = mine.get(name, row.default)
        reach = (row.max - row.min) // 10
        lo, hi = sorted((v // 2, 2 * v)) if v else (-reach, reach)
        lo, hi = max(lo, row.min), min(hi, row.max)
        if hi > lo:
            axes.append(Axis(row, (v,)))
            bounds.append((lo, hi))
    return axes, bounds


def advise(rf, rp, bike, jobs=2, generations=3, popsize=3, seed=1, progress=None):
    """The settings ridden on ``rp`` (the replay of ``rf``), ranked: (ranked Settings,
    the rider's, the windows ridden)."""
    mine = yours(rf)
    revision = rf.revision
    strategies = suite.pick_strategies(None)
    with tempfile.TemporaryDirectory() as folder:
        names = write_windows(rp, folder)
        backend = sweep_backends.backend(None, jobs)
        ridden = {}                 # every generation asks for the baseline again: ridden once

        def ride_all(rides):
            todo = list({r.key: r for r in rides if r.key not in ridden}.values())
            for ride, row, _ in backend.run(todo, None, bike, revision):
                if row is None:
                    raise UserError(f"a ride of the advice failed twice ({ride.key})")
                ridden[ride.key] = row
                if progress:
                    progress(1)
            return {r.key: ridden[r.key] for r in rides}

        try:
            # the rider's setting at the shipped values is ridden once, as theirs
            settings = [mine] + [Setting("shipped", s, ()) for s in strategies
                                 if (s, ()) != (mine.strategy, mine.values)]
            rows = ride_all([Ride(s.strategy, n, seed, s.values) for s in settings for n in names])
            for s in settings:
                _score(s, [rows[Ride(s.strategy, n, seed, s.values).key] for n in names])
            tuned = _tuned(mine, names, seed, ride_all, generations, popsize) if generations else None
        finally:
            backend.close()
    if tuned is not None:
        settings.append(tuned)
    return rank(settings, mine), mine, windows(rp)


def _tuned(mine, names, seed, ride_all, generations, popsize):
    axes, bounds = _axes(mine.strategy, mine.values)
    if not axes:
        return None
    fixed = tuple((n, r) for n, r in mine.values if n not in {a.name for a in axes})
    held = [Axis(parameters.find(sweep_plan.rows(), n), (r,)) for n, r in fixed]
    opt = Optimisation(axes + held, bounds + [(r, r) for _, r in fixed], names, [seed], mine.strategy,
                       mine.strategy, INDEX, 0, ride_all)
    best, _ = opt.run(generations, popsize)
    ridden = tuple(zip([a.name for a in axes + held], best))
    tuned = Setting("tuned", mine.strategy, ridden)
    rows = ride_all([Ride(mine.strategy, n, seed, ridden) for n in names])
    _score(tuned, [rows[Ride(mine.strategy, n, seed, ridden).key] for n in names])
    return tuned


def _score(setting, rows):
    setting.wk = float(np.sqrt(np.mean([r[INDEX] ** 2 for r in rows])))
    setting.bottom_outs = int(sum(r["bottom_outs"] for r in rows))


def rank(settings, mine):
    """Wk RMS first among those that bottom out no more than the rider's, then the rest."""
    def key(s):
        over = s.bottom_outs > mine.bottom_outs
        return over, s.bottom_outs if over else 0, s.wk
    return sorted(settings, key=key)


def advice(ranked, mine):
    """The advice in a line, and the rider's setting in another."""
    best = ranked[0]
    you = f"your setting: {mine.strategy} ({mine.shown() or 'its shipped values'}), Wk RMS {mine.wk:.3f} m/s², " \
          f"{mine.bottom_outs} bottom-out{'s' if mine.bottom_outs != 1 else ''}"
    if best is mine or (best.strategy == mine.strategy and best.wk >= mine.wk):
        return "on this ride, your setting is the best of those tried", you
    change = 100.0 * (best.wk / mine.wk - 1.0)
    what = f"{best.strategy}" + (f" with {best.shown()}" if best.shown() else "")
    return (f"on this ride, {what} ({best.label}): {change:+.0f} % Wk RMS, "
            f"{best.bottom_outs - mine.bottom_outs:+d} bottom-outs", you)
