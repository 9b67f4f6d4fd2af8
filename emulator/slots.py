"""The two image slots in the RCM3000's program flash and their trailers (docs/image.md).

    0x00000 - 0x0FFFF   the bootloader (64 KB; the emulated bootloader is Python, the
                        region stays erased)
    0x10000 - 0x47FFF   slot A (224 KB): the image from its start, the trailer in the
                        slot's last 4 KB sector
    0x48000 - 0x7FFFF   slot B (224 KB), the same

The trailer is MCUboot's idea (bootutil's image trailer) in the flash's own terms: flags
that go from 0xFF to 0x01 by programming one byte, so a power cut leaves each of them
set or not, never torn, and nothing is erased but by a new transfer:

    +0   order u32    activation order: the bootloader boots the highest activated slot
    +4   magic[16]    MCUboot's boot magic: the slot is activated (written after order)
    +20  permanent    image_ok: confirmed (BL_ACTIVATE permanent, or CONFIRM)
    +21  tried        copy_done's role here: the bootloader is starting it on test
    +22  bad          reverted, or it failed its checks at boot
    +64  sha[32]      the upload writing the slot: its file's SHA-256 …
    +96  size u32     … and size (programmed once its sectors are erased)
    +128 done[56]     one flag a 4 KB image sector, set once it is programmed whole

The upload record lets an upload cut by a lost link or a power cut go on where the slot's
flash says it stopped: the sectors before the first one not done hold what was sent.
"""
import struct
from dataclasses import dataclass

from emulator.chips.sst39sf040 import SECTOR
from protocol import mcuboot

BOOT_SIZE = 0x10000
SLOT_SIZE = 0x38000
BASES = (BOOT_SIZE, BOOT_SIZE + SLOT_SIZE)
IMAGE_MAX = SLOT_SIZE - SECTOR
NAMES = ("A", "B")
# MCUboot's boot magic (bootutil: BOOT_MAGIC for an 8-byte max alignment)
BOOT_MAGIC = bytes.fromhex("77c295f360d2ef7f3552500f2cb67980")
ORDER, MAGIC, PERMANENT, TRIED, BAD = 0, 4, 20, 21, 22
UPLOAD_SHA, UPLOAD_SIZE, DONE = 64, 96, 128
SET = 0x01
UNSET_ORDER = 0xFFFFFFFF


@dataclass(frozen=True)
class Trailer:
    order: int
    activated: bool
    permanent: bool
    tried: bool
    bad: bool


class Slot:
    """Slot ``index`` (0 = A, 1 = B) of ``flash`` (an SST39SF040); ``busy(seconds)``
    accounts the chip's busy time."""

    def __init__(self, flash, index, busy):
        self.flash, self.index, self.busy = flash, index, busy
        self.base = BASES[index]
        self.trailer_at = self.base + SLOT_SIZE - SECTOR

    @property
    def name(self):
        return NAMES[self.index]

    def trailer(self):
        raw = self.flash.read(self.trailer_at, BAD + 1)
        order = struct.unpack_from("<I", raw, ORDER)[0]
        return Trailer(order=order, activated=raw[MAGIC:MAGIC + 16] == BOOT_MAGIC,
                       permanent=raw[PERMANENT] == SET, tried=raw[TRIED] == SET, bad=raw[BAD] == SET)

    def erased(self):
        """Nothing was ever written at the slot's start (no image header)."""
        return self.flash.read(self.base, 4) == b"\xff" * 4

    def stored(self, size=IMAGE_MAX):
        """The slot's first ``size`` bytes."""
        return self.flash.read(self.base, min(size, IMAGE_MAX))

    def image_bytes(self):
        """The image the slot holds, as long as its header and TLVs say (ImageError when
        there is none or it is cut short)."""
        data = self.stored()
        return data[:mcuboot.length(data)]

    def upload_record(self):
        """(sha, size) of the upload that wrote the slot, or None."""
        raw = self.flash.read(self.trailer_at + UPLOAD_SHA, 36)
        if raw == b"\xff" * 36:
            return None
        return raw[:32], struct.unpack_from("<I", raw, 32)[0]

    def done_sectors(self):
        """How many image sectors from the slot's start were programmed whole."""
        flags = self.flash.read(self.trailer_at + DONE, IMAGE_MAX // SECTOR)
        return next((i for i, f in enumerate(flags) if f != SET), len(flags))

    def blank(self, address):
        return self.flash.read(address, SECTOR) == b"\xff" * SECTOR

    # --- writing -------------------------------------------------------------------------
    def record_upload(self, sha, size):
        self.busy(self.flash.program(self.trailer_at + UPLOAD_SHA, sha + struct.pack("<I", size)))

    def sector_done(self, index):
        self.busy(self.flash.program(self.trailer_at + DONE + index, bytes((SET,))))

    def sectors(self, size):
        """Addresses of the sectors a transfer of ``size`` bytes erases: the trailer's
        first (the slot stops being activated before its image is touched), then the
        image's."""
        return [self.trailer_at] + [self.base + i for i in range(0, size, SECTOR)]

    def erase(self, address):
        self.busy(self.flash.erase_sector(address))

    def program(self, offset, data):
        self.busy(self.flash.program(self.base + offset, data))

    def mark(self, field):
        self.busy(self.flash.program(self.trailer_at + field, bytes((SET,))))

    def activate(self, order, permanent):
        """Order first, then the magic (the commit), then image_ok."""
        self.busy(self.flash.program(self.trailer_at + ORDER, struct.pack("<I", order)))
        self.busy(self.flash.program(self.trailer_at + MAGIC, BOOT_MAGIC))
        if permanent:
            self.mark(PERMANENT)
