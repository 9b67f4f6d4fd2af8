"""Long ride files for the tests and benchmarks that need an hour of log: a real ride's
record pages repeated end to end, each copy's ticks, page indices and sequence numbers
moved on and its CRCs made again — what a board logging that long writes, page for page."""
import binascii
import struct

from protocol import ridelog as R


def repeated(data, copies):
    """``data`` (a ride's pages) made ``copies`` times as long: the setup page once, the
    record pages again and again, a copy's first record one decimation after the last."""
    pages = [data[i:i + R.PAGE_SIZE] for i in range(0, len(data), R.PAGE_SIZE)]
    heads = [R.parse_scan(p) for p in pages]
    records = [(p, h) for p, h in zip(pages, heads) if h.kind == R.KIND_RIDE]
    info = R.Info.unpack(records[0][0][R.SCAN.size:R.HEADER])
    last = records[-1][1]
    span = last.first_tick + last.records * info.decimation
    out = [p for p, h in zip(pages, heads) if h.kind == R.KIND_SETUP]
    index = len(out)
    for k in range(copies):
        for p, h in records:
            head = R.Head(h.kind, h.flags if k == copies - 1 else h.flags & ~R.LAST, h.ride, index, index,
                          h.first_tick + k * span, h.records)
            page = bytearray(R.scan_bytes(head) + p[R.SCAN.size:R.CRC_AT])
            out.append(bytes(page) + struct.pack("<I", binascii.crc32(page)))
            index += 1
    return b"".join(out)
