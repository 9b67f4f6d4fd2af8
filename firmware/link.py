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

SMP (mcumgr's management protocol, docs/protocol.md §8) is answered on the same line:
its OS group (echo, reset, parameters, info) and image group (state, upload, erase) onto
``hal.Image``'s update service — the bootloader's rules, while the application runs.

Services register their handlers with ``serve`` (the ride logger's LOG_*); a handler
that works over several passes (a generator, ``protocol.device``) gets one slice of
work per pass. Commands nobody serves answer UNKNOWN_COMMAND.
"""
import hal
from firmware import version
from protocol import commands as C
from protocol.commands import Cmd, Mode, Status
from protocol import smp_os
from protocol.device import Port
from protocol.smp_image import ImageGroup
from protocol.smp_server import SmpServer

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
        about = {"s": "MTB MRS", "n": f"rev{revision}", "r": f"{version.MAJOR}.{version.MINOR}.{version.PATCH}",
                 "v": "app", "m": "RCM3000", "p": "Rabbit 3000", "i": f"MTB MRS rev {revision}",
                 "o": version.NAME}
        super().__init__(uart, smp=SmpServer({**smp_os.handlers(about, self._smp_reset),
                                              **ImageGroup(image).handlers()}, background=[image.pump]))
        self.image, self.watchdog, self.revision = image, watchdog, revision
        self.serve({Cmd.INFO: self._info, Cmd.RESET: self._reset})
        self.resetting = False

    def _info(self, payload):
        C.EMPTY.unpack(payload)
        return Status.OK, C.INFO.pack(**info(Mode.APP, revision=self.revision))

    def _reset(self, payload):
        target = C.RESET.unpack(payload)["target"]
        if target == C.RESET_AGENT or not self.resets_into(target):
            return Status.NOT_ALLOWED, b""
        return Status.OK, b""

    def _smp_reset(self, boot_mode):
        return self.resets_into(C.RESET_BOOTLOADER if boot_mode == 1 else C.RESET_BOOT)

    def resets_into(self, target):
        """Reset into ``target`` once the answer has gone out; False when the board cannot."""
        if not self.image.next_boot(target):
            return False
        self.resetting = True
        self.watchdog.start(0)
        return True
