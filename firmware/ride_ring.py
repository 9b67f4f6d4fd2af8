"""The ride log's page ring on the AT45DB642D and its directory, rebuilt at every boot
from the pages themselves (the page format is ``protocol.ridelog``, docs/logs.md the
reference).

- **Ring.** Pages are written in one order around the log area, each with a chip-wide
  sequence number; when the chip is full the next page overwrites the oldest (its ride
  is then flagged "overwritten"). ``take`` hands out the ring's head, ``overwrite`` says
  a page is about to be erased, ``landed`` that it is on the chip.
- **Directory.** Rebuilt at every boot by the boot scan (``poll``, a slice a pass) from
  the pages' 24-byte scan headers, 8 pages a pass (the chip's SPI time for a full chip is
  about 0.28 s), never from an index page a power cut could ruin. A chip whose first and
  last pages are both erased is empty (the ring starts at page 0 and no page can be
  rewritten while both neighbours of the wrap are erased), so a fresh board boots at
  once. The newest page is read whole: a power cut inside its program tore it, and it
  becomes the ring's head. A ride whose last page lacks the "last" flag was cut (power
  loss, watchdog reset). An erase note, a page of its own in the ring, is applied by the
  scan to the rides before it.

The recorder (``firmware.logger``) writes through it; the LOG_* service
(``firmware.log_service``) and ``mrs logs`` offline (``tools.logs.rides``) read it.
"""
import hal
from protocol import commands as C
from protocol import ridelog
from protocol.ridelog import PAGE_SIZE, Info, PageError

RING = hal.DF_PAGES             # pages of the log area (0 .. RING − 1)
READY = 0x80
SCAN_PER_PASS = 8
READ_CHUNK = 192                # bytes per pass out of the chip for the scan, LOG_READ and LOG_CHECK
NOTE = -1                       # owner of a page holding an erase note
BUSY_PASSES = 1000              # a chip busy longer than this many passes is broken


class Ride:
    __slots__ = ("number", "pages", "complete", "ending", "overwritten", "start_tick", "rate_hz")

    def __init__(self, number, start_tick=0, rate_hz=0):
        self.number, self.start_tick, self.rate_hz = number, start_tick, rate_hz
        self.pages = []                 # physical pages, in sequence order, programmed
        self.complete = False
        self.ending = False             # stopped, its last page not yet on the chip
        self.overwritten = False

    @property
    def length(self):
        return len(self.pages) * PAGE_SIZE


def flags(ride, recording=None):
    """LOG_LIST's flags of a ride (``recording``: the ride being recorded, if any)."""
    if ride is recording or (ride.ending and not ride.complete):
        return C.LOG_OVERWRITTEN if ride.overwritten else 0
    return ((C.LOG_COMPLETE if ride.complete else C.LOG_CUT)
            | (C.LOG_OVERWRITTEN if ride.overwritten else 0))


class Ring:
    def __init__(self, dataflash):
        self.df = dataflash
        self.size = size = RING
        self.rides = {}                 # ride number → Ride, oldest first
        self.owner = [0] * size         # physical page → ride number, NOTE or 0
        self.corrupt_pages = []         # pages whose scan header failed its CRC
        self.failed = None              # why the chip cannot log, once the scan found out
        self.ready = False              # the directory is built
        self.seq = self.head = self.last_number = 0
        self._scan = self._scanning()

    def poll(self):
        """One slice of the boot scan; True once the directory is built (or the chip
        found unusable: ``failed`` says why)."""
        if self._scan is not None:
            try:
                next(self._scan)
                return False
            except StopIteration:
                self._scan = None
                self.ready = True
        return True

    # --- writing ---------------------------------------------------------------------------
    def take(self):
        """The ring's head for the next page (written with ``seq`` as it was)."""
        page = self.head
        self.head = (page + 1) % self.size
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        return page

    def overwrite(self, page, recording):
        """The page is about to be erased: whatever owned it loses it (a ride left with no
        page leaves the directory, unless it is ``recording``)."""
        number = self.owner[page]
        self.owner[page] = 0
        ride = self.rides.get(number) if number > 0 else None
        if ride is None:
            return
        ride.pages.remove(page)
        ride.overwritten = True
        if not ride.pages and ride is not recording:
            del self.rides[number]

    def landed(self, page, ride, last):
        """The page is on the chip: it joins its ride (or is an erase note)."""
        if ride is NOTE:
            self.owner[page] = NOTE
        elif ride.number in self.rides:
            ride.pages.append(page)
            self.owner[page] = ride.number
            ride.complete = last

    def forget(self, numbers):
        """The rides leave the directory (an erase note for them is on its way)."""
        for n in numbers:
            for p in self.rides.pop(n).pages:
                self.owner[p] = 0

    def next_number(self):
        n = self.last_number % 0xFFFE + 1           # 1 … 65534; 0xFFFF means "all"
        self.last_number = n
        return n

    def owns(self, page, number):
        """Whether ride ``number`` still holds the page (the ring may have taken it)."""
        return self.owner[page] == number

    # --- the boot scan ---------------------------------------------------------------------
    def _chip_problem(self):
        if bytes(self.df.ident()) != hal.DF_ID:
            return "no AT45DB642D answers"
        if self.df.status() & 0x01:
            return "the DataFlash is in power-of-two page mode (the log needs 1056-byte pages)"
        return None

    def _until_ready(self, passes=BUSY_PASSES):
        """Yield until the chip is ready (it may still be programming a page the CPU
        ordered before a watchdog reset); False if it never is."""
        for _ in range(passes):
            if self.df.status() & READY:
                return True
            yield
        return False

    def _scanning(self):
        """The directory from the pages, as a costatement: a slice per pass. Every scan
        header, then the newest page whole (a power cut inside its program tore it: it
        is left out and becomes the ring's head), then the first page of each ride for
        its start and rate."""
        size, found = self.size, []
        if not (yield from self._until_ready()):
            self.failed = "the DataFlash stays busy"
            return
        self.failed = self._chip_problem()
        if self.failed is not None:
            return
        if self._scan_head(0) or self._scan_head(size - 1) or self.corrupt_pages:
            self.corrupt_pages.clear()
            for first in range(0, size, SCAN_PER_PASS):
                for page in range(first, min(size, first + SCAN_PER_PASS)):
                    head = self._scan_head(page)
                    if head is not None:
                        found.append((head.seq, page, head))
                yield
            found.sort(key=lambda item: item[0])
        if found:
            page = found[-1][1]
            data = bytearray()
            for byte in range(0, PAGE_SIZE, READ_CHUNK):
                data += self.df.read_page(page, byte, min(READ_CHUNK, PAGE_SIZE - byte))
                yield
            if not ridelog.intact(data):
                found.pop()
        self._build(found)
        self.corrupt_pages = [p for p in self.corrupt_pages if p != self.head]
        rides = list(self.rides.values())
        for first in range(0, len(rides), SCAN_PER_PASS):
            for ride in rides[first:first + SCAN_PER_PASS]:
                info = Info.unpack(self.df.read_page(ride.pages[0], ridelog.SCAN.size, ridelog.INFO.size))
                ride.start_tick, ride.rate_hz = info.start_tick, info.rate_hz
            yield

    def _scan_head(self, page):
        """A page's scan header (None when erased or corrupt: corrupt ones are noted)."""
        try:
            return ridelog.parse_scan(self.df.read_page(page, 0, ridelog.SCAN.size))
        except PageError:
            self.corrupt_pages.append(page)
            return None

    def _build(self, found):
        """The directory from the pages found, in sequence order: rides, erase notes
        applied, the ring's head after the newest page."""
        rides, last_number = {}, 0
        for _, page, head in found:
            if head.kind == ridelog.KIND_ERASE:
                gone = [n for n in rides if n != head.first_tick] if head.ride == ridelog.ALL \
                    else [head.ride]
                for n in gone:
                    for p in rides.pop(n, Ride(n)).pages:
                        self.owner[p] = 0
                self.owner[page] = NOTE
                last_number = max(last_number, head.index)
                continue
            ride = rides.get(head.ride)
            if ride is None:
                ride = rides[head.ride] = Ride(head.ride)
                ride.overwritten = head.index != 0
            ride.pages.append(page)
            ride.complete = bool(head.flags & ridelog.LAST)
            self.owner[page] = head.ride
            last_number = max(last_number, head.ride)
        self.rides = rides
        self.last_number = last_number
        if found:
            seq, page, _ = found[-1]
            self.seq, self.head = (seq + 1) & 0xFFFFFFFF, (page + 1) % self.size
        else:
            self.seq, self.head = 0, 0
