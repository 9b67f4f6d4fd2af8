"""Rabbit 3000 (RCM3000) peripherals the firmware uses: Timer B, the watchdog, a UART.

Timer B (Rabbit 3000 User's Manual, ch. 12): a 10-bit up-counter clocked by perclk/2 or
perclk/16 (perclk = 29.4912 MHz) with match registers that raise an interrupt. A periodic
tick reloads the match register with +N counts (N ≤ 1024) in its handler, and a tick
longer than 1024 counts takes M matches (a software postscaler). The requested rate is
therefore quantized to a period of M·N counts; ``TimerB.configure`` picks perclk/16, the
fewest matches M and the nearest N, and reports the actual period (1000 Hz → 2 × 922
counts = 1000.434 µs). Time is kept in perclk cycles, exactly.

Watchdog (ch. 7): timeouts 0.25, 0.5, 1 or 2 s; not hit within the timeout → CPU reset.

UART: a serial port as the Dynamic C driver sees it — bounded receive and transmit
buffers (``rx_size``/``tx_size``), bytes moving at the baud rate (10 bits a byte, 8N1).
"""
import math
from dataclasses import dataclass

PERCLK_HZ = 29_491_200
CLOCK_DIVIDERS = (16, 2)
COUNTER_SPAN = 1024
WATCHDOG_TIMEOUTS_S = (0.25, 0.5, 1.0, 2.0)


@dataclass(frozen=True)
class TickPeriod:
    divider: int      # perclk / divider clocks the counter
    match_step: int   # N counts between matches
    matches: int      # M matches per tick
    cycles: int       # the period in perclk cycles

    @property
    def ns(self):
        return round(self.cycles * 1e9 / PERCLK_HZ)

    @property
    def seconds(self):
        return self.cycles / PERCLK_HZ


class TimerB:
    @staticmethod
    def configure(rate_hz, divider=16):
        """The tick period Timer B can make for a requested rate."""
        if not rate_hz > 0:
            raise ValueError(f"tick rate must be positive, not {rate_hz}")
        counts = PERCLK_HZ / divider / rate_hz
        matches = max(1, math.ceil(counts / COUNTER_SPAN))
        step = min(COUNTER_SPAN, max(1, round(counts / matches)))
        return TickPeriod(divider, step, matches, divider * step * matches)


class Watchdog:
    def __init__(self):
        self.timeout_s = None
        self.last_kick = 0.0

    def start(self, index, now):
        self.timeout_s = WATCHDOG_TIMEOUTS_S[index]
        self.last_kick = now

    def kick(self, now):
        self.last_kick = now

    def expired(self, now):
        return self.timeout_s is not None and now - self.last_kick >= self.timeout_s


class Uart:
    def __init__(self, baud=115200, rx_size=255, tx_size=255):
        self.baud, self.rx_size, self.tx_size = baud, rx_size, tx_size
        self.rx = bytearray()       # arrived from the host, not yet read by the firmware
        self.tx = bytearray()       # written by the firmware, not yet on the wire
        self.wire_out = bytearray()  # on the wire towards the host
        self._in_flight = bytearray()
        self._credit = 0.0
        self._next_baud = baud
        self.overruns = 0

    # firmware side (hal.Uart)
    def read(self, max_bytes=-1):
        if not self.rx:
            return b""
        n = len(self.rx) if max_bytes < 0 else min(max_bytes, len(self.rx))
        data = bytes(self.rx[:n])
        del self.rx[:n]
        return data

    def write(self, data):
        n = min(len(data), self.tx_size - len(self.tx))
        self.tx += data[:n]
        return n

    def set_baud(self, baud):
        """Change the rate once the bytes already queued have gone out (the driver waits
        for the transmitter to empty, as the Rabbit's serial port needs)."""
        self._next_baud = baud
        if not self.tx:
            self.baud = baud

    def reset(self, baud):
        """A CPU reset: the port starts again at ``baud``, its FIFOs empty."""
        self.baud = self._next_baud = baud
        self.rx.clear()
        self.tx.clear()
        self._credit = 0.0

    # host side
    def host_send(self, data):
        self._in_flight += data

    def host_receive(self):
        data = bytes(self.wire_out)
        self.wire_out.clear()
        return data

    def advance(self, seconds):
        """Move bytes for ``seconds`` of line time in both directions."""
        if not (self._in_flight or self.tx):
            self._credit = 0.0
            return
        self._credit += seconds * self.baud / 10.0
        n = int(self._credit)
        self._credit -= n
        if self._in_flight:             # most periods only send (TELEMETRY events going out)
            incoming = self._in_flight[:n]
            del self._in_flight[:n]
            room = self.rx_size - len(self.rx)
            self.rx += incoming[:room]
            self.overruns += max(0, len(incoming) - room)
        self.wire_out += self.tx[:n]
        del self.tx[:n]
        if not self.tx and self._next_baud != self.baud:
            self.baud = self._next_baud
