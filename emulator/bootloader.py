"""The emulated board's bootloader (mode 0, docs/protocol.md §7): MCUboot's A/B scheme with
test boot and revert, on the RCM3000's program flash (``emulator.slots``).

At every reset (``rom(keys)`` is the board's entry point) it either stays — RESET
target 1 asked for it, or no slot holds a bootable image — and serves BL_* on the
UART, or boots a slot:

- the activated slots, highest activation order first, not marked bad: the image's
  header, SHA-256 and signature (by a trusted key) are checked, else the slot is passed
  over (not marked: a board started without a key it trusted before is not to lose
  the image); a confirmed one boots; a test one boots once (``tried`` is set first); a test
  one already tried and not confirmed is reverted (marked bad) and the next is taken;
- with no activated slot left (a cut while a trailer was being rewritten), a slot with a
  good image boots, the highest version first — not one below a confirmed image's
  security counter, nor one a reset would revert.

The image's firmware runs from its own modules (``emulator.image_modules``); its
``hal.Image`` (``board.image``) confirms it and sets what the next reset starts. An
image is started with the watchdog running (2 s), so a firmware that dies before it
sets up its own is reset all the same — and a test image reverted.

The service: BL_STATUS; BL_BEGIN erases the slot (its trailer, then the image's sectors,
one per pass) — or, named by the file's SHA-256, goes on from what the slot kept of a cut
transfer of that image (``emulator.updates``) — and refuses the slot the board boots from
while the other holds no good image; BL_ERASE empties a slot; BL_DATA takes the stream
in order (chunks that arrive ahead of a lost one wait, up to EARLY_MAX), inflates it when
compressed and queues it for the update service, whose pump programs it a slice a
main-loop pass, holding its answer while PROGRAM_BACKLOG bytes wait (the host's window
slows down); BL_END waits for the last byte, reads the image back and checks it — VERIFY_FAILED
(size, stream, header, hash) or AUTH_FAILED (signature, or a security counter lower
than a confirmed image's unless BL_BEGIN allowed it) — and answers the stored bytes'
SHA-256; BL_ACTIVATE checks again and writes the trailer. RESET target 0 resets once the
response has left the UART. SMP (mcumgr, docs/protocol.md §8) is answered on the same
line, its image group onto the same slots and rules.
"""
import hashlib
import zlib

import hal
from emulator import image_modules, slots
from emulator.updates import Updates
from emulator.chips.sst39sf040 import SST39SF040
from protocol import commands as C
from protocol import mcuboot
from protocol.commands import Cmd, Mode, Status
from protocol.device import Port
from protocol import smp_os
from protocol.smp_image import ImageGroup
from protocol.smp_server import SmpServer

VERSION = (1, 0, 0)
NAME = "MTB MRS boot"
EARLY_MAX = 32                  # stream chunks held while an earlier one is missing (2 windows)
PROGRAM_BACKLOG = 8192          # inflated bytes waiting for the flash before BL_DATA waits
BOOT_WATCHDOG = 3               # index of hal.WATCHDOG_TIMEOUTS_S: 2 s
STAY = 1                        # board.boot_target: the next reset stays in the bootloader


def flash_of(board):
    """The board's program flash (``flash.bin`` in its folder), opened once."""
    if board.program_flash is None:
        board.program_flash = SST39SF040(board.folder / "flash.bin")
    return board.program_flash


def rom(trusted_keys):
    """The board's entry point: the bootloader, trusting ``trusted_keys``
    (Ed25519PublicKey)."""
    def power_on(board):
        return Bootloader(board, trusted_keys).start()
    return power_on


def unsigned_reason(image, trusted_keys):
    """Why no key in ``trusted_keys`` verifies the image's signature: BL_REFUSED's
    REFUSED_SIGNATURE when it names one of them (the image changed after signing), else
    REFUSED_KEY."""
    named = image.key_hash and any(mcuboot.key_hash(k) == image.key_hash for k in trusted_keys)
    return C.REFUSED_SIGNATURE if named else C.REFUSED_KEY


def untrusted(board, trusted_keys):
    """(slot index, key hash, reason) of each slot whose image parses but that no key in
    ``trusted_keys`` verifies: what a board started without its owner's keys cannot boot."""
    out = []
    for i in range(2):
        slot = slots.Slot(flash_of(board), i, busy=lambda seconds: None)
        try:
            image = mcuboot.parse(slot.image_bytes())
        except mcuboot.ImageError:
            continue
        if mcuboot.signed_by(image, trusted_keys) is None:
            out.append((i, image.key_hash, unsigned_reason(image, trusted_keys)))
    return out


def factory_program(board, image):
    """A new board as it leaves the factory: ``image`` in slot A, confirmed (by the
    factory's programmer: no board time passes)."""
    slot = slots.Slot(flash_of(board), 0, busy=lambda seconds: None)
    for address in slot.sectors(len(image)):
        slot.erase(address)
    slot.program(0, image)
    slot.activate(order=1, permanent=True)


class _Transfer:
    def __init__(self, slot, size, compressed, allow_downgrade, start, upload):
        self.slot, self.size, self.allow_downgrade = slot, size, allow_downgrade
        self.upload = upload            # the update service's upload: its queue, programmed by its pump
        self.inflater = zlib.decompressobj() if compressed else None
        self.next_offset = 0            # stream bytes taken so far
        self.early = {}                 # offset → chunk that arrived ahead
        self.error = None

    @property
    def queue(self):
        """Image bytes waiting for the flash (the update service programs them)."""
        return self.upload.queue

    @property
    def written(self):
        """Image bytes programmed (from a resumed transfer's start)."""
        return self.upload.written

    def take(self, data):
        if self.error is not None:
            return
        self.next_offset += len(data)
        try:
            out = self.inflater.decompress(data) if self.inflater is not None else data
        except zlib.error as e:
            self.error = f"not a zlib stream ({e})"
            return
        if self.written + len(self.queue) + len(out) > self.size:
            self.error = "more image bytes than BL_BEGIN announced"
            return
        self.queue.extend(out)

    def take_early(self):
        """Chunks that waited for the one just taken, as far as they now join on."""
        while True:
            joining = [o for o in self.early if o <= self.next_offset]
            if not joining:
                return
            offset = min(joining)
            data = self.early.pop(offset)
            if offset + len(data) > self.next_offset:
                self.take(data[self.next_offset - offset:])

    def ended(self):
        """Why the stream is not a whole image of ``size`` bytes, or None."""
        if self.error is not None:
            return self.error
        if self.inflater is not None and not self.inflater.eof and self.next_offset:
            return "the zlib stream is not complete"        # (none at all: a resume with nothing left)
        if self.written != self.size:
            return f"{self.written} of {self.size} bytes arrived"
        return None


class _Running(Updates):
    """``hal.Image`` of the image the bootloader started: its update services are the
    bootloader's (``Updates``), for the slot it runs from."""

    def __init__(self, board, slot, testing, bootloader):
        super().__init__(bootloader, running=slot)
        self._board, self._slot, self._testing = board, slot, testing
        self._bootloader = bootloader

    def running(self):
        return self._slot.index, self._bootloader.slot_entries()

    def testing(self):
        return self._testing

    def confirm(self):
        super().confirm()
        self._testing = False

    def next_boot(self, target):
        self._board.boot_target = STAY if target == C.RESET_BOOTLOADER else 0
        return True


class Bootloader:
    def __init__(self, board, trusted_keys):
        self.board = board
        self.keys = list(trusted_keys)
        flash = flash_of(board)
        self.slots = [slots.Slot(flash, i, board.bus_time) for i in range(2)]
        self.updates = Updates(self)
        self.transfer = None
        self.downgrade_allowed = None   # the slot whose BL_BEGIN allowed a lower security counter
        self.port = None
        self.leaving = False

    # --- booting -------------------------------------------------------------------------
    def start(self):
        board = self.board
        if board.boot_target == STAY:
            board.boot_target = 0
            return self.serve()
        while True:
            choice = self.choose(write=True)
            if choice is None:
                return self.serve()
            slot, testing, image = choice
            try:
                main = image_modules.entry(image.payload, image.sha256)
            except image_modules.ImageImportError:
                slot.mark(slots.BAD)
                continue
            board.image = _Running(board, slot, testing, self)
            board.watchdog.start(BOOT_WATCHDOG)
            try:
                return main(board)
            except Exception:  # noqa: BLE001 — a firmware that dies at boot hangs; the watchdog resets it
                return None

    def check(self, slot, allow_downgrade=True):
        """(OK, image) when the slot holds a whole image signed by a trusted key (and, unless
        ``allow_downgrade``, not below a confirmed image's security counter), else
        (VERIFY_FAILED, why) or (AUTH_FAILED, its BL_REFUSED payload: which rule)."""
        try:
            image = mcuboot.parse(slot.image_bytes())
        except mcuboot.ImageError as e:
            return Status.VERIFY_FAILED, str(e)
        if mcuboot.signed_by(image, self.keys) is None:
            return Status.AUTH_FAILED, C.BL_REFUSED.pack(reason=unsigned_reason(image, self.keys),
                                                         counter=image.security_counter, floor=0)
        if not allow_downgrade:
            floor = self.confirmed_counter(other_than=slot)
            if image.security_counter < floor:
                return Status.AUTH_FAILED, C.BL_REFUSED.pack(reason=C.REFUSED_DOWNGRADE,
                                                             counter=image.security_counter, floor=floor)
        return Status.OK, image

    def confirmed_counter(self, other_than):
        counters = [0]
        for slot in self.slots:
            t = slot.trailer()
            if slot is other_than or not (t.activated and t.permanent) or t.bad:
                continue
            try:
                counters.append(mcuboot.parse(slot.image_bytes()).security_counter)
            except mcuboot.ImageError:
                continue
        return max(counters)

    def choose(self, write):
        """(slot, testing, image) the reset boots, or None; with ``write`` the trailer
        flags are set on the way (tried, bad)."""
        activated = [(s.trailer(), s) for s in self.slots]
        activated = sorted(((t.order, s, t) for t, s in activated if t.activated and not t.bad),
                           key=lambda c: c[0], reverse=True)
        for _, slot, trailer in activated:
            status, image = self.check(slot)
            if status != Status.OK:
                continue                # not marked: a key left out of --trust is not a bad image
            if trailer.permanent:
                return slot, False, image
            if not trailer.tried:
                if write:
                    slot.mark(slots.TRIED)
                return slot, True, image
            if write:                   # a test image that was not confirmed: reverted
                slot.mark(slots.BAD)
        good = []
        for slot in self.slots:
            if not self.bootable(slot):
                continue
            status, image = self.check(slot, allow_downgrade=False)
            if status == Status.OK:
                good.append((image.version, slot.index, slot, image))
        if not good:
            return None
        _, _, slot, image = max(good, key=lambda g: g[:2])
        return slot, False, image

    def bootable(self, slot):
        """A good image that a reset would not revert: not marked bad, not a test image
        that was tried and not confirmed, and it checks."""
        t = slot.trailer()
        if t.bad or (t.activated and t.tried and not t.permanent):
            return False
        return self.check(slot)[0] == Status.OK

    # --- the service ---------------------------------------------------------------------
    def serve(self):
        major, minor, patch = VERSION
        revision = self.board.revision
        info = {"s": "MTB MRS", "n": f"rev{revision}", "r": f"{major}.{minor}.{patch}", "v": "boot",
                "m": "RCM3000", "p": "Rabbit 3000", "i": f"MTB MRS rev {revision}", "o": NAME}
        smp = SmpServer({**smp_os.handlers(info, self._smp_reset), **ImageGroup(self.updates).handlers()},
                        background=[self.updates.pump])
        self.port = Port(self.board.uart, {
            Cmd.INFO: self._info, Cmd.RESET: self._reset, Cmd.BL_STATUS: self._status,
            Cmd.BL_BEGIN: self._begin, Cmd.BL_DATA: self._data, Cmd.BL_END: self._end,
            Cmd.BL_ACTIVATE: self._activate, Cmd.BL_ERASE: self._erase_slot}, smp=smp)
        return self.main_loop

    def _smp_reset(self, boot_mode):
        self.board.boot_target = STAY if boot_mode == 1 else 0
        self.leaving = True
        return True

    def main_loop(self):
        board = self.board
        self.port.poll(int(board.now() * 1000))
        if self.transfer is not None and self.updates.open is not self.transfer.upload:
            self.transfer = None            # an SMP upload or erase took the slots over
        if self.leaving and not self.port.out and not board.uart.tx:
            board.reset()

    def _info(self, payload):
        C.EMPTY.unpack(payload)
        major, minor, patch = VERSION
        return Status.OK, C.INFO.pack(proto=C.PROTO_VERSION, mode=Mode.BOOT, board_id=C.BOARD_ID,
                                      hw_rev=self.board.revision, fw_major=major, fw_minor=minor, fw_patch=patch,
                                      serial=0, df_pages=hal.DF_PAGES, df_page_size=hal.DF_PAGE_SIZE,
                                      max_payload=1024, name=NAME.encode())

    def _reset(self, payload):
        target = C.RESET.unpack(payload)["target"]
        if target == C.RESET_AGENT:
            return Status.NOT_ALLOWED, b""
        if target == C.RESET_BOOT:
            self.leaving = True
        return Status.OK, b""

    def slot_state(self, slot):
        """(BL_STATUS state, image or None)."""
        if slot.erased():
            return C.SLOT_EMPTY, None
        trailer = slot.trailer()
        # an image not activated is judged as BL_ACTIVATE would judge it: one below a
        # confirmed image's security counter, its downgrade not allowed, is refused
        status, image = self.check(slot, allow_downgrade=trailer.activated or self.downgrade_allowed is slot)
        if status != Status.OK:
            try:
                return C.SLOT_BAD, mcuboot.parse(slot.image_bytes())   # whole, but not trusted
            except mcuboot.ImageError:
                return C.SLOT_BAD, None
        if trailer.bad:
            return C.SLOT_BAD, image
        if not trailer.activated:
            return C.SLOT_VALID, image
        return (C.SLOT_CONFIRMED if trailer.permanent else C.SLOT_TEST), image

    def slot_entries(self):
        """Each slot as BL_STATUS gives it: (state, major, minor, patch, size, sha256)."""
        entries = []
        for slot in self.slots:
            state, image = self.slot_state(slot)
            major, minor, patch, _ = image.version if image else (0, 0, 0, 0)
            entries.append((state, major, minor, patch, image.size if image else 0,
                            image.sha256 if image else bytes(32)))
        return entries

    def _status(self, payload):
        C.EMPTY.unpack(payload)
        choice = self.choose(write=False)
        return Status.OK, C.pack_bl_status(choice[0].index if choice is not None else 0xFF,
                                           self.slot_entries())

    def _begin(self, payload):
        req = C.BL_BEGIN.unpack(payload)
        index, size, compression, flags = req["slot"], req["size"], req["compression"], req["flags"]
        if index not in (0, 1) or compression not in (C.COMPRESSION_NONE, C.COMPRESSION_ZLIB) \
                or len(flags) not in (0, 1, 33):
            return Status.BAD_ARGUMENT, b""
        sha = bytes(flags[1:]) or None
        if not 0 < size <= slots.IMAGE_MAX:
            return Status.OUT_OF_RANGE, b""
        slot, other = self.slots[index], self.slots[1 - index]
        choice = self.choose(write=False)
        if choice is not None and choice[0] is slot and not self.bootable(other):
            return Status.NOT_ALLOWED, b""          # the only bootable image: never written
        allow = bool(flags and flags[0] & C.BEGIN_ALLOW_DOWNGRADE)
        self.transfer = None
        self.downgrade_allowed = None
        held = self.updates.holder(sha, size) if sha is not None else None
        if held is not None and held != index:      # the other slot has this very file: not opened
            return Status.OK, C.BL_BEGUN.pack(start=0, held=held)
        return self._opened(slot, size, sha, compression == C.COMPRESSION_ZLIB, allow)

    def _opened(self, slot, size, sha, compressed, allow):
        start = yield from self.updates.upload(size, sha, slot)
        self.transfer = _Transfer(slot, size, compressed, allow, start, self.updates.open)
        held = slot.index if start == size else C.HELD_NONE
        return Status.OK, C.BL_BEGUN.pack(start=start, held=held) if sha is not None else b""

    def _erase_slot(self, payload):
        index = C.BL_ERASE.unpack(payload)["slot"]
        self.transfer = None
        return self._erased(index)

    def _erased(self, index):
        try:
            yield from self.updates.erase(index)
        except hal.Refused as e:
            return (Status.BAD_ARGUMENT if e.kind == "slot" else Status.NOT_ALLOWED), b""
        return Status.OK, b""

    def _data(self, payload):
        req = C.BL_DATA.unpack(payload)
        t = self.transfer
        if t is None:
            return Status.NOT_ALLOWED, b""
        offset, data = req["offset"], req["data"]
        if offset > t.next_offset:
            if offset not in t.early:
                if len(t.early) >= EARLY_MAX:
                    return Status.BUSY, b""
                t.early[offset] = data
            return Status.OK, b""
        if offset + len(data) > t.next_offset:
            t.take(data[t.next_offset - offset:])
            t.take_early()
        return self._drained(t)

    def _drained(self, t):
        """OK once the flash has caught up to PROGRAM_BACKLOG (a generator: it holds the
        answer, and with it the requests behind it)."""
        while len(t.queue) > PROGRAM_BACKLOG:
            yield
        return Status.OK, b""

    def _end(self, payload):
        C.EMPTY.unpack(payload)
        t = self.transfer
        if t is None:
            return Status.NOT_ALLOWED, b""
        return self._ended(t)

    def _ended(self, t):
        while t.queue and t.error is None:
            yield
        self.transfer = None
        if t.ended() is not None:
            return Status.VERIFY_FAILED, b""
        status, why = self.check(t.slot, t.allow_downgrade)
        if status == Status.AUTH_FAILED:
            return status, why
        if status != Status.OK:
            return status, b""
        if t.allow_downgrade:
            self.downgrade_allowed = t.slot
        return Status.OK, C.BL_ENDED.pack(sha256=hashlib.sha256(t.slot.stored(t.size)).digest())

    def _activate(self, payload):
        req = C.BL_ACTIVATE.unpack(payload)
        index, mode = req["slot"], req["mode"]
        if index not in (0, 1) or mode not in (C.ACTIVATE_TEST, C.ACTIVATE_PERMANENT):
            return Status.BAD_ARGUMENT, b""
        slot = self.slots[index]
        status, why = self.check(slot, allow_downgrade=self.downgrade_allowed is slot)
        if status == Status.AUTH_FAILED:
            return status, why
        if status != Status.OK:
            return status, b""
        self.activate(slot, permanent=mode == C.ACTIVATE_PERMANENT)
        return Status.OK, b""

    def activate(self, slot, permanent):
        """The next reset boots ``slot``: its trailer (afresh) above every other's order."""
        trailer = slot.trailer()
        if trailer != slots.Trailer(slots.UNSET_ORDER, False, False, False, False):
            slot.erase(slot.trailer_at)
        orders = [s.trailer().order for s in self.slots if s.trailer().activated]
        slot.activate(order=max(orders, default=0) + 1, permanent=permanent)
