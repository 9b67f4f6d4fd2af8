"""The board's end of the serial link in the application (PROTOCOL.md §3-§4).

Bytes from ``hal.Uart`` go into the protocol's sans-IO ``Responder``; its responses wait
in a queue that is fed to the UART's FIFO as room allows (a frame is up to 1036 bytes,
the FIFO 255). The common commands:

- PING, LINK_STATS, SET_BAUD: the responder's own (SET_BAUD's new rate is set on the
  UART once its response has left the queue; the 2 s fallback runs on tick time);
- INFO: this board and firmware;
- RESET target 0 reboots: the firmware stops kicking the watchdog, which resets the CPU
  within its timeout (the response has gone out by then). Targets 1 (bootloader) and 2
  (agent) answer NOT_ALLOWED: this image has neither.

Services register their handlers with ``serve`` (the ride logger's LOG_*); a handler
that works over several passes (a generator, ``protocol.device``) gets one slice of
work per pass. Commands nobody serves answer UNKNOWN_COMMAND.
"""
import hal
from firmware import version
from protocol import commands as C
from protocol.commands import Cmd, Mode, Status
from protocol.device import Responder

QUEUE_LIMIT = 4096          # bytes of responses waiting for the FIFO; beyond, new ones wait


def info(mode, name=version.NAME, serial=0):
    """INFO's fields for this board and firmware version."""
    return dict(proto=C.PROTO_VERSION, mode=mode, board_id=C.BOARD_ID, hw_rev=1,
                fw_major=version.MAJOR, fw_minor=version.MINOR, fw_patch=version.PATCH,
                serial=serial, df_pages=hal.DF_PAGES, df_page_size=hal.DF_PAGE_SIZE,
                max_payload=1024, name=name.encode())


class Link:
    def __init__(self, uart, period_ns):
        self.uart = uart
        self.period_ns = period_ns
        self.responder = Responder({Cmd.INFO: self._info, Cmd.RESET: self._reset})
        self.out = bytearray()
        self.baud = self.responder.baud
        self.resetting = False

    def serve(self, handlers):
        """Answer these commands ({cmd: handler}) from now on."""
        self.responder.handlers.update(handlers)

    def poll(self, ticks):
        """One pass: read, answer, send what fits; ``ticks`` is the control-tick count."""
        responder = self.responder
        data = self.uart.read() if len(self.out) < QUEUE_LIMIT else b""
        if data:
            self.out += responder.receive(data, self._ms(ticks))
        if responder.busy and len(self.out) < QUEUE_LIMIT:
            self.out += responder.work(self._ms(ticks))
        if self.out:
            n = self.uart.write(bytes(self.out[:255]))
            del self.out[:n]
        if responder.awaiting_host:
            responder.poll(self._ms(ticks))
        if not self.out and responder.baud != self.baud:
            self.baud = responder.baud
            self.uart.set_baud(self.baud)

    def _ms(self, ticks):
        return ticks * self.period_ns // 1_000_000

    def _info(self, payload):
        C.EMPTY.unpack(payload)
        return Status.OK, C.INFO.pack(**info(Mode.APP))

    def _reset(self, payload):
        target = C.RESET.unpack(payload)["target"]
        if target != C.RESET_BOOT:
            return Status.NOT_ALLOWED, b""
        self.resetting = True
        return Status.OK, b""
