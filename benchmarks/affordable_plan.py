"""What a receding-horizon plan reaches on a compute budget: the causal controller's
knowledge, a board's arithmetic.

    .venv/bin/python benchmarks/affordable_plan.py [--roads iso-c-5 iso-d-5] [--seconds S]
                                                   [--budgets M:H ...] [--replan MS]

``clairvoyant.py --causal`` plans on what perfect sensors could know: the true state and
the rear road up to a wheelbase ahead (where the front wheel has been). It polishes each
plan with L-BFGS-B, hundreds of rides of the model for every 20 ms. This script gives that
planner a budget. Every ``--replan`` ms, M candidate plans of H knots (5 ms each) are
ridden on the plant's own model from the true state, on the inputs foreseen
(``Optimiser.foreseen``), and priced as ``clairvoyant.py``'s receding horizon prices them
(Σ Wk(a)², the bump stops' depth and entries). The cheapest one's first ``--replan`` ms ride the true road.
The candidates are:
- the last plan, shifted;
- 0 A and 2 A held;
- the shifted plan with Gaussian steps (SPREAD_A, seeded) for the rest.

The cost is M·H·5 ms of model riding per ``--replan`` ms: model-milliseconds per tick. It
is scored from rest on the plant (``clairvoyant.score``) against the best held current,
as the bounds table scores the causal column (docs/results.md, "A plan on a budget").

The model here is the plant itself: the most any budget could buy. A board's model would be
coarser.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.clairvoyant import (CURRENTS, KNOT_TICKS, MAX_A, SNAP_ENTRIES, SNAP_STOP,  # noqa: E402
                                    SPREAD_A, STOP_PRICE, Optimiser, per_tick, score)
from emulator.plant.simulation import TICK_S  # noqa: E402
from tools.bench import scenarios  # noqa: E402

BUDGETS = ("4:5", "4:20", "16:20", "64:25", "256:25")
REPLAN_MS = 20


def choose(opt, state, k, previous, plans, horizon, rng):
    """The cheapest of ``plans`` candidate plans of ``horizon`` knots from ``state`` at knot
    ``k`` (``previous``: the last plan, already shifted to start at k), ridden on the
    inputs foreseen there."""
    trial = np.clip(previous + SPREAD_A * rng.standard_normal((plans, horizon)), 0.0, MAX_A)
    trial[0] = previous
    if plans > 2:
        trial[1], trial[2] = 0.0, MAX_A
    s, z, stop = state
    snap_s, _, snap_k = opt.ride(np.zeros(plans, dtype=int), (np.tile(s, (plans, 1)), np.tile(z, (plans, 1, 1)),
                                                              np.full(plans, stop)), trial, opt.foreseen(k, 2 * horizon))
    prices = opt.price(snap_s, snap_k, horizon) + STOP_PRICE * snap_k[:, -1, SNAP_ENTRIES]
    return trial[int(np.argmin(prices))]


def shift(plan, knots):
    """A plan ``knots`` later: its tail, the last level held."""
    return np.append(plan[knots:], np.full(min(knots, plan.size), plan[-1]))[:plan.size]


def advance(opt, state, k, levels):
    """The true ride from ``state`` at knot k through ``levels`` (A per knot): the state after."""
    s, z, stop = state
    snap_s, snap_z, snap_k = opt.ride([k], (s[None], z[None], [stop]), np.asarray(levels, dtype=float)[None])
    m = len(levels)
    return snap_s[0, m], snap_z[0, m], bool(snap_k[0, m, SNAP_STOP])


def plan_on_budget(opt, plans, horizon, replan_knots, seed=0):
    """The currents (A per knot) of the budgeted receding-horizon controller."""
    rng = np.random.default_rng(seed)
    state = opt.rest
    plan = np.zeros(horizon)
    chosen = np.empty(opt.knots)
    for k in range(0, opt.knots, replan_knots):
        plan = choose(opt, state, k, shift(plan, replan_knots), plans, horizon, rng)
        m = min(replan_knots, opt.knots - k)
        chosen[k:k + m] = plan[:m]
        state = advance(opt, state, k, plan[:m])
    return chosen


def against_held(sc, seconds, plans):
    """Each plan (A per knot) ridden from rest on the plant beside every held current
    (``clairvoyant.score``): (the plans' indices, the best held current's index in
    CURRENTS, its indices)."""
    ticks = int(round(seconds / TICK_S))
    amps = np.vstack([np.repeat(np.asarray(CURRENTS)[:, None], ticks, axis=1)]
                     + [per_tick(c, KNOT_TICKS, ticks) for c in plans])
    res = score(sc, seconds, amps)
    held = res[:len(CURRENTS)]
    j = min(range(len(held)), key=lambda i: held[i]["wk_rms_saddle_ms2"])
    return res[len(CURRENTS):], j, held[j]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--roads", nargs="+", default=["iso-c-5", "iso-d-5"])
    ap.add_argument("--seconds", type=float, default=None, help="ride length (default: the scenario's)")
    ap.add_argument("--budgets", nargs="+", default=list(BUDGETS), metavar="M:H",
                    help="candidate plans per replan : knots (5 ms) each looks ahead")
    ap.add_argument("--replan", type=int, default=REPLAN_MS, help="ms between plans (a multiple of 5)")
    a = ap.parse_args(argv)
    replan_knots = max(1, a.replan // KNOT_TICKS)
    try:
        budgets = [tuple(int(x) for x in b.split(":")) for b in a.budgets]
    except ValueError:
        ap.error("--budgets: each is PLANS:KNOTS, two whole numbers")
    for plans, horizon in budgets:
        if plans < 1 or horizon < replan_knots:
            ap.error(f"--budgets {plans}:{horizon}: at least one plan, and a horizon no shorter than the "
                     f"{replan_knots} knots between plans")
    print(f"replan every {replan_knots * KNOT_TICKS} ms, knots of {KNOT_TICKS} ms; cost in model-ms per ms")
    for name in a.roads:
        sc = scenarios.SCENARIOS[name]
        seconds = a.seconds or sc.duration_s
        ticks = int(round(seconds / TICK_S))
        opt = Optimiser(sc, seconds, False)
        chosen = []
        for plans, horizon in budgets:
            t0 = time.perf_counter()
            chosen.append(plan_on_budget(opt, plans, horizon, replan_knots))
            chosen[-1] = (plans, horizon, chosen[-1], time.perf_counter() - t0)
        res, j, held = against_held(sc, seconds, [c[2] for c in chosen])
        best = held["wk_rms_saddle_ms2"]
        print(f"\n{name}: best held current {CURRENTS[j]:g} A, Wk RMS {best:.4f} m/s², "
              f"{held['bottom_outs']} bottom-outs")
        print(f"  {'plans':>5} {'knots':>5} {'horizon':>8} {'cost/tick':>9} {'Wk RMS':>8} {'bottom-outs':>11} "
              f"{'rms A':>6} {'took':>6}")
        for (plans, horizon, c, took), r in zip(chosen, res):
            cost = plans * horizon * KNOT_TICKS / (replan_knots * KNOT_TICKS)
            rms_a = float(np.sqrt(np.mean(per_tick(c, KNOT_TICKS, ticks) ** 2)))
            print(f"  {plans:>5} {horizon:>5} {horizon * KNOT_TICKS:>6} ms {cost:>9.0f} "
                  f"{r['wk_rms_saddle_ms2'] / best - 1:>+8.1%} {r['bottom_outs']:>11} {rms_a:>6.2f} {took:>5.0f}s",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
