"""The README's ride-quality table for a board revision, in one command: what the
firmware reaches on the bench beside what the plant allows with more and more knowledge,
what the board's estimator sees of the strut, and bob while pedalling.

    .venv/bin/python benchmarks/ride_quality.py [--board rev1|rev2] [--roads NAME ...]
                                                [--bounds FILE.json] [--fresh]
    (the board's part: ~3 minutes on 2 cores; the plant's bounds, once: ~1 hour)

Wk RMS of the saddle against the best passive setting on the bench's seeded rough roads
(0 A on each; bottom-outs counted, and none more than passive is allowed to count):

1. firmware: every strategy of the bench ridden on the ``--board`` revision (firmware in
   the loop, ``tools.bench.suite``): the best of them, and the ``observer`` strategy;
2. classical laws on the plant's true state, their best gain (``ceiling.LAWS``);
3. the clipped linear law of six true states, its weights searched (``ceiling.search``);
4. a causal controller with perfect sensors and the front wheel's preview of the rear
   road (``clairvoyant.Optimiser.causal``, CAUSAL_KNOTS of 5 ms);
5. the road known in advance (``clairvoyant.Optimiser.polish`` from 0 A).

Columns 2-5 are the plant's alone (no board, no sensors: the same for either revision);
they are computed once a road into ``--bounds`` (JSON) and read from there after,
unless ``--fresh``. The last column: the firmware's best against 80 % of column 4.

Then the board's estimator (``firmware.estimator``, run by the observer strategy) against
the plant's strut on iso-c-5 and iso-d-5 — correlation and RMS error of its extension
and rate, at the wheel — beside the best linear estimate any causal filter could make of
the rate from the board's eight channels (``observer.py``, fitted on two other rides);
and bob while pedalling (seated at 60-110 rpm, standing at 70) on the bench's board and
on board 4: the bob energy against passive-soft and the coil's mean-square current, for
anti-bob (on rev 2 also anti-bob holding firm, ``bob_gain`` 0), the observer and whole-bike.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import ceiling, clairvoyant  # noqa: E402
from benchmarks import observer as linear_estimate  # noqa: E402
from emulator.plant.params import load_bike  # noqa: E402
from firmware.params import BY_NAME  # noqa: E402
import hal  # noqa: E402
from tools.bench import recording, scenarios, suite  # noqa: E402
from tools.design import estimator_design  # noqa: E402
from tools.bikes import DEFAULT as DEFAULT_BIKE  # noqa: E402

ROUGH = ceiling.ROUGH
CAUSAL_KNOTS = 25
ESTIMATOR_ROADS = ("iso-c-5", "iso-d-5")
SEED = 1                                      # the bench's board
PEDALLING = ("pedalling-60", "pedalling-75", "pedalling-90", "pedalling-110", "standing-70")
BOB_SEEDS = (SEED, 4)                         # and a board neither the bench nor bob_gain's tune used


def bounds(roads):
    """Columns 2-5 per road: % against 0 A, and their bottom-outs."""
    out = {}
    for name in roads:
        sc = scenarios.SCENARIOS[name]
        obs, _, fs = ceiling.ride(name, 1, ceiling.constant([0.0]), None)
        _, (base,) = ceiling.wk(obs, fs)
        classical = min(float(ceiling.wk(ceiling.ride(name, len(g), law, None)[0], fs)[1].min())
                        for law, g in ceiling.LAWS.values())
        searched, _ = ceiling.search(name, None, fs)
        opt = clairvoyant.Optimiser(sc, sc.duration_s, sc.pedalling)
        ticks = int(round(sc.duration_s / clairvoyant.TICK_S))
        plans = [opt.causal(CAUSAL_KNOTS), opt.polish(np.zeros(opt.knots))]
        res = clairvoyant.score(sc, sc.duration_s, np.vstack([clairvoyant.per_tick(p, clairvoyant.KNOT_TICKS, ticks)
                                                             for p in plans]))
        out[name] = {"passive_wk": float(base), "classical": 100 * (classical / base - 1),
                     "searched": 100 * (float(searched) / base - 1),
                     "causal": 100 * (res[0]["wk_rms_saddle_ms2"] / base - 1),
                     "causal_bottom_outs": res[0]["bottom_outs"],
                     "known_road": 100 * (res[1]["wk_rms_saddle_ms2"] / base - 1),
                     "known_road_bottom_outs": res[1]["bottom_outs"]}
        print(f"  bounds of {name}: {out[name]}", file=sys.stderr, flush=True)
    return out


def firmware_columns(revision, roads):
    """Per road: (best strategy, its %, its bottom-outs, observer %, observer bottom-outs),
    against the best passive setting of the same board."""
    results = suite.suite(scenarios.pick(list(roads)), suite.pick_strategies(None), SEED,
                          progress=True, revision=revision)
    out = {}
    for name in roads:
        rows = {r.strategy: r.metrics for r in results if r.scenario == name}
        passive = min((rows[s] for s in suite.PASSIVE), key=lambda m: m["wk_rms_saddle_ms2"])
        allowed = {s: m for s, m in rows.items() if s not in suite.PASSIVE
                   and m["bottom_outs"] <= passive["bottom_outs"]}
        best = min(allowed, key=lambda s: allowed[s]["wk_rms_saddle_ms2"])

        def pct(m):
            return 100 * (m["wk_rms_saddle_ms2"] / passive["wk_rms_saddle_ms2"] - 1)
        out[name] = (best, pct(rows[best]), rows[best]["bottom_outs"], pct(rows["observer"]),
                     rows["observer"]["bottom_outs"])
    return out


def estimator(revision, name):
    """(corr x, RMS x mm, corr v, RMS v mm/s, sd of v) of the observer's estimator on a
    bench ride, at the wheel, after the bench's settling time: the firmware's estimator
    replayed on what the board's pipeline fed it (``tools.design.estimator_design``: the same
    numbers as the board's, tested)."""
    sc = scenarios.SCENARIOS[name]
    milli, lever = estimator_design.leverage(load_bike(DEFAULT_BIKE))
    r = estimator_design.ride(DEFAULT_BIKE, sc, SEED, sc.duration_s, lever, revision)
    return estimator_design.compare(r, estimator_design.replay(r, milli, BY_NAME["est_blend"].default))


def bob(revision, name, seed):
    """{rider: (bob energy change against passive-soft %, mean-square current A²)} on a
    pedalling scenario: anti-bob, on rev 2 also anti-bob holding firm (``bob_gain`` 0),
    the observer and whole-bike."""
    sc = scenarios.SCENARIOS[name]
    riders = {"passive-soft": ("passive-soft", {}), "antibob": ("antibob", {}), "observer": ("observer", {}),
              "whole-bike": ("whole-bike", {})}
    if hal.BOARDS[revision].stroke_channel is not None:     # anti-bob reads the stroke
        riders["antibob, firm held"] = ("antibob", {"bob_gain": 0})
    out = {}
    for label, (strategy, values) in riders.items():
        amps = []

        def booted(app):
            limit = app.limiter.limit

            def logged(ma):
                ma = limit(ma)
                amps.append(ma / 1000)
                return ma
            app.limiter.limit = logged

        rec = recording.ride(sc, strategy, seed, sc.duration_s,
                             recording.user_block(seed, strategy, revision=revision, **values), booted=booted,
                             revision=revision)
        out[label] = (rec.indices()["bob_energy_j"], float(np.mean(np.square(amps[rec.settle:]))))
    base = out.pop("passive-soft")[0]
    return {s: (100 * (e / base - 1), ms) for s, (e, ms) in out.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--board", choices=("rev1", "rev2"), default="rev1")
    ap.add_argument("--roads", nargs="+", choices=ROUGH, default=list(ROUGH), metavar="NAME",
                    help=f"the rough roads (default all: {' '.join(ROUGH)})")
    ap.add_argument("--bounds", default="out/ride-quality-bounds.json", metavar="FILE.json",
                    help="the plant's columns: read from here, or computed and written here")
    ap.add_argument("--fresh", action="store_true", help="compute the plant's columns again")
    a = ap.parse_args(argv)
    revision = int(a.board[-1])
    path = Path(a.bounds)
    plant = json.loads(path.read_text()) if path.exists() and not a.fresh else {}
    missing = [r for r in a.roads if r not in plant]
    if missing:
        print(f"the plant's bounds of {' '.join(missing)} (kept in {path})...", file=sys.stderr)
        path.parent.mkdir(parents=True, exist_ok=True)
        for name in missing:                    # one road at a time: an hour's work, kept as it goes
            plant.update(bounds([name]))
            path.write_text(json.dumps(plant, indent=1))
    fw = firmware_columns(revision, a.roads)
    print(f"\nboard {a.board}: Wk RMS against the best passive setting (bench seeds; bottom-outs in brackets)\n")
    print("| road | firmware, best strategy | observer | classical laws, true states | searched law, "
          "true states | causal, perfect sensors | road known | firmware / 80 % of causal |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name in a.roads:
        best, pct, bo, obs_pct, obs_bo = fw[name]
        b = plant[name]
        goal = 0.8 * b["causal"]
        print(f"| {name} | {pct:+.1f} % ({best}{f', {bo}' if bo else ''}) | {obs_pct:+.1f} %"
              f"{f' ({obs_bo})' if obs_bo else ''} | {b['classical']:+.1f} % | {b['searched']:+.1f} % | "
              f"{b['causal']:+.1f} % | {b['known_road']:+.1f} % | {goal:+.1f} %: "
              f"{'met' if pct <= goal else 'not met'} |")
    print(f"\nthe estimator on board {a.board} (at the wheel, against the plant's strut):")
    for name in ESTIMATOR_ROADS:
        cx, ex, cv, ev, sv = estimator(revision, name)
        ext = "held at the sag (no stroke sensor)" if np.isnan(cx) else f"corr {cx:.3f}"
        print(f"  {name}: extension {ext}, RMS error {ex:.2f} mm; rate corr {cv:.3f}, "
              f"RMS error {ev:.0f} mm/s (the rate's sd {sv:.0f} mm/s)")
    lin = linear_estimate.best_linear(revision)
    print("  the best linear estimate from the eight channels (observer.py): "
          + ", ".join(f"ISO {c}: x corr {x:.2f}, v corr {v:.2f}" for c, (x, v) in lin.items()))
    for seed in BOB_SEEDS:
        print(f"\nbob against passive-soft (mean-square coil current), board seed {seed}"
              f"{' (the bench)' if seed == SEED else ' (held out)'}:")
        for name in PEDALLING:
            print(f"  {name:14}" + "  ".join(f"{s} {pct:+.1f} % ({ms:.2f} A²)"
                                          for s, (pct, ms) in bob(revision, name, seed).items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
