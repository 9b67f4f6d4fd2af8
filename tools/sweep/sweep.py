"""``mrs sweep``: the bench's rides over a grid of parameter values, scenarios, strategies
and board seeds — on local processes, a Dask LocalCluster or a running Dask scheduler —
into one table, resumable; or, with ``--optimize``, the parameters tuned on an index.

    mrs sweep --param NAME=START:STOP:STEP|V1,V2,… … [--scenario NAME …] [--strategy NAME …]
              [--road FILE.csv …] [--seeds A-B] [--bike FILE.toml] [--board rev1|rev2] [--duration S]
              [--road-seed-shift K]
              [--jobs N | --cluster local|tcp://HOST:PORT] [--index NAME] --out DIR
    mrs sweep --optimize --param NAME=LO:HI … --strategy NAME [--against NAME]
              [--generations N] [--popsize N] … --out DIR

The rides (``tools.sweep.sweep_plan``) run on ``tools.sweep.sweep_backends``; each one finished is
journaled (``tools.sweep.sweep_journal``) so a sweep stopped (Ctrl-C, a machine lost) and
started again with the same arguments rides only what is missing. The table
(``DIR/rides.parquet``, or ``.csv`` without pyarrow) has one row per ride in the plan's
order: strategy, scenario, seed, road shift, each swept parameter (physical units) and
every index; ``DIR/report.md`` is ``tools.sweep.sweep_report``'s.
"""
import json
import sys
from pathlib import Path

from tqdm import tqdm

from firmware.params import STRATEGIES
from tools import bikes, boards
from tools.bench import scenarios, suite
from tools.sweep import sweep_plan
from tools.helptext import about
from tools.errors import UserError
from tools.bench.metrics import KEYS


def register(sub):
    p = sub.add_parser("sweep", help="the bench over a grid of parameters, scenarios and seeds",
                       description=about(__doc__))
    p.add_argument("--param", action="append", default=[], metavar="NAME=RANGE",
                   help="a swept parameter: NAME=START:STOP:STEP or NAME=V1,V2,… (physical units)")
    p.add_argument("--params", metavar="FILE.toml",
                   help="every ride's other values: a file of mrs param export or mrs design (those "
                        "unlike the firmware's defaults ride as one-value axes; --param over them)")
    p.add_argument("--scenario", nargs="+", metavar="NAME", help="scenarios (default: the ISO C and D roads)")
    p.add_argument("--road", nargs="+", default=[], metavar="FILE.csv",
                   help="road files with their speed_ms (mrs logs replay writes them), ridden beside --scenario's "
                        "(only these when no --scenario is given)")
    p.add_argument("--strategy", nargs="+", metavar="NAME", help="strategies (default: clipped-optimal)")
    p.add_argument("--seeds", default="1", metavar="A-B", help="board seeds (default 1)")
    bikes.add_argument(p)
    boards.add_argument(p)
    p.add_argument("--duration", type=float, metavar="S", help="override every scenario's duration")
    p.add_argument("--road-seed-shift", type=int, default=0, metavar="K",
                   help="ride each road with its seed + K: roads the bench does not score (default 0)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.add_argument("--cluster", metavar="local|tcp://HOST:PORT",
                   help="run on Dask: a LocalCluster of --jobs workers, or a running scheduler")
    p.add_argument("--index", default="wk_rms_saddle_ms2", metavar="NAME",
                   help="the index the report (and --optimize) ranks by (default wk_rms_saddle_ms2)")
    p.add_argument("--optimize", action="store_true", help="tune the --param ranges on --index")
    p.add_argument("--against", default="passive-soft", metavar="NAME",
                   help="--optimize: the strategy each ride is scored against (default passive-soft)")
    p.add_argument("--generations", type=int, default=10, metavar="N", help="--optimize: at most N (default 10)")
    p.add_argument("--popsize", type=int, default=4, metavar="N",
                   help="--optimize: population per parameter (scipy's popsize, default 4)")
    p.add_argument("--out", required=True, metavar="DIR", help="the sweep's folder (table, journal, report)")
    p.set_defaults(run=run)


DEFAULT_SCENARIOS = ("iso-c-3", "iso-c-5", "iso-c-8", "iso-d-3", "iso-d-5", "iso-d-8")


def _check(args):
    if args.index not in KEYS:
        raise UserError(f"--index {args.index}: no such index; valid: {', '.join(KEYS)}")
    if not 1 <= args.jobs <= 64:
        raise UserError(f"--jobs {args.jobs} is out of range (1 to 64)")
    names = [sc.name for sc in scenarios.pick(args.scenario or ([] if args.road else list(DEFAULT_SCENARIOS)))]
    for path in args.road:
        name = scenarios.ROAD_PREFIX + str(Path(path).resolve())
        scenarios.named(name)                    # read here: a bad file is one line before any ride
        names.append(name)
    strategies = suite.pick_strategies(args.strategy or ["clipped-optimal"])
    suite.check_duration(args.duration)
    axes = [sweep_plan.axis(t) for t in args.param]
    if len({a.name for a in axes}) != len(axes):
        raise UserError("--param names a parameter twice")
    if args.params:
        axes += sweep_plan.fixed(args.params, {a.name for a in axes})
    return axes, names, strategies, sweep_plan.seeds(args.seeds)


class Sweep:
    """The rides of one folder: what the journal has, the rest ridden on the backend."""

    def __init__(self, journal, backend, duration, bike, revision=1):
        self.journal, self.backend, self.duration, self.bike = journal, backend, duration, bike
        self.revision = revision
        self.retried = self.failed = 0

    def ride(self, rides, desc="sweep"):
        """Ride what the journal lacks of ``rides``; returns {key: row} for all that finished."""
        done = self.journal.done
        todo = list({r.key: r for r in rides if r.key not in done}.values())
        total = len({r.key for r in rides})
        bar = tqdm(total=total, initial=total - len(todo), desc=desc, unit="ride", file=sys.stderr,
                   smoothing=0.1)
        try:
            for ride, row, tries in self.backend.run(todo, self.duration, self.bike, self.revision):
                self.retried += tries - 1
                if row is None:
                    self.failed += 1
                    print(f"mrs sweep: {ride.key}: its worker died twice under it; left out",
                          file=sys.stderr)
                else:
                    self.journal.add(ride.key, row, tries)
                bar.update()
        finally:
            bar.close()
        return {r.key: done[r.key]["row"] for r in rides if r.key in done}


def _row(ride, row, axes):
    values = dict(ride.values)
    out = {"strategy": ride.strategy, "scenario": ride.scenario, "seed": ride.seed,
           "road_shift": ride.road_shift}
    out.update({a.name: float(a.show(values[a.name])) for a in axes})
    out.update(row)
    return out


def run(args):
    axes, names, strategies, seed_list = _check(args)
    bike, revision = bikes.of(args), boards.of(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: is a file, not a folder")
    spec = {"params": args.param, "scenarios": names, "strategies": strategies, "seeds": seed_list,
            "bike": bike, "board": args.board, "duration": args.duration, "road_seed_shift": args.road_seed_shift,
            "optimize": args.optimize and {"index": args.index, "against": args.against,
                                           "generations": args.generations, "popsize": args.popsize}}
    if args.params:                     # the values held from the file: another file, another sweep
        spec["held"] = {a.name: a.raws[0] for a in axes[len(args.param):]}
    from tools.sweep import sweep_backends, sweep_journal
    backend = sweep_backends.backend(args.cluster, args.jobs)     # an unreachable one before any file
    try:
        journal = sweep_journal.Journal(out, spec)
    except BaseException:
        backend.close()
        raise
    sweep = Sweep(journal, backend, args.duration, bike, revision)
    try:
        if args.optimize:
            return _optimize(args, sweep, axes, names, strategies, seed_list, out)
        rides = sweep_plan.plan(axes, names, strategies, seed_list, args.road_seed_shift)
        print(f"{len(rides)} rides on {backend.name}; {sum(r.key in journal.done for r in rides)} "
              f"already in {journal.path}")
        rows = sweep.ride(rides)
        table = [_row(r, rows[r.key], axes) for r in rides if r.key in rows]
        return _finish(args, sweep, axes, table, len(rides), out)
    except KeyboardInterrupt:
        print(f"mrs sweep: interrupted: {len(journal.done)} rides kept in {journal.path}; "
              "run again with the same arguments to resume", file=sys.stderr)
        return 130
    finally:
        journal.close()
        backend.close()


def _finish(args, sweep, axes, table, planned, out):
    from tools.sweep import sweep_journal, sweep_report
    path = sweep_journal.write_table(out, table) if table else None
    summary = (f"{len(table)} of {planned} rides in `{path.name if path else '-'}`; "
               f"{sweep.retried} ridden again after their worker died, {sweep.failed} failed.")
    report = sweep_report.write(out, table, [a.name for a in axes], args.index, summary)
    print(summary.replace("`", ""))
    print(f"report written to {report}")
    return 1 if sweep.failed else 0


def _optimize(args, sweep, axes, names, strategies, seed_list, out):
    from tools.sweep.sweep_optimize import Optimisation
    if len(strategies) != 1:
        raise UserError("--optimize tunes one --strategy")
    if args.against not in STRATEGIES:
        raise UserError(f"--against {args.against}: unknown strategy; valid: {', '.join(STRATEGIES)}")
    if not 1 <= args.generations <= 1000 or not 1 <= args.popsize <= 100:
        raise UserError("--generations is 1 to 1000, --popsize 1 to 100")
    if not axes:
        raise UserError("--optimize needs at least one --param NAME=LO:HI:STEP")
    bounds = []
    for a, text in zip(axes, args.param):
        if len(a.raws) < 2 or ":" not in text:
            raise UserError(f"--param {text}: --optimize needs a range LO:HI:STEP")
        bounds.append((min(a.raws), max(a.raws)))
    bounds += [(a.raws[0], a.raws[0]) for a in axes[len(args.param):]]     # --params': held
    opt = Optimisation(axes, bounds, names, seed_list, strategies[0], args.against, args.index,
                       args.road_seed_shift, lambda rides: sweep.ride(rides, "generation"))
    best, score = opt.run(args.generations, args.popsize)
    shown = ", ".join(f"{a.name}={a.show(r)}" for a, r in zip(axes, best))
    lines = ["# Optimisation", "",
             f"{args.index} against {args.against}, mean over {len(names)} scenarios × "
             f"{len(seed_list)} board seeds (road seeds +{args.road_seed_shift}), "
             f"{len(opt.history)} candidates scored.", "",
             f"Best: {shown} — {score:+.2f} %.", "", "| candidate | score |", "|---|---:|"]
    ranked = sorted(dict(opt.history).items(), key=lambda cs: cs[1])
    lines += [f"| {', '.join(a.show(r) for a, r in zip(axes, c))} | {s:+.2f} % |" for c, s in ranked[:20]]
    (out / "optimize.md").write_text("\n".join(lines) + "\n")
    (out / "optimize.json").write_text(json.dumps({
        "index": args.index, "against": args.against, "score_pct": score,
        "best": {a.name: float(a.show(r)) for a, r in zip(axes, best)},
        "best_raw": {a.name: r for a, r in zip(axes, best)},
        "candidates": [[list(c), s] for c, s in ranked]}, indent=1) + "\n")
    print(f"best: {shown}: {score:+.2f} % {args.index} against {args.against}")
    print(f"written {out / 'optimize.md'}, {out / 'optimize.json'}")
    return 0
