"""Frames on the wire (docs/protocol.md §2): ``COBS(body) 0x00``, body = header + payload + CRC.

header: ``seq u8, cmd u8, kind u8, status u8``; CRC-16/CCITT-FALSE over header + payload,
little-endian. COBS is the ``cobs`` package (Cheshire & Baker's byte stuffing).

``Decoder`` is the receiving half as a sans-IO object: bytes in, frames out. It drops and
counts whatever is not a valid frame — a COBS error, a body shorter than 6 or longer than
1030 bytes, a wrong CRC, an unknown kind — and resynchronises on the next 0x00. It never
holds more than one maximal encoded frame: a run of bytes without a delimiter longer than
that is dropped as oversized and skipped up to the next 0x00.
"""
from typing import NamedTuple

from cobs import cobs

from protocol.crc import crc16

HEADER = 4
CRC = 2
MAX_PAYLOAD = 1024
MIN_BODY = HEADER + CRC
MAX_BODY = HEADER + MAX_PAYLOAD + CRC
# COBS adds one byte per 254 plus one
MAX_ENCODED = MAX_BODY + MAX_BODY // 254 + 1
KINDS = (0, 1, 2)                       # request, response, event


class Frame(NamedTuple):
    """One frame (immutable; a tuple: a board makes one per TELEMETRY event, 100 a second,
    and a frozen dataclass costs twice the encoding)."""
    seq: int
    cmd: int
    kind: int
    status: int = 0
    payload: bytes = b""


def encode(frame):
    """The wire bytes of a frame, delimiter included."""
    if len(frame.payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(frame.payload)} bytes exceeds {MAX_PAYLOAD}")
    body = bytes((frame.seq & 0xFF, frame.cmd, frame.kind, frame.status)) + bytes(frame.payload)
    body += crc16(body).to_bytes(2, "little")
    return cobs.encode(body) + b"\x00"


class Decoder:
    """Bytes in, valid frames out; ``dropped`` counts by reason."""

    def __init__(self):
        self._buf = bytearray()
        self._skipping = False
        self.frames = 0
        self.dropped = {"cobs": 0, "length": 0, "crc": 0, "kind": 0, "oversized": 0}

    @property
    def dropped_total(self):
        return sum(self.dropped.values())

    def feed(self, data):
        """The frames completed by ``data`` (a list, possibly empty)."""
        out = []
        start = 0
        while True:
            end = data.find(b"\x00", start)
            if end < 0:
                self._accumulate(data[start:])
                return out
            self._accumulate(data[start:end])
            if self._skipping:
                self._skipping = False
            elif self._buf:
                frame = self._parse(bytes(self._buf))
                if frame is not None:
                    out.append(frame)
            self._buf.clear()
            start = end + 1

    def _accumulate(self, chunk):
        if self._skipping or not chunk:
            return
        self._buf += chunk
        if len(self._buf) > MAX_ENCODED:
            self.dropped["oversized"] += 1
            self._buf.clear()
            self._skipping = True

    def _parse(self, encoded):
        try:
            body = cobs.decode(encoded)
        except cobs.DecodeError:
            self.dropped["cobs"] += 1
            return None
        if not MIN_BODY <= len(body) <= MAX_BODY:
            self.dropped["length"] += 1
            return None
        if crc16(body[:-CRC]) != int.from_bytes(body[-CRC:], "little"):
            self.dropped["crc"] += 1
            return None
        if body[2] not in KINDS:
            self.dropped["kind"] += 1
            return None
        self.frames += 1
        return Frame(body[0], body[1], body[2], body[3], body[HEADER:-CRC])
