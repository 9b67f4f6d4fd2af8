"""Tune a law's gains (``clipped-optimal``, ``observer`` or ``whole-bike``) on the comfort index,
firmware in the loop, with ``mrs sweep --optimize``, then score them on the bench's roads.

    .venv/bin/python benchmarks/tune_gains.py [--strategy clipped-optimal|observer|whole-bike]
        [--board rev1|rev2] [--generations N] [--popsize N] [--board-seeds A-B]
        [--jobs N | --cluster local|tcp://HOST:PORT] [--out DIR]
    (~10 minutes on 2 cores with the defaults)

The seed's §4.2 derives a control law "throughout a chosen index optimization"; this does
it on the bench itself. Every candidate is the firmware's own law (fixed point, on the
emulated board of ``--board``, its gains in the user block) riding the six ISO C
and D roads at 3, 5 and 8 m/s on each of ``--board-seeds`` (sensor units and noise; not
the bench's seed 1), the roads' seeds shifted by TRAIN_SEED_SHIFT, so neither the roads
nor the boards it is tuned on are the ones the bench scores. The index is ``mrs sweep
--optimize``'s: the mean of the Wk RMS change against passive-soft on the same road and
board, in %, plus 50 per bottom-out; the search is its differential evolution over
RANGES, each generation ridden as one batch on the backend, resumable in ``--out``.

Then skyhook-cont, the firmware's default gains and the gains found ride the bench's
roads on the bench's board (seed 1) and on a board neither the search nor the bench used
(HELD_OUT_BOARD), each as one ``mrs sweep`` of its own, and the table is printed.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tools import cli  # noqa: E402

from tools.sweep import sweep_plan  # noqa: E402
from tools.sweep.sweep_journal import read_table  # noqa: E402

ROADS = ("iso-c-3", "iso-c-5", "iso-c-8", "iso-d-3", "iso-d-5", "iso-d-8")
RANGES = {"clipped-optimal": {"co_v_saddle": "0:3000:1", "co_v_rel": "-2000:1000:1",
                               "co_a_saddle": "-50:100:0.1", "co_a_rear": "-50:50:0.1"},
          "observer": {"obs_k_x": "-32000:8000:1", "obs_k_v": "-3000:1000:1",
                       "obs_k_s": "0:3000:1", "obs_k_w": "-2000:2000:1"},
          "whole-bike": {"wb_k_x": "-120000:0:10", "wb_k_v": "-5000:1000:1", "wb_k_s": "0:3000:1",
                         "wb_k_w": "-2000:1000:1", "wb_k_p": "-1000:1000:1", "wb_k_f": "-2000:500:1",
                         "wb_dead_ma": "0:150:1"}}
TRAIN_SEED_SHIFT = 1000
BENCH_BOARD, HELD_OUT_BOARD = 1, 4


def sweep(*args):
    code = cli.main(["sweep", *map(str, args)])
    if code:
        sys.exit(code)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strategy", choices=RANGES, default="clipped-optimal")
    ap.add_argument("--board", choices=("rev1", "rev2"), default="rev1")
    ap.add_argument("--generations", type=int, default=15)
    ap.add_argument("--popsize", type=int, default=4, help="scipy's: population per gain")
    ap.add_argument("--board-seeds", default="2-3", help="board seeds to tune on (default 2-3)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cluster", help="local or tcp://HOST:PORT: run on Dask")
    ap.add_argument("--out", help="the sweeps' folders (default out/STRATEGY-BOARD)")
    a = ap.parse_args(argv)
    out = Path(a.out or f"out/{a.strategy}-{a.board}")
    ranges = RANGES[a.strategy]
    backend = ["--jobs", a.jobs, "--board", a.board] + (["--cluster", a.cluster] if a.cluster else [])
    params = [x for name, r in ranges.items() for x in ("--param", f"{name}={r}")]
    sweep("--optimize", "--strategy", a.strategy, *params, "--scenario", *ROADS,
          "--seeds", a.board_seeds, "--road-seed-shift", TRAIN_SEED_SHIFT, "--generations", a.generations,
          "--popsize", a.popsize, *backend, "--out", out / "tune")
    found = json.loads((out / "tune" / "optimize.json").read_text())["best"]
    rows = {r.name: r for r in sweep_plan.rows()}
    defaults = {name: float(rows[name].show(rows[name].default)) for name in ranges}
    laws = {"passive-soft": ("passive-soft", {}), "skyhook-cont": ("skyhook-cont", {}),
            "default gains": (a.strategy, defaults), "gains found": (a.strategy, found)}
    print(f"\n{a.strategy} on {a.board}: gains found on boards {a.board_seeds}: {found}; "
          f"the firmware's defaults: {defaults}")
    for board in (BENCH_BOARD, HELD_OUT_BOARD):
        wk = {}
        for label, (strategy, values) in laws.items():
            folder = out / f"board-{board}-{label.replace(' ', '-')}"
            sweep("--strategy", strategy, *[x for n, v in values.items() for x in ("--param", f"{n}={v:g}")],
                  "--scenario", *ROADS, "--seeds", board, *backend, "--out", folder)
            rows = read_table(next(folder.glob("rides.*")))
            wk[label] = {r["scenario"]: (float(r["wk_rms_saddle_ms2"]), int(r["bottom_outs"])) for r in rows}
        print(f"\nbench roads, board seed {board}{' (the bench)' if board == BENCH_BOARD else ' (held out)'}: "
              "Wk RMS against passive-soft (bottom-outs):")
        print(f"{'':18}" + "".join(f"{r:>10}" for r in ROADS) + f"{'mean':>8}")
        for label in list(laws)[1:]:
            pct = [100.0 * (wk[label][r][0] / wk["passive-soft"][r][0] - 1.0) for r in ROADS]
            print(f"{label:18}" + "".join(f"{p:+9.1f}%" + ("" if wk[label][r][1] == 0 else f"({wk[label][r][1]})")
                                          for p, r in zip(pct, ROADS)) + f"{np.mean(pct):+7.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
