"""Safety: sensor faults → fail-safe current, and the RD-1005-3's coil limits.

Sensor faults, per channel, each reached within 20 ms at 1 kHz:
- railed: the code at the ADC's end of scale (|code| ≥ 32000), two ticks running — a
  disconnected sensor (its input pulled to 0 V) or a short to a rail;
- implausible: beyond anything the ±2 g sensor can output (|code| ≥ 12000, ≈ 2.9 g)
  while not railed, two ticks running;
- stuck: the very same code for ``STUCK_TICKS`` ticks while the reading is inside the
  sensor's range, within ±2.3 g of the channel's zero-g code (a saturated sensor
  legitimately holds its rail value on a hard hit); the sensor's noise (~20 codes rms)
  makes an unchanged code for 12 ms a fault.
A fault latches until the next boot: the firmware commands ``failsafe_ma``.

Each revision's parts carry their windows (``hal.BOARDS``): on board revision 2 the
axles' ±16 g parts are implausible only beyond their saturation (|code| ≥ 31000,
≈ 20.7 g) and in range for stuck within ±16 g of zero; the shock's potentiometer is only
ever railed (its wiper off the track, or its lead cut): it spans
most of the ADC's scale, and it may hold its code while the bike stands.

Coil limits (LORD RD-1005-3): 1 A continuous, 2 A intermittent. Commands are clipped to
2000 mA, and a running mean of I² (time constant 2^13 ticks ≈ 8 s) above (1 A)² limits
the command to 1000 mA until it falls below (0.9 A)².
"""
from itertools import compress
from operator import eq, lt

import hal

RAIL = hal.RAIL
STUCK_TICKS = 12
CONFIRM_TICKS = 2

FAULT_STUCK, FAULT_RAILED, FAULT_IMPLAUSIBLE, FAULT_OVERRUN = 0x100, 0x200, 0x400, 0x800

MAX_MA = 2000
CONTINUOUS_MA = 1000
DUTY_SHIFT = 13
_CLEAR = [0] * 8
CHANNELS = range(8)


def limits(revision):
    """(implausible, in range for stuck) codes per channel of a board revision: its
    parts' windows (hal.BOARDS)."""
    parts = hal.BOARDS[revision].parts
    return [part.implausible for part in parts], [part.in_range for part in parts]


class SensorMonitor:
    """Feed it each tick's codes; ``faults`` is the latched fault word (channel bits 0-7).
    ``zero_codes`` are the channels' zero-g codes (the calibration offsets)."""

    def __init__(self, zero_codes, revision=1):
        self.implausible, self.in_range = limits(revision)
        # the windows' lower ends (not |code|: a 16-bit abs of the ADC's −32768 is itself)
        self.below = [-lim for lim in self.implausible]
        self.zero = list(zero_codes)
        self.last = [None] * 8
        self.same = {}
        self.bad = [0] * 8
        self.faults = 0

    def check(self, codes):
        faults = self.faults
        if all(map(lt, self.below, codes)) and all(map(lt, codes, self.implausible)):
            # the usual tick: every reading plausible (inside its window), nothing to count
            if self.bad != _CLEAR:
                self.bad = list(_CLEAR)
        else:
            faults |= self._out_of_range(codes)
        counting = {}
        # a live sensor's noise moves its code every tick: only repeated codes need a look
        for ch in compress(CHANNELS, map(eq, codes, self.last)):
            d = codes[ch] - self.zero[ch]
            r = self.in_range[ch]
            if -r < d < r:                         # a saturated sensor may hold its code
                n = counting[ch] = self.same.get(ch, 0) + 1
                if n >= STUCK_TICKS - 1:           # STUCK_TICKS equal readings
                    faults |= FAULT_STUCK | (1 << ch)
        self.same = counting                       # channel → repeats so far, in range
        self.last = codes            # a fresh list every tick (the ADC driver makes it)
        self.faults = faults
        return faults == 0

    def _out_of_range(self, codes):
        faults = 0
        for ch in CHANNELS:
            c = codes[ch]
            kind = 0
            if c >= RAIL or c <= -RAIL:
                kind = FAULT_RAILED
            elif c >= self.implausible[ch] or c <= -self.implausible[ch]:
                kind = FAULT_IMPLAUSIBLE
            self.bad[ch] = self.bad[ch] + 1 if kind else 0
            if self.bad[ch] >= CONFIRM_TICKS:
                faults |= kind | (1 << ch)
        return faults


class CoilLimiter:
    """Clip a command to the coil's ratings; ``duty`` is the running mean of I², mA²."""

    def __init__(self):
        self.duty = 0
        self.limited = False

    def limit(self, ma):
        ma = 0 if ma < 0 else MAX_MA if ma > MAX_MA else ma
        if self.limited:
            self.limited = self.duty > 810_000
        else:
            self.limited = self.duty > CONTINUOUS_MA * CONTINUOUS_MA
        if self.limited and ma > CONTINUOUS_MA:
            ma = CONTINUOUS_MA
        self.duty += (ma * ma - self.duty) >> DUTY_SHIFT
        return ma
