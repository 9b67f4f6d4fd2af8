"""``mrs``: the MTB MRS command line.

Every sub-command lives in a module named after it, in the room of its workflow
(``tools/bench/``, ``tools/board/``, ``tools/logs/``, ``tools/field/``, ``tools/deploy/``,
``tools/identify/``, ``tools/design/``, ``tools/sweep/``; ``tools/review/`` serves ``mrs logs``),
and registers itself here.
Only the module of the command given is imported (``mrs deploy`` needs neither the
plant nor scipy: it starts in a fraction of the second ``mrs --help`` takes).
A user's mistake (unknown name, bad file, out-of-range value) is a ``UserError``, a
``ParamError``, a ``BoardFileError`` or a backend's ``HalError``: one line on stderr and exit code 2, never a
traceback.
"""
import argparse
import importlib
import os
import sys

from emulator.board_files import BoardFileError
from hal import HalError
from emulator.plant.params import ParamError
from tools.errors import UserError

# command → the module that registers it (tools/<room>/<command>.py), in the order --help lists them
COMMANDS = {"bench": "bench.bench", "dyno": "bench.dyno", "run": "bench.run",
            "emulator": "board.emulator", "bringup": "board.bringup", "reset": "board.reset",
            "logs": "logs.logs", "param": "field.param", "tune": "field.tune",
            "keygen": "deploy.keygen", "image": "deploy.image", "deploy": "deploy.deploy",
            "identify": "identify.identify", "design": "design.design", "sweep": "sweep.sweep"}


class Parser(argparse.ArgumentParser):
    """argparse with its errors (a missing argument, ``--jobs two``) in one line too; the
    usage is for ``--help``. Sub-commands' parsers are of this class as well."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parser(command=None):
    """The command line; with ``command`` (one of COMMANDS) only its module's commands."""
    p = Parser(prog="mrs", description="MTB MRS: semi-active MR rear suspension tools")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    names = [COMMANDS[command]] if command in COMMANDS else dict.fromkeys(COMMANDS.values())
    for name in names:
        importlib.import_module(f"tools.{name}").register(sub)
    return p


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser(argv[0] if argv else None).parse_args(argv)
    try:
        return args.run(args) or 0
    except (UserError, ParamError, BoardFileError, HalError) as e:
        print(f"mrs {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mrs {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:                 # the output went into `head` and the like
        sys.stdout = open(os.devnull, "w")
        return 0


if __name__ == "__main__":
    sys.exit(main())
