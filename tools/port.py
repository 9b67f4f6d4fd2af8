"""How a command reaches a board, declared once for every command with a link: ``--port``
(any pyserial URL), or ``--port | --board-dir`` where a board folder will do
(``mrs logs``, ``mrs param``), and how patient the link is with a line that loses frames
(``--timeout``, ``--retries``). Long transfers (``mrs logs``, ``mrs deploy``) wait long by
default (a window of kilobyte answers, 50 sends); commands of short exchanges (``mrs
param``, ``mrs tune``, ``mrs run``, ``mrs bringup``, ``mrs reset``) give up sooner."""
from contextlib import contextmanager

from protocol import commands as C
from protocol.transport import Client, LinkError, StatusError
from tools.errors import UserError

RETRIES = 50
SHORT = {"timeout_s": 0.25, "retries": 5}       # the patience of short exchanges


def add_port(parser, needs, required=True):
    """``--port URL`` of a board in ``needs`` (\"app mode\", \"agent mode\", ...)."""
    parser.add_argument("--port", required=required, metavar="URL",
                        help=f"pyserial URL of a board in {needs} (/dev/ttyUSB0, mrs-board/tty, "
                             "socket://HOST:PORT)")


def add_where(parser, needs, folder):
    """``--port URL | --board-dir DIR``, one of them required; ``folder`` says what of
    the board folder the command reads."""
    where = parser.add_mutually_exclusive_group(required=True)
    add_port(where, needs, required=False)
    where.add_argument("--board-dir", metavar="DIR", help=f"a board folder: {folder}")


def add_patience(parser, timeout_s=None, retries=RETRIES):
    """``--timeout`` and ``--retries``; ``timeout_s`` None: from the baud rate (``timeout_for``)."""
    said = "from the baud rate" if timeout_s is None else f"{timeout_s:g}"
    parser.add_argument("--timeout", type=float, default=timeout_s, metavar="S",
                        help=f"seconds before a request is sent again (default {said})")
    parser.add_argument("--retries", type=int, default=retries, metavar="N",
                        help=f"times a request is sent again before giving up (default {retries})")


def add_link(parser, needs, short=False):
    """``--port`` and the patience of a long transfer, or with ``short`` of short exchanges."""
    add_port(parser, needs)
    add_patience(parser, **(SHORT if short else {}))


def timeout_for(baud):
    """Long enough for a window of kilobyte answers to come back at ``baud``."""
    return max(0.25, 2 * C.WINDOW * (C.LOG_READ_MAX + 20) * 10 / baud)


def of(args, baud=C.DEFAULT_BAUD):
    """(timeout_s, retries) from the arguments, checked."""
    if args.retries is not None and not 0 <= args.retries <= 1000:
        raise UserError("--retries must be 0..1000")
    if args.timeout is not None and not 0.001 <= args.timeout <= 10:
        raise UserError("--timeout must be 0.001..10 s")
    return args.timeout or timeout_for(baud), args.retries


@contextmanager
def connected(url, timeout_s, retries):
    """A link to the board at ``url``; a link that fails (no such port, the port busy, no
    answer, an error status nobody handled) is one line (UserError)."""
    try:
        with Client(url, timeout_s=timeout_s, retries=retries) as client:
            yield client
    except (LinkError, StatusError) as e:
        raise UserError(str(e)) from None


@contextmanager
def reached(port_url, board_dir, offline, online, timeout_s, retries):
    """What a command works on: ``offline(board_dir)`` for a board folder, else
    ``online(client)`` on a link to ``port_url`` (``connected``)."""
    if board_dir:
        yield offline(board_dir)
        return
    with connected(port_url, timeout_s, retries) as client:
        yield online(client)


def client(args, baud=C.DEFAULT_BAUD):
    """``connected`` to ``--port`` with the command's patience."""
    return connected(args.port, *of(args, baud))
