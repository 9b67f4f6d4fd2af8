"""The mode a board answers INFO in (PROTOCOL.md §4: boot, app or agent), and the
services it has, checked before a tool relies on them: a board in the wrong mode, or
without a service, is the user's mistake, said in one line."""
from protocol import commands as C
from protocol.commands import Cmd, Mode, Status
from protocol.transport import StatusError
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


def call(client, cmd, payload, service):
    """A request to one of the board's services; a board without it (UNKNOWN_COMMAND)
    is said in one line naming ``service``."""
    try:
        return client.call(cmd, payload)
    except StatusError as e:
        if e.status == Status.UNKNOWN_COMMAND:
            raise UserError(f"{client.url}: the board has no {service} "
                            f"({C.command_name(cmd)} unknown)") from None
        raise
