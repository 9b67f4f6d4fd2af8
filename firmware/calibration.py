"""Accelerometer calibration: per-channel zero offsets measured at rest, kept in Nvm.

At rest the vertical axes read +1 g and the longitudinal ones 0 g (the bike level on its
wheels), so each channel's offset is its mean code over ``SAMPLES`` ticks minus that
expectation. The record in the user block: magic, the 8 offsets (int16) and a CRC-32,
kept twice like the parameters' (a flipped bit or a power cut spoils one copy, and the
other loads; a user block of an older firmware has the first copy only, and it loads).

Before anything is saved the samples must look like a live sensor on a bike at rest;
otherwise the calibration is refused, naming the first channel that fails, and the old
one is kept:

- *railed*: a sample at the ADC's top (≥ 32000: the input shorted to 5 V);
- *disconnected*: a sample at its bottom (≤ −32000: the input pulled to 0 V);
- *stuck*: every sample the same code (a live sensor's noise, ~20 codes rms, moves it);
- *noisy*: samples spread more than NOISY_RMS (≈ 25 mg rms) on one or two channels;
  on three or more it is the bike that moves (*moving*);
- *offset*: a zero-g code beyond MAX_OFFSET (≈ 0.3 g: the part's tolerance is 0.1 g,
  its gain's 5 % of the 1 g the vertical axes feel): a sensor mounted wrong, or a bike
  not level.

A record whose offsets are beyond MAX_OFFSET does not load either (an older firmware
could save one), so no offset the pipeline ever sees can overflow its int16.

Board revision 2 (hal.board): its axle sensors read 1 g at ACCEL16_CODES_PER_G, and
its CH_STROKE carries the shock's potentiometer, which is absolute (its offset is 0;
railed, disconnected and noisy still apply: a potentiometer at rest may hold its code,
so stuck does not). Each revision's record has its own magic: a rev-2 board does not
take a rev-1 calibration, nor the other way round.
Integers only: the spread is the mean square of each sample's distance from the first
one, clamped to ±2000 codes so that the sums fit an int32.
"""
import binascii
import struct

import hal

SAMPLES_SHIFT = 9               # 512 ticks, half a second at 1 kHz
SAMPLES = 1 << SAMPLES_SHIFT
NVM_OFFSETS = (1024, 1536)
RECORD = struct.Struct("<I8hI")
ABSOLUTE = None                 # a channel that needs no offset (rev 2's potentiometer)


def expected(revision):
    """Each channel's code at rest: 1 g on the vertical axes, 0 g on the longitudinal
    ones, in its part's codes per g; ABSOLUTE where there is nothing to zero."""
    out = []
    for ch in range(8):
        per_g = hal.codes_per_g(revision, ch)
        out.append(ABSOLUTE if per_g is None else per_g if ch % 2 == 0 else 0)
    return tuple(out)
RAIL = 32000
MAX_OFFSET = 1200
NOISY_RMS = 100
SPREAD_CLAMP = 2000
MOVING_CHANNELS = 3


def load(nvm, revision=1):
    """The stored offsets of the first copy that is valid and plausible (and made on
    this board revision), or None."""
    for at in NVM_OFFSETS:
        offsets = _copy(nvm, at, revision)
        if offsets is not None:
            return offsets
    return None


def save(nvm, offsets, revision=1):
    """Both copies, a damaged one first (a power cut then always leaves a whole one)."""
    record = RECORD.pack(hal.BOARDS[revision].calibration_magic, *offsets, binascii.crc32(struct.pack("<8h", *offsets)))
    damaged = [at for at in NVM_OFFSETS if _copy(nvm, at, revision) is None]
    for at in damaged + [at for at in NVM_OFFSETS if at not in damaged]:
        nvm.write(at, record)


def _copy(nvm, at, revision):
    magic, *offsets, crc = RECORD.unpack(nvm.read(at, RECORD.size))
    if magic != hal.BOARDS[revision].calibration_magic or crc != binascii.crc32(struct.pack("<8h", *offsets)):
        return None
    if any(not -MAX_OFFSET <= o <= MAX_OFFSET for o in offsets):
        return None
    return offsets


class Calibration:
    """Sums SAMPLES scans, then gives the offsets or why not (sans-IO: feed it scans,
    read ``done``, then ``result``)."""

    def __init__(self, revision=1):
        self.expected = expected(revision)
        self.names = hal.channel_names(revision)
        self.sums = [0] * 8
        self.first = None
        self.dev = [0] * 8                  # Σ (code − first), clamped
        self.dev2 = [0] * 8                 # Σ (code − first)²
        self.low = [0x7FFF] * 8
        self.high = [-0x8000] * 8
        self.n = 0

    def add(self, codes):
        if self.first is None:
            self.first = list(codes)
        for ch in range(8):
            c = codes[ch]
            self.sums[ch] += c
            d = c - self.first[ch]
            d = -SPREAD_CLAMP if d < -SPREAD_CLAMP else SPREAD_CLAMP if d > SPREAD_CLAMP else d
            self.dev[ch] += d
            self.dev2[ch] += d * d
            if c < self.low[ch]:
                self.low[ch] = c
            if c > self.high[ch]:
                self.high[ch] = c
        self.n += 1

    @property
    def done(self):
        return self.n >= SAMPLES

    def offsets(self):
        half = 1 << (SAMPLES_SHIFT - 1)
        return [0 if e is ABSOLUTE else ((s + half) >> SAMPLES_SHIFT) - e
                for s, e in zip(self.sums, self.expected)]

    def result(self):
        """(offsets, None) when the samples are a live sensor at rest, else (None, why):
        why names the channel and what is wrong with it, in 16 characters at most."""
        names = self.names
        for ch in range(8):
            if self.high[ch] >= RAIL:
                return None, f"{names[ch]} railed"
            if self.low[ch] <= -RAIL:
                return None, f"{names[ch]} discon."
            if self.high[ch] == self.low[ch] and self.expected[ch] is not ABSOLUTE:
                return None, f"{names[ch]} stuck"
        spread = [(self.dev2[ch] >> SAMPLES_SHIFT) - (self.dev[ch] >> SAMPLES_SHIFT) ** 2
                  for ch in range(8)]
        noisy = [ch for ch in range(8) if spread[ch] > NOISY_RMS * NOISY_RMS]
        if len(noisy) >= MOVING_CHANNELS:
            return None, "bike moving"
        if noisy:
            return None, f"{names[noisy[0]]} noisy"
        offsets = self.offsets()
        for ch in range(8):
            if not -MAX_OFFSET <= offsets[ch] <= MAX_OFFSET:
                return None, f"{names[ch]} offset"
        return offsets, None
