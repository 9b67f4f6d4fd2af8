"""``mrs param``: the board's parameters, over the link or in a board folder.

    mrs param list     (--port URL | --board-dir DIR) [--json]
    mrs param get      NAME ...
    mrs param set      NAME VALUE [NAME VALUE ...]     (physical units: set hybrid_alpha 0.7)
    mrs param save | defaults
    mrs param export   FILE.toml
    mrs param import   FILE.toml [--yes]

Over ``--port`` (a board in app mode) ``set`` and ``defaults`` change RAM and take effect
between two ticks; ``save`` makes them survive a power cycle. On ``--board-dir`` there is
no RAM: ``set``, ``defaults`` and ``import`` write the folder's user block at once.
``import`` shows what it would change, applies it after a confirmation (or ``--yes``)
and saves; one unknown name or out-of-range value refuses the whole file.
"""
import json
import sys
from pathlib import Path

from firmware.params import BY_NAME
from tools import port
from tools.field import parameters
from tools.errors import UserError


def register(sub):
    p = sub.add_parser("param", help="the board's parameters: list, get, set, save, export, import",
                       description="The board's parameters, over the link or in a board folder.")
    cmds = p.add_subparsers(dest="action", required=True,
                            metavar="{list,get,set,save,defaults,export,import}")

    def board_args(q):
        port.add_where(q, "app mode", "its userblock.bin")
        port.add_patience(q, **port.SHORT)

    for name, text, run in (("list", "every parameter: value, unit, bounds, default", list_params),
                            ("save", "save the values in RAM to the user block", save),
                            ("defaults", "the defaults in RAM (not saved)", defaults)):
        q = cmds.add_parser(name, help=text)
        board_args(q)
        if name == "list":
            q.add_argument("--json", action="store_true")
        q.set_defaults(run=run)
    q = cmds.add_parser("get", help="the values of some parameters")
    board_args(q)
    q.add_argument("names", nargs="+", metavar="NAME")
    q.set_defaults(run=get)
    q = cmds.add_parser("set", help="set parameters, in physical units")
    board_args(q)
    q.add_argument("pairs", nargs="+", metavar="NAME VALUE")
    q.set_defaults(run=set_)
    q = cmds.add_parser("export", help="every parameter into a TOML file")
    board_args(q)
    q.add_argument("file", metavar="FILE.toml")
    q.set_defaults(run=export)
    q = cmds.add_parser("import", help="set and save the parameters of a TOML file")
    board_args(q)
    q.add_argument("file", metavar="FILE.toml")
    q.add_argument("--yes", action="store_true", help="do not ask")
    q.set_defaults(run=import_)


def opened(port_url: str | None = None, board_dir: str | Path | None = None,
           timeout_s: float = port.SHORT["timeout_s"], retries: int = port.SHORT["retries"]):
    """The parameters of a board at ``port_url`` (in app mode: ``BoardParams``) or in a
    board folder's user block (``FolderParams``); a failing link is one line. From a
    script: ``with opened(url) as p: p.set(parameters.find(p.rows(), "sky_gain"), 800)``."""
    return port.reached(port_url, board_dir, parameters.FolderParams, parameters.BoardParams,
                        timeout_s, retries)


def board(args):
    """``opened`` on the command's --port or --board-dir."""
    return opened(args.port, args.board_dir, *port.of(args))


def _offline(source):
    return isinstance(source, parameters.FolderParams)


def list_params(args):
    with board(args) as source:
        rows = source.rows()
    if args.json:
        print(json.dumps({"where": source.where, "params": [
            {"id": r.id, "name": r.name, "value": r.show(), "raw": r.value, "unit": r.unit,
             "min": r.show(r.min), "max": r.show(r.max), "default": r.show(r.default), "doc": doc(r)}
            for r in rows]}))
        return 0
    if _offline(source) and not source.saved:
        print(f"{source.where} holds no saved parameters: the firmware's defaults", file=sys.stderr)
    print(f"{'id':>3}  {'name':<16}{'value':>16}  {'unit':<9}{'range':<20}{'default':<28}what it is")
    for r in rows:
        changed = " (changed)" if r.value != r.default else ""
        span = f"one of {r.max - r.min + 1}" if r.name in parameters.ENUMS else \
            f"{r.show(r.min)} .. {r.show(r.max)}"
        print(f"{r.id:>3}  {r.name:<16}{r.show():>16}  {r.unit:<9}{span:<20}{r.show(r.default) + changed:<28}"
              f"{doc(r)}".rstrip())
    return 0


def doc(row):
    """What a parameter is, from this host's firmware table (PARAM_DESC carries no text);
    empty for a name a newer firmware has and this host does not."""
    known = BY_NAME.get(row.name)
    return known.doc if known is not None else ""


def get(args):
    with board(args) as source:
        rows = source.rows()
    for name in args.names:
        r = parameters.find(rows, name)
        print(f"{r.name} = {r.show()}{' ' + r.unit if r.unit else ''}")
    return 0


def set_(args):
    if len(args.pairs) % 2:
        raise UserError("give NAME VALUE pairs")
    with board(args) as source:
        rows = source.rows()
        changes = [(parameters.find(rows, n), v) for n, v in zip(args.pairs[::2], args.pairs[1::2])]
        raws = [(row, row.parse(v)) for row, v in changes]        # all checked before any is set
        for row, raw in raws:
            source.set(row, raw)
            print(f"{row.name} = {row.show(raw)}{' ' + row.unit if row.unit else ''}")
        if _offline(source):
            source.save()
            print(f"saved in {source.where}")
    return 0


def save(args):
    with board(args) as source:
        source.save()
    print(f"saved on {source.where}")
    return 0


def defaults(args):
    with board(args) as source:
        source.defaults()
        if _offline(source):
            source.save()
    print(f"defaults in {'the user block of ' if _offline(source) else 'RAM on '}{source.where}"
          f"{'' if _offline(source) else ' (not saved: mrs param save)'}")
    return 0


def export(args):
    with board(args) as source:
        rows = source.rows()
    lines = [f"# MTB MRS parameters from {source.where}", ""]
    for r in rows:
        value = f'"{r.show()}"' if r.name in parameters.ENUMS else r.show()
        note = ", ".join(x for x in (r.unit, f"{r.show(r.min)} .. {r.show(r.max)}", f"default {r.show(r.default)}") if x)
        lines.append(f"{r.name} = {value}  # {note}")
    try:
        Path(args.file).write_text("\n".join(lines) + "\n")
    except OSError as e:
        raise UserError(f"{args.file}: cannot write ({e.strerror})") from None
    print(f"{len(rows)} parameters written to {args.file}")
    return 0


def import_(args):
    doc = parameters.read_file(args.file)
    with board(args) as source:
        rows = source.rows()
        plan = []
        for name, value in doc.items():
            row = parameters.find(rows, name)
            raw = row.parse(value)
            if raw != row.value:
                plan.append((row, raw))
        if not plan:
            print("nothing to change")
            return 0
        for row, raw in plan:
            print(f"  {row.name}: {row.show()} -> {row.show(raw)}{' ' + row.unit if row.unit else ''}")
        if not args.yes:
            if not sys.stdin.isatty():
                raise UserError("import asks first: answer on a terminal, or give --yes")
            if input(f"apply {len(plan)} changes to {source.where} and save? [y/N] ").strip().lower() \
                    not in ("y", "yes"):
                print("nothing changed")
                return 1
        for row, raw in plan:
            source.set(row, raw)
        source.save()
    print(f"{len(plan)} changes applied and saved on {source.where}")
    return 0
