"""The mode a board answers INFO in (PROTOCOL.md §4: boot, app or agent), checked before a
tool relies on it: a board in the wrong one is the user's mistake, said in one line."""
from protocol import commands as C
from protocol.commands import Cmd, Mode
from tools.errors import UserError


def require(client, mode, hint):
    """INFO's fields when the board is in ``mode``; else a UserError ending with ``hint``."""
    info = C.INFO.unpack(client.call(Cmd.INFO))
    if info["mode"] != mode:
        try:
            name = Mode(info["mode"]).name.lower()
        except ValueError:
            name = f"an unknown ({info['mode']})"
        raise UserError(f"{client.url}: the board is in {name} mode, not {Mode(mode).name.lower()} "
                        f"({hint})")
    return info
