"""The board's end of the serial link in the application (docs/protocol.md §3-§4).

Bytes from ``hal.Uart`` go into the protocol's sans-IO responder through a
``protocol.device.Port`` (responses queued for the UART's FIFO, SET_BAUD applied once
its response has gone, the 2 s fallback on tick time). The common commands:

- PING, LINK_STATS, SET_BAUD: the responder's own;
- INFO: this board and firmware;
- RESET: target 0 reboots the active image, target 1 the bootloader (when the board has
  one, ``hal.Image``): the firmware tells the bootloader what to start, sets the
  watchdog to its shortest timeout (0.25 s) and stops kicking it, so the CPU resets
  once the response has gone out. Target 2 (agent) answers NOT_ALLOWED: that is not an image's to start.

Services register their handlers with ``serve`` (the ride logger's LOG_*); a handler
that works over several passes (a generator, ``protocol.device``) gets one slice of
work per pass. Commands nobody serves answer UNKNOWN_COMMAND.
"""
import hal
from firmware import version
from protocol import commands as C
from protocol.commands import Cmd, Mode, Status
from protocol.device import Port

QUEUE_LIMIT = Port.QUEUE_LIMIT


def info(mode, name=version.NAME, serial=0, revision=1):
    """INFO's fields for this board (of ``revision``) and firmware version."""
    return dict(proto=C.PROTO_VERSION, mode=mode, board_id=C.BOARD_ID, hw_rev=revision,
                fw_major=version.MAJOR, fw_minor=version.MINOR, fw_patch=version.PATCH,
                serial=serial, df_pages=hal.DF_PAGES, df_page_size=hal.DF_PAGE_SIZE,
                max_payload=1024, name=name.encode())


class Link(Port):
    """``poll(now_ms)`` once a main-loop pass, on the firmware's time (its ticks in ms)."""

    def __init__(self, uart, image, watchdog, revision=1):
        super().__init__(uart)
        self.image, self.watchdog, self.revision = image, watchdog, revision
        self.serve({Cmd.INFO: self._info, Cmd.RESET: self._reset})
        self.resetting = False

    def _info(self, payload):
        C.EMPTY.unpack(payload)
        return Status.OK, C.INFO.pack(**info(Mode.APP, revision=self.revision))

    def _reset(self, payload):
        target = C.RESET.unpack(payload)["target"]
        if target == C.RESET_AGENT or not self.image.next_boot(target):
            return Status.NOT_ALLOWED, b""
        self.resetting = True
        self.watchdog.start(0)
        return Status.OK, b""
