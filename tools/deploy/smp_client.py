"""One SMP request from the host (docs/protocol.md §8), for ``mrs deploy --status``: the
board's image state as mcumgr's clients ask it, on the same serial port as the project's
protocol. (Uploads over SMP are smpclient's and smpmgr's job; this asks one question.)"""
import random
import time

from protocol import smp
from protocol.transport import LinkError, open_port


class NoAnswer(Exception):
    pass


def request(url, op, group, command, body, timeout_s=1.0):
    """The response body to one SMP request; NoAnswer when none comes within ``timeout_s``
    (a firmware without SMP), LinkError when the port cannot be opened."""
    seq = random.randrange(256)
    packets = smp.Packets(limit=1 << 16)
    with open_port(url) as port:
        port.write(b"".join(smp.lines(smp.packet(op, group, command, body, seq))))
        deadline, buffer = time.monotonic() + timeout_s, b""
        while time.monotonic() < deadline:
            buffer += port.read(4096)
            while b"\n" in buffer:
                line, buffer = buffer.split(b"\n", 1)
                start = max(line.rfind(smp.START), line.rfind(smp.CONTINUATION))
                data = packets.feed(line[start:] + b"\n") if start >= 0 else None
                if data is None:
                    continue
                try:
                    answer = smp.parse(data)
                except smp.BadPacket:
                    continue
                if answer.header.seq == seq and answer.header.group == group:
                    return answer.body
    raise NoAnswer(f"{url}: no SMP answer within {timeout_s:.1f} s")


__all__ = ["LinkError", "NoAnswer", "request"]
