"""The ride log's record decoding (``protocol.ridelog``: docs/logs.md, "Record encoding")
compiled with numba for the host tools: a full 8 MB DataFlash log is ~7 900 pages and a
million records, which the reference decoder (``ridelog.decode_records``, pure Python,
what the firmware's own codec mirrors) takes seconds over. Bit for bit the same records:
tests/tools/test_record_decoder.py holds it to the reference on hypothesis' records.
"""
import functools

import numba
import numpy as np

import hal
from protocol import ridelog
from protocol.ridelog import A_SHIFT, AUX_BITS, CHANNELS, ESCAPE_BITS, K_SHIFT, KEY_BITS, QMAX

DAC_FULL_SCALE = hal.DAC_FULL_SCALE


@numba.njit(cache=True)
def _bits(buf, pos, n):
    v = 0
    for i in range(pos, pos + n):
        v = (v << 1) | ((buf[i >> 3] >> (7 - (i & 7))) & 1)
    return v


@numba.njit(cache=True)
def _signed16(v):
    return v - 0x10000 if v & 0x8000 else v


@numba.njit(cache=True)
def _decode(buf, nbits, count, rest, k0, c1s, c2s, out):
    """``count`` records of ``buf`` into ``out`` (count, 12); the bit position where they
    end, or −1 when the payload ends inside a record or a Rice code is bad."""
    if nbits < KEY_BITS:
        return -1
    for ch in range(10):
        v = _bits(buf, 16 * ch, 16)
        out[0, ch] = _signed16(v) if ch < 9 else v
    out[0, 10] = _bits(buf, 160, 8)
    out[0, 11] = _bits(buf, 168, 16)
    pos = KEY_BITS
    A = np.empty(CHANNELS, dtype=np.int64)
    for ch in range(CHANNELS):
        A[ch] = 1 << (k0[ch] + K_SHIFT - 1)
    for j in range(1, count):
        for ch in range(CHANNELS):
            a = out[j - 1, ch]
            b = out[j - 2, ch] if j >= 2 else a
            if a == b:
                if pos >= nbits:
                    return -1
                bit = (buf[pos >> 3] >> (7 - (pos & 7))) & 1
                pos += 1
                if bit == 0:
                    out[j, ch] = a
                    continue
            r = rest[ch]
            p = r + ((c1s[ch] * (a - r) + c2s[ch] * (b - r)) >> 3)
            av = A[ch]
            kk = 0
            v = av >> K_SHIFT
            while v:
                kk += 1
                v >>= 1
            q = 0
            while True:
                if pos >= nbits or q > QMAX:
                    return -1
                bit = (buf[pos >> 3] >> (7 - (pos & 7))) & 1
                pos += 1
                if bit:
                    break
                q += 1
            if q == QMAX:
                if pos + ESCAPE_BITS > nbits:
                    return -1
                u = _bits(buf, pos, ESCAPE_BITS)
                pos += ESCAPE_BITS
            elif kk:
                if pos + kk > nbits:
                    return -1
                u = (q << kk) | _bits(buf, pos, kk)
                pos += kk
            else:
                u = q
            out[j, ch] = p - ((u + 1) >> 1) if u & 1 else p + (u >> 1)
            A[ch] = av + u - (av >> A_SHIFT)
        if pos >= nbits:
            return -1
        bit = (buf[pos >> 3] >> (7 - (pos & 7))) & 1
        pos += 1
        if bit:
            if pos + AUX_BITS > nbits:
                return -1
            out[j, 9] = _bits(buf, pos, 12)
            out[j, 10] = _bits(buf, pos + 12, 8)
            out[j, 11] = _bits(buf, pos + 20, 16)
            pos += AUX_BITS
        else:
            code = (out[j, 8] * DAC_FULL_SCALE + 1000) // 2000          # hal.dac_code
            out[j, 9] = 4095 if code > 4095 else code
            out[j, 10] = out[j - 1, 10]
            out[j, 11] = out[j - 1, 11]
    return pos


@functools.lru_cache(maxsize=64)
def _predictor(offsets, revision):
    """(rest codes, a1, a2) per channel of a calibration and board revision, as arrays."""
    coeff = np.array(ridelog.coeffs(revision), dtype=np.int64)
    return (np.array(ridelog.rest_codes(offsets, revision), dtype=np.int64),
            coeff[:, 0].copy(), coeff[:, 1].copy())


def decode_records(payload, nbits, count, offsets, k, revision=1, out=None):
    """``ridelog.decode_records``'s records as a (count, 12) int64 array (into ``out``,
    such an array, when given)."""
    if out is None:
        out = np.zeros((count, len(ridelog.FIELDS)), dtype=np.int64)
    if count == 0:
        return out
    rest, c1, c2 = _predictor(tuple(offsets), revision)
    end = _decode(np.frombuffer(bytes(payload), dtype=np.uint8), nbits, count, rest,
                  np.array(k, dtype=np.int64), c1, c2, out)
    if end < 0:
        raise ridelog.PageError("payload ends inside a record")
    if end != nbits:
        raise ridelog.PageError("payload and records disagree in length")
    return out
