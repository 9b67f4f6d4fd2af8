"""The board's side of the link (docs/protocol.md §3-§4), sans-IO: bytes in, bytes out.

``Responder`` decodes requests, answers each with exactly one response of the same
``seq`` and ``cmd``, and keeps the common commands to itself: PING, LINK_STATS and
SET_BAUD; INFO, RESET and every other command go to the handlers its owner registers.
A handler takes the payload and returns ``(status, payload)``; a ``LayoutError`` it
raises becomes BAD_LENGTH, any other exception INTERNAL (kept in ``internal_errors``:
a board answers, it does not crash), a command without a handler UNKNOWN_COMMAND.

A handler whose work would hold the main loop too long (a DataFlash read of a kilobyte
is more than a control tick of SPI time) returns a generator instead — a Dynamic C
costatement: it yields between slices of its work and returns ``(status, payload)``.
``work`` runs one slice (the owner calls it once per main-loop pass). Requests are executed one at a time in the
order they arrived, so responses stay in order; up to ``QUEUE`` wait behind a running
one (more are dropped and counted in ``overflow``: the host retries them), and a repeat
of one waiting or running is dropped (its answer is on the way).

Retries: the responder remembers its last ``MEMORY`` (16) responses by (seq, cmd), so a
request the host re-sends because its response was lost — possibly one of 8 in flight —
is answered from memory, not executed again (§3 asks for the last one; with 8 in flight
one is not enough, see MEMORY). ``duplicates`` counts them. A repeated SET_BAUD sets its
rate again as its answer goes out (the host switches on that answer).

SET_BAUD: the response goes out at the old rate, then ``baud`` changes (the owner's I/O
shell applies it after writing the response). Away from its home rate ``poll`` reverts
to it when no valid frame arrived within BAUD_FALLBACK_MS of the switch (docs/protocol.md),
and also — once the host had talked at the new rate — after HOST_GONE_MS without one: a
host that vanished in the middle of a transfer leaves a board the next one finds at the
home rate (at once, if it searches the rates as ``Client.sync`` does). A line noisy
enough to spoil every frame for a few seconds is not taken for a host gone (a deploy on
a bad line lives through such spells): only HOST_GONE_MS without one valid frame is.

``Port`` is the responder on a board's UART (a ``hal.Uart``): the application's link
and the bootloader's both run one from their main loops, with mcumgr's SMP served on
the same line (``protocol.shared_line`` tells the two apart, ``protocol.smp_server``
answers SMP).

Time is an integer count of milliseconds passed in by the owner (no floats: the
firmware runs this too).
"""
from collections import OrderedDict, deque

from protocol import commands as C
from protocol.commands import Cmd, Kind, LayoutError, Status
from protocol.frame import Decoder, Frame, encode
from protocol.shared_line import SharedLine

# With the host's sliding window of 8 seqs, between a request's first execution and the
# arrival of its last retry (the line keeps order) the board can execute at most 14 other
# requests: the older ones of its window arriving late, and the 7 after it.
MEMORY = 2 * C.WINDOW
QUEUE = 2 * C.WINDOW
SUPPORTED_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)


class Responder:
    def __init__(self, handlers=None, baud=C.DEFAULT_BAUD):
        self.handlers = dict(handlers or {})
        self.decoder = Decoder()
        self.memory = OrderedDict()
        self.tx_frames = 0
        self.duplicates = 0
        self.internal_errors = []
        self.baud = self.home_baud = baud    # the rate a fallback returns to
        self._switched_at = 0
        self._heard_at = None           # the last valid frame's time since the switch
        self._event_seq = 0
        self.waiting = deque()          # requests not yet executed
        self.running = None             # (frame, generator) of a handler in progress
        self.overflow = 0

    def receive(self, data, now_ms=0):
        """The response bytes for the requests completed by ``data``."""
        out = bytearray()
        for frame in self.decoder.feed(data):
            self._heard_at = now_ms
            if frame.kind != Kind.REQUEST:
                continue
            key = (frame.seq, frame.cmd)
            reply = self.memory.get(key)
            if reply is not None:
                self.duplicates += 1
                out += reply
                self.tx_frames += 1
                if frame.cmd == Cmd.SET_BAUD:
                    # the host switches on this answer: so must the board again, had it
                    # fallen back meanwhile (its first answer lost, the retry garbled at
                    # the new rate for 2 s), or the two would sit at different rates
                    self._dispatch(frame, now_ms)
            elif self._pending(key):
                self.duplicates += 1
            elif len(self.waiting) >= QUEUE:
                self.overflow += 1
            else:
                self.waiting.append(frame)
                out += self._run(now_ms)
        return bytes(out)

    @property
    def busy(self):
        """A handler is in progress (``work`` has slices to run)."""
        return self.running is not None

    def work(self, now_ms=0):
        """One slice of the handler in progress, then whatever it let through; the
        response bytes completed."""
        frame, gen = self.running
        result = self._guarded(lambda: _slice(gen))
        if result is None:
            return b""
        self.running = None
        return self._answer(frame, *result) + self._run(now_ms)

    def _pending(self, key):
        if self.running is not None and (self.running[0].seq, self.running[0].cmd) == key:
            return True
        return any((f.seq, f.cmd) == key for f in self.waiting)

    def _run(self, now_ms):
        out = bytearray()
        while self.waiting and self.running is None:
            frame = self.waiting.popleft()
            result = self._guarded(lambda: self._dispatch(frame, now_ms))
            if isinstance(result, tuple):
                out += self._answer(frame, *result)
            else:
                self.running = (frame, result)      # its first slice on the next ``work``
        return bytes(out)

    def _guarded(self, call):
        """``call()``, with a handler's LayoutError answered BAD_LENGTH and any other
        failure INTERNAL."""
        try:
            return call()
        except LayoutError:
            return Status.BAD_LENGTH, b""
        except Exception as e:  # noqa: BLE001 — a board answers, whatever went wrong in a handler
            self.internal_errors.append(f"{type(e).__name__}: {e}")
            return Status.INTERNAL, b""

    def _answer(self, frame, status, payload):
        reply = encode(Frame(frame.seq, frame.cmd, Kind.RESPONSE, status, payload))
        self.memory[(frame.seq, frame.cmd)] = reply
        if len(self.memory) > MEMORY:
            self.memory.popitem(last=False)
        self.tx_frames += 1
        return reply

    def event(self, cmd, payload):
        """An unsolicited event frame (its seq counts events mod 256)."""
        frame = Frame(self._event_seq, cmd, Kind.EVENT, 0, payload)
        self._event_seq = (self._event_seq + 1) & 0xFF
        self.tx_frames += 1
        return encode(frame)

    @property
    def away(self):
        """At a rate a SET_BAUD chose, not the home one (``poll`` has work to do)."""
        return self.baud != self.home_baud

    def poll(self, now_ms):
        """Back to the home rate when the host did not follow a switch, or went silent
        after it had; True when it went back."""
        if not self.away:
            return False
        if self._heard_at is None:
            gone = now_ms - self._switched_at >= C.BAUD_FALLBACK_MS
        else:
            gone = now_ms - self._heard_at >= C.HOST_GONE_MS
        if gone:
            self.baud = self.home_baud
        return gone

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
            self._switched_at, self._heard_at = now_ms, None
            return Status.OK, b""
        handler = self.handlers.get(cmd)
        if handler is None:
            return Status.UNKNOWN_COMMAND, b""
        return handler(payload)


class Port:
    """A ``Responder`` on a UART, pumped once per main-loop pass: bytes read go in, the
    responses wait in ``out`` and go to the UART's FIFO as room allows (a frame is up to
    1036 bytes, the FIFO 255), a handler in progress gets one slice of work, and a
    SET_BAUD's new rate is set on the UART once its response has left the queue (the
    2 s fallback runs on the owner's time). The UART's rate at start is the home rate.
    """
    QUEUE_LIMIT = 4096      # bytes of responses waiting for the FIFO; beyond, new ones wait

    def __init__(self, uart, handlers=None, smp=None):
        self.uart = uart
        self.responder = Responder(handlers, baud=uart.baud)
        self.out = bytearray()
        self.baud = self.responder.baud
        self.smp = smp                  # an SmpServer beside the project's protocol (§8)
        self.line = SharedLine() if smp is not None else None

    def serve(self, handlers):
        """Answer these commands ({cmd: handler}) from now on."""
        self.responder.handlers.update(handlers)

    def poll(self, now_ms):
        responder, out = self.responder, self.out
        data = self.uart.read() if len(out) < self.QUEUE_LIMIT else b""
        if data:
            if self.line is not None:
                data, lines = self.line.feed(data)
                if lines:
                    out += self.smp.receive(lines)
            out += responder.receive(data, now_ms)
        if self.smp is not None:
            self.smp.background()
            if self.smp.running is not None and len(out) < self.QUEUE_LIMIT:
                out += self.smp.work()
        # ``busy`` and ``away`` written out: a main-loop pass runs this every tick, and a
        # property costs a call
        if responder.running is not None and len(out) < self.QUEUE_LIMIT:
            out += responder.work(now_ms)
        if out:
            n = self.uart.write(bytes(out[:255]))
            del out[:n]
        if responder.baud != responder.home_baud:
            responder.poll(now_ms)
        if not out and responder.baud != self.baud:
            self.baud = responder.baud
            self.uart.set_baud(self.baud)


def _slice(gen):
    """Run a generator handler to its next yield: None, or its (status, payload) when it
    returned."""
    try:
        next(gen)
    except StopIteration as stop:
        return stop.value
    return None
