"""The board's side of the link (PROTOCOL.md §3-§4), sans-IO: bytes in, bytes out.

``Responder`` decodes requests, answers each with exactly one response of the same
``seq`` and ``cmd``, and keeps the common commands to itself: PING, LINK_STATS and
SET_BAUD; INFO, RESET and every other command go to the handlers its owner registers.
A handler takes the payload and returns ``(status, payload)``; a ``LayoutError`` it
raises becomes BAD_LENGTH, any other exception INTERNAL (kept in ``internal_errors``:
a board answers, it does not crash), a command without a handler UNKNOWN_COMMAND.

Retries: the responder remembers its last ``MEMORY`` (16) responses by (seq, cmd), so a
request the host re-sends because its response was lost — possibly one of 8 in flight —
is answered from memory, not executed again (§3 asks for the last one; with 8 in flight
one is not enough, see MEMORY). ``duplicates`` counts them.

SET_BAUD: the response goes out at the old rate, then ``baud`` changes (the owner's I/O
shell applies it after writing the response). If no valid frame arrives within
BAUD_FALLBACK_MS of the switch, ``poll`` reverts to DEFAULT_BAUD: a host that vanished
after a baud change can always find the board again.

Time is an integer count of milliseconds passed in by the owner (no floats: the
firmware runs this too).
"""
from collections import OrderedDict

from protocol import commands as C
from protocol.commands import Cmd, Kind, LayoutError, Status
from protocol.frame import Decoder, Frame, encode

# With the host's sliding window of 8 seqs, between a request's first execution and the
# arrival of its last retry (the line keeps order) the board can execute at most 14 other
# requests: the older ones of its window arriving late, and the 7 after it.
MEMORY = 2 * C.WINDOW
SUPPORTED_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)


class Responder:
    def __init__(self, handlers=None):
        self.handlers = dict(handlers or {})
        self.decoder = Decoder()
        self.memory = OrderedDict()
        self.tx_frames = 0
        self.duplicates = 0
        self.internal_errors = []
        self.baud = C.DEFAULT_BAUD
        self._switched_at = None
        self._event_seq = 0

    def receive(self, data, now_ms=0):
        """The response bytes for the requests completed by ``data``."""
        out = bytearray()
        for frame in self.decoder.feed(data):
            self._switched_at = None
            if frame.kind != Kind.REQUEST:
                continue
            key = (frame.seq, frame.cmd)
            reply = self.memory.get(key)
            if reply is not None:
                self.duplicates += 1
            else:
                reply = self._execute(frame, now_ms)
                self.memory[key] = reply
                if len(self.memory) > MEMORY:
                    self.memory.popitem(last=False)
            out += reply
            self.tx_frames += 1
        return bytes(out)

    def event(self, cmd, payload):
        """An unsolicited event frame (its seq counts events mod 256)."""
        frame = Frame(self._event_seq, cmd, Kind.EVENT, 0, payload)
        self._event_seq = (self._event_seq + 1) & 0xFF
        self.tx_frames += 1
        return encode(frame)

    @property
    def awaiting_host(self):
        """A baud change waits for its first valid frame (``poll`` has work to do)."""
        return self._switched_at is not None

    def poll(self, now_ms):
        """Revert a baud change no valid frame followed in time; True when it did."""
        if self._switched_at is not None and now_ms - self._switched_at >= C.BAUD_FALLBACK_MS:
            self._switched_at = None
            if self.baud != C.DEFAULT_BAUD:
                self.baud = C.DEFAULT_BAUD
                return True
        return False

    def _execute(self, frame, now_ms):
        try:
            status, payload = self._dispatch(frame, now_ms)
        except LayoutError:
            status, payload = Status.BAD_LENGTH, b""
        except Exception as e:  # noqa: BLE001 — a board answers, whatever went wrong in a handler
            self.internal_errors.append(f"{type(e).__name__}: {e}")
            status, payload = Status.INTERNAL, b""
        return encode(Frame(frame.seq, frame.cmd, Kind.RESPONSE, status, payload))

    def _dispatch(self, frame, now_ms):
        cmd, payload = frame.cmd, frame.payload
        if cmd == Cmd.PING:
            return Status.OK, payload
        if cmd == Cmd.LINK_STATS:
            C.EMPTY.unpack(payload)
            d = self.decoder
            return Status.OK, C.LINK_STATS.pack(rx_frames=d.frames, rx_dropped=d.dropped_total,
                                                tx_frames=self.tx_frames, duplicates=self.duplicates)
        if cmd == Cmd.SET_BAUD:
            baud = C.SET_BAUD.unpack(payload)["baud"]
            if baud not in SUPPORTED_BAUDS:
                return Status.OUT_OF_RANGE, b""
            self.baud = baud
            self._switched_at = now_ms
            return Status.OK, b""
        handler = self.handlers.get(cmd)
        if handler is None:
            return Status.UNKNOWN_COMMAND, b""
        return handler(payload)
