"""The Simple Management Protocol (SMP) of mcumgr, as its serial transport carries it
(docs/protocol.md §8): the pure codec, bytes in and out.

A *packet* is an 8-byte header and a CBOR map (the ``cbor2`` package):

    byte 0   op (bits 0-2: 0 read, 1 read response, 2 write, 3 write response) and
             version (bits 3-4: 0 = SMP v1, 1 = SMP v2)
    byte 1   flags
    2-3      length of the CBOR body, big-endian
    4-5      group, big-endian (0 OS, 1 image, ...)
    6        sequence number
    7        command within the group

On the line a packet is ``u16 length (packet + CRC), packet, u16 CRC-16/XMODEM`` (both
big-endian), base64-encoded and cut into lines of at most LINE bytes: the first starts
``0x06 0x09``, the others ``0x04 0x14``, each ends ``\\n``; each line's base64 decodes on
its own (the cut falls on a 4-character boundary).

``Packets`` is the receiving half (lines in, packets out; what does not decode is dropped
and counted by reason), ``lines`` the sending half.
"""
import base64
import binascii
import struct
from typing import NamedTuple

import cbor2
import crcmod.predefined

START, CONTINUATION = b"\x06\x09", b"\x04\x14"
LINE = 128                          # bytes of a line on the wire, marker and newline included
HEADER = struct.Struct(">BBHHBB")
READ, READ_RSP, WRITE, WRITE_RSP = range(4)
V1, V2 = 0, 1

crc16_xmodem = crcmod.predefined.mkPredefinedCrcFun("xmodem")


class Header(NamedTuple):
    op: int
    version: int
    flags: int
    length: int
    group: int
    seq: int
    command: int

    def pack(self):
        return HEADER.pack(self.op & 0x7 | (self.version & 0x3) << 3, self.flags, self.length,
                           self.group, self.seq, self.command)

    @classmethod
    def unpack(cls, data):
        first, flags, length, group, seq, command = HEADER.unpack_from(data)
        return cls(first & 0x7, first >> 3 & 0x3, flags, length, group, seq, command)


class Packet(NamedTuple):
    header: Header
    body: dict


class BadPacket(Exception):
    pass


def packet(op, group, command, body, seq=0, version=V2):
    """The bytes of a packet (header + CBOR body)."""
    cbor = cbor2.dumps(body)
    return Header(op, version, 0, len(cbor), group, seq, command).pack() + cbor


def parse(data):
    """A ``Packet`` from its bytes; BadPacket when the header and body disagree or the
    body is not one CBOR map."""
    if len(data) < HEADER.size:
        raise BadPacket(f"{len(data)} bytes, shorter than a header")
    header = Header.unpack(data)
    cbor = data[HEADER.size:]
    if header.length != len(cbor):
        raise BadPacket(f"header says {header.length} body bytes, {len(cbor)} came")
    try:
        body = cbor2.loads(cbor) if cbor else {}
    except (cbor2.CBORDecodeError, ValueError, TypeError, OverflowError) as e:
        raise BadPacket(f"body is not CBOR ({e})") from None
    if not isinstance(body, dict):
        raise BadPacket("body is not a CBOR map")
    return Packet(header, body)


def response(request, body):
    """The response packet's bytes to ``request`` (a Header): op + 1, the same version,
    group, sequence and command."""
    return packet(request.op + 1, request.group, request.command, body, request.seq, request.version)


def lines(data, line=LINE):
    """The serial transport's lines for one packet's bytes (a list)."""
    framed = struct.pack(">H", len(data) + 2) + data + struct.pack(">H", crc16_xmodem(data))
    text = base64.b64encode(framed)
    per_line = (line - 3) // 4 * 4              # marker (2) and newline (1) around it
    chunks = [text[i:i + per_line] for i in range(0, len(text), per_line)]
    return [(START if i == 0 else CONTINUATION) + c + b"\n" for i, c in enumerate(chunks)]


class Packets:
    """Lines in (each with its marker and newline), packets' bytes out. ``limit`` is the
    most a packet may take decoded (length, packet and CRC: the board's buffer)."""

    def __init__(self, limit):
        self.limit = limit
        self._frame = None              # decoded bytes of the packet being assembled
        self.packets = 0
        self.dropped = {"base64": 0, "crc": 0, "oversized": 0, "orphan": 0, "cut": 0}

    @property
    def dropped_total(self):
        return sum(self.dropped.values())

    def feed(self, line):
        """The packet ``line`` completes (its bytes), or None."""
        marker, text = line[:2], line[2:].rstrip(b"\r\n")
        try:
            chunk = base64.b64decode(text, validate=True)
        except (binascii.Error, ValueError):
            self._drop("base64")
            return None
        if marker == START:
            if self._frame is not None:
                self._drop("cut")               # a new packet began before the last ended
            self._frame = bytearray(chunk)
        elif self._frame is None:
            self._drop("orphan")
            return None
        else:
            self._frame += chunk
        frame = self._frame
        if len(frame) < 2:
            return None
        length = struct.unpack_from(">H", frame)[0]
        if length + 2 > self.limit or len(frame) > length + 2:
            self._drop("oversized")
            return None
        if len(frame) < length + 2:
            return None
        self._frame = None
        data, crc = bytes(frame[2:-2]), struct.unpack_from(">H", frame, len(frame) - 2)[0]
        if length < 2 or crc16_xmodem(data) != crc:
            self.dropped["crc"] += 1
            return None
        self.packets += 1
        return data

    def _drop(self, reason):
        self.dropped[reason] += 1
        self._frame = None
