"""The ride log format: the DataFlash pages the firmware's logger writes, which LOG_READ
returns and ``ride-NNNN.bin`` keeps, byte for byte (docs/logs.md is the reference).

A page is one AT45DB642D page (1056 bytes) and decodes on its own — no index page, no
state carried from the page before — so a power cut or a corrupt page costs that page
only:

    0   24  scan header: magic "MRL1", kind (1 ride, 2 erase note), flags (bit0: the
            ride's last page, written when it was stopped), ride u16, seq u32 (the
            chip-wide page sequence: the ring's order), index u32 (page of the ride),
            first_tick u32 (ticks since the ride started, of the first record),
            records u16, CRC-16/CCITT-FALSE of bytes 0-21 (what the boot scan reads)
    24  40  ride header: start_tick u32 (the firmware's tick when the ride started),
            period_ns u32 (Timer B's actual period), tick_hz u16, decimation u16 (a
            record every n ticks), bits u16 (payload bits used), firmware version
            (u8, u8, u16), the calibration's 8 zero-g codes (i16), 9 Rice parameters
            (4 bits each, 5 bytes), the board revision u8 (0 in the logs of firmware
            before it was kept: rev 1)
    64  988 payload: the records, a bit stream, MSB first (on a setup page: the setup)
  1052   4  CRC-32/IEEE of bytes 0-1051, little-endian

A record is one logged tick: the 8 ADC codes, the coil current command (mA), the DAC
code, the strategy and the fault word. The page's first record is stored raw (16 bits a
field, strategy 8). Each later one, per channel (8 codes, then mA):

- when the channel's last two values were equal (a rail, a held current), one bit: 0
  the value repeats (nothing follows), 1 it does not;
- otherwise, or after that 1, the prediction residual r = x − p, zig-zag mapped to
  u ≥ 0 and Rice coded with parameter k: q = u >> k zeros, a one, the k low bits of u;
  q ≥ 24 escapes: 24 zeros, a one, u in 19 bits (enough for any int16 input). k adapts
  as A ← A + u − A/16, k = bit_length(A / 32), the same on both sides (LOCO-I's idea, an
  exponential mean); a page header keeps k at most 15.

The predictor is a fixed second-order one around the channel's rest code R (zero-g
code, +1 g on the vertical axes; 0 for the current): p = R + (a1·(x1 − R) + a2·(x2 − R))
>> 3, with (a1, a2) per channel fitted on bench rides (the axles' hop is fast and
mean-reverting, the frame's motion smoother). On a rev-2 board CH_STROKE carries the
shock's potentiometer, which has no rest code: its predictor is the line through the two
last values (a1, a2 = 16, −8, whatever R), and the axles' rest codes are the ±16 g
parts' 1 g. Then one bit for the
rest: 0 when the DAC code is the W-Box's code for the current and the strategy and the
faults are unchanged, else 1 and the three raw (12, 8, 16 bits).

A setup page (kind 3) says what the ride was ridden with: the first page of every ride
holds the whole parameter table as it was at the start, with the running image's SHA-256
and slot; later ones each hold changes made during the ride (menu, PARAM_SET), at the tick
each took effect. Payload: form u8 (0 the start, 1 changes), the image's SHA-256 (32
bytes, zeros on a board without a bootloader), its slot u8 (0xFF: none), then ``records``
entries of tick u32 (since the ride's start), parameter id u8 and value i32.

Integers only: the firmware encodes with this module.
"""
import binascii
import struct

import hal

PAGE_SIZE = hal.DF_PAGE_SIZE
MAGIC = b"MRL1"
FORMAT = 1                         # the digit of MAGIC: a later format is "MRL2" and beyond
KIND_RIDE, KIND_ERASE, KIND_SETUP = 1, 2, 3
LAST = 0x01
ALL = 0xFFFF                       # an erase note for every ride before it
SCAN = struct.Struct("<4sBBHIIIHH")
INFO = struct.Struct("<IIHHHBBH8h5sB")
HEADER = SCAN.size + INFO.size
CRC_AT = PAGE_SIZE - 4
PAYLOAD_BITS = (CRC_AT - HEADER) * 8
CHANNELS = 9                       # the 8 ADC codes and the current, predicted
FIELDS = hal.CHANNEL_NAMES + ("ma", "dac", "strategy", "faults")
QMAX = 24
ESCAPE_BITS = 19
K_MAX = 15
A_SHIFT, K_SHIFT = 4, 5
# (a1, a2) in eighths per channel: front z, x, bars z, x, saddle z, x, rear z, x, mA
COEFFS = ((7, -5), (8, -4), (12, -6), (7, 0), (12, -6), (6, 1), (7, -5), (8, -4), (8, 0))
KEY_BITS = 16 * 10 + 8 + 16
AUX_BITS = 12 + 8 + 16
K_START = (10, 6, 9, 5, 9, 5, 10, 6, 3)      # a first page's Rice parameters
_ERASED = b"\xff" * SCAN.size


class PageError(ValueError):
    """A page that does not decode: erased, foreign, or corrupt."""


class NewerFormat(PageError):
    """A page of a later log format or page kind than this codec knows."""


COEFFS_REV2 = tuple((16, -8) if ch == hal.CH_STROKE else c for ch, c in enumerate(COEFFS))


def rest_codes(offsets, revision=1):
    """The channels' codes at rest from the calibration's zero-g codes (vertical axes
    read +1 g, in their part's codes), and 0 for the current."""
    def one_g(ch):
        return 0 if ch % 2 else hal.codes_per_g(revision, ch)
    return tuple(o + one_g(ch) for ch, o in enumerate(offsets)) + (0,)


def coeffs(revision):
    """The predictor's (a1, a2) per channel of a board revision."""
    return COEFFS_REV2 if revision == 2 else COEFFS


# --- the scan header: what the boot scan reads of every page ----------------------------
class Head:
    __slots__ = ("kind", "flags", "ride", "seq", "index", "first_tick", "records")

    def __init__(self, kind, flags, ride, seq, index, first_tick, records):
        self.kind, self.flags, self.ride, self.seq = kind, flags, ride, seq
        self.index, self.first_tick, self.records = index, first_tick, records


def scan_bytes(head):
    """The 24 scan bytes of a Head."""
    body = SCAN.pack(MAGIC, head.kind, head.flags, head.ride, head.seq, head.index,
                     head.first_tick, head.records, 0)[:-2]
    return body + binascii.crc_hqx(body, 0xFFFF).to_bytes(2, "little")


def parse_scan(data):
    """A page's first 24 bytes: a Head, or None for an erased page; PageError otherwise."""
    data = bytes(data[:SCAN.size])
    if data == _ERASED:
        return None
    if len(data) < SCAN.size:
        raise PageError("short header")
    magic, kind, flags, ride, seq, index, first, records, hcrc = SCAN.unpack(data)
    if magic != MAGIC:
        if magic[:3] == MAGIC[:3] and magic[3:].isdigit() and int(magic[3:]) > FORMAT:
            raise NewerFormat(f"log format {int(magic[3:])}, newer than this mrs reads ({FORMAT}): "
                              "update mrs")
        raise PageError("not a ride log page")
    if hcrc != binascii.crc_hqx(data[:-2], 0xFFFF):
        raise PageError("header CRC")
    if kind not in (KIND_RIDE, KIND_ERASE, KIND_SETUP):
        raise NewerFormat(f"page kind {kind}, newer than this mrs reads: update mrs")
    return Head(kind, flags, ride, seq, index, first, records)


class Info:
    """The ride header of a page (bytes 24-63)."""
    __slots__ = ("start_tick", "period_ns", "tick_hz", "decimation", "bits", "version",
                 "offsets", "k", "revision")

    def __init__(self, start_tick, period_ns, tick_hz, decimation, bits=0, version=(0, 0, 0),
                 offsets=(0,) * 8, k=K_START, revision=1):
        self.start_tick, self.period_ns, self.tick_hz = start_tick, period_ns, tick_hz
        self.decimation, self.bits, self.version = decimation, bits, tuple(version)
        self.offsets, self.k, self.revision = tuple(offsets), tuple(k), revision

    @property
    def rate_hz(self):
        """The nominal logging rate (tick_hz / decimation, whole Hz)."""
        return self.tick_hz // self.decimation if self.decimation else 0

    def pack(self):
        packed = 0
        for k in self.k:
            packed = (packed << 4) | k
        return INFO.pack(self.start_tick, self.period_ns, self.tick_hz, self.decimation,
                         self.bits, *self.version, *self.offsets,
                         (packed << 4).to_bytes(5, "big"), self.revision)

    @classmethod
    def unpack(cls, data):
        start, period, tick_hz, dec, bits, major, minor, patch, *rest = INFO.unpack(data)
        offsets, ks = rest[:8], int.from_bytes(rest[8], "big") >> 4
        k = tuple((ks >> (4 * (CHANNELS - 1 - i))) & 0xF for i in range(CHANNELS))
        return cls(start, period, tick_hz, dec, bits, (major, minor, patch), offsets, k, rest[9] or 1)


def page(head, info, payload=b""):
    """A whole page: headers, payload (at most 988 bytes, the rest erased) and CRC-32."""
    body = scan_bytes(head) + info.pack() + bytes(payload)
    body += b"\xff" * (CRC_AT - len(body))
    return body + binascii.crc32(body).to_bytes(4, "little")


def note(seq, ride, last_ride, keep, info):
    """An erase note: ``ride`` (or ALL but ``keep``, the ride being recorded, 0 for none)
    is erased from the rides before ``seq``; ``last_ride`` (the newest ride number so
    far) keeps the numbering going after every ride is gone. In the scan header they
    stand in ``ride``, ``index`` and ``first_tick``."""
    return page(Head(KIND_ERASE, 0, ride, seq, last_ride, keep, 0), info)


# --- setup pages: what a ride was ridden with -------------------------------------------------
SETUP_START, SETUP_CHANGE = 0, 1
SETUP_HEAD = struct.Struct("<B32sB")
SETUP_ENTRY = struct.Struct("<IBi")
SETUP_MAX = (CRC_AT - HEADER - SETUP_HEAD.size) // SETUP_ENTRY.size   # entries a page holds
NO_SLOT = 0xFF
NO_IMAGE = bytes(32)


class Setup:
    """A setup page's content: ``entries`` are (tick since the ride's start, parameter id,
    value); ``image_hash`` is NO_IMAGE and ``slot`` NO_SLOT on a board without a bootloader."""
    __slots__ = ("form", "image_hash", "slot", "entries")

    def __init__(self, form, image_hash=NO_IMAGE, slot=NO_SLOT, entries=()):
        self.form, self.image_hash, self.slot = form, bytes(image_hash), slot
        self.entries = tuple(entries)

    def payload(self):
        return SETUP_HEAD.pack(self.form, self.image_hash, self.slot) + \
            b"".join(SETUP_ENTRY.pack(*e) for e in self.entries)


def setup_page(seq, ride, index, info, setup):
    """A setup page of ``ride`` (its ``index``-th page); the scan header's first_tick is the
    first entry's tick."""
    if len(setup.entries) > SETUP_MAX:
        raise ValueError(f"{len(setup.entries)} setup entries: a page holds {SETUP_MAX}")
    body = setup.payload()
    first = setup.entries[0][0] if setup.entries else 0
    info = Info(info.start_tick, info.period_ns, info.tick_hz, info.decimation, 8 * len(body), info.version,
                info.offsets, info.k, info.revision)
    return page(Head(KIND_SETUP, 0, ride, seq, index, first, len(setup.entries)), info, body)


def decode_setup(payload, count):
    """A Setup from a setup page's payload of ``count`` entries."""
    if len(payload) != SETUP_HEAD.size + count * SETUP_ENTRY.size:
        raise PageError("setup length")
    form, image_hash, slot = SETUP_HEAD.unpack_from(payload)
    if form not in (SETUP_START, SETUP_CHANGE):
        raise NewerFormat(f"setup form {form}, newer than this mrs reads: update mrs")
    return Setup(form, image_hash, slot,
                 SETUP_ENTRY.iter_unpack(payload[SETUP_HEAD.size:]))


# --- records ------------------------------------------------------------------------------
class Encoder:
    """Packs records into one page's payload. ``start`` takes the page's first record,
    ``add`` the next ones and says False when one no longer fits (the caller starts a
    new page with it); ``payload`` and ``k`` (the Rice parameters to start the next page
    with) then describe the page."""

    def __init__(self, offsets, k=K_START, revision=1):
        # p = R + (a1·(x1 − R) + a2·(x2 − R)) >> 3 = (a1·x1 + a2·x2 + (8 − a1 − a2)·R) >> 3
        # exactly (8·R is whole eighths): (a1, a2, (8 − a1 − a2)·R) per channel
        self.chans = tuple((c1, c2, (8 - c1 - c2) * r)
                           for r, (c1, c2) in zip(rest_codes(offsets, revision), coeffs(revision)))
        self.k0 = tuple(k)
        self.acc = 0
        self.bits = 0
        self.records = 0

    def start(self, rec):
        acc = 0
        for v in rec[:10]:
            acc = (acc << 16) | (v & 0xFFFF)
        acc = (acc << 8 | rec[10] & 0xFF) << 16 | rec[11] & 0xFFFF
        self.acc, self.bits, self.records = acc, KEY_BITS, 1
        self.A = [1 << (k + K_SHIFT - 1) for k in self.k0]
        self.h1 = self.h2 = rec

    def add(self, rec):
        h1 = self.h1
        acc = 1                             # a leading 1: the record's length is its bit_length − 1
        A = []
        for x, a, b, (c1, c2, c0), av in zip(rec, h1, self.h2, self.chans, self.A):
            if a == b:
                if x == a:
                    acc <<= 1
                    A.append(av)
                    continue
                acc = (acc << 1) | 1
            e = x - ((c1 * a + c2 * b + c0) >> 3)
            u = e << 1 if e >= 0 else ~(e << 1)
            k = (av >> K_SHIFT).bit_length()
            q = u >> k
            if q < QMAX:
                # q zeros, a one, u's k low bits: the q + 1 + k bits of 2^k + u − q·2^k
                acc = (acc << (q + 1 + k)) | (u + ((1 - q) << k))
            else:
                if u >> ESCAPE_BITS:
                    raise ValueError(f"record {rec} out of the coder's range")
                acc = (acc << (QMAX + 1 + ESCAPE_BITS)) | (1 << ESCAPE_BITS) | u
            A.append(av + u - (av >> A_SHIFT))
        if rec[9] == hal.dac_code(rec[8]) and rec[10] == h1[10] and rec[11] == h1[11]:
            acc <<= 1
        else:
            acc = (((acc << 1 | 1) << 12 | rec[9] & 0xFFF) << 8 | rec[10] & 0xFF) << 16 | rec[11] & 0xFFFF
        n = acc.bit_length() - 1
        if self.bits + n > PAYLOAD_BITS:
            return False
        self.acc = (self.acc << n) | (acc ^ (1 << n))
        self.bits += n
        self.records += 1
        self.A, self.h2, self.h1 = A, h1, rec
        return True

    @property
    def payload(self):
        pad = -self.bits % 8
        return (self.acc << pad).to_bytes((self.bits + pad) >> 3, "big")

    @property
    def k(self):
        return tuple(min(K_MAX, (a >> K_SHIFT).bit_length()) for a in self.A)


def decode_records(payload, nbits, count, offsets, k, revision=1):
    """The ``count`` records of a payload (lists of the 12 fields) of a board revision."""
    if count == 0:
        return []
    # the payload as a string of '0'/'1': str.find scans a unary run at C speed
    bits = bin(int.from_bytes(payload, "big") | (1 << 8 * len(payload)))[3:3 + nbits]
    try:
        out, end = _decode(bits, count, rest_codes(offsets, revision), k, coeffs(revision))
    except (ValueError, IndexError):
        raise PageError("payload ends inside a record") from None
    if end != len(bits):
        raise PageError("payload and records disagree in length")
    return out


def _decode(s, count, rest, k, coeff):
    """Records from the bit string ``s``: the mirror of ``Encoder.add``, in one loop."""
    find, dac_code = s.find, hal.dac_code
    key = [int(s[i:i + 16], 2) for i in range(0, 160, 16)]
    first = [v - 0x10000 if v & 0x8000 else v for v in key[:9]] + \
        [key[9], int(s[160:168], 2), int(s[168:184], 2)]
    pos = KEY_BITS
    out = [first]
    A = [1 << (kk + K_SHIFT - 1) for kk in k]
    chans = tuple((ch, rest[ch], *coeff[ch]) for ch in range(CHANNELS))
    h1 = h2 = first
    for _ in range(count - 1):
        rec = [0] * 12
        for ch, r, c1, c2 in chans:
            a, b = h1[ch], h2[ch]
            if a == b:
                pos += 1
                if s[pos - 1] == "0":
                    rec[ch] = a
                    continue
            p = r + ((c1 * (a - r) + c2 * (b - r)) >> 3)
            av = A[ch]
            kk = (av >> K_SHIFT).bit_length()
            one = find("1", pos, pos + QMAX + 1)
            if one < 0:
                raise ValueError("bad Rice code")
            q, pos = one - pos, one + 1
            if q == QMAX:
                u = int(s[pos:pos + ESCAPE_BITS], 2)
                pos += ESCAPE_BITS
            elif kk:
                u = (q << kk) | int(s[pos:pos + kk], 2)
                pos += kk
            else:
                u = q
            rec[ch] = p + (-((u + 1) >> 1) if u & 1 else u >> 1)
            A[ch] = av + u - (av >> A_SHIFT)
        if s[pos] == "1":
            rec[9], rec[10], rec[11] = (int(s[pos + 1:pos + 13], 2), int(s[pos + 13:pos + 21], 2),
                                        int(s[pos + 21:pos + 37], 2))
            pos += 1 + AUX_BITS
        else:
            pos += 1
            rec[9], rec[10], rec[11] = dac_code(rec[8]), h1[10], h1[11]
        out.append(rec)
        h2, h1 = h1, rec
    return out, pos


class Page:
    """One decoded page: its Head, Info and records (a setup page: its Setup)."""
    __slots__ = ("head", "info", "records", "setup")

    def __init__(self, head, info, records, setup=None):
        self.head, self.info, self.records, self.setup = head, info, records, setup


def intact(data):
    """Whether a whole page's CRC-32 holds."""
    return len(data) == PAGE_SIZE and \
        binascii.crc32(bytes(data[:CRC_AT])) == int.from_bytes(data[CRC_AT:], "little")


def check_page(data):
    """A whole page's (Head, Info, payload), its CRC and fields checked; PageError for an
    erased, foreign or corrupt page."""
    data = bytes(data)
    if len(data) != PAGE_SIZE:
        raise PageError(f"{len(data)} bytes, not a {PAGE_SIZE}-byte page")
    head = parse_scan(data)
    if head is None:
        raise PageError("erased")
    if not intact(data):
        raise PageError("CRC-32")
    info = Info.unpack(data[SCAN.size:HEADER])
    if info.revision not in hal.REVISIONS:
        raise PageError(f"board revision {info.revision}")
    if info.bits > PAYLOAD_BITS:
        raise PageError("payload length")
    return head, info, data[HEADER:HEADER + (info.bits + 7) // 8]


def decode_page(data):
    """A page's records; PageError for an erased, foreign or corrupt page."""
    head, info, payload = check_page(data)
    if head.kind == KIND_SETUP:
        return Page(head, info, [], decode_setup(payload, head.records))
    if head.kind != KIND_RIDE:
        return Page(head, info, [])
    return Page(head, info, decode_records(payload, info.bits, head.records, info.offsets, info.k,
                                           info.revision))
