"""TI ADS8345: 16-bit, 8-channel SAR ADC with a serial (SPI) interface, at the byte level.

Datasheet facts modelled (docs/board.md, TI SBAS177):
- control byte, MSB first: S A2 A1 A0 x SGL/DIF PD1 PD0; a frame starts at a byte whose
  bit 7 (S) is 1 while the chip waits for a start bit; bytes with S = 0 are leading zeros;
- single-ended channel addresses are *not* in natural order: CH0..CH7 = A2A1A0 000, 100,
  001, 101, 010, 110, 011, 111 (control bytes 0x87, 0xC7, 0x97, 0xD7, 0xA7, 0xE7, 0xB7,
  0xF7 with PD = 11); differential pairs CH0-CH1, CH2-CH3, … with A2 swapping the inputs;
- bipolar input COM ± VREF, output binary two's complement, code = (V − COM)/VREF·32768
  rounded and clipped to −32768…32767 (differential: (V+ − V−)/VREF·32768);
- 24-clock framing: after the control byte DOUT is low for one clock (BUSY), then the 16
  result bits MSB first, so byte 2 carries D15-D9, byte 3 D8-D1, and D0 comes out on the
  25th clock — bit 7 of the next byte, i.e. of the next frame's control byte (continuous
  conversion) or of a trailing byte; the input is sampled during the control byte;
- ≤ 100 kSPS: 24 clocks at DCLK ≤ 2.4 MHz (``frame_time_s``).

Bad input, as the chip would: DIN is ignored during the 16 data clocks; a transaction that
ends inside a frame (CS high) aborts that conversion and returns what had been clocked out
(partial result bytes); PD1-PD0 = 01 (internal-clock mode) and 10 (reserved) are not
modelled as conversions: that frame's data bytes read 0x00 (``unsupported`` counts them).
Never raises.
"""
import math
import struct
from operator import itemgetter

import numpy as np
from numba.extending import register_jitable

SINGLE_ENDED = (0, 2, 4, 6, 1, 3, 5, 7)      # A2A1A0 → channel: ch = A2 | A0<<1 | A1<<2
CONTROL = tuple(0x87 | (a << 4) for a in (0b000, 0b100, 0b001, 0b101, 0b010, 0b110, 0b011, 0b111))
DIFFERENTIAL = ((0, 1), (2, 3), (4, 5), (6, 7), (1, 0), (3, 2), (5, 4), (7, 6))
CLOCKS_PER_FRAME = 24
MAX_DCLK_HZ = 2.4e6


def _inputs(control):
    """(+input, −input) a control byte selects; −input −1 means COM (single-ended)."""
    a = (control >> 4) & 0b111
    if control & 0b100:
        return SINGLE_ENDED[a], -1
    return DIFFERENTIAL[a]


class ADS8345:
    def __init__(self, vref=2.5, com=2.5, dclk_hz=MAX_DCLK_HZ):
        self.vref, self.com, self.dclk_hz = vref, com, dclk_hz
        self.vin = [com] * 8            # the analog inputs, volts, set by the front end
        self._codes = None              # their single-ended results, when the front end has them
        self.conversions = 0
        self.unsupported = 0
        self._plans = {}

    def set_inputs(self, vin, codes=None):
        """New input volts (any sequence of 8, read at each conversion: the board hands
        over its sensors' output row, which it rewrites every period), and optionally their
        single-ended results already converted (by ``convert`` in a compiled front end: the
        same rounding, done once per sample)."""
        self.vin, self._codes = vin, codes

    def code(self, control):
        """The conversion result (signed) of a control byte at the present inputs."""
        return self._convert(*_inputs(control))

    def _convert(self, pos, neg):
        v = self.vin[pos] - (self.com if neg < 0 else self.vin[neg])
        c = math.floor(v * (32768.0 / self.vref) + 0.5)
        return -32768 if c < -32768 else 32767 if c > 32767 else c

    def _plan(self, tx):
        """(position, +input, −input or −1 for COM, supported) of every frame of a
        transaction: a pure function of tx, cached."""
        frames, i, n = [], 0, len(tx)
        while i < n:
            if tx[i] & 0x80:
                frames.append((i, *_inputs(tx[i]), tx[i] & 0b11 not in (0b01, 0b10)))
                i += 3
            else:
                i += 1
        return tuple(frames)

    def transaction(self, tx):
        """Clock ``tx`` through DIN with CS low; returns what DOUT shifted out."""
        plan = self._plans.get(tx)
        if plan is None:
            if len(self._plans) > 64:
                self._plans.clear()
            frames = self._plan(bytes(tx))
            whole = frames and all(neg < 0 and ok and i + 3 < len(tx) for i, _, neg, ok in frames)
            plan = self._plans[tx] = (frames, (layout(len(tx), tuple(f[0] for f in frames)),
                                               itemgetter(*(f[1] for f in frames)),
                                               len(frames) == 1) if whole else None)
        frames, fast = plan
        n = len(tx)
        codes = self._codes
        if fast is not None and codes is not None:
            # every frame single-ended and whole, results at hand: DOUT is the results
            # packed where the frames' result bytes are, one clock late (the BUSY bit)
            words, channels, single = fast
            picked = channels(codes)
            self.conversions += len(frames)
            packed = words.pack(picked) if single else words.pack(*picked)
            return (int.from_bytes(packed, "big") >> 1).to_bytes(n, "big")
        out = bytearray(n)
        for i, pos, neg, supported in frames:
            if n < i + 2:
                continue
            if supported:
                r = (codes[pos] if neg < 0 and codes is not None else self._convert(pos, neg)) & 0xFFFF
                self.conversions += 1
            else:
                r = 0
                self.unsupported += 1
            out[i + 1] = r >> 9
            if i + 2 < n:   # else CS rose inside the frame: the conversion is lost half way
                out[i + 2] = (r >> 1) & 0xFF
                if i + 3 < n:
                    out[i + 3] |= (r & 1) << 7
        return bytes(out)

    def frame_time_s(self, nbytes):
        """How long a transaction of nbytes keeps the bus (8 DCLKs a byte)."""
        return 8 * nbytes / self.dclk_hz


@register_jitable
def convert(volts, vref, com, codes):
    """Single-ended results of 8 inputs, as ``ADS8345.code`` rounds them (compiled)."""
    for ch in range(8):
        c = np.floor((volts[ch] - com) * (32768.0 / vref) + 0.5)
        codes[ch] = -32768 if c < -32768 else 32767 if c > 32767 else int(c)


def layout(nbytes, frame_starts):
    """The frames' 16-bit results as big-endian words at their second and third bytes (a
    ``struct.Struct`` of nbytes): DOUT one bit earlier, i.e. the bytes of DOUT·2."""
    key = (nbytes, frame_starts)
    found = _LAYOUTS.get(key)
    if found is None:
        fmt, pos = ">", 0
        for start in frame_starts:
            if start < pos:
                raise ValueError(f"frames at {frame_starts} overlap")
            fmt += f"{start + 1 - pos}xh"
            pos = start + 3
        found = _LAYOUTS[key] = struct.Struct(fmt + f"{max(0, nbytes - pos)}x")
    return found


_LAYOUTS = {}


def decode(rx, frame_starts):
    """Signed results from a transaction's DOUT bytes: D15-D9, D8-D1, then D0 in bit 7 of
    the byte after the frame — 16 consecutive bits from bit 6 of the frame's second byte."""
    return results(rx, layout(len(rx), frame_starts))


def results(rx, words):
    """The signed results in DOUT bytes rx at a ``layout``'s words: DOUT shifted left by
    its BUSY clock (into n + 1 bytes, the first holding the bit shifted out) puts each
    result in a big-endian word. What the board's SPI driver uses, its layout made once."""
    n = len(rx)
    return list(words.unpack_from((int.from_bytes(rx, "big") << 1).to_bytes(n + 1, "big"), 1))
