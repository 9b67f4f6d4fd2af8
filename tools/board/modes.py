"""The mode a board answers INFO in (docs/protocol.md §4: boot, app or agent), and the
services it has, checked before a tool relies on them: a board in the wrong mode
(``require``, the serial backend's own check), or without a service, is the user's
mistake, said in one line."""
from emulator.backends.serial_link import require_mode as require
from protocol import commands as C
from protocol.commands import Status
from protocol.transport import StatusError
from tools.errors import UserError

__all__ = ["require", "call"]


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
