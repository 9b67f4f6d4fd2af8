"""The board's SMP server (docs/protocol.md §8), sans-IO: SMP lines in, SMP lines out.

Handlers are registered by (group, command, op) — op READ or WRITE — and take the
request's CBOR map; each returns the response's map, or a generator (a Dynamic C
costatement, as ``protocol.device``'s handlers: an erase is a sector at a time) that
returns it. A handler raises ``SmpError`` to answer an error:

- a group's own error (``group`` set): SMP v2's ``{"err": {"group": g, "rc": rc}}`` to a v2
  request, and to a v1 request the MGMT_ERR the group translates it to (``v1``), as
  Zephyr's ``mg_translate_error`` does;
- an SMP error (MGMT_ERR, ``group`` None): ``{"rc": rc}`` in either version.

``rsn`` says why in words (mcumgr's verbose error responses), where the body has an
``rc``: SMP v2's err map takes no other field. A request nobody serves
answers MGMT_ERR.ENOTSUP; a body that is not a CBOR map, or a header whose length
disagrees, is dropped and counted; a handler that fails answers MGMT_ERR.EUNKNOWN and
is kept in ``internal_errors`` — a board answers, it does not crash.

``background`` runs once a main-loop pass, whatever arrives: an upload's chunk is
answered once taken, and programmed there while the next is on the wire.

Requests run one at a time in the order they came; while one runs, BUFFERS - 1 more
wait in their buffers and later ones are dropped (``overflow``): mcumgr's clients send
one request and wait for its answer.
"""
from collections import deque

from protocol import smp

BUFFER = 1024                   # bytes of one SMP buffer: length, packet and CRC decoded
BUFFERS = 2                     # one request running, one arriving

# MGMT_ERR (mcumgr's smp error codes)
EOK, EUNKNOWN, ENOMEM, EINVAL, ETIMEOUT, ENOENT, EBADSTATE, EMSGSIZE, ENOTSUP, ECORRUPT, \
    EBUSY, EACCESSDENIED = range(12)


class SmpError(Exception):
    def __init__(self, rc, group=None, v1=EUNKNOWN, rsn=None):
        super().__init__(rsn or f"rc {rc}")
        self.rc, self.group, self.v1, self.rsn = rc, group, v1, rsn


class SmpServer:
    def __init__(self, handlers=None, line=smp.LINE, background=()):
        self.handlers = dict(handlers or {})
        self.background_work = list(background)     # called every pass: an upload's flash writes
        self.line = line
        self.packets = smp.Packets(BUFFER)
        self.waiting = deque()
        self.running = None             # (header, generator)
        self.bad_packets = 0
        self.overflow = 0
        self.internal_errors = []

    def serve(self, handlers):
        self.handlers.update(handlers)

    def receive(self, lines):
        """The response bytes for the requests these lines complete."""
        for line in lines:
            data = self.packets.feed(line)
            if data is None:
                continue
            try:
                request = smp.parse(data)
            except smp.BadPacket:
                self.bad_packets += 1
                continue
            if request.header.op not in (smp.READ, smp.WRITE):
                continue                # a response: not a request to this board
            if len(self.waiting) + (self.running is not None) >= BUFFERS:
                self.overflow += 1
                continue
            self.waiting.append(request)
        return self._run()

    @property
    def busy(self):
        return self.running is not None

    def background(self):
        """The work of a main-loop pass that answers no request (an upload's flash writes)."""
        for work in self.background_work:
            work()

    def work(self):
        """One slice of the request in progress; the response bytes it completed."""
        header, gen = self.running
        try:
            next(gen)
            return b""
        except StopIteration as stop:
            body = stop.value
        except Exception as e:  # noqa: BLE001 — the failing request is answered, see _answer
            body = self._failure(header, e)
        self.running = None
        return self._lines(header, body) + self._run()

    def _run(self):
        out = bytearray()
        while self.waiting and self.running is None:
            request = self.waiting.popleft()
            header = request.header
            handler = self.handlers.get((header.group, header.command, header.op))
            if handler is None:
                out += self._lines(header, {"rc": ENOTSUP})
                continue
            try:
                result = handler(request.body)
            except Exception as e:  # noqa: BLE001
                out += self._lines(header, self._failure(header, e))
                continue
            if isinstance(result, dict):
                out += self._lines(header, result)
            else:
                self.running = (header, result)
        return bytes(out)

    def _failure(self, header, e):
        """The error body for a handler that raised ``e``."""
        if not isinstance(e, SmpError):
            self.internal_errors.append(f"{type(e).__name__}: {e}")
            return {"rc": EUNKNOWN}
        if e.group is None:
            body = {"rc": e.rc}
        elif header.version == smp.V2:
            body = {"err": {"group": e.group, "rc": e.rc}}
        else:
            body = {"rc": e.v1}
        if e.rsn and "rc" in body:      # v2's err map has no room for it (smp's ErrorV2)
            body["rsn"] = e.rsn
        return body

    def _lines(self, header, body):
        return b"".join(smp.lines(smp.response(header, body), self.line))
