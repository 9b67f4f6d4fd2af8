"""The LOG_* service (docs/protocol.md §5, docs/logs.md): LOG_LIST, LOG_READ, LOG_CHECK,
LOG_ERASE and LOG_CONTROL on the ride ring (``firmware.ride_ring``) and the recorder
(``firmware.logger``).

Every chip access is a slice of a pass, as the recorder's: LOG_READ returns up to
LOG_READ_MAX bytes, read a READ_CHUNK a pass while the chip is ready; LOG_CHECK's CRC-32
runs in the background (BUSY until it is known) on the passes that read nothing else, and
a LOG_READ slice that covers where the check has got to counts for it, so a download
(LOG_CHECK first, then reading in order) reads each byte off the chip once. A page the
ring took back while it was read answers IO_ERROR: the bytes would be another ride's.
"""
import binascii

from firmware import ride_ring
from firmware.ride_ring import READ_CHUNK, READY
from protocol import commands as C
from protocol.commands import Cmd, Status
from protocol.ridelog import PAGE_SIZE


class LogService:
    def __init__(self, logger, now_ticks):
        """``now_ticks()`` is the firmware's tick (LOG_CONTROL's start)."""
        self.logger, self.ring, self.df = logger, logger.ring, logger.df
        self.now_ticks = now_ticks
        self._check = None              # [ride, pages, crc, pages done, byte] of LOG_CHECK
        self._checked = {}              # ride number → (Ride, pages, first page, crc)
        self._read_this_pass = False

    def poll(self):
        """One pass: a slice of the background check, unless a LOG_READ read this pass."""
        if not self.ring.ready or self.ring.failed is not None:
            return
        if self._check is not None and not self._read_this_pass:
            self._check_step()
        self._read_this_pass = False

    def read(self, number, offset, length):
        """LOG_READ as a generator: a slice per pass, waiting out the chip's programs."""
        ride = self.ring.rides.get(number)
        if ride is None:
            return Status.NOT_FOUND, b""
        pages = list(ride.pages)
        total = len(pages) * PAGE_SIZE
        if offset > total:
            return Status.OUT_OF_RANGE, b""
        n = min(length, C.LOG_READ_MAX, total - offset)
        out = bytearray()
        while len(out) < n:
            if self.df.status() & READY:
                page, byte = divmod(offset + len(out), PAGE_SIZE)
                if not self.ring.owns(pages[page], number):
                    return Status.IO_ERROR, b""     # overwritten by the ring meanwhile
                k = min(READ_CHUNK, n - len(out), PAGE_SIZE - byte)
                data = self.df.read_page(pages[page], byte, k)
                self._fold(pages[page], byte, data)
                out += data
                self._read_this_pass = True
            if len(out) < n:
                yield
        return Status.OK, C.LOG_DATA.pack(offset=offset, data=bytes(out))

    def check(self, number):
        """LOG_CHECK: (length, CRC-32) of the ride's bytes when known, else None (the
        check runs in the background: ask again)."""
        ride = self.ring.rides[number]
        key = (len(ride.pages), ride.pages[0] if ride.pages else None)
        done = self._checked.get(number)
        if done is not None and done[0] is not ride:
            done = None                             # another ride of the same number
        if done is not None and done[1:3] == key:
            return ride.length, done[3]
        if not ride.pages:
            return 0, 0
        c = self._check
        if c is not None and c[0] is ride and c[1][0] == ride.pages[0]:
            c[1] = list(ride.pages)                 # it grew: the check goes on to its end
        elif done is not None and done[2] == ride.pages[0]:
            self._check = [ride, list(ride.pages), done[3], done[1], 0]   # on from the last check
        else:
            self._check = [ride, list(ride.pages), 0, 0, 0]
        return None

    def _check_step(self):
        c = self._check
        if not self.df.status() & READY:
            return
        ride, pages, _, done, byte = c
        if not self.ring.owns(pages[done], ride.number):
            self._check = None                      # overwritten: asked again, it restarts
            return
        self._checked_bytes(self.df.read_page(pages[done], byte, min(READ_CHUNK, PAGE_SIZE - byte)))

    def _fold(self, page, byte, data):
        """A LOG_READ's slice that covers where the check has got to counts for it too."""
        c = self._check
        if c is None or c[3] == len(c[1]) or c[1][c[3]] != page or not byte <= c[4] < byte + len(data):
            return
        self._checked_bytes(data[c[4] - byte:])

    def _checked_bytes(self, data):
        ride, pages, crc, done, byte = self._check
        crc = binascii.crc32(data, crc)
        byte += len(data)
        if byte == PAGE_SIZE:
            done, byte = done + 1, 0
        if done == len(pages):
            rides = self.ring.rides
            self._checked = {n: v for n, v in self._checked.items() if n in rides}
            self._checked[ride.number] = (ride, len(pages), pages[0], crc)
            self._check = None
        else:
            self._check[2:] = [crc, done, byte]

    def handlers(self):
        """The LOG_* handlers for ``Link.serve``."""
        ring, logger = self.ring, self.logger

        def wait_ready():
            while not ring.ready:
                yield

        def listed(payload):
            first = C.LOG_LIST.unpack(payload)["first"]
            yield from wait_ready()
            if ring.failed:
                return Status.IO_ERROR, b""
            rides = list(ring.rides.values())
            chosen = rides[first:first + C.LOG_LIST_MAX]
            entries = b"".join(C.LOG_ENTRY.pack(ride=r.number, length=r.length, rate_hz=r.rate_hz,
                                                flags=ride_ring.flags(r, logger.recording),
                                                start_tick=r.start_tick & 0xFFFFFFFF)
                               for r in chosen)
            return Status.OK, C.LOG_LISTED.pack(total=len(rides), n=len(chosen), entries=entries)

        def read(payload):
            req = C.LOG_READ.unpack(payload)
            yield from wait_ready()
            if ring.failed:
                return Status.IO_ERROR, b""
            return (yield from self.read(req["ride"], req["offset"], req["length"]))

        def check(payload):
            number = C.LOG_RIDE.unpack(payload)["ride"]
            yield from wait_ready()
            if ring.failed:
                return Status.IO_ERROR, b""
            if number not in ring.rides:
                return Status.NOT_FOUND, b""
            known = self.check(number)
            if known is None:
                return Status.BUSY, b""
            return Status.OK, C.LOG_CHECKED.pack(length=known[0], crc32=known[1])

        def erase(payload):
            number = C.LOG_RIDE.unpack(payload)["ride"]
            yield from wait_ready()
            if ring.failed:
                return Status.IO_ERROR, b""
            if logger.recording is not None and number == logger.recording.number:
                return Status.NOT_ALLOWED, b""
            return (Status.OK if logger.erase(number) else Status.NOT_FOUND), b""

        def control(payload):
            action = C.LOG_CONTROL.unpack(payload)["action"]
            if action not in (C.LOG_STOP, C.LOG_START):
                return Status.BAD_ARGUMENT, b""
            yield from wait_ready()
            if ring.failed:
                return Status.IO_ERROR, b""
            if action == C.LOG_START and logger.params["log_hz"] == 0:
                return Status.NOT_ALLOWED, b""
            if action == C.LOG_START:
                ride = logger.start(self.now_ticks())
            else:
                ride = logger.stop() or ring.rides.get(ring.last_number)
            return Status.OK, C.LOG_RIDE.pack(ride=ride.number if ride else 0)

        return {Cmd.LOG_LIST: listed, Cmd.LOG_READ: read, Cmd.LOG_CHECK: check,
                Cmd.LOG_ERASE: erase, Cmd.LOG_CONTROL: control}
