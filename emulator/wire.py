"""One direction of a serial cable with its impairments, sans-IO: bytes put in at a time,
bytes taken out when they have arrived.

- throughput: at ``baud`` (8N1: 10 bit times per byte) a byte leaves after the one
  before it; ``baud=None`` is an ideal line;
- latency: every byte arrives ``latency_s`` after it left;
- ``drop``: each byte is lost with this probability; ``corrupt``: each byte that is not
  lost has one random bit flipped with this probability (a noisy line's single-bit error).

Seeded: the same bytes put in give the same bytes out.
"""
from collections import deque

import numpy as np


class Wire:
    def __init__(self, baud=None, latency_s=0.0, drop=0.0, corrupt=0.0, seed=0):
        for name, p in (("drop", drop), ("corrupt", corrupt)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} probability {p} is not within 0..1")
        if latency_s < 0:
            raise ValueError(f"latency {latency_s} s is negative")
        self.latency_s, self.drop, self.corrupt = latency_s, drop, corrupt
        self.set_baud(baud)
        self._rng = np.random.default_rng(seed)
        self._free_at = 0.0
        self._queue = deque()          # (arrival time, bytes)
        self.dropped = self.corrupted = 0

    def set_baud(self, baud):
        """The line's rate from now on (None: an ideal line)."""
        self.baud = baud
        self.byte_s = 10.0 / baud if baud else 0.0

    def put(self, data, now):
        if not data:
            return
        data = self._impair(bytearray(data))
        start = max(now, self._free_at)
        if self.byte_s:
            # bytes leave one after another; deliver in pieces so a reader sees them trickle
            self._free_at = start + len(data) * self.byte_s
            step = max(1, int(0.0005 / self.byte_s))
            for i in range(0, len(data), step):
                piece = bytes(data[i:i + step])
                self._queue.append((start + (i + len(piece)) * self.byte_s + self.latency_s, piece))
        else:
            self._queue.append((start + self.latency_s, bytes(data)))

    def take(self, now):
        out = bytearray()
        q = self._queue
        while q and q[0][0] <= now:
            out += q.popleft()[1]
        return bytes(out)

    def next_arrival(self):
        return self._queue[0][0] if self._queue else None

    def _impair(self, data):
        if self.drop == 0.0 and self.corrupt == 0.0:
            return data
        n = len(data)
        keep = self._rng.random(n) >= self.drop
        flip = (self._rng.random(n) < self.corrupt) & keep
        bits = self._rng.integers(0, 8, n)
        for i in np.flatnonzero(flip):
            data[i] ^= 1 << int(bits[i])
        self.dropped += int(n - keep.sum())
        self.corrupted += int(flip.sum())
        return bytearray(np.frombuffer(bytes(data), dtype=np.uint8)[keep].tobytes())
