"""Accelerometer calibration: per-channel zero offsets measured at rest, kept in Nvm.

At rest the vertical axes read +1 g and the longitudinal ones 0 g (the bike level on its
wheels), so each channel's offset is its mean code over ``SAMPLES`` ticks minus that
expectation. The record in the user block: magic, the 8 offsets (int16) and a CRC-32.
"""
import binascii
import struct

import hal

SAMPLES_SHIFT = 9               # 512 ticks, half a second at 1 kHz
SAMPLES = 1 << SAMPLES_SHIFT
NVM_OFFSET = 1024
MAGIC = 0x4D524331              # "MRC1"
RECORD = struct.Struct("<I8hI")
EXPECTED = tuple(hal.ACCEL_CODES_PER_G if ch % 2 == 0 else 0 for ch in range(8))  # Z, X, …


def load(nvm):
    """The stored offsets, or None when there is no valid record."""
    magic, *offsets, crc = RECORD.unpack(nvm.read(NVM_OFFSET, RECORD.size))
    if magic != MAGIC or crc != binascii.crc32(struct.pack("<8h", *offsets)):
        return None
    return offsets


def save(nvm, offsets):
    nvm.write(NVM_OFFSET, RECORD.pack(MAGIC, *offsets, binascii.crc32(struct.pack("<8h", *offsets))))


class Calibration:
    """Sums SAMPLES scans, then gives the offsets (sans-IO: feed it scans, read ``done``)."""

    def __init__(self):
        self.sums = [0] * 8
        self.n = 0

    def add(self, codes):
        for ch in range(8):
            self.sums[ch] += codes[ch]
        self.n += 1

    @property
    def done(self):
        return self.n >= SAMPLES

    def offsets(self):
        half = 1 << (SAMPLES_SHIFT - 1)
        return [((s + half) >> SAMPLES_SHIFT) - e for s, e in zip(self.sums, EXPECTED)]
