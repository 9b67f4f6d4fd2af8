"""TELEMETRY (docs/protocol.md §5): events of the control loop's state at ``rate_hz`` for a
host to chart — tick, strategy, fault word, DAC code, coil current and the 8 ADC codes.

The tick leaves its codes where the main loop finds them; the main loop packs an event
every tick_hz / rate_hz ticks and queues it behind the link's responses. Rates from 1 to
MAX_HZ (at 115200 baud 100 events of 35 bytes a second leave most of the line to the
requests); 0 stops. An event that finds the link's queue full is dropped and counted
(``dropped``), never waited for.
"""
from firmware.link import QUEUE_LIMIT
from protocol import commands as C
from protocol.commands import Cmd, Status

MAX_HZ = 100


class Telemetry:
    def __init__(self, link, tick_hz):
        self.link, self.tick_hz = link, tick_hz
        self.every = 0                  # ticks between events, 0: off
        self.next = 0
        self.dropped = 0

    def handlers(self):
        """TELEMETRY for ``Link.serve``: a rate, 0 for off."""
        return {Cmd.TELEMETRY: self._rate}

    def _rate(self, payload):
        rate = C.TELEMETRY.unpack(payload)["rate_hz"]
        if rate > MAX_HZ:
            return Status.OUT_OF_RANGE, b""
        self.every = max(1, self.tick_hz // rate) if rate else 0
        self.next = 0
        return Status.OK, b""

    def poll(self, app):
        """From the main loop: an event when one is due."""
        if not self.every or app.ticks < self.next:
            return
        self.next = app.ticks + self.every
        link = self.link
        if len(link.out) >= QUEUE_LIMIT:
            self.dropped += 1
            return
        link.out += link.responder.event(Cmd.TELEMETRY, C.TELEMETRY_EVENT.pack(
            tick=app.ticks & 0xFFFFFFFF, strategy=app.strategy_index, faults=app.faults,
            dac=app.code, coil_ma=app.ma, accel=app.last_codes))
