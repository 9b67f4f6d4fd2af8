"""``mrs logs``: the board's ride logs — list, download, export, plot, erase, report.

    mrs logs list     (--port URL | --board-dir DIR) [--json]
    mrs logs download (--port URL | --board-dir DIR) (RIDE ... | --all) --out DIR [--baud B]
    mrs logs export   RIDE.bin --format csv|parquet|npz [--out FILE]
    mrs logs plot     RIDE.bin --out FILE.png
    mrs logs report   RIDE.bin [--json] [--bike FILE.toml] [--plot FILE.png]
    mrs logs compare  RIDE.bin RIDE.bin ... [--json] [--bike FILE.toml]
    mrs logs review   RIDE.bin ... --out REVIEW.html [--bike FILE.toml]
    mrs logs erase    --port URL (RIDE ... | --all) [--yes]
    mrs logs start    --port URL        (LOG_CONTROL: a new ride; "stop" ends the one recorded)

``--port`` is any pyserial URL of a board in app mode; ``--board-dir`` reads a board
folder's ``dataflash.bin`` (an emulator's, or a dump read out by a programmer) with no
board attached. A download writes ``ride-NNNN.bin`` (exactly the bytes LOG_READ gives:
its CRC-32 is LOG_CHECK's) and ``ride-NNNN.npz`` (decoded, as ``export`` makes it); over
the link it switches to ``--baud`` (default 921600) and back, shows bytes/s and the time
left, verifies the CRC-32 and resumes from ``ride-NNNN.bin.part`` after an interruption.
A corrupt page is a warning line naming it; the rest of the ride is still read.

``compare`` puts rides side by side (``tools.review.ride_compare``: Wk RMS, travel, bottom-outs,
the coil, the parameter diff); ``review`` writes one self-contained page that opens offline
in a browser (``tools.review.ride_review``). Both read what they can: a truncated file's whole
pages, a ride file that does not read at all is left out with a line (when none reads:
one line and exit 2).

The same from a script, without argparse: ``list_rides(port_url)`` and
``download_rides(port_url, [3], "rides/")`` (or ``board_dir=``), and ``opened`` for the
rest of the rides' interface (``tools.logs.rides``).
"""
import json
import sys
from dataclasses import dataclass
from typing import ContextManager, Sequence
from pathlib import Path

import numpy as np

from protocol import commands as C
from protocol.commands import Cmd
from protocol.device import SUPPORTED_BAUDS
from protocol.transport import StatusError
from tools import bikes, port
from tools.field import parameters
from tools.logs import download, ride_export, ride_report, ride_travel, ridefile, rides
from tools.review import ride_compare
from tools.errors import UserError, folder

DOWNLOAD_BAUD = 921600


def register(sub):
    p = sub.add_parser("logs", help="ride logs: list, download, export, plot, report, compare, review, "
                                    "replay, advise, erase",
                       description="The board's ride logs (its AT45DB642D DataFlash).")
    cmds = p.add_subparsers(dest="action", required=True,
                            metavar="{list,download,export,plot,report,compare,review,replay,advise,erase,start,stop}")

    def board_args(q):
        port.add_where(q, "app mode", "read its dataflash.bin, no board attached")
        port.add_patience(q)

    def port_args(q):
        port.add_link(q, "app mode")

    q = cmds.add_parser("list", help="the rides on the board, a line each")
    board_args(q)
    q.add_argument("--json", action="store_true", help="print the list as JSON")
    q.set_defaults(run=list_command)

    q = cmds.add_parser("download", help="rides into DIR/ride-NNNN.bin (+ .npz), verified")
    board_args(q)
    q.add_argument("ride", nargs="*", type=int, metavar="RIDE", help="ride numbers")
    q.add_argument("--all", action="store_true", help="every ride on the board")
    q.add_argument("--out", required=True, metavar="DIR", help="where the files go (made if missing)")
    q.add_argument("--baud", type=int, default=DOWNLOAD_BAUD, metavar="B",
                   help=f"line rate for the transfer (default {DOWNLOAD_BAUD}; back to 115200 after)")
    q.set_defaults(run=download_command)

    q = cmds.add_parser("export", help="a ride file as CSV, Parquet or npz (g, mA, s, codes kept)")
    q.add_argument("file", metavar="RIDE.bin")
    q.add_argument("--format", required=True, choices=ride_export.FORMATS)
    q.add_argument("--out", metavar="FILE", help="default: RIDE beside the .bin, with the format's suffix")
    q.set_defaults(run=export)

    q = cmds.add_parser("plot", help="a ride file as a PNG: accelerations, current, strategy, PSDs")
    q.add_argument("file", metavar="RIDE.bin")
    q.add_argument("--out", required=True, metavar="FILE.png")
    q.set_defaults(run=plot)

    q = cmds.add_parser("report", help="a ride file's ISO 2631-1 indices, as the bench scores rides; "
                                           "on a rev-2 board its travel: sag, histograms, bottom-outs")
    q.add_argument("file", metavar="RIDE.bin")
    q.add_argument("--json", action="store_true")
    q.add_argument("--bike", default=bikes.DEFAULT, metavar="FILE.toml",
                   help="rev 2: the bike whose shock stroke and bump stop the travel is read against "
                        f"(default {bikes.DEFAULT})")
    q.add_argument("--plot", metavar="FILE.png", help="rev 2: the travel and shaft-velocity histograms")
    q.set_defaults(run=report)

    q = cmds.add_parser("compare", help="rides side by side: comfort, travel, coil, parameter diff")
    q.add_argument("files", nargs="+", metavar="RIDE.bin")
    q.add_argument("--json", action="store_true")
    q.add_argument("--bike", default=bikes.DEFAULT, metavar="FILE.toml",
                   help=f"the bike the travel and coil are read against (default {bikes.DEFAULT})")
    q.set_defaults(run=compare)

    q = cmds.add_parser("review", help="rides as one HTML page: plots with zoom and a linked cursor, "
                                       "histograms, PSDs, events, parameter diff")
    q.add_argument("files", nargs="+", metavar="RIDE.bin")
    q.add_argument("--out", required=True, metavar="REVIEW.html")
    q.add_argument("--bike", default=bikes.DEFAULT, metavar="FILE.toml",
                   help=f"the bike the travel and coil are read against (default {bikes.DEFAULT})")
    q.set_defaults(run=review)

    q = cmds.add_parser("replay", help="the road under the wheels rebuilt from a ride, as a road file "
                                       "mrs bench --road rides; --check rides it again")
    q.add_argument("file", metavar="RIDE.bin")
    bikes.add_argument(q)
    q.add_argument("--out", metavar="ROAD.csv", help="the road file (default RIDE.road.csv beside the ride)")
    q.add_argument("--speed", type=float, metavar="M/S",
                   help="the speed ridden, where the log cannot tell it (a log below 500 Hz); by default "
                        "it is read off the lag between the wheels")
    q.add_argument("--check", action="store_true",
                   help="ride the replay with the ride's strategy and setup and compare the shock's stroke "
                        "with the logged one (revision 2)")
    q.add_argument("--json", action="store_true")
    q.set_defaults(run=replay)

    q = cmds.add_parser("advise", help="every strategy, and yours tuned, ridden on the ride's replay: what "
                                       "would have been better")
    q.add_argument("file", metavar="RIDE.bin")
    bikes.add_argument(q)
    q.add_argument("--speed", type=float, metavar="M/S", help="as mrs logs replay's")
    q.add_argument("--jobs", type=int, default=2, metavar="N", help="processes (default 2)")
    q.add_argument("--generations", type=int, default=3, metavar="N",
                   help="the optimisation of your strategy: generations (default 3, 0 = none)")
    q.add_argument("--review", metavar="REVIEW.html", help="also write the ride's review page with the advice")
    q.add_argument("--json", action="store_true")
    q.set_defaults(run=advise)

    q = cmds.add_parser("erase", help="erase rides on the board (asks first)")
    port_args(q)
    q.add_argument("ride", nargs="*", type=int, metavar="RIDE")
    q.add_argument("--all", action="store_true", help="every ride but the one being recorded")
    q.add_argument("--yes", action="store_true", help="do not ask")
    q.set_defaults(run=erase)

    for action, text in (("start", "start recording a new ride"), ("stop", "stop the ride being recorded")):
        q = cmds.add_parser(action, help=text)
        port_args(q)
        q.set_defaults(run=control)


@dataclass
class Saved:
    """A ride downloaded: its file (``fetched``: how it came), and its decoded records."""
    fetched: download.Fetched
    ride: ridefile.RideFile
    npz: Path
    still_recording: bool


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a ride's transfer: what is kept of it, for the next run to resume."""

    def __init__(self, ride, part, kept):
        super().__init__(ride)
        self.ride, self.part, self.kept = ride, part, kept


def opened(port_url: str | None = None, board_dir: str | Path | None = None, baud: int = C.DEFAULT_BAUD,
           timeout_s: float | None = None, retries: int = port.RETRIES) -> ContextManager[rides.DumpRides | rides.BoardRides]:
    """The rides of a board at ``port_url`` (in app mode) or of a board folder's
    ``dataflash.bin``; link failures become one line (UserError)."""
    return port.reached(port_url, board_dir, rides.DumpRides, rides.BoardRides,
                        timeout_s or port.timeout_for(baud), retries)


def list_rides(port_url: str | None = None, board_dir: str | Path | None = None,
               **link) -> tuple[str, list[rides.Entry], list[str]]:
    """(where, entries, warnings): the rides on the board or in the folder, and a line
    for each corrupt page found."""
    with opened(port_url, board_dir, **link) as source:
        return source.where, source.entries(), source.warnings()


def download_rides(port_url: str | None = None, wanted: Sequence[int] | None = None, out: str | Path = ".",
                   board_dir: str | Path | None = None, baud: int = DOWNLOAD_BAUD, progress: bool = False,
                   **link) -> tuple[str, list[Saved], list[str]]:
    """Download rides (``wanted``: their numbers, None: every one) into ``out``: each
    ``ride-NNNN.bin`` verified against the board's CRC-32 (resumed from its ``.part``)
    and decoded into ``ride-NNNN.npz``. Over a link the line moves to ``baud`` and back.
    Returns ``(where, [Saved], warnings)``; Ctrl-C is ``Interrupted``."""
    out = folder(out, "--out")
    if baud not in SUPPORTED_BAUDS:
        raise UserError(f"--baud {baud}: valid rates are {', '.join(map(str, SUPPORTED_BAUDS))}")
    warnings = []
    with opened(port_url, board_dir, baud, **link) as source:
        if isinstance(source, rides.DumpRides):
            chosen = rides.pick(source.entries(), wanted, wanted is None, source.where)
            warnings += source.warnings()
            got = [download.from_dump(source, e, out) for e in chosen]
        else:
            with source.client.faster(baud):
                # the listing reads each ride's first page: at the transfer's rate, whose timeout it has
                chosen = rides.pick(source.entries(), wanted, wanted is None, source.where)
                got = []
                for e in chosen:
                    try:
                        got.append(download.from_board(source, e, out, progress))
                    except KeyboardInterrupt:
                        part = download.path_for(out, e.ride).with_name(f"ride-{e.ride:04d}.bin.part")
                        raise Interrupted(e.ride, part, part.stat().st_size if part.exists() else 0) from None
    recording = {e.ride for e in chosen if e.flag_text.startswith("recording")}
    saved = []
    for f in got:
        rf = ridefile.decode(f.path.read_bytes(), str(f.path))
        warnings += [f"ride {rf.ride}: {w}" for w in rf.warnings]
        npz = f.path.with_suffix(".npz")
        ride_export.write(rf, npz, "npz")
        saved.append(Saved(f, rf, npz, rf.ride in recording))
    return source.where, saved, warnings


def _link(args, baud=C.DEFAULT_BAUD):
    """The link options of a command's arguments, for the functions above."""
    timeout_s, retries = port.of(args, baud)
    return {"timeout_s": timeout_s, "retries": retries}


def list_command(args):
    where, entries, warnings = list_rides(args.port, args.board_dir, **_link(args))
    for w in warnings:
        print(f"mrs logs: warning: {w}", file=sys.stderr)
    changed = rides.changed(entries)
    if args.json:
        print(json.dumps({"where": str(where), "rides": [
            {"ride": e.ride, "start_s": round(e.start_s, 3), "duration_s": round(e.duration_s, 3),
             "rate_hz": e.rate_hz, "bytes": e.length, "flags": e.flags, "state": e.flag_text,
             "strategy": e.strategy, "setup": e.setup, "changed": c}
            for e, c in zip(entries, changed)]}))
        return 0
    if not entries:
        print(f"no rides on {where}")
        return 0
    print(f"{'ride':>5}  {'start':>12}  {'duration':>9}  {'rate':>7}  {'size':>9}  {'strategy':<15}  flags")
    for e, c in zip(entries, changed):
        print(f"{e.ride:>5}  {'boot+' + format(e.start_s, '.1f') + 's':>12}  {e.duration_s:>8.1f}s  "
              f"{e.rate_hz:>5}Hz  {e.length / 1024:>7.1f}KB  {e.strategy or '(not logged)':<15}  {e.flag_text}")
        if c:
            print(f"{'':>7}changed: " + ", ".join(f"{n} {parameters.shown(n, v)}" for n, v in c.items()))
    return 0


def download_command(args):
    try:
        _, saved, warnings = download_rides(args.port, None if args.all else args.ride or [], args.out,
                                            args.board_dir, args.baud, sys.stderr.isatty(),
                                            **_link(args, args.baud))
    except Interrupted as e:
        print(f"mrs logs: interrupted: {e.kept} bytes of ride {e.ride} kept in {e.part}; "
              "run again to resume", file=sys.stderr)
        return 130
    for w in warnings:
        print(f"mrs logs: warning: {w}", file=sys.stderr)
    for s in saved:
        f, rf = s.fetched, s.ride
        still = " (still recording: what was logged so far)" if s.still_recording else ""
        if args.board_dir:
            how = f"from the chip dump (CRC-32 {f.crc32:08x})"
        else:
            how = f"CRC-32 verified ({f.crc32:08x}); {f.fetched} bytes fetched in {f.seconds:.1f} s"
            how += f" ({f.fetched / f.seconds / 1024:.1f} KB/s)" if f.seconds and f.fetched else ""
            how += f", {f.resent} requests sent again" if f.resent else ""
            how += f", resumed at {f.resumed_at}" if f.resumed_at else ""
        print(f"{f.path}: {f.length} bytes, {len(rf.ticks)} records, {rf.duration_s:.1f} s{still}; "
              f"{how}; decoded into {s.npz.name}")
    return 0


def export(args):
    rf = _load(args.file)
    out = Path(args.out) if args.out else Path(args.file).with_suffix("." + args.format)
    targets = [out] + ([ride_export.sidecar(out)] if args.format == "csv" else [])
    if any(t.resolve() == Path(args.file).resolve() for t in targets):
        raise UserError(f"--out {out}: that would write over the ride {args.file}; choose another file")
    ride_export.write(rf, out, args.format)
    kept = {"csv": f"; its setup in {ride_export.sidecar(out)}", "parquet": "; its setup in the "
            "schema's metadata (mrs.setup)", "npz": "; its setup in setup_json"}[args.format]
    if rf.setup is None:
        kept = " (the log holds no setup: a firmware older than its setup pages wrote it)"
    print(f"{out}: {len(rf.ticks)} records of ride {rf.ride}{kept}")
    return 0


def plot(args):
    from tools.logs import ride_plot                 # matplotlib: only when plotting
    rf = _load(args.file)
    ride_plot.write(rf, args.out)
    print(f"plot written to {args.out}")
    return 0


def report(args):
    rf = _load(args.file)
    m = ride_report.indices(rf)
    if rf.stroke_mm is not None:
        m["travel"] = ride_travel.travel(rf, args.bike)
        if args.plot:
            ride_travel.plot(m["travel"], args.plot)
    elif args.plot:
        raise UserError(f"--plot: ride {rf.ride} was logged on a rev-1 board, which has no stroke sensor")
    if args.json:
        print(json.dumps(m))
        return 0
    print(f"ride {m['ride']}: {m['duration_s']:.1f} s, {m['records']} records at {m['rate_hz']:.1f} Hz")
    print(f"  Wk RMS   {m['wk_rms_saddle_ms2']:.3f} m/s²")
    print(f"  VDV      {m['vdv_saddle']:.2f} m/s^1.75")
    print(f"  peak     {m['peak_saddle_ms2']:.1f} m/s²   crest factor {m['crest_factor']:.1f}")
    print(f"  coil     {m['mean_coil_ma']:.0f} mA mean; records with a sensor fault: {m['fault_records']}")
    railed = [f"{name} {share:.0%}" for name, share in m["at_rail"].items() if share >= 0.01]
    if railed:
        print(f"  at the sensor's rail (saturated, not a fault): {', '.join(railed)} of the time")
    if "travel" in m:
        print("\n".join(ride_travel.lines(m["travel"])))
        if args.plot:
            print(f"histograms written to {args.plot}")
    return 0


def _readable(files):
    """The rides of ``files`` that read (a truncated one's whole pages), a warning line for
    each problem; one line when none reads."""
    rides, labels = [], []
    for f in files:
        try:
            rf = ridefile.load(f, partial=True)
        except UserError as e:
            print(f"mrs logs: warning: {e} (left out)", file=sys.stderr)
            continue
        for w in rf.warnings:
            print(f"mrs logs: warning: {f}: {w}", file=sys.stderr)
        rides.append(rf)
        labels.append(f"ride {rf.ride} ({Path(f).name})")
    if not rides:
        raise UserError("none of the ride files reads")
    return rides, labels


def _scored(files, bike):
    """The readable rides that can be scored: (rides, labels, ride_compare's result)."""
    rides, labels, summaries, lines = ride_compare.scored(*_readable(files), bike)
    for line in lines:
        print(f"mrs logs: warning: {line}", file=sys.stderr)
    if not rides:
        raise UserError("none of the rides is long enough to score")
    return rides, labels, ride_compare.compare(rides, summaries)


def compare(args):
    _, _, result = _scored(args.files, args.bike)
    if args.json:
        print(json.dumps(result))
        return 0
    print("\n".join(ride_compare.table(result)))
    return 0


def review(args):
    from tools.review import page as review_page
    from tools.review import ride_review
    rides, labels, result = _scored(args.files, args.bike)
    page = ride_review.review(rides, labels, args.bike, result["rides"])
    page.notes = result["notes"]
    size = review_page.write(page, args.out, args.files)
    print(f"{args.out}: {len(rides)} ride(s), {size / 1e6:.1f} MB, opens offline in a browser")
    return 0


def _replayed(args):
    from tools.replay import replay as replays
    bike = bikes.of(args)
    rf = ridefile.load(args.file, partial=True)
    for w in rf.warnings:
        print(f"mrs logs: warning: {args.file}: {w}", file=sys.stderr)
    return replays, bike, rf, replays.replay(rf, Path(args.file).name, bike, args.speed)


def replay(args):
    out = Path(args.out or Path(args.file).with_suffix(".road.csv"))
    if out.resolve() == Path(args.file).resolve():
        raise UserError(f"--out {out}: that is the ride being replayed")
    replays, bike, rf, rp = _replayed(args)
    try:
        rp.write(out)
    except OSError as e:
        raise UserError(f"--out {out}: cannot write ({e.strerror})") from None
    result = {"ride": args.file, "road": str(out), "revision": rp.revision, "rate_hz": rp.rate_hz,
              "duration_s": rp.duration_s, "speed_ms": rp.speed_ms,
              "correlation": None if args.speed is not None else rp.correlation,
              "wheels": "both" if rp.both else "front", "road_rms_mm": rp.rms_mm,
              "length_m": float(rp.x[-1] - rp.x[0]), "notes": rp.notes}
    if args.check:
        pair = replays.ride_again(rf, rp, bike)
        if pair is None:
            raise UserError(f"{args.file}: logged on a rev{rf.revision} board, which has no stroke sensor: "
                            "--check compares the shock's stroke, which needs revision 2")
        logged, again = pair
        result["check"] = {"stroke_rms_mm": float(np.std(logged)),
                           "difference_rms_mm": float(np.std(again - logged)),
                           "difference_share": float(np.std(again - logged) / np.std(logged))}
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{args.file}: {rp.duration_s:.1f} s at {rp.speed_ms:.2f} m/s ("
          + (f"read off the wheels' lag, correlation {rp.correlation:.2f}" if args.speed is None else "given")
          + f"), {result['length_m']:.0f} m of road, {rp.rms_mm:.1f} mm rms "
          f"({result['wheels']} wheel{'s' if rp.both else ''})")
    for note in rp.notes:
        print(f"  note: {note}")
    if args.check:
        c = result["check"]
        print(f"  ridden again: the stroke {c['difference_rms_mm']:.2f} mm rms from the logged one "
              f"({c['difference_share']:.1%} of its {c['stroke_rms_mm']:.2f} mm rms, 0.5-20 Hz, "
              f"{replays.EDGE_S:g} s left out at either end)")
    print(f"{out}: ride it with mrs bench --road {out}")
    return 0


def advise(args):
    from tqdm import tqdm
    from tools.replay import advise as advising
    if not 1 <= args.jobs <= 64 or not 0 <= args.generations <= 100:
        raise UserError("--jobs is 1 to 64, --generations 0 to 100")
    if args.review:
        from tools.review import page as review_page
        review_page.check_out(args.review, [args.file], "--review")
    _, bike, rf, rp = _replayed(args)
    advising.yours(rf)                       # a setup the bench cannot ride: one line before any ride
    with tqdm(desc="advise", unit="ride", file=sys.stderr, disable=args.json) as bar:
        ranked, mine, stretches = advising.advise(rf, rp, bike, args.jobs, args.generations, progress=bar.update)
    lines = advising.advice(ranked, mine)
    header = ["rank", "setting", "strategy", "Wk RMS (m/s²)", "vs yours", "bottom-outs", "knobs"]
    change = [100.0 * (s.wk / mine.wk - 1.0) for s in ranked]
    rows = [[str(k + 1), s.label, s.strategy, f"{s.wk:.3f}", f"{c:+.1f} %", str(s.bottom_outs), s.shown()]
            for k, (s, c) in enumerate(zip(ranked, change))]
    if args.review:
        from tools.review import ride_review
        scored, labels, result = _scored([args.file], bike)
        page = ride_review.review(scored, labels, bike, result["rides"])
        page.notes = result["notes"] + rp.notes
        page.advice = {"lines": list(lines), "header": header, "rows": rows}
        review_page.write(page, args.review, [args.file], "--review")
    if args.json:
        print(json.dumps({
            "ride": args.file, "speed_ms": rp.speed_ms, "duration_s": rp.duration_s, "revision": rf.revision,
            "windows": [{"start_m": a, "seconds": b} for a, b in stretches], "advice": lines[0],
            "settings": [{"rank": k + 1, "label": s.label, "strategy": s.strategy, "values": dict(s.values),
                          "shown": s.shown(), "wk_rms_saddle_ms2": s.wk, "bottom_outs": s.bottom_outs,
                          "wk_change_pct": c} for k, (s, c) in enumerate(zip(ranked, change))]}))
        return 0
    ridden = "the whole ride" if len(stretches) == 1 else \
        f"{len(stretches)} windows of {stretches[0][1]:g} s spread over its {rp.duration_s / 60:.0f} min"
    print(f"{args.file}: replayed at {rp.speed_ms:.2f} m/s, {ridden}, on a rev{rf.revision} board")
    print(f"  {'':>2} {'setting':<8} {'strategy':<16} {'Wk RMS':>7} {'vs yours':>9} {'bottom':>6}  knobs")
    for row in rows:
        print(f"  {row[0]:>2} {row[1]:<8} {row[2]:<16} {row[3]:>7} {row[4]:>9} {row[5]:>6}  {row[6]}")
    for line in lines:
        print(line)
    if args.review:
        print(f"{args.review}: the ride's review page, the advice at its end")
    return 0


def erase(args):
    with opened(args.port, None, **_link(args)) as source:
        entries = source.entries()
        chosen = rides.pick(entries, args.ride, args.all, source.where)
        live = [e.ride for e in entries if e.flag_text.startswith("recording")]
        if args.all:
            chosen = [e for e in chosen if e.ride not in live]
        elif any(e.ride in live for e in chosen):
            raise UserError(f"ride {live[0]} is being recorded: stop it first (mrs logs stop)")
        if not chosen:
            print(f"no ride to erase on {source.where}")
            return 0
        names = "ride " + ", ".join(str(e.ride) for e in chosen)
        if args.all:
            names = "every ride" + (f" but ride {live[0]} (being recorded)" if live else "")
        if not args.yes:
            if not sys.stdin.isatty():
                raise UserError("erase asks first: answer on a terminal, or give --yes")
            if input(f"erase {names} on {source.where}? [y/N] ").strip().lower() not in ("y", "yes"):
                print("nothing erased")
                return 1
        try:
            for ride in ([C.LOG_ALL] if args.all else [e.ride for e in chosen]):
                source.erase(ride)
        except StatusError as e:
            if e.status == C.Status.NOT_ALLOWED:
                raise UserError("a ride being recorded cannot be erased: stop it first (mrs logs stop)") from None
            raise
        print(f"erased {names}")
    return 0


def control(args):
    """LOG_CONTROL: start a ride, or stop the one being recorded."""
    action = C.LOG_START if args.action == "start" else C.LOG_STOP
    with opened(args.port, None, **_link(args)) as source:
        try:
            ride = C.LOG_RIDE.unpack(source.call(Cmd.LOG_CONTROL, C.LOG_CONTROL.pack(action=action)))["ride"]
        except StatusError as e:
            if e.status == C.Status.NOT_ALLOWED:
                raise UserError("logging is off on this board (its log_hz parameter is 0)") from None
            raise
    if action == C.LOG_START:
        print(f"recording ride {ride}")
    else:
        print(f"ride {ride} stopped" if ride else "no ride was recorded")
    return 0


def _load(path):
    rf = ridefile.load(path)
    for w in rf.warnings:
        print(f"mrs logs: warning: {w}", file=sys.stderr)
    return rf
