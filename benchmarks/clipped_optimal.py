"""Tune the clipped-optimal strategy's gains on the comfort index, firmware in the loop.

    .venv/bin/python benchmarks/clipped_optimal.py [--iterations N] [--jobs N]   (~7 minutes)

The seed's §4.2 derives a control law "throughout a chosen index optimization"; this does
it on the bench itself. Every candidate is the firmware's own ``clipped-optimal``
(fixed point, on the emulated board, its gains in the user block) riding the six ISO
C and D roads at 3, 5 and 8 m/s — with road seeds shifted by TRAIN_SEED_SHIFT, so the
roads it is tuned on are not the ones the bench scores. The index is the mean over those
rides of the Wk-weighted saddle acceleration relative to passive-soft on the same road,
in %, plus 50 per bottom-out. A (1 + 8) evolution strategy from skyhook-cont's law
(co_v_saddle = sky_gain, the rest 0), its step grown on success and shrunk otherwise.
Prints the gains found, then both laws on the bench's own seeds.
"""
import argparse
import dataclasses
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from firmware.params import BY_NAME  # noqa: E402
from tools import recording, scenarios# noqa: E402

ROADS = ("iso-c-3", "iso-c-5", "iso-c-8", "iso-d-3", "iso-d-5", "iso-d-8")
GAINS = ("co_v_saddle", "co_v_rel", "co_a_saddle", "co_a_rear")
STEP = np.array([250.0, 250.0, 100.0, 100.0])      # the search's unit step per gain
TRAIN_SEED_SHIFT = 1000
CANDIDATES = 8
BOTTOM_OUT_PENALTY = 50.0


def shifted(name, shift):
    sc = scenarios.SCENARIOS[name]
    return dataclasses.replace(sc, road={**sc.road, "seed": sc.road["seed"] + shift})


def wk(job):
    """(Wk RMS, bottom-outs) of one ride: (road, seed shift, strategy, parameter values)."""
    road, shift, strategy, values = job
    sc = shifted(road, shift)
    m = recording.ride(sc, strategy, 1, sc.duration_s, recording.user_block(1, strategy, **values)).indices()
    return m["wk_rms_saddle_ms2"], m["bottom_outs"]


def as_values(gains):
    return {name: int(np.clip(round(g), BY_NAME[name].min, BY_NAME[name].max))
            for name, g in zip(GAINS, gains)}


def baseline(ex, shift):
    """passive-soft's Wk RMS per road: what every law is held against (deterministic, so
    ridden once per set of seeds)."""
    return [w for w, _ in ex.map(wk, [(r, shift, "passive-soft", {}) for r in ROADS])]


def relative(ex, shift, laws, base):
    """Per law (strategy, values) and road: % Wk RMS against ``base``, bottom-outs."""
    res = list(ex.map(wk, [(r, shift, strategy, values) for strategy, values in laws for r in ROADS]))
    return [[(100.0 * (w / b - 1.0), bo) for (w, bo), b in zip(res[len(ROADS) * k:len(ROADS) * (k + 1)], base)]
            for k in range(len(laws))]


def index(rows):
    return float(np.mean([pct + BOTTOM_OUT_PENALTY * bo for pct, bo in rows]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=25, help="generations of the search")
    ap.add_argument("--jobs", type=int, default=2, help="processes")
    ap.add_argument("--seed", type=int, default=0, help="the search's random seed")
    a = ap.parse_args(argv)
    if a.iterations < 0 or a.jobs < 1:
        ap.error("--iterations must be >= 0 and --jobs >= 1")
    rng = np.random.default_rng(a.seed)
    best = np.array([BY_NAME["sky_gain"].default, 0.0, 0.0, 0.0])
    sigma = 1.0
    with ProcessPoolExecutor(a.jobs) as ex:
        train = baseline(ex, TRAIN_SEED_SHIFT)
        best_index = index(relative(ex, TRAIN_SEED_SHIFT, [("clipped-optimal", as_values(best))], train)[0])
        print(f"start (skyhook-cont's law): training index {best_index:+.2f} %", flush=True)
        for it in range(a.iterations):
            cands = [best + sigma * STEP * rng.normal(size=best.size) for _ in range(CANDIDATES)]
            scores = [index(r) for r in relative(ex, TRAIN_SEED_SHIFT,
                                                 [("clipped-optimal", as_values(c)) for c in cands], train)]
            k = int(np.argmin(scores))
            if scores[k] < best_index:
                best, best_index, sigma = cands[k], scores[k], sigma * 1.2
            else:
                sigma *= 0.85
            print(f"{it + 1:3d}  training index {best_index:+.2f} %  step x{sigma:.2f}  {as_values(best)}",
                  flush=True)
        found = as_values(best)
        tests = relative(ex, 0, [("skyhook-cont", {}), ("clipped-optimal", found)], baseline(ex, 0))
    print(f"\ngains found: {found}")
    print("bench seeds, Wk RMS against passive-soft (bottom-outs):")
    print(f"{'':18}" + "".join(f"{r:>10}" for r in ROADS) + f"{'mean':>8}")
    for label, rows in zip(("skyhook-cont", "clipped-optimal"), tests):
        print(f"{label:18}" + "".join(f"{p:+9.1f}%" + ("" if bo == 0 else f"({bo})") for p, bo in rows)
              + f"{np.mean([p for p, _ in rows]):+7.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
