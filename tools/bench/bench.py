"""``mrs bench``: the HIL bench — the firmware in the loop on the emulated board, every
(scenario, strategy) pair, ISO 2631-1 indices, a comparison table and a report with plots.

    mrs bench [--scenario NAME ...] [--road FILE [--speed V]] [--strategy NAME ...]
              [--duration S] [--seed N] [--params FILE.toml] [--param NAME=VALUE …]
              [--bike FILE.toml] [--board rev1|rev2] [--jobs N] [--out DIR] [--json]
    mrs bench --profile [--json]

The command's shell: the pairs are ridden by ``tools.bench.suite`` (each one a
``tools.bench.recording`` ride), the report drawn by ``tools.bench.report`` and the profile taken by
``tools.bench.profiler``; imports run that way only.
"""
import json
from pathlib import Path

from tools import bikes, boards
from tools.bench import suite
from tools.helptext import about
from tools.errors import folder


def register(sub):
    p = sub.add_parser("bench", help="HIL bench: firmware in the loop on the emulated board",
                       description=about(__doc__))
    p.add_argument("--scenario", nargs="+", metavar="NAME", help="scenarios (default: all)")
    p.add_argument("--road", metavar="FILE.csv", help="a road file (header x_m,z_m; mrs logs replay writes one) to ride")
    p.add_argument("--speed", type=float, metavar="M/S", help="speed on --road (default: the file's speed_ms)")
    p.add_argument("--strategy", nargs="+", metavar="NAME",
                   help="strategies (default: all but identify and shaped)")
    p.add_argument("--duration", type=float, metavar="S", help="override every scenario's duration")
    p.add_argument("--seed", type=int, default=1, help="board seed: sensor units and noise (default 1)")
    p.add_argument("--params", metavar="FILE.toml",
                   help="parameter values for every ride's user block: a file of mrs param export "
                        "or mrs design (its strategy aside: --strategy chooses)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter's value in every ride's user block (physical units, as mrs param; "
                        "over --params)")
    bikes.add_argument(p)
    boards.add_argument(p)
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="processes (default 1)")
    p.add_argument("--out", metavar="DIR", help="write report.md and PNG plots here")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--profile", action="store_true", help="real-time factor and where the time goes")
    p.set_defaults(run=run)


def run(args):
    if args.profile:
        from tools.bench import profiler
        return profiler.profile(args)
    chosen, strategies = suite.choose(args)
    bike = bikes.of(args)
    if args.out:
        folder(args.out, "--out")
    values = suite.user_values(args.params, args.param)
    results = suite.suite(chosen, strategies, args.seed, args.duration, args.jobs,
                          progress=not args.json, bike=bike, values=values, revision=boards.of(args))
    if args.json:
        print(json.dumps({"results": [{"scenario": r.scenario, "strategy": r.strategy,
                                       "metrics": {k: r.metrics[k] for k in suite.JSON_KEYS}}
                                      for r in results]}))
    else:
        print(suite.table(results))
    if args.out:
        from tools.bench import report                  # matplotlib: only when a report is asked for
        path = report.write(results, Path(args.out), args.seed, args.bike, args.board)
        if not args.json:
            print(f"report written to {path}")
    return 0
