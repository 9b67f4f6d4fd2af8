"""Which law past the clipped linear family: shapes and states compared at equal search
effort, on the firmware's own estimate, on the bench's board.

    .venv/bin/python benchmarks/law_family.py [--roads iso-c-5 iso-d-5] [--laws NAME ...]
                                              [--rounds 12] [--seed 1]
    (~45 s a law and road on 2 cores)

Every law reads the state the firmware estimates (``firmware.estimator``, as the
``observer`` strategy does; the law itself in floating point, ``execution_gap.FloatLaw``'s
way) and commands I = 0 + shape(|d|) where d·v > 0, else soft (0 A), 0-1 A, the coil's
limiter in place. d is a weighted sum of the states:

- four: the observer's (the rear strut's extension past the sag and rate, the frame's
  velocity at the saddle, the rear wheel's);
- six: those and two rates the board can make from its accelerometers, leaky-integrated
  over 2^8 ticks: the bars' velocity over the saddle's and the front axle's over the bars
  (the fork's rate) — ``firmware/control/whole_bike.py``'s.

The shapes: ``lin`` |d| (the clipped linear family); ``dead`` max(|d| − θ, 0); ``force``
|d| / (1 + |v| / v₀) (a force wanted, the current cut as the strut's rate grows); ``pow``
|d|^q; ``bang`` 1 A where |d| > θ; ``asym`` a dead zone and weights of their own while
the strut extends and while it compresses. Each law's weights (and its one shape parameter) are found by the
same random search (``execution_gap.search``'s: 24 Gaussian steps a round about the best,
shrinking by 0.8 a round, no more bottom-outs than passive-soft), from the same start, on
the bench's own seed: a comparison of what each family can reach, not settings to ship
(``benchmarks/tune_gains.py`` tunes those on other boards and roads). Table:
docs/results.md, "A law outside the family".
"""
import argparse
import multiprocessing
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.execution_gap import FloatLaw, passive, ride  # noqa: E402
from benchmarks.ceiling import ROUGH  # noqa: E402
from firmware.control.whole_bike import LEAK_SHIFT  # noqa: E402
from tools.bench import scenarios  # noqa: E402

RIDES = 24
# the searches' common start: about where a first search of the four-state law went, its
# extension's weight past the observer's ±32000 (mA per m, mA per m/s)
START = [-60000.0, -2000.0, 1300.0, -1000.0]
# (states, shape, the shape parameter's range)
LAWS = {"four-lin": (4, "lin", None), "four-dead": (4, "dead", (0.0, 0.2)),
        "four-force": (4, "force", (0.05, 1.0)), "four-pow": (4, "pow", (0.5, 2.0)),
        "four-bang": (4, "bang", (0.02, 0.5)), "four-asym": (4, "asym", (0.0, 0.2)),
        "six-lin": (6, "lin", None), "six-dead": (6, "dead", (0.0, 0.2)), "six-asym": (6, "asym", (0.0, 0.2))}
# the current (A, before the 0-1 A clip) for |d|, the strut's rate v and the shape parameter q
SHAPES = {"lin": lambda a, v, q: a, "dead": lambda a, v, q: a - q, "asym": lambda a, v, q: a - q,
          "force": lambda a, v, q: a / (1 + abs(v) / q), "pow": lambda a, v, q: a ** q,
          "bang": lambda a, v, q: 1.0 if a > q else 0.0}


class Shaped(FloatLaw):
    """A law of LAWS on the firmware's estimate."""

    def __init__(self, app, board, gains_si, shape, q, dt_s):
        super().__init__(app, board, gains_si, 0.0, 1.0, False, 0)
        self.shape, self.current, self.q = shape, SHAPES[shape], q
        self.keep, self.dt = 1.0 - 2.0 ** -LEAK_SHIFT, dt_s
        self.pitch = self.fork = 0.0

    def command(self, s):
        e = self.estimator.step(s)
        self.pitch = self.pitch * self.keep + (s.a_bars - s.a_saddle) * 1e-3 * self.dt
        self.fork = self.fork * self.keep + (s.a_front_raw - s.a_bars) * 1e-3 * self.dt
        v = e.v * 1e-3
        f = np.array([e.x * 1e-6, v, s.v_saddle * 1e-3, e.v_wheel * 1e-3, self.pitch, self.fork])
        k = self.k
        if self.shape == "asym":
            half = k.size // 2
            k = k[:half] if v > 0 else k[half:]
        d = float(k @ f[:k.size])
        if d * v <= 0:
            return 0
        return int(round(1000 * min(max(self.current(abs(d), v, self.q), 0.0), 1.0)))


def _ride(job):
    sc, seed, gains, shape, q = job
    gains_si = np.array(gains) * 1e-3

    def law(app, board):
        return Shaped(app, board, gains_si, shape, q, app.period_ns * 1e-9)
    return ride(sc, seed, 2, {}, law)[:2]


def start(states, shape):
    one = START + [0.0, 0.0] if states == 6 else START
    return np.array(one * (2 if shape == "asym" else 1))


def search(sc, seed, name, rounds, rng_seed=0):
    """(best Wk RMS, its weights, its shape parameter) of law ``name`` on ``sc``."""
    states, shape, q_range = LAWS[name]
    rng = np.random.default_rng(rng_seed)
    best_g = start(states, shape)
    unit = np.maximum(np.abs(best_g), 1000.0)
    best_q = 0.0 if q_range is None else (q_range[0] + q_range[1]) / 2
    best, bottoms = np.inf, passive(sc, seed, 2)[1]
    spread = 0.5
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        for _ in range(rounds):
            trial = best_g + rng.normal(0.0, spread, (RIDES, best_g.size)) * unit
            trial[0] = best_g
            qs = np.full(RIDES, best_q)
            if q_range is not None:
                qs = np.clip(best_q + rng.normal(0.0, spread, RIDES) * (q_range[1] - q_range[0]) / 2, *q_range)
                qs[0] = best_q
            out = pool.map(_ride, [(sc, seed, list(g), shape, q) for g, q in zip(trial, qs)])
            for g, q, (wk, b) in zip(trial, qs, out):
                if b <= bottoms and wk < best:
                    best, best_g, best_q = wk, g.copy(), q
            spread *= 0.8
    return best, best_g, best_q


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--roads", nargs="+", choices=ROUGH, default=["iso-c-5", "iso-d-5"])
    ap.add_argument("--laws", nargs="+", choices=LAWS, default=list(LAWS))
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--seed", type=int, default=1, help="the board's seed (the bench's: 1)")
    a = ap.parse_args(argv)
    print(f"rev 2, board seed {a.seed}: Wk RMS against passive-soft, {a.rounds} rounds of {RIDES} rides a law")
    for road in a.roads:
        sc = scenarios.SCENARIOS[road]
        base = passive(sc, a.seed, 2)[0]
        for name in a.laws:
            wk, g, q = search(sc, a.seed, name, a.rounds)
            print(f"  {road} {name:11} {wk / base - 1:+7.2%}  weights {np.round(g).astype(int).tolist()}"
                  + ("" if LAWS[name][2] is None else f", shape parameter {q:.3f}"), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
