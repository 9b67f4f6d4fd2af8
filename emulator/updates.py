"""The bootloader's update service: ``hal.Image``'s images, upload, write, finish, select
and erase over the two slots (docs/image.md), by the rules BL_* deploys follow.

One ``Updates`` serves the bootloader's own SMP server (nothing running) and one serves
the application it started (``running``: the slot it runs from). An upload goes to the
free slot: the one not running — in the bootloader, the one the next reset would not
boot. It never touches the running image, nor the only bootable one; and while the
running image is on test — or, in the bootloader, the next reset starts one on test — it
is refused (the other slot holds what a revert comes back to).

Resumption: ``upload`` writes the upload record (its file's SHA-256 and size) into the
slot's trailer once the trailer is erased, and ``write`` sets a sector's done flag once
it is programmed whole. An upload of the same image goes on from the first sector not
done, after erasing those after it that hold anything (a cut may have left a sector
half programmed); a slot already holding the whole image is not written at all.
"""
import hashlib

import hal
from emulator import slots
from emulator.chips.sst39sf040 import SECTOR
from protocol import commands as C
from protocol import mcuboot
from protocol.commands import Status

PROGRAM_SLICE = 71              # bytes programmed per pass: 71 × 14 µs, just under a 1 ms tick
APP_SLICE = 48                  # … beside a running application: 0.67 ms, what its passes leave (56 makes ticks late)
BACKLOG = 2048                  # bytes taken but not programmed before an upload's answer waits
REFUSED_KIND = {C.REFUSED_KEY: "key", C.REFUSED_SIGNATURE: "signature", C.REFUSED_DOWNGRADE: "downgrade"}


def on_test(slot):
    """The slot's image was activated on test, started and not confirmed."""
    t = slot.trailer()
    return t.activated and t.tried and not t.permanent


class Upload:
    def __init__(self, slot, size, sha, written):
        self.slot, self.size, self.sha, self.written = slot, size, sha, written
        self.queue = bytearray()        # taken, not yet programmed (``pump`` programs it)

    @property
    def taken(self):
        """The offset the next chunk is expected at."""
        return self.written + len(self.queue)


class Updates:
    def __init__(self, bootloader, running=None):
        self.bootloader, self.running_slot = bootloader, running
        self.open = None
        self.slice = PROGRAM_SLICE if running is None else APP_SLICE

    # --- state ---------------------------------------------------------------------------
    def images(self):
        boot = self.bootloader
        choice = boot.choose(write=False)
        next_slot = choice[0] if choice is not None else None
        out = []
        for slot in boot.slots:
            if slot.erased():
                continue
            try:
                image = mcuboot.parse(slot.image_bytes())
            except mcuboot.ImageError:
                continue
            trailer = slot.trailer()
            active = slot is self.running_slot
            if self.running_slot is not None:        # the next reset starts another image
                pending = slot is next_slot and not active
            else:                               # a test activation not yet tried
                pending = slot is next_slot and trailer.activated and not trailer.tried \
                    and not trailer.permanent
            bootable = active or boot.bootable(slot) and boot.slot_state(slot)[0] != C.SLOT_BAD
            out.append(hal.SlotImage(slot.index, image.version, image.sha256, image.size,
                                     bootable=bootable,
                                     pending=pending,
                                     confirmed=trailer.activated and trailer.permanent and not trailer.bad,
                                     active=active, permanent=pending and trailer.permanent))
        return out

    def free_slot(self):
        boot = self.bootloader
        if self.running_slot is not None:
            if on_test(self.running_slot):
                raise hal.Refused("pending", "the running image is on test: confirm it (or reset to "
                                            "revert) before writing over the other slot")
            return boot.slots[1 - self.running_slot.index]
        choice = boot.choose(write=False)
        if choice is not None and choice[1]:
            raise hal.Refused("pending", f"slot {choice[0].name} boots next on test: the other slot is "
                                         "what a revert comes back to")
        return boot.slots[0] if choice is None else boot.slots[1 - choice[0].index]

    def holder(self, sha, size):
        """The slot whose first ``size`` bytes are the file of SHA-256 ``sha``, or None."""
        return next((s.index for s in self.bootloader.slots
                     if hashlib.sha256(s.stored(size)).digest() == sha), None)

    # --- writing -------------------------------------------------------------------------
    def upload(self, size, sha, slot=None):
        """hal.Image.upload (``slot``: the bootloader's BL_BEGIN names its own)."""
        if not 0 < size <= slots.IMAGE_MAX:
            raise hal.Refused("too-large", f"{size} bytes: a slot holds {slots.IMAGE_MAX}")
        slot = slot if slot is not None else self.free_slot()
        self.open = None
        sha = sha if sha is not None and len(sha) == 32 else None   # mcumgr's shorter tags name no file
        kept = 0
        if sha is not None and hashlib.sha256(slot.stored(size)).digest() == sha:
            kept = size                                 # the slot holds it already
        elif sha is not None and slot.upload_record() == (sha, size) and not slot.trailer().activated:
            kept = min(slot.done_sectors() * SECTOR, size)
            if kept == size:                            # all of it programmed, yet not this file: anew
                kept = 0
        if 0 < kept < size:
            for address in range(slot.base + kept, slot.base + size, SECTOR):
                if not slot.blank(address):
                    slot.erase(address)
                    yield
        elif kept == 0:
            for address in slot.sectors(size):
                slot.erase(address)
                if address == slot.trailer_at and sha is not None:
                    slot.record_upload(sha, size)
                yield
        self.open = Upload(slot, size, sha, kept)
        return kept

    def program(self, data):
        """Program ``data`` where the open upload stands, in one go (the caller slices),
        setting the done flag of each sector it completes."""
        u = self.open
        u.slot.program(u.written, data)
        before = u.written // SECTOR
        u.written += len(data)
        after = u.written // SECTOR if u.written < u.size else (u.size + SECTOR - 1) // SECTOR
        for index in range(before, after):
            u.slot.sector_done(index)

    def write(self, offset, data):
        """hal.Image.write: returns the offset the upload stands at after it (a chunk not
        at that offset is not written: the caller is told where to go on). The chunk is
        taken into RAM and programmed by ``pump`` while the next one is on the wire; the
        answer waits only while more than BACKLOG bytes wait for the flash."""
        u = self.open
        if u is None:
            raise hal.Refused("no-upload", "no upload is open: its first chunk (offset 0) opens it")
        if offset != u.taken:
            return u.taken
        if offset + len(data) > u.size:
            raise hal.Refused("overrun", f"{offset + len(data)} bytes is more than the {u.size} announced")
        u.queue += data
        while len(u.queue) > BACKLOG:
            yield
        return u.taken

    def pump(self):
        """hal.Image.pump: one slice of the taken bytes into the flash (each main-loop pass)."""
        u = self.open
        if u is not None and u.queue:
            n = min(self.slice, len(u.queue))
            self.program(bytes(u.queue[:n]))
            del u.queue[:n]

    def finish(self):
        """hal.Image.finish: the stored bytes against the upload's SHA-256, then the
        bootloader's checks (signature by a trusted key, hash, security counter)."""
        u = self.open
        if u is None or u.taken != u.size:
            raise hal.Refused("no-upload", "the upload is not complete")
        while u.queue:
            yield
        yield
        self.open = None
        if u.sha is not None and hashlib.sha256(u.slot.stored(u.size)).digest() != u.sha:
            raise hal.Refused("hash", "the stored bytes do not hash to the upload's SHA-256")
        return self.checked(u.slot)

    def checked(self, slot, allow_downgrade=False):
        """The slot's SlotImage if it passes the bootloader's checks, else Refused."""
        status, why = self.bootloader.check(slot, allow_downgrade)
        if status == Status.VERIFY_FAILED:
            raise hal.Refused("corrupt", f"not a whole image ({why})")
        if status == Status.AUTH_FAILED:
            refused = C.BL_REFUSED.unpack(why)
            kind = REFUSED_KIND[refused["reason"]]
            raise hal.Refused(kind, {
                "key": "no key this board trusts signed it",
                "signature": "its signature does not verify: it changed after signing",
                "downgrade": f"a downgrade: security counter {refused['counter']} is below the "
                             f"confirmed image's {refused['floor']}"}[kind])
        return next(i for i in self.images() if i.slot == slot.index)

    def select(self, sha256, permanent):
        boot = self.bootloader
        found = [i for i in self.images() if i.hash == sha256]
        if not found:
            raise hal.Refused("no-image", "no slot holds an image of that hash")
        slot = boot.slots[found[0].slot]
        if slot is self.running_slot:
            if not permanent:
                raise hal.Refused("active", "that image runs already: it can be confirmed, not tested")
            self.confirm()
            return self.images()
        self.checked(slot)
        boot.activate(slot, permanent)
        return self.images()

    def confirm(self):
        """hal.Image.confirm: the running image marked good."""
        if self.running_slot is None:
            raise hal.Refused("no-image", "nothing runs in the bootloader to confirm: name the image's hash")
        if not self.running_slot.trailer().permanent:
            self.running_slot.mark(slots.PERMANENT)

    def erase(self, index):
        boot = self.bootloader
        if index not in (0, 1):
            raise hal.Refused("slot", f"slot {index}: the board has slots 0 and 1")
        slot = boot.slots[index]
        choice = boot.choose(write=False)
        if slot is self.running_slot or (choice is not None and choice[0] is slot
                                    and not boot.bootable(boot.slots[1 - index])):
            raise hal.Refused("in-use", f"slot {'AB'[index]} holds the running or the only bootable image")
        if choice is not None and choice[1] and choice[0] is not slot or \
                self.running_slot is not None and on_test(self.running_slot):
            raise hal.Refused("in-use", f"slot {'AB'[index]} is what the image on test reverts to")
        self.open = None
        for address in [slot.trailer_at] + [slot.base + i for i in range(0, slots.IMAGE_MAX, SECTOR)]:
            if not slot.blank(address):
                slot.erase(address)
                yield
