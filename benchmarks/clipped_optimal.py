"""Tune the clipped-optimal strategy's gains on the comfort index, firmware in the loop.

    .venv/bin/python benchmarks/clipped_optimal.py [--iterations N] [--board-seeds A,B] [--jobs N]
    (~10 minutes on 2 cores with the defaults)

The seed's §4.2 derives a control law "throughout a chosen index optimization"; this does
it on the bench itself. Every candidate is the firmware's own ``clipped-optimal``
(fixed point, on the emulated board, its gains in the user block) riding the six ISO
C and D roads at 3, 5 and 8 m/s on each of ``--board-seeds`` (sensor units and noise;
not the bench's seed 1) — with road seeds shifted by TRAIN_SEED_SHIFT, so neither the
roads nor the boards it is tuned on are the ones the bench scores. The index is the mean
over those rides of the Wk-weighted saddle acceleration relative to passive-soft on the
same road and board, in %, plus 50 per bottom-out. A (1 + 8) evolution strategy from
skyhook-cont's law (co_v_saddle = sky_gain, the rest 0), its step grown on success and
shrunk otherwise. Prints the gains found, then skyhook-cont, the firmware's default gains
and the gains found, on the bench's roads on its board (seed 1) and on a board seed
neither the search nor the bench used (``HELD_OUT_BOARD``).
"""
import argparse
import dataclasses
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from firmware.params import BY_NAME  # noqa: E402
from tools import recording, scenarios  # noqa: E402

ROADS = ("iso-c-3", "iso-c-5", "iso-c-8", "iso-d-3", "iso-d-5", "iso-d-8")
GAINS = ("co_v_saddle", "co_v_rel", "co_a_saddle", "co_a_rear")
STEP = np.array([250.0, 250.0, 100.0, 100.0])      # the search's unit step per gain
TRAIN_SEED_SHIFT = 1000
BENCH_BOARD, HELD_OUT_BOARD = 1, 4
CANDIDATES = 8
BOTTOM_OUT_PENALTY = 50.0


def shifted(name, shift):
    sc = scenarios.SCENARIOS[name]
    return dataclasses.replace(sc, road={**sc.road, "seed": sc.road["seed"] + shift})


def wk(job):
    """(Wk RMS, bottom-outs) of one ride: (road, seed shift, board seed, strategy, values)."""
    road, shift, board, strategy, values = job
    sc = shifted(road, shift)
    m = recording.ride(sc, strategy, board, sc.duration_s,
                       recording.user_block(board, strategy, **values)).indices()
    return m["wk_rms_saddle_ms2"], m["bottom_outs"]


def as_values(gains):
    return {name: int(np.clip(round(g), BY_NAME[name].min, BY_NAME[name].max))
            for name, g in zip(GAINS, gains)}


def rides(shift, boards):
    return [(r, shift, b) for b in boards for r in ROADS]


def baseline(ex, shift, boards):
    """passive-soft's Wk RMS per road and board: what every law is held against
    (deterministic, so ridden once per set of seeds)."""
    return [w for w, _ in ex.map(wk, [(*ride, "passive-soft", {}) for ride in rides(shift, boards)])]


def relative(ex, shift, boards, laws, base):
    """Per law (strategy, values), per road and board: % Wk RMS against ``base``, bottom-outs."""
    n = len(base)
    res = list(ex.map(wk, [(*ride, strategy, values) for strategy, values in laws
                           for ride in rides(shift, boards)]))
    return [[(100.0 * (w / b - 1.0), bo) for (w, bo), b in zip(res[n * k:n * (k + 1)], base)]
            for k in range(len(laws))]


def index(rows):
    return float(np.mean([pct + BOTTOM_OUT_PENALTY * bo for pct, bo in rows]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=15, help="generations of the search")
    ap.add_argument("--board-seeds", default="2,3", help="board seeds to tune on (default 2,3)")
    ap.add_argument("--jobs", type=int, default=2, help="processes")
    ap.add_argument("--seed", type=int, default=0, help="the search's random seed")
    a = ap.parse_args(argv)
    try:
        boards = [int(x) for x in a.board_seeds.split(",")]
    except ValueError:
        ap.error(f"--board-seeds {a.board_seeds}: give integers separated by commas")
    if a.iterations < 0 or a.jobs < 1:
        ap.error("--iterations must be >= 0 and --jobs >= 1")
    rng = np.random.default_rng(a.seed)
    best = np.array([BY_NAME["sky_gain"].default, 0.0, 0.0, 0.0])
    sigma = 1.0
    with ProcessPoolExecutor(a.jobs) as ex:
        train = baseline(ex, TRAIN_SEED_SHIFT, boards)

        def score(candidates):
            laws = [("clipped-optimal", as_values(c)) for c in candidates]
            return [index(r) for r in relative(ex, TRAIN_SEED_SHIFT, boards, laws, train)]

        best_index = score([best])[0]
        print(f"start (skyhook-cont's law), boards {boards}: training index {best_index:+.2f} %", flush=True)
        for it in range(a.iterations):
            cands = [best + sigma * STEP * rng.normal(size=best.size) for _ in range(CANDIDATES)]
            scores = score(cands)
            k = int(np.argmin(scores))
            if scores[k] < best_index:
                best, best_index, sigma = cands[k], scores[k], sigma * 1.2
            else:
                sigma *= 0.85
            print(f"{it + 1:3d}  training index {best_index:+.2f} %  step x{sigma:.2f}  {as_values(best)}",
                  flush=True)
        found = as_values(best)
        defaults = {name: BY_NAME[name].default for name in GAINS}
        laws = [("skyhook-cont", {}), ("clipped-optimal", defaults), ("clipped-optimal", found)]
        labels = ("skyhook-cont", "default gains", "gains found")
        print(f"\ngains found on boards {boards}: {found}; the firmware's defaults: {defaults}")
        for board in (BENCH_BOARD, HELD_OUT_BOARD):
            tests = relative(ex, 0, [board], laws, baseline(ex, 0, [board]))
            print(f"\nbench roads, board seed {board}{' (the bench)' if board == BENCH_BOARD else ' (held out)'}: "
                  "Wk RMS against passive-soft (bottom-outs):")
            print(f"{'':18}" + "".join(f"{r:>10}" for r in ROADS) + f"{'mean':>8}")
            for label, rows in zip(labels, tests):
                print(f"{label:18}" + "".join(f"{p:+9.1f}%" + ("" if bo == 0 else f"({bo})") for p, bo in rows)
                      + f"{np.mean([p for p, _ in rows]):+7.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
