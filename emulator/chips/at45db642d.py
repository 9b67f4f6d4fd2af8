"""Atmel AT45DB642D: 64-Mbit DataFlash, SPI, two SRAM buffers in front of 8192 pages.

Datasheet facts modelled (docs/board.md, Atmel 3542):
- 8192 pages of 1056 bytes (or 1024 after the one-time power-of-two configuration
  3D 2A 80 A6), addressed by 24 bits: page PA12-0 above byte BA10-0 (BA9-0 for 1024);
- two 1056-byte SRAM buffers; reads D2 (page, 4 dummy bytes), E8 (continuous, 4 dummy),
  0B (continuous, 1 dummy), 03 (continuous, none), D4/D6 (buffer, 1 dummy), D1/D3
  (buffer, none); writes 84/87 (buffer); 83/86 buffer → page with built-in erase, 88/89
  without erase, 82/85 program through buffer, 53/55 page → buffer, 60/61 compare,
  58/59 auto page rewrite, 81 page erase, 50 block (8 pages), 7C sector (0a: pages 0-7,
  0b: 8-255, then 256 pages each), C7 94 80 9A chip erase; D7 status, 9F ID 1F 28 00 00;
- programming only clears bits (a page programmed without erase is ANDed with the
  buffer); erased bytes read 0xFF;
- status register: bit7 RDY (1 = ready), bit6 COMP (1 = last compare differed), bits5-2
  density 1111, bit1 PROTECT, bit0 PAGE SIZE (1 = 1024);
- the device is busy for milliseconds after a program or erase (typical times below):
  while busy only the status register and the *other* buffer answer; any other command
  is ignored and SO stays high-impedance (reads 0xFF; ``ignored_busy`` counts them);
- a buffer-to-page program lands over its busy time: a built-in erase clears the page at
  once, then the buffer's bytes are programmed in address order, an eighth of the page
  at a time in proportion to the time passed, brought up to date whenever the chip is
  next clocked. A board that loses
  power meanwhile (dropped without ``close``) leaves the page torn as of then, which is
  how power cuts inside a program are tested; ``flush`` (a clean power-off waits for
  ready) completes it;
- endurance 100 000 cycles per page (``erase_counts``) and the sibling-rewrite rule: every
  page of a sector must be rewritten within 10 000 cumulative page erase/program
  operations of its sector (``rewrite_due`` lists pages past that).

Unknown opcodes and truncated commands are ignored (SO high-impedance, 0xFF). Contents,
wear counters and the page-size configuration are persisted in a folder: ``dataflash.bin``
(the raw pages, as a flash dump) and ``dataflash.wear``; buffers are SRAM and start 0xFF.
The configuration is kept as a mark (``POWER_OF_TWO``) and not as a bit, so that one
flipped bit in the file cannot reconfigure the chip: a word that is neither 0 nor the
mark is a damaged file, refused.
"""
import mmap
from pathlib import Path

import numpy as np

from emulator import board_files

PAGES = 8192
PHYS_PAGE = 1056
ID = bytes((0x1F, 0x28, 0x00, 0x00))
DENSITY_BITS = 0b1111 << 2
ENDURANCE = 100_000
SIBLING_LIMIT = 10_000

# typical busy times, s (docs/board.md ranges; Atmel 3542 AC characteristics)
T_PROGRAM_ERASE = 0.017
T_PROGRAM = 0.003
T_PAGE_ERASE = 0.015
T_BLOCK_ERASE = 0.045
T_SECTOR_ERASE = 1.6
T_CHIP_ERASE = 40.0
T_TRANSFER = 0.0002

SECTORS = 33   # 0a, 0b, 1..31
LAND_STEPS = 8  # a program lands in eighths of the page
POWER_OF_TWO = 0x32574F50      # "POW2": the wear file's word once configured


def sector_of(page):
    """Sector slot of a page: 0 = sector 0a (pages 0-7), 1 = 0b (8-255), then 2..32."""
    if page < 8:
        return 0
    if page < 256:
        return 1
    return page // 256 + 1


_SECTOR_OF = np.array([sector_of(p) for p in range(PAGES)])


def sector_pages(slot):
    if slot == 0:
        return range(0, 8)
    if slot == 1:
        return range(8, 256)
    return range((slot - 1) * 256, slot * 256)


class AT45DB642D:
    def __init__(self, folder):
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        data = folder / "dataflash.bin"
        wear = folder / "dataflash.wear"
        size = PAGES * PHYS_PAGE
        board_files.ensure(data, size)
        # wear file: erase count and sibling mark per page, operations per sector, config
        wear_words = 2 * PAGES + SECTORS + 1
        board_files.ensure(wear, 4 * wear_words, fill=b"\x00")
        with open(data, "r+b") as fh:
            self._map = mmap.mmap(fh.fileno(), size)
        self._mem = np.frombuffer(self._map, dtype=np.uint8).reshape(PAGES, PHYS_PAGE)
        self._dirty = None              # (first, last) page written since the last flush
        w = np.memmap(wear, dtype="<u4", mode="r+", shape=(wear_words,))
        self._wear = w
        self.erase_counts = w[:PAGES]
        self._marks = w[PAGES:2 * PAGES]
        self._sector_ops = w[2 * PAGES:2 * PAGES + SECTORS]
        self._config = w[2 * PAGES + SECTORS:]
        if self._config[0] not in (0, POWER_OF_TWO):
            raise board_files.BoardFileError(
                f"{wear}: its page-size word is {int(self._config[0]):#010x}, neither 0 nor the "
                "power-of-two mark (a damaged file); left as it is (move it away, or use "
                "another --board-dir)")
        self.buffers = [bytearray(b"\xff" * PHYS_PAGE) for _ in range(2)]
        self.busy_until = 0.0
        self._busy_buffer = None
        self._landing = None            # (page, bytes, from byte, start, end) of a program
        self.comp = 0
        self.protect = 0
        self.ignored_busy = 0
        self.ignored = 0
        self._written = False           # since the last flush: a chip only read syncs nothing

    # --- geometry ----------------------------------------------------------------------
    @property
    def _pow2(self):
        return int(self._config[0] == POWER_OF_TWO)

    @property
    def page_size(self):
        return 1024 if self._pow2 else 1056

    def _split(self, a1, a2, a3):
        addr = (a1 << 16) | (a2 << 8) | a3
        bits = 10 if self._pow2 else 11
        return (addr >> bits) & (PAGES - 1), addr & ((1 << bits) - 1)

    # --- state -------------------------------------------------------------------------
    def busy(self, now):
        return now < self.busy_until

    def status(self, now):
        ready = 0 if self.busy(now) else 0x80
        return ready | (self.comp << 6) | DENSITY_BITS | (self.protect << 1) | self._pow2

    def page(self, page):
        """A page's addressable contents (for tests and tools)."""
        return bytes(self._mem[page, :self.page_size])

    def since_rewrite(self):
        """Per page, the operations its sector saw since the page was last rewritten."""
        return self._sector_ops.astype(np.int64)[_SECTOR_OF] - self._marks.astype(np.int64)

    def rewrite_due(self):
        """Pages past the sibling-rewrite limit of their sector."""
        return np.flatnonzero(self.since_rewrite() > SIBLING_LIMIT).tolist()

    def flush(self):
        """Write what changed back to the files: msync of the pages written only (over
        the whole 8 MB it costs milliseconds), nothing for a session that only read."""
        self._land(float("inf"))
        if self._dirty is not None:
            first, last = self._dirty
            start = first * PHYS_PAGE // mmap.ALLOCATIONGRANULARITY * mmap.ALLOCATIONGRANULARITY
            self._map.flush(start, (last + 1) * PHYS_PAGE - start)
            self._dirty = None
        if self._written:
            self._wear.flush()
            self._written = False

    # --- the SPI transaction -------------------------------------------------------------
    def transaction(self, tx, now):
        """One CS-low period: ``tx`` clocked into SI at time ``now`` (s); returns SO."""
        tx = bytes(tx)
        out = bytearray(b"\xff" * len(tx))
        if not tx:
            return bytes(out)
        if self._landing is not None:
            self._land(now)
        op = tx[0]
        if op == 0xD7:
            out[1:] = bytes([self.status(now)]) * (len(tx) - 1)
            return bytes(out)
        if self.busy(now) and not self._other_buffer(op):
            self.ignored_busy += 1
            return bytes(out)
        handler = _COMMANDS.get(op)
        if handler is None:
            if tx[:4] == b"\x3d\x2a\x80\xa6":
                self._config[0] = POWER_OF_TWO
                self._written = True
            elif tx[:4] == b"\xc7\x94\x80\x9a":
                self._erase(range(PAGES), now, T_CHIP_ERASE)
            else:
                self.ignored += 1
            return bytes(out)
        if handler(self, tx, out, now) is False:
            self.ignored += 1
        return bytes(out)

    def _other_buffer(self, op):
        b = _BUFFER_OPS.get(op)
        return b is not None and self._busy_buffer is not None and b != self._busy_buffer

    def _land(self, now):
        """Program the bytes of the page in flight that are due by ``now``."""
        if self._landing is None:
            return
        page, src, done, start, end = self._landing
        size = len(src)
        due = size if now >= end else int(LAND_STEPS * (now - start) / (end - start)) * size // LAND_STEPS
        if due > done:
            self._mem[page, done:due] &= src[done:due]
        self._landing = None if due >= len(src) else (page, src, max(done, due), start, end)

    def _go_busy(self, now, seconds, buffer=None):
        self.busy_until = now + seconds
        self._busy_buffer = buffer

    def _touch(self, pages, erased):
        self._written = True
        first, last = (pages[0], pages[-1]) if self._dirty is None else self._dirty
        self._dirty = (min(first, pages[0]), max(last, pages[-1]))
        for p in pages:
            s = sector_of(p)
            self._sector_ops[s] += 1
            self._marks[p] = self._sector_ops[s]
            if erased:
                self.erase_counts[p] += 1

    def _erase(self, pages, now, seconds):
        pages = list(pages)
        self._mem[pages[0]:pages[-1] + 1] = 0xFF
        self._touch(pages, erased=True)
        self._go_busy(now, seconds)

    # --- commands: each returns False when the command is incomplete (then ignored) ------
    def _read_page(self, tx, out, now):
        if len(tx) < 8:
            return False
        page, byte = self._split(*tx[1:4])
        size = self.page_size
        data = self._mem[page, :size]
        n = len(tx) - 8
        if byte + n <= size:                    # no wrap at the page's end
            out[8:] = data[byte:byte + n].tobytes()
            return
        idx = (byte + np.arange(n)) % size
        out[8:] = data[idx].tobytes()

    def _page_erase(self, tx, out, now):
        if len(tx) < 4:
            return False
        page, _ = self._split(*tx[1:4])
        self._erase([page], now, T_PAGE_ERASE)

    def _block_erase(self, tx, out, now):
        if len(tx) < 4:
            return False
        page, _ = self._split(*tx[1:4])
        first = page & ~7
        self._erase(range(first, first + 8), now, T_BLOCK_ERASE)

    def _sector_erase(self, tx, out, now):
        if len(tx) < 4:
            return False
        page, _ = self._split(*tx[1:4])
        self._erase(sector_pages(sector_of(page)), now, T_SECTOR_ERASE)

    def _ident(self, tx, out, now):
        for k in range(1, len(tx)):
            out[k] = ID[k - 1] if k - 1 < len(ID) else 0x00


# --- command factories: each makes the handler of one opcode (one buffer, one variant) ---

def _continuous(dummies):
    def read(self, tx, out, now):
        head = 4 + dummies
        if len(tx) < head:
            return False
        page, byte = self._split(*tx[1:4])
        size = self.page_size
        flat = self._mem[:, :size].reshape(-1) if size == PHYS_PAGE else None
        start = page * size + byte
        n = len(tx) - head
        idx = (start + np.arange(n)) % (PAGES * size)
        if flat is not None:
            out[head:] = flat[idx].tobytes()
        else:
            out[head:] = self._mem[idx // size, idx % size].tobytes()

    return read


def _buffer_read(buffer, dummies):
    def read(self, tx, out, now):
        head = 4 + dummies
        if len(tx) < head:
            return False
        _, byte = self._split(*tx[1:4])
        size = self.page_size
        buf = self.buffers[buffer]
        for k in range(len(tx) - head):
            out[head + k] = buf[(byte + k) % size]

    return read


def _buffer_write(buffer):
    def write(self, tx, out, now):
        if len(tx) < 4:
            return False
        _, byte = self._split(*tx[1:4])
        size = self.page_size
        buf = self.buffers[buffer]
        data = tx[4:]
        if byte + len(data) <= size:            # the usual write: no wrap at the buffer's end
            buf[byte:byte + len(data)] = data
            return
        for k, b in enumerate(data):
            buf[(byte + k) % size] = b

    return write


def _program(buffer, erase):
    def program(self, tx, out, now):
        if len(tx) < 4:
            return False
        page, _ = self._split(*tx[1:4])
        size = self.page_size
        src = np.frombuffer(bytes(self.buffers[buffer][:size]), dtype=np.uint8)
        if erase:
            self._mem[page, :size] = 0xFF
        seconds = T_PROGRAM_ERASE if erase else T_PROGRAM
        self._landing = (page, src, 0, now, now + seconds)
        self._touch([page], erased=erase)
        self._go_busy(now, seconds, buffer)

    return program


def _through_buffer(buffer):
    write, erase_program = _buffer_write(buffer), _program(buffer, True)

    def program(self, tx, out, now):
        if len(tx) < 4:
            return False
        write(self, tx, out, now)
        erase_program(self, tx, out, now)

    return program


def _to_buffer(buffer, compare=False, rewrite=False):
    erase_program = _program(buffer, True)

    def transfer(self, tx, out, now):
        if len(tx) < 4:
            return False
        page, _ = self._split(*tx[1:4])
        size = self.page_size
        data = bytes(self._mem[page, :size])
        if compare:
            self.comp = int(data != bytes(self.buffers[buffer][:size]))
            self._go_busy(now, T_TRANSFER, buffer)
        elif rewrite:
            self.buffers[buffer][:size] = data
            erase_program(self, tx, out, now)
        else:
            self.buffers[buffer][:size] = data
            self._go_busy(now, T_TRANSFER, buffer)

    return transfer


_C = AT45DB642D
_COMMANDS = {
    0xD2: _C._read_page,
    0xE8: _continuous(4), 0x0B: _continuous(1), 0x03: _continuous(0),
    0xD4: _buffer_read(0, 1), 0xD6: _buffer_read(1, 1),
    0xD1: _buffer_read(0, 0), 0xD3: _buffer_read(1, 0),
    0x84: _buffer_write(0), 0x87: _buffer_write(1),
    0x83: _program(0, True), 0x86: _program(1, True),
    0x88: _program(0, False), 0x89: _program(1, False),
    0x82: _through_buffer(0), 0x85: _through_buffer(1),
    0x53: _to_buffer(0), 0x55: _to_buffer(1),
    0x60: _to_buffer(0, compare=True), 0x61: _to_buffer(1, compare=True),
    0x58: _to_buffer(0, rewrite=True), 0x59: _to_buffer(1, rewrite=True),
    0x81: _C._page_erase, 0x50: _C._block_erase, 0x7C: _C._sector_erase,
    0x9F: _C._ident,
}
_BUFFER_OPS = {0xD4: 0, 0xD1: 0, 0x84: 0, 0xD6: 1, 0xD3: 1, 0x87: 1}
