"""Clairvoyant control: the currents a controller would command if it knew the bike's exact
state, the damper's exact model and the whole road ahead.

    .venv/bin/python benchmarks/clairvoyant.py [--scenario NAME ...] [--knot MS]
                                               (~4 minutes per scenario on 2 cores)

``ceiling.py`` tries laws of the true states. This script drops the law and
optimises the current itself, on the plant, for the bench's seeded ride: one level per
knot (default 5 ms; the W-Box and the damper answer in < 15 ms), 0 to 2 A (the W-Box's
whole range; the coil's 1 A continuous rating is *not* enforced, so the figure is
generous). The price of a plan is the bench's own index — Σ Wk(a_saddle)² over the ride —
plus a price on the depth inside a bump stop far above any comfort gain, so that no plan
buys comfort with bottom-outs; on the pedalling scenario it is the energy the damper
dissipates (the bob energy). Three controllers:

- ``polish``: L-BFGS-B on every knot of the whole ride at once (bounds 0-2 A), the gradient
  by one-sided differences, each knot's change ridden for 1.5 s from its snapshot of the
  nominal ride (every difference is one bike of a parallel batch);
- ``mpc``: receding horizon (model-predictive control with a perfect model and preview):
  every knot, 256 candidate plans for the next 25 knots refined by 3 rounds of the
  cross-entropy method, the first knot of the best applied; a start for the polish
  (``--start mpc``) to check that it does not depend on where it starts;
- ``causal`` (``--causal KNOTS``): no future the bike could not sense. Every 20 ms the
  plan for the next KNOTS is polished on the inputs a controller with perfect sensors
  could foresee — the true state, the rear road up to one wheelbase ahead (where the front
  wheel has been), the front road held where it is — and its first 20 ms ride the true
  road. It is one controller, so what it reaches is achievable, not a bound; without the
  preview (``--blind``) it is worse than passive (+27.6 % on iso-d-5): planning on a road
  held still is certainty equivalence, and the road does not hold still.

The chosen currents are replayed from rest by ``ceiling.ride`` (``simulate``: an independent
run) and scored with ``tools.bench.metrics.indices``, beside the best constant current of a sweep (the
best passive setting, on the same plant). What this is not: a proof (an optimiser can miss
a better plan) but the strongest controller we can build, and more than any causal one can
know. Measured on iso-c-5: the finer the knot, the better (20, 10, 5, 2 ms: −16.0, −20.3,
−22.4, −23.3 % Wk RMS against 0 A), and at 20 ms the polish from the MPC's plan lands where
the polish from 0 A does (−15.4 against −16.0 %).
"""
import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba.extending import register_jitable
from scipy.optimize import minimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emulator.plant import integrator, layout as L  # noqa: E402
from emulator.plant.jit import parallel_kernel  # noqa: E402
from benchmarks.ceiling import ride  # noqa: E402
from emulator.plant.simulation import TICK_S, Plant, ride_inputs  # noqa: E402
from tools.bench import metrics, scenarios  # noqa: E402
from tools.bench.recording import SETTLE_S  # noqa: E402

ROUGH = ("iso-c-3", "iso-c-5", "iso-c-8", "iso-d-3", "iso-d-5", "iso-d-8")
KNOT_TICKS = 5                  # one current level per 5 ms
HORIZON_KNOTS = 25              # for --start mpc: 0.5 s at --knot 20, a body period and a half
PLANS, ROUNDS, ELITE = 256, 3, 16
MAX_A = 2.0
SPREAD_A = 0.6
STOP_PRICE = 1e4                # (m/s²)²·ticks per bump-stop entry: over any horizon's comfort cost
DEPTH_PRICE = 1e9               # per m²·tick inside a bump stop: 5 mm for 20 ms costs 5e5
WINDOW_TICKS = 1500             # 1.5 s: how far a knot's change is followed for its gradient
STEP_A = 0.05
POLISH_ITERATIONS = 150
CURRENTS = (0.0, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0)
SNAP_COST, SNAP_DEPTH, SNAP_ENTRIES, SNAP_STOP = range(4)
REPLAN_TICKS = 20              # the causal controller plans afresh every 20 ms


@register_jitable
def _snapshot(into_s, into_z, into_k, s, z, acc, depth, n, was):
    into_s[:] = s
    into_z[:] = z
    into_k[SNAP_COST], into_k[SNAP_DEPTH], into_k[SNAP_ENTRIES], into_k[SNAP_STOP] = acc, depth, n, was


@parallel_kernel
def _ride(start, s0, z0, stop0, p, ug, sub, plans, knot, h, sos, limits, snap_s, snap_z, snap_k):
    """Row j of ``plans`` (amps, one level per ``knot`` ticks) from tick start[j] and the
    state s0[j], Wk filter state z0[j], in-stop flag stop0[j]. Snapshots at the start and
    after every knot i (index i + 1): the state, the filter state, and the running
    (Σ Wk(a_saddle)², Σ depth² inside a bump stop, bump-stop entries, in-stop flag).
    ``limits`` = (front travel, rear travel, bump-stop engagement, W-Box A per V)."""
    for j in numba.prange(plans.shape[0]):
        s = s0[j].copy()
        z = z0[j].copy()
        work = np.empty((integrator.SCRATCH_ROWS, L.NSTATE))
        out = np.empty(L.NOUTPUT)
        acc, depth, n, was = 0.0, 0.0, 0, stop0[j]
        _snapshot(snap_s[j, 0], snap_z[j, 0], snap_k[j, 0], s, z, acc, depth, n, was)
        for i in range(plans.shape[1]):
            cmd = plans[j, i] / limits[3]
            for t in range(knot):
                a = start[j] + i * knot + t
                integrator.bike_tick(s, p, ug[a * sub:(a + 1) * sub + 1], cmd, h, work, out)
                x = out[L.O_ACC_SADDLE]
                for q in range(sos.shape[0]):       # scipy's sosfilt: transposed direct form II
                    y = sos[q, 0] * x + z[q, 0]
                    z[q, 0] = sos[q, 1] * x - sos[q, 4] * y + z[q, 1]
                    z[q, 1] = sos[q, 2] * x - sos[q, 5] * y
                    x = y
                acc += x * x
                over = max(out[L.O_TRAVEL_F] - limits[0], out[L.O_TRAVEL_R] - limits[1]) + limits[2]
                if over > 0.0:
                    depth += over * over
                    if not was:
                        n += 1
                was = over > 0.0
            _snapshot(snap_s[j, i + 1], snap_z[j, i + 1], snap_k[j, i + 1], s, z, acc, depth, n, was)


class Optimiser:
    """One ride's currents, one level per knot: ``mpc()`` (receding horizon) and
    ``polish(plan)`` (L-BFGS-B on the whole ride)."""

    def __init__(self, scenario, seconds, bob, plans=PLANS, rounds=ROUNDS, horizon=HORIZON_KNOTS,
                 knot=KNOT_TICKS, seed=0):
        self.plans, self.rounds, self.horizon, self.knot = plans, rounds, horizon, knot
        self.window = WINDOW_TICKS // knot
        plant = Plant()
        p = plant.P[0]
        self.p, self.h, self.sub = p, plant.h, plant.substeps
        self.knots = int(round(seconds / plant.tick_s)) // knot
        total = (self.knots + max(horizon, self.window)) * knot
        self.u = ride_inputs(plant, scenario.ride(), total)[0]
        self.sos = np.ascontiguousarray(metrics.wk_digital(1.0 / plant.tick_s))
        self.limits = np.array([p[L.P_TRAVEL_F], p[L.P_TRAVEL_R], p[L.P_BS_ENGAGE], p[L.P_DRV_GAIN]])
        self.bob = bob
        self.rng = np.random.default_rng(seed)
        self.rest = (plant.S[0].copy(), np.zeros((self.sos.shape[0], 2)), False)
        self.preview_ticks = int(round(plant.wheelbase_m / scenario.speed_ms / plant.tick_s)) \
            if scenario.speed_ms > 0 else 0

    def ride(self, knot0, states, plans, u=None):
        """Snapshots of every plan from knot knot0[j] and state states (s, z, stop) per row,
        on the inputs u (default: the ride's own, from its start)."""
        m, k = plans.shape
        snap_s, snap_z = np.empty((m, k + 1, L.NSTATE)), np.empty((m, k + 1) + self.sos.shape[:1] + (2,))
        snap_k = np.empty((m, k + 1, 4))
        s0, z0, stop0 = states
        _ride(np.asarray(knot0, dtype=np.int64) * self.knot, s0, z0, np.asarray(stop0, dtype=np.bool_),
              self.p, self.u if u is None else u, self.sub, np.ascontiguousarray(plans), self.knot, self.h, self.sos,
              self.limits, snap_s, snap_z, snap_k)
        return snap_s, snap_z, snap_k

    def price(self, snap_s, snap_k, i, i0=0):
        """The price between snapshots i0 and i of each row (i, i0: scalars or per-row
        indices; one row with index arrays prices windows of that one ride)."""
        rows = np.arange(snap_s.shape[0])
        d = snap_k[rows, i] - snap_k[rows, i0]
        comfort = (snap_s[rows, i, L.E_MR] - snap_s[rows, i0, L.E_MR]) if self.bob else d[:, SNAP_COST]
        return comfort + DEPTH_PRICE * d[:, SNAP_DEPTH]

    def mpc(self):
        s, z, stop = self.rest
        best = np.zeros(self.horizon)
        chosen = np.empty(self.knots)
        for k in range(self.knots):
            mean, spread = np.append(best[1:], best[-1]), np.full(self.horizon, SPREAD_A)
            top, top_price = mean, np.inf
            for r in range(self.rounds):
                plans = np.clip(mean + spread * self.rng.standard_normal((self.plans, self.horizon)), 0.0, MAX_A)
                plans[0] = top
                if r == 0:          # the obvious ones always compete: soft, firm
                    plans[1], plans[2] = 0.0, MAX_A
                m = self.plans
                snap_s, _, snap_k = self.ride(np.full(m, k), (np.tile(s, (m, 1)), np.tile(z, (m, 1, 1)),
                                                              np.full(m, stop)), plans)
                prices = self.price(snap_s, snap_k, self.horizon) + STOP_PRICE * snap_k[:, -1, SNAP_ENTRIES]
                order = np.argsort(prices)
                if prices[order[0]] < top_price:
                    top, top_price = plans[order[0]].copy(), prices[order[0]]
                elite = plans[order[:ELITE]]
                mean, spread = elite.mean(axis=0), np.maximum(elite.std(axis=0), 0.05)
            best = top
            chosen[k] = top[0]
            snap_s, snap_z, snap_k = self.ride([k], (s[None], z[None], [stop]), top[None, :1])
            s, z, stop = snap_s[0, 1], snap_z[0, 1], bool(snap_k[0, 1, SNAP_STOP])
        return chosen

    def polish(self, plan, iterations=POLISH_ITERATIONS, u=None, state=None):
        """L-BFGS-B on the price of ``plan`` ridden on the inputs u from ``state`` (default:
        the whole ride from rest). The gradient by one-sided differences, each knot's
        change followed for WINDOW_TICKS from its snapshot of the nominal ride (the bike
        forgets a brief change within a second or so)."""
        s, z, stop = state or self.rest
        n = plan.size
        w = min(self.window, n)
        rows = np.arange(n)
        ends = np.minimum(w, n - rows)

        def price_and_gradient(x):
            snap_s, snap_z, snap_k = self.ride([0], (s[None], z[None], [stop]), x[None], u)
            padded = np.append(x, np.full(w, x[-1]))
            plans = np.stack([padded[k:k + w] for k in rows])
            step = np.where(x + STEP_A <= MAX_A, STEP_A, -STEP_A)
            plans[:, 0] += step
            ps, _, pk = self.ride(rows, (snap_s[0, :-1], snap_z[0, :-1], snap_k[0, :-1, SNAP_STOP]), plans, u)
            base = self.price(snap_s, snap_k, rows + ends, rows)   # the nominal ride over each window
            return self.price(snap_s, snap_k, n)[0], (self.price(ps, pk, ends) - base) / step

        res = minimize(price_and_gradient, plan, jac=True, method="L-BFGS-B",
                       bounds=[(0.0, MAX_A)] * n, options={"maxiter": iterations})
        return res.x

    def foreseen(self, knot, knots):
        """The inputs a causal controller can foresee at knot ``knot`` for ``knots`` knots:
        the front road as it is now (its future unknown: height held, rate 0), the rear
        road up to one wheelbase ahead (the front wheel has been there), then held; the
        rider's forces as they will be."""
        sub, t0 = self.sub, knot * self.knot
        u = self.u[t0 * sub:(t0 + knots * self.knot) * sub + 1].copy()
        u[1:, L.RF], u[1:, L.RFD] = u[0, L.RF], 0.0
        seen = min(self.preview_ticks * sub, u.shape[0] - 1)
        u[seen + 1:, L.RR], u[seen + 1:, L.RRD] = u[seen, L.RR], 0.0
        return u

    def causal(self, horizon_knots, iterations=8):
        """Receding horizon on what a causal controller with perfect sensors can know: the
        true state and ``foreseen`` inputs. Every REPLAN_TICKS the plan for the next
        ``horizon_knots`` is polished on the foreseen inputs (from the last plan, shifted),
        and its first REPLAN_TICKS ride the true road."""
        every_knots = max(1, REPLAN_TICKS // self.knot)
        state = self.rest
        plan = np.zeros(horizon_knots)
        chosen = np.empty(self.knots)
        for k in range(0, self.knots, every_knots):
            shifted = np.append(plan[every_knots:], np.full(every_knots, plan[-1]))
            plan = self.polish(shifted, iterations, self.foreseen(k, 2 * horizon_knots), state)
            m = min(every_knots, self.knots - k)
            chosen[k:k + m] = plan[:m]
            snap_s, snap_z, snap_k = self.ride([k], tuple(np.asarray(x)[None] for x in state), plan[None, :m])
            state = (snap_s[0, m], snap_z[0, m], bool(snap_k[0, m, SNAP_STOP]))
        return chosen


def score(scenario, seconds, amps_per_tick):
    """Replay currents (N bikes × ticks, A) from rest (``ceiling.ride``): the indices per bike."""
    last = amps_per_tick.shape[1] - 1

    def command(plant):
        volts = amps_per_tick / plant.P[0, L.P_DRV_GAIN]
        return lambda k, obs: volts[:, min(k, last)]

    obs, states, fs = ride(scenario.name, amps_per_tick.shape[0], command, seconds)
    p = Plant().P[0]
    return [metrics.indices(obs[:, j], states[[0, -1], j], fs, p[L.P_TRAVEL_F], p[L.P_TRAVEL_R],
                            p[L.P_BS_ENGAGE], scenario.pedalling) for j in range(obs.shape[1])]


def per_tick(plan, knot, ticks):
    """A plan (A per knot of ``knot`` ticks) as currents per tick, the last level held."""
    amps = np.repeat(plan, knot)
    return np.append(amps, np.full(ticks - amps.size, plan[-1]))


def at_least(low, kind=int):
    """An argparse type: a number of ``kind`` not below ``low``."""
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text}") from None
        if not value >= low:
            raise argparse.ArgumentTypeError(f"{text} is below {low}")
        return value
    return parse


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", nargs="+", choices=list(scenarios.SCENARIOS), metavar="NAME",
                    default=list(ROUGH) + ["pedalling-90"])
    ap.add_argument("--seconds", type=at_least(0.6, float), default=None,
                    help="ride length (default: the scenario's)")
    ap.add_argument("--plans", type=at_least(ELITE), default=PLANS, help="candidate plans per round")
    ap.add_argument("--rounds", type=at_least(1), default=ROUNDS, help="cross-entropy rounds per knot")
    ap.add_argument("--horizon", type=at_least(1), default=HORIZON_KNOTS, help="knots looked ahead by --start mpc")
    ap.add_argument("--knot", type=at_least(1), default=KNOT_TICKS, help="ticks (ms) a current level lasts")
    ap.add_argument("--iterations", type=at_least(0), default=POLISH_ITERATIONS,
                    help="L-BFGS-B iterations of the whole-ride polish (0: no polish)")
    ap.add_argument("--start", choices=("mpc", "soft"), default="soft",
                    help="what the whole-ride polish starts from: the receding-horizon plan or 0 A")
    ap.add_argument("--causal", type=at_least(0), metavar="KNOTS", default=0,
                    help="also a causal controller with perfect sensors, its horizon KNOTS long")
    ap.add_argument("--blind", action="store_true",
                    help="the causal controller does not see the rear road ahead (no front-wheel preview)")
    a = ap.parse_args(argv)
    key = {False: "wk_rms_saddle_ms2", True: "bob_energy_j"}
    for sc in scenarios.pick(a.scenario):
        seconds = a.seconds or sc.duration_s
        ticks = int(round(seconds / TICK_S))
        t0 = time.perf_counter()
        opt = Optimiser(sc, seconds, sc.pedalling, a.plans, a.rounds, a.horizon, a.knot)
        if a.blind:
            opt.preview_ticks = 0
        start = opt.mpc() if a.start == "mpc" else np.zeros(opt.knots)
        plans = {a.start: start}
        if a.iterations:
            plans["polished"] = opt.polish(start, a.iterations)
        if a.causal:
            plans["blind" if a.blind else "causal"] = opt.causal(a.causal)
        amps = np.vstack([np.repeat(np.asarray(CURRENTS)[:, None], ticks, axis=1)]
                         + [per_tick(x, a.knot, ticks) for x in plans.values()])
        res = score(sc, seconds, amps)
        k = key[sc.pedalling]
        passive = res[:len(CURRENTS)]
        j = min(range(len(passive)), key=lambda i: passive[i][k])
        best = passive[j]
        cells = []
        for (name, plan), r in zip(plans.items(), res[len(CURRENTS):]):
            rms_a = float(np.sqrt(np.mean(per_tick(plan, a.knot, ticks)[round(SETTLE_S / TICK_S):] ** 2)))
            cells.append(f"{name} {r[k]:.3f} ({r[k] / best[k] - 1:+.1%}, {r['bottom_outs']} bottom-outs, "
                         f"rms {rms_a:.2f} A)")
        print(f"{sc.name}: {k} at 0 A {passive[0][k]:.3f}, best passive {CURRENTS[j]:g} A {best[k]:.3f} "
              f"({best['bottom_outs']} bottom-outs); clairvoyant: " + "; ".join(cells)
              + f" [{time.perf_counter() - t0:.0f} s]", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
