"""The ``whole-bike`` strategy on the bench beside the ``observer`` it grows from: the six
ISO roads and a trail no tuning used, on the bench's board and a held-out one, on both
board revisions; and bob while pedalling.

    .venv/bin/python benchmarks/whole_bike.py [--boards 1 4] [--revisions 2 1] [--jobs 2]
    (~20 s on 2 cores)

Firmware in the loop (``tools.bench.suite``, the bench's seeded roads, each board's own
units and noise): Wk RMS of the saddle against the best passive setting of the same board
and road, with bottom-outs against passive's. Its gains were tuned by
``benchmarks/tune_gains.py --strategy whole-bike --board rev2`` on boards 2-3 and the
roads' seeds shifted by 1000, so neither the bench's board (1), the held-out board (4)
nor these road seeds took part; nor did the root garden or the pedalling rides. Beside
each ISO road: the causal controller's figure (docs/results.md's bounds table,
``benchmarks/ride_quality.py``; CAUSAL) and whole-bike's share of it. Table:
docs/results.md, "A law outside the family".
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.ride_quality import ROUGH, bob  # noqa: E402
from tools.bench import scenarios, suite  # noqa: E402

TRAIL = ("root-garden",)
LAWS = ("observer", "whole-bike")
# the causal controller with perfect sensors, % against 0 A (docs/results.md's bounds table)
CAUSAL = {"iso-c-3": -16.4, "iso-c-5": -14.4, "iso-c-8": -13.5, "iso-d-3": -25.7, "iso-d-5": -27.5,
          "iso-d-8": -23.3}


def rows(revision, seed, jobs):
    """{road: {law: (% against best passive, bottom-outs), "passive": bottom-outs}}."""
    results = suite.suite(scenarios.pick(list(ROUGH + TRAIL)), list(suite.PASSIVE + LAWS), seed,
                          jobs=jobs, progress=False, revision=revision)
    out = {}
    for name in ROUGH + TRAIL:
        got = {r.strategy: r.metrics for r in results if r.scenario == name}
        passive = min((got[s] for s in suite.PASSIVE), key=lambda m: m["wk_rms_saddle_ms2"])
        out[name] = {law: (100 * (got[law]["wk_rms_saddle_ms2"] / passive["wk_rms_saddle_ms2"] - 1),
                           got[law]["bottom_outs"]) for law in LAWS}
        out[name]["passive"] = passive["bottom_outs"]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--boards", nargs="+", type=int, default=[1, 4])
    ap.add_argument("--revisions", nargs="+", type=int, choices=(1, 2), default=[2, 1])
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    for revision in a.revisions:
        for seed in a.boards:
            table = rows(revision, seed, a.jobs)
            print(f"\nrev {revision}, board seed {seed}{' (the bench)' if seed == 1 else ''}: Wk RMS against the "
                  "best passive setting (bottom-outs: the law's / passive's)")
            print(f"  {'road':12} {'observer':>16} {'whole-bike':>16} {'causal':>8} {'whole-bike of causal':>21}")
            for name, r in table.items():
                share = f"{r['whole-bike'][0] / CAUSAL[name]:.0%}" if name in CAUSAL else ""
                cells = "".join(f"{r[law][0]:+10.2f} % ({r[law][1]}/{r['passive']})" for law in LAWS)
                causal = f"{CAUSAL[name]:+7.1f}%" if name in CAUSAL else ""
                print(f"  {name:12}{cells}{causal:>9} {share:>21}")
            print("  bob against passive-soft (mean-square coil current):")
            for name in ("pedalling-90", "standing-70"):
                print(f"    {name:14}" + "  ".join(f"{s} {pct:+.1f} % ({ms:.2f} A²)"
                                                for s, (pct, ms) in bob(revision, name, seed).items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
