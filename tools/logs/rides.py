"""The rides on a board, for ``mrs logs``: over the serial link (LOG_LIST, LOG_READ,
LOG_CHECK, LOG_ERASE on a board in app mode) or offline from a board folder's
``dataflash.bin`` — the raw chip dump a programmer also reads out, whose directory is
rebuilt by the firmware's own boot scan (``firmware.ride_ring``) on a read-only view.

Both give the same entries (ride, length, rate, flags, start tick, duration, and the
setup it started with, from its first page) and the same bytes: a ride's pages in order,
exactly what LOG_READ returns.
"""
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import hal
from firmware import ride_ring
from firmware.params import TABLE
from firmware.ride_ring import Ring
from protocol import commands as C
from protocol import ridelog
from protocol.commands import Cmd, Mode, Status
from protocol.transport import StatusError
from tools.board import modes
from tools.logs import download, ridefile
from tools.errors import UserError

PAGE = ridelog.PAGE_SIZE
DUMP_SIZE = hal.DF_PAGES * PAGE
FLAG_NAMES = ((C.LOG_COMPLETE, "complete"), (C.LOG_CUT, "cut (power loss or reset)"),
              (C.LOG_OVERWRITTEN, "overwritten"))


@dataclass
class Entry:
    ride: int
    length: int
    rate_hz: int
    flags: int
    start_tick: int
    period_ns: int = 0
    duration_s: float = 0.0
    setup: dict = None             # parameter name → value at its start; None: not logged
    first_strategy: int = None     # the strategy of its first record (a log without setup pages)

    @property
    def strategy(self):
        return ridefile.strategy_name(self.setup.get("strategy") if self.setup is not None else self.first_strategy)

    @property
    def flag_text(self):
        names = [name for bit, name in FLAG_NAMES if self.flags & bit]
        if not self.flags & (C.LOG_COMPLETE | C.LOG_CUT):
            names.insert(0, "recording")
        return ", ".join(names)

    @property
    def start_s(self):
        """When the ride started, in s after its boot."""
        return self.start_tick * self.period_ns * 1e-9


def _timing(entry, last_page_head):
    """Fill an entry's period and duration from its last page's first 64 bytes."""
    if len(last_page_head) < ridelog.HEADER:
        return entry
    try:
        head = ridelog.parse_scan(last_page_head)
    except ridelog.PageError:
        return entry
    info = ridelog.Info.unpack(last_page_head[ridelog.SCAN.size:ridelog.HEADER])
    if head is None or not info.decimation:
        return entry
    entry.period_ns = info.period_ns
    entry.duration_s = (head.first_tick + head.records * info.decimation) * info.period_ns * 1e-9
    return entry


def _first_page(entry, data):
    """Fill an entry's setup from its first page (a log without setup pages: the strategy
    of its first record; a first page that does not decode: nothing)."""
    try:
        page = ridelog.decode_page(data)
    except ridelog.PageError:
        return
    if page.setup is not None and page.setup.form == ridelog.SETUP_START:
        entry.setup = ridefile.setup_values(page.setup)
    elif page.records:
        entry.first_strategy = page.records[0][10]


def changed(entries):
    """For each entry, the parameters whose start values differ from the ride listed
    before it with a setup (the first: from the firmware's defaults): name → value."""
    before = {p.name: p.default for p in TABLE}
    out = []
    for e in entries:
        if e.setup is None:
            out.append(None)
            continue
        out.append({n: v for n, v in e.setup.items() if before.get(n) != v})
        before = e.setup
    return out


class DumpFlash:
    """``hal.DataFlash`` over a chip dump, read-only: what the boot scan needs."""

    def __init__(self, path):
        path = Path(path)
        try:
            size = path.stat().st_size
        except OSError as e:
            raise UserError(f"{path}: cannot read ({e.strerror})") from None
        if size != DUMP_SIZE:
            raise UserError(f"{path}: {size} bytes is not an AT45DB642D dump ({DUMP_SIZE} bytes: "
                            f"{hal.DF_PAGES} pages of {PAGE})")
        self.mem = np.memmap(path, dtype=np.uint8, mode="r", shape=(hal.DF_PAGES, PAGE))

    def status(self):
        return 0x80 | 0b1111 << 2           # ready, 64 Mbit, 1056-byte pages

    def ident(self):
        return hal.DF_ID

    def read_page(self, page, offset, length):
        return bytes(self.mem[page, offset:offset + length])

    def _read_only(self, *_, **__):
        raise UserError("a chip dump is read-only: erase rides on the board itself (--port)")

    write_buffer = program = erase_page = _read_only


class DumpRides:
    """The rides of a board folder's ``dataflash.bin``."""

    def __init__(self, folder):
        self.where = Path(folder) / "dataflash.bin"
        flash = DumpFlash(self.where)
        self.ring = Ring(flash)
        while not self.ring.poll():
            pass
        self.flash = flash

    def entries(self):
        out = []
        for ride in self.ring.rides.values():
            e = Entry(ride.number, ride.length, ride.rate_hz, ride_ring.flags(ride), ride.start_tick)
            if ride.pages:
                _timing(e, self.flash.read_page(ride.pages[-1], 0, ridelog.HEADER))
                _first_page(e, self.flash.read_page(ride.pages[0], 0, PAGE))
            out.append(e)
        return out

    def warnings(self):
        """One line per corrupt page: headers the scan could not read, pages of a ride
        whose CRC-32 fails."""
        lines = [f"chip page {p}: corrupt header, in no ride" for p in self.ring.corrupt_pages]
        for ride in self.ring.rides.values():
            for i, p in enumerate(ride.pages):
                if not ridelog.intact(self.flash.read_page(p, 0, PAGE)):
                    lines.append(f"ride {ride.number}: page {i} of {len(ride.pages)} (chip page {p}) corrupt")
        return lines

    def data(self, number):
        return b"".join(self.flash.read_page(p, 0, PAGE) for p in self.ring.rides[number].pages)


class BoardRides:
    """The rides of a board in app mode behind a ``protocol.transport.Client``."""

    def __init__(self, client):
        self.client = client
        self.where = client.url
        modes.require(client, Mode.APP, "ride logs are served in app mode: mrs emulator --mode app")

    def entries(self):
        out, first, total = [], 0, None
        while total is None or first < total:
            reply = C.LOG_LISTED.unpack(self.call(Cmd.LOG_LIST, C.LOG_LIST.pack(first=first)))
            total, raw = reply["total"], reply["entries"]
            if reply["n"] == 0:
                break
            size = C.LOG_ENTRY.size
            out += [Entry(**C.LOG_ENTRY.unpack(raw[i:i + size])) for i in range(0, len(raw), size)]
            first += reply["n"]
        heads = self.client.pipeline(
            (Cmd.LOG_READ, C.LOG_READ.pack(ride=e.ride, offset=e.length - PAGE, length=ridelog.HEADER))
            for e in out if e.length)
        with_pages = [e for e in out if e.length]
        for e, payload in zip(with_pages, heads):
            _timing(e, C.LOG_DATA.unpack(payload)["data"])
        for e in with_pages:                    # the first page whole: the setup it started with
            first = bytearray()
            download.read(self.client, e.ride, 0, PAGE, first.extend)
            _first_page(e, first)
        return out

    def warnings(self):
        return []

    def check(self, ride):
        """(length, CRC-32) of the ride, or None while the board is still working it out."""
        try:
            reply = C.LOG_CHECKED.unpack(self.call(Cmd.LOG_CHECK, C.LOG_RIDE.pack(ride=ride)))
        except StatusError as e:
            if e.status == Status.BUSY:
                return None
            raise
        return reply["length"], reply["crc32"]

    def erase(self, ride):
        self.call(Cmd.LOG_ERASE, C.LOG_RIDE.pack(ride=ride))

    def call(self, cmd, payload=b""):
        try:
            return modes.call(self.client, cmd, payload, "ride logger")
        except StatusError as e:
            if e.status == Status.IO_ERROR:
                raise UserError(f"{self.where}: the board's DataFlash does not answer") from None
            raise


def pick(entries, wanted, all_rides, where):
    """The entries asked for (every one with ``all_rides``); one line for an unknown ride."""
    by_number = {e.ride: e for e in entries}
    if all_rides:
        return entries
    if not wanted:
        raise UserError("name the rides (ride numbers) or give --all")
    missing = [n for n in wanted if n not in by_number]
    if missing:
        have = ", ".join(map(str, by_number)) or "none"
        raise UserError(f"ride {missing[0]} is not on {where} (rides: {have})")
    return [by_number[n] for n in wanted]

