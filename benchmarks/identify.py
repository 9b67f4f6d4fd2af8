"""Do the identification's 95 % intervals hold? Coverage over seeded bikes, rev 1 and 2.

    .venv/bin/python benchmarks/identify.py [--bikes 20] [--revisions 1 2] [--seconds 60 30]

Each trial (``tools.identify.trial``) is a bike of its own seed, every identified
parameter scaled within ±20 % of g-zero's, ridden on the emulated board of a revision:
the README's identification ride (the ``identify`` strategy at 200 ± 200 mA on
``tarmac-4``, logged at 1 kHz, a fitted ride and a held-out one) and fitted by
``mrs identify grey``'s method with every identified parameter free. Printed per board
revision and parameter: how often it was pinned (not refused as beyond the data), the
coverage of its interval among the pinned (the truth inside, bike by bike), the median
and worst error, the median interval half-width; the fits' time and held-out VAF; and
the identified damper against the true one on the dyno's grid (``trial.damper_error``).
``--scenario`` and ``--current`` change the ride.
The seeds start at 1000, beyond any the suite uses.
"""
import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tools.identify import trial  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bikes", type=int, default=20)
    ap.add_argument("--revisions", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seconds", type=float, nargs=2, default=[60.0, 30.0], metavar=("FIT", "HELD"))
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--scenario", default="tarmac-4")
    ap.add_argument("--current", type=int, nargs=2, default=[200, 200], metavar=("MEAN_MA", "AMP_MA"))
    ap.add_argument("--design", action="store_true",
                    help="also design clipped-optimal by mrs design lqr on the identified and the true "
                         "bike and ride both on the true one (iso-c-5, iso-d-5)")
    a = ap.parse_args(argv)
    for revision in a.revisions:
        outcomes = []
        for seed in range(a.first_seed, a.first_seed + a.bikes):
            with tempfile.TemporaryDirectory() as folder:
                o = trial.run(seed, revision, Path(folder), tuple(a.seconds), scenario=a.scenario,
                              current=tuple(a.current))
                if a.design:
                    o.design = trial.design_check(o, Path(folder), revision)
                    print(f"rev {revision} bike {seed}: LQR designed on the identified bike, ridden on the "
                          "true one: " + ", ".join(f"{s} Wk {r - 1:+.2%} ({b} bottom-outs, true design {bt})"
                                                   for s, (r, b, bt) in o.design.items()), flush=True)
            outcomes.append(o)
            print(f"rev {revision} bike {seed}: fit {o.fit_s:.1f} s, held-out VAF {o.vaf_held:.2f} %, "
                  f"damper {o.damper_error:.1%} rms off; "
                  + ", ".join(f"{n.split('.')[-1]} {e:+.1%}{'' if p else ' (kept)'}"
                              for n, e, p in zip(o.names, o.error, o.pinned)), flush=True)
        report(revision, outcomes)
    return 0


def report(revision, outcomes):
    names = outcomes[0].names
    pinned = np.array([o.pinned for o in outcomes])
    inside = np.array([o.inside for o in outcomes])
    error = np.abs(np.array([o.error for o in outcomes]))
    width = np.array([o.ci95 / np.abs(o.value) for o in outcomes])
    print(f"\nrevision {revision}: {len(outcomes)} bikes, {tuple(outcomes[0].names)} free")
    print(f"{'parameter':<28} {'pinned':>7} {'coverage':>9} {'|err| med':>10} {'|err| max':>10} {'±95 % med':>10}")
    for i, name in enumerate(names):
        p = pinned[:, i]
        cov = f"{inside[p, i].sum()}/{p.sum()}" if p.any() else "-"
        med = f"{np.median(error[p, i]):.1%}" if p.any() else "-"
        top = f"{error[p, i].max():.1%}" if p.any() else "-"
        wid = f"{np.median(width[p, i]):.1%}" if p.any() else "-"
        print(f"{name:<28} {p.sum():>4}/{len(p):<2} {cov:>9} {med:>10} {top:>10} {wid:>10}")
    print(f"all pinned pairs: coverage {inside[pinned].mean():.1%} ({inside[pinned].sum()}/{pinned.sum()})")
    print(f"fit time median {np.median([o.fit_s for o in outcomes]):.1f} s, max {max(o.fit_s for o in outcomes):.1f} s; "
          f"held-out VAF median {np.median([o.vaf_held for o in outcomes]):.2f} %, "
          f"min {min(o.vaf_held for o in outcomes):.2f} %; damper on the dyno's grid "
          f"{np.median([o.damper_error for o in outcomes]):.1%} rms off (median), "
          f"{max(o.damper_error for o in outcomes):.1%} (worst)", flush=True)
    if outcomes[0].design is not None:
        worst = max(abs(r - 1) for o in outcomes for r, _, _ in o.design.values())
        extra = sum(max(0, b - bt) for o in outcomes for _, b, bt in o.design.values())
        print(f"LQR on the identified bike against the true bike's design: Wk RMS worst {worst:.2%} off, "
              f"{extra} more bottom-outs in all", flush=True)
    print(flush=True)


if __name__ == "__main__":
    sys.exit(main())
