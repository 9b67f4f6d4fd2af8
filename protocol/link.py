"""The host's side of the link (docs/protocol.md §3), sans-IO: requests in, bytes out;
bytes in, completed requests out. Time (seconds, any monotonic origin) is passed in.

- every new request takes the next ``seq`` (mod 256); up to ``window`` (≤ 8) are in
  flight at once, all within ``window`` consecutive seqs of the oldest unanswered one (a
  sliding window: so the board's memory of its last 8 responses always holds the answer
  to any retry — over an in-order line a retry cannot arrive after 8 newer requests);
- a request unanswered ``timeout_s`` after it was sent is sent again with the *same*
  ``seq`` (the board answers a repeat from its memory), at most ``retries`` times; then
  ``send`` raises ``LinkTimeout``. Responses come in order, so when a later request is
  answered, an older one still waiting is re-sent at once rather than at its timeout;
- RESET and SET_BAUD are not idempotent: each waits until nothing is in flight, and
  nothing is sent after it until it completes;
- responses to a request no longer in flight (a late answer to a retry) are counted in
  ``stale`` and dropped; events go to ``events``;
- a response that cannot be the answer (``commands.plausible``: the wrong length for its
  layout or for a PING's echo) is a frame whose CRC-16 held by chance on a noisy line:
  it is counted in ``implausible`` and its request sent again at once, same seq;
- BAD_LENGTH to a request is a request damaged on the way whose CRC-16 held by chance
  (the host packs every request with its layout): the board executed nothing, and a
  retry with the same seq would only fetch the same answer from its memory, so the
  request goes again as a new one, with a new seq, up to ``DAMAGED_RESENDS`` times
  (``damaged`` counts them); a request really of the wrong length gets its BAD_LENGTH.
  Not RESET or SET_BAUD: an OK answer damaged into BAD_LENGTH would have them run twice
  (a second RESET reaching the new boot reverts an image on test).
"""
from collections import deque
from dataclasses import dataclass

from protocol.commands import WINDOW, Cmd, Kind, Status, command_name, plausible
from protocol.frame import Decoder, Frame, encode

EXCLUSIVE = (Cmd.RESET, Cmd.SET_BAUD)
DAMAGED_RESENDS = 2


class LinkTimeout(Exception):
    def __init__(self, request):
        super().__init__(f"no response to {command_name(request.cmd)} after {request.sends} tries")
        self.request = request


@dataclass
class Request:
    cmd: int
    payload: bytes
    seq: int = -1
    sends: int = 0
    sent_at: float = 0.0
    response: Frame = None
    done: bool = False
    damaged: int = 0


class Link:
    def __init__(self, window=WINDOW, timeout_s=0.25, retries=5, first_seq=0):
        if not 1 <= window <= WINDOW:
            raise ValueError(f"window must be 1..{WINDOW}")
        self.window, self.timeout_s, self.retries = window, timeout_s, retries
        self.decoder = Decoder()
        self.queue = deque()
        self.in_flight = deque()
        self.events = deque()
        self._seq = first_seq & 0xFF
        self.sent_frames = 0
        self.resent_frames = 0
        self.stale = 0
        self.implausible = 0
        self.damaged = 0

    def request(self, cmd, payload=b""):
        """Queue a request; it goes out on a later ``send``."""
        r = Request(int(cmd), bytes(payload))
        self.queue.append(r)
        return r

    def send(self, now):
        """Bytes to write now: retries of timed-out requests, then new ones the window allows."""
        out = bytearray()
        for r in self.in_flight:
            if now - r.sent_at >= self.timeout_s:
                if r.sends > self.retries:
                    raise LinkTimeout(r)
                out += self._emit(r, now)
                self.resent_frames += 1
        while self.queue and (not self.in_flight or
                              (self._seq - self.in_flight[0].seq) & 0xFF < self.window):
            r = self.queue[0]
            exclusive = r.cmd in EXCLUSIVE
            if self.in_flight and (exclusive or self.in_flight[-1].cmd in EXCLUSIVE):
                break
            self.queue.popleft()
            r.seq = self._seq
            self._seq = (self._seq + 1) & 0xFF
            self.in_flight.append(r)
            out += self._emit(r, now)
        return bytes(out)

    def abandon(self):
        """Forget every request, queued or in flight (after a LinkTimeout)."""
        self.in_flight.clear()
        self.queue.clear()

    def receive(self, data):
        """The requests ``data`` completes, in order."""
        done = []
        for frame in self.decoder.feed(data):
            if frame.kind == Kind.EVENT:
                self.events.append(frame)
                continue
            if frame.kind != Kind.RESPONSE:
                continue
            match = next((r for r in self.in_flight
                          if r.seq == frame.seq and r.cmd == frame.cmd), None)
            if match is None:
                self.stale += 1
                continue
            if not plausible(frame.cmd, match.payload, frame.status, frame.payload):
                self.implausible += 1
                match.sent_at = float("-inf")
                continue
            if (frame.status == Status.BAD_LENGTH and match.damaged < DAMAGED_RESENDS
                    and match.cmd not in EXCLUSIVE):
                match.damaged += 1
                self.damaged += 1
                self.resent_frames += 1
                self.in_flight.remove(match)
                self.queue.appendleft(match)        # a new seq at the next send
                continue
            # responses come in order: an older request sent before this one and still
            # waiting lost its request or its answer, so it goes again at the next send
            for r in self.in_flight:
                if r is match:
                    break
                if r.sent_at <= match.sent_at:
                    r.sent_at = float("-inf")
            self.in_flight.remove(match)
            match.response, match.done = frame, True
            done.append(match)
        return done

    def _emit(self, r, now):
        r.sends += 1
        r.sent_at = now
        self.sent_frames += 1
        return encode(Frame(r.seq, r.cmd, Kind.REQUEST, 0, r.payload))
