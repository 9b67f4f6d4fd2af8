"""Two protocols on one serial line, told apart at the board (docs/protocol.md §8.1): the
project's COBS frames and mcumgr's SMP lines.

The rule works on *units*: what lies between two boundaries, a boundary being the line's
start, a 0x00 and the newline that ends an SMP line. A unit's first byte decides:

- 0x01, 0x02 or 0x03: a project frame, up to and including the next 0x00. Every request
  starts so: its COBS code byte is one more than the count of non-zero bytes before the
  body's first zero, and a request's kind byte (body[2]) is 0;
- 0x06 then 0x09, or 0x04 then 0x14: an SMP line, up to and including the next ``\\n``.
  SMP lines are base64 text: they never hold a 0x00;
- anything else (a stray newline, line noise, a response echoed back): skipped up to the
  next boundary.

A 0x00 always ends a unit: an SMP line cut by one is dropped (counted), and the 0x00 goes
to the frame decoder, which is how a frame after it is found. A frame unit longer than
the longest frame (``frame.MAX_ENCODED``) or an SMP unit longer than a line (``smp.LINE``)
is skipped to the next boundary, so a line whose noise opened a frame that never ends is
heard again, by either protocol, within a frame's length.
"""
from protocol import frame, smp

FRAME_STARTS = (0x01, 0x02, 0x03)
SMP_FIRST = {0x06: 0x09, 0x04: 0x14}
AT_BOUNDARY, IN_FRAME, IN_SMP, SKIPPING = range(4)


class SharedLine:
    """Bytes in; (bytes for the frame decoder, complete SMP lines) out."""

    def __init__(self):
        self.state = AT_BOUNDARY
        self._line = bytearray()
        self._frame_bytes = 0
        self.skipped = 0                # bytes of units neither protocol's
        self.lines_cut = 0              # SMP lines ended by a 0x00 or over-long

    def feed(self, data):
        """(bytes of project frames, [SMP lines, marker and newline included])."""
        frames, lines = bytearray(), []
        i, n = 0, len(data)
        while i < n:
            state = self.state
            if state == AT_BOUNDARY:
                b = data[i]
                if b == 0:
                    frames.append(0)
                    i += 1
                elif b in FRAME_STARTS:
                    self.state, self._frame_bytes = IN_FRAME, 0
                elif b in SMP_FIRST:
                    self.state = IN_SMP
                    self._line.clear()
                else:
                    self.state = SKIPPING
            elif state == IN_FRAME:
                end = data.find(0, i)
                stop = n if end < 0 else end + 1
                room = frame.MAX_ENCODED + 1 - self._frame_bytes
                if stop - i > room:                     # longer than any frame: not one
                    frames += data[i:i + room]
                    frames.append(0)                    # the decoder drops what it holds
                    i += room
                    self.state = SKIPPING
                    continue
                frames += data[i:stop]
                self._frame_bytes += stop - i
                i = stop
                if end >= 0:
                    self.state = AT_BOUNDARY
            elif state == IN_SMP:
                i = self._smp(data, i, frames, lines)
            else:
                i = self._skip(data, i, frames)
        return bytes(frames), lines

    def _smp(self, data, i, frames, lines):
        line = self._line
        if len(line) < 2:                               # the marker, a byte at a time
            if line and data[i] != SMP_FIRST[line[0]]:
                self.state = SKIPPING                   # its first byte alone: noise
                return i
            line.append(data[i])
            return i + 1
        newline, zero = data.find(b"\n", i), data.find(0, i)
        ends = [e for e in (newline, zero) if e >= 0]
        stop = min(ends) if ends else len(data)
        if len(line) + stop - i >= smp.LINE:            # longer than a line: not one
            self.lines_cut += 1
            self.state = SKIPPING
            return i
        line += data[i:stop]
        if not ends:
            return stop
        if stop == zero:
            self.lines_cut += 1
            frames.append(0)
        else:
            lines.append(bytes(line) + b"\n")
        self.state = AT_BOUNDARY
        return stop + 1

    def _skip(self, data, i, frames):
        while i < len(data):
            b = data[i]
            i += 1
            if b == 0:
                frames.append(0)
                self.state = AT_BOUNDARY
                return i
            if b == 0x0A:
                self.state = AT_BOUNDARY
                return i
            self.skipped += 1
        return i
