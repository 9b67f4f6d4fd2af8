"""Can a small policy stand in for the plan? The budgeted planner distilled, DAgger-style.

    .venv/bin/python benchmarks/distil.py [--iterations 4] [--budget 1024:25] [--hidden 32]
                                          [--no-hysteresis] [--label-noise ROAD]

The expert is ``affordable_plan.choose`` at ``--budget`` (1024 plans of 25 knots every
20 ms reach −14.4 % and −23.8 % on iso-c-5 and iso-d-5, docs/results.md). The learner is
a one-hidden-layer ReLU network, small enough for the board, from features of the bike's
true state and the rear road's rate ahead (where the front wheel has been; 0 past the
wheelbase) to the current for the next knot (5 ms). DAgger (Ross, Gordon and Bagnell,
2011): the expert's own rides label the first data set. Then the learner rides, the expert
labels the states it reaches (every 20 ms), and the learner is fitted again on all the
labels so far.

The policy trains on the ISO C and D roads at 3, 5 and 8 m/s with road seeds the bench
does not use (+1000). It is scored on the bench's six ISO roads at their own seeds, from
rest on the plant, against the best held current, as the bounds table scores
(``clairvoyant.score``). ``--no-hysteresis`` leaves the Bouc-Wen state out of the
features: it is the one state a board would have to model rather than measure.
"""
import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.affordable_plan import advance, against_held, choose, shift  # noqa: E402
from benchmarks.clairvoyant import KNOT_TICKS, MAX_A, Optimiser  # noqa: E402
from benchmarks.execution_gap import true_state  # noqa: E402
from emulator.plant import bicycle, layout as L  # noqa: E402
from tools.bench import scenarios  # noqa: E402

ROUGH = ("iso-c-3", "iso-c-5", "iso-c-8", "iso-d-3", "iso-d-5", "iso-d-8")
LEADS_MS = (0, 10, 20, 30, 40, 60, 80, 100, 130, 160, 200)
REPLAN_KNOTS = 4
SEED_SHIFT = 1000


def features(opt, s, k, sag, hysteresis=True):
    """The policy's inputs at knot k in state s: the strut's extension past the sag and
    its rate at the wheel, the frame's velocities at the saddle and the bars, the pitch
    rate, both axles' velocities, the W-Box's current and eq (15)'s filtered one, the
    Bouc-Wen state (``hysteresis``), and the rear road's rate LEADS_MS ahead where the
    front wheel has seen it."""
    sites = np.zeros(4)
    x, v, v_saddle, v_wheel = true_state(s, opt.p, sag, sites)
    state = [x, v, v_saddle, sites[1], s[L.VPHI], s[L.VZ2], v_wheel, s[L.DRV], s[L.U]] \
        + ([s[L.ZBW]] if hysteresis else [])
    tick = k * KNOT_TICKS
    ahead = [opt.u[(tick + lead) * opt.sub, L.RRD] if lead <= opt.preview_ticks else 0.0 for lead in LEADS_MS]
    return np.array(state + ahead)


class Policy:
    """y = W2·relu(W1·x + b1) + b2 on standardised x, fitted by Adam on squared error."""

    def __init__(self, n_in, hidden, seed=0):
        rng = np.random.default_rng(seed)
        self.w1 = rng.normal(0, np.sqrt(2.0 / n_in), (hidden, n_in))
        self.b1 = np.zeros(hidden)
        self.w2 = rng.normal(0, np.sqrt(1.0 / hidden), hidden)
        self.b2 = 0.0
        self.mean, self.std = np.zeros(n_in), np.ones(n_in)

    def __call__(self, x):
        h = np.maximum(self.w1 @ ((x - self.mean) / self.std) + self.b1, 0.0)
        return float(np.clip(self.w2 @ h + self.b2, 0.0, MAX_A))

    def fit(self, X, y, steps=4000, batch=256, lr=3e-3, seed=0):
        rng = np.random.default_rng(seed)
        self.mean, self.std = X.mean(axis=0), X.std(axis=0) + 1e-9
        Z = (X - self.mean) / self.std
        params = [self.w1, self.b1, self.w2, np.array([self.b2])]
        m = [np.zeros_like(q) for q in params]
        v = [np.zeros_like(q) for q in params]
        for t in range(1, steps + 1):
            i = rng.integers(0, len(Z), batch)
            z, target = Z[i], y[i]
            pre = z @ params[0].T + params[1]
            h = np.maximum(pre, 0.0)
            out = h @ params[2] + params[3][0]
            e = (out - target) / batch
            g2, gb2 = h.T @ e, np.array([e.sum()])
            dh = np.outer(e, params[2]) * (pre > 0)
            grads = [dh.T @ z, dh.sum(axis=0), g2, gb2]
            for q, g, mq, vq in zip(params, grads, m, v):
                mq *= 0.9
                mq += 0.1 * g
                vq *= 0.999
                vq += 0.001 * g * g
                q -= lr * (mq / (1 - 0.9 ** t)) / (np.sqrt(vq / (1 - 0.999 ** t)) + 1e-8)
        self.w1, self.b1, self.w2, self.b2 = params[0], params[1], params[2], float(params[3][0])
        pred = np.array([self(x) for x in X])
        return float(np.sqrt(np.mean((pred - y) ** 2)))


def rollout(opt, budget, policy=None, hysteresis=True, seed=0, label=True):
    """One ride: the learner's (or, without ``policy``, the expert's) currents per knot,
    and (``label``) the expert's labels (features, current) every REPLAN_KNOTS at the
    states reached."""
    rng = np.random.default_rng(seed)
    plans, horizon = budget
    state = opt.rest
    sag = bicycle.rear_stroke(state[0], opt.p)[0]
    plan = np.zeros(horizon)
    chosen, X, y = np.empty(opt.knots), [], []
    for k in range(opt.knots):
        if k % REPLAN_KNOTS == 0 and (label or policy is None):
            plan = choose(opt, state, k, shift(plan, REPLAN_KNOTS), plans, horizon, rng)
            X.append(features(opt, state[0], k, sag, hysteresis))
            y.append(plan[0])
        level = plan[k % REPLAN_KNOTS] if policy is None else policy(features(opt, state[0], k, sag, hysteresis))
        chosen[k] = level
        state = advance(opt, state, k, [level])
    return chosen, X, y


def label_noise(name, budget, knots=800):
    """How far the expert's label at a state is from the expert's label at the same state
    with other random candidates: the expert's own ride on ``name``, relabelled every
    REPLAN_KNOTS with another seed. Returns (labels' RMS, the two's RMS difference, share
    of labels at 0 A)."""
    sc = scenarios.SCENARIOS[name]
    opt = Optimiser(sc, sc.duration_s, False)
    first, second = np.random.default_rng(0), np.random.default_rng(1)
    state, plan, a, b = opt.rest, np.zeros(budget[1]), [], []
    for k in range(0, min(knots, opt.knots), REPLAN_KNOTS):
        previous = shift(plan, REPLAN_KNOTS)
        plan = choose(opt, state, k, previous, *budget, first)
        a.append(plan[0])
        b.append(choose(opt, state, k, previous, *budget, second)[0])
        state = advance(opt, state, k, plan[:REPLAN_KNOTS])
    a, b = np.array(a), np.array(b)
    return float(np.sqrt(np.mean(a ** 2))), float(np.sqrt(np.mean((a - b) ** 2))), float(np.mean(a < 0.01))


def training_roads():
    sc = scenarios.SCENARIOS
    for name in ROUGH:
        base = sc[name]
        yield dataclasses.replace(base, name=f"{name}+{SEED_SHIFT}",
                                  road={**base.road, "seed": base.road["seed"] + SEED_SHIFT})


def evaluate(policy, hysteresis, budget):
    """Per bench road: (the policy's Wk RMS change, bottom-outs) against the best held current."""
    out = {}
    for name in ROUGH:
        sc = scenarios.SCENARIOS[name]
        chosen = rollout(Optimiser(sc, sc.duration_s, False), budget, policy, hysteresis, label=False)[0]
        (r,), _, held = against_held(sc, sc.duration_s, [chosen])
        out[name] = (r["wk_rms_saddle_ms2"] / held["wk_rms_saddle_ms2"] - 1, r["bottom_outs"])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=4)
    ap.add_argument("--budget", default="1024:25", metavar="M:H")
    ap.add_argument("--hidden", type=int, default=32)
    ap.add_argument("--no-hysteresis", action="store_true")
    ap.add_argument("--label-noise", metavar="ROAD", help="only measure the expert's label noise on ROAD")
    a = ap.parse_args(argv)
    budget = tuple(int(x) for x in a.budget.split(":"))
    if a.label_noise:
        rms, diff, zero = label_noise(a.label_noise, budget)
        print(f"{a.label_noise}, expert {a.budget}: labels {rms:.3f} A RMS, {zero:.0%} at 0 A; relabelled from the "
              f"same states with other candidates, {diff:.3f} A RMS apart")
        return 0
    hysteresis = not a.no_hysteresis
    roads = [(sc, Optimiser(sc, sc.duration_s, False)) for sc in training_roads()]
    X, y = [], []
    policy = None
    for it in range(a.iterations + 1):
        t0 = time.perf_counter()
        for sc, opt in roads:
            _, xs, ys = rollout(opt, budget, policy, hysteresis, seed=it)
            X += xs
            y += ys
        policy = Policy(len(X[0]), a.hidden, seed=it)
        rms = policy.fit(np.array(X), np.array(y))
        print(f"iteration {it}: {len(y)} labels, fit RMS {rms:.3f} A [{time.perf_counter() - t0:.0f} s]", flush=True)
        scores = evaluate(policy, hysteresis, budget)
        print("  bench roads: " + ", ".join(f"{n} {c:+.1%} ({b})" for n, (c, b) in scores.items()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
