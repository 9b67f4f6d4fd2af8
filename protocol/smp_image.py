"""SMP's image management group (group 1) on the board (docs/protocol.md §8.4): state
read and write, upload with resumption, erase — onto ``hal.Image``'s update service, so
an SMP upload is held to the bootloader's rules as a BL_* deploy is.

Slots are the board's own: 0 is A, 1 is B (mcumgr's "slot" field); the board has one
image (mcumgr's "image" 0). A refusal (``hal.Refused``) answers the image group's error
(IMG_MGMT_ERR, which SMP v1 gets translated as Zephyr's img_mgmt_translate_error_code
does, with the reason in ``rsn``). mcumgr's img_mgmt checks no signature (MCUboot does, at boot): the board checks
it at the upload's end and answers a signature that fails — no key it trusts, or one
that does not verify — as an invalid TLV, as it does a hash TLV that does not match:

    not-image   INVALID_IMAGE_HEADER_MAGIC (23)     header      INVALID_IMAGE_HEADER (22)
    length      INVALID_LENGTH (21)                 no-upload   INVALID_OFFSET (20)
    too-large   INVALID_IMAGE_TOO_LARGE (30)        overrun     INVALID_IMAGE_DATA_OVERRUN (31)
    hash        INVALID_HASH (24): the stored bytes against the upload's "sha"
    key, signature, corrupt   INVALID_TLV (5)
    downgrade   CURRENT_VERSION_IS_NEWER (27): below the confirmed image's security counter
    pending     IMAGE_ALREADY_PENDING (28): the running image is on test, or the next
                reset starts one on test (the other slot is what it reverts to)
    no-image    HASH_NOT_FOUND (8)                  active      IMAGE_SETTING_TEST_TO_ACTIVE_DENIED (33)
    slot        INVALID_SLOT (14)
    in-use      MGMT_ERR.EBADSTATE (6): an erase of the running or only bootable image,
                or of what an image on test reverts to
    no-bootloader   MGMT_ERR.ENOTSUP (8)

A chunk at another offset than the one the board stands at is not written, and is
answered with the offset it expects (mcumgr's rule: the client goes on from there).
"""
import struct

import hal
from protocol import smp
from protocol.smp_server import EBADSTATE, EINVAL, ENOTSUP, EUNKNOWN, SmpError

GROUP = 1
STATE, UPLOAD, ERASE = 0, 1, 5
# an MCUboot image's header: its magic, and its size (docs/image.md; protocol.mcuboot parses
# images, with the signature checks the firmware does not carry)
IMAGE_MAGIC, IMAGE_HEADER = 0x96F3B83D, 32
# IMG_MGMT_ERR, and the MGMT_ERR Zephyr's img_mgmt_translate_error_code gives it for v1
GROUP_ERRORS = {"not-image": (23, EUNKNOWN), "header": (22, EINVAL), "length": (21, EINVAL),
                "no-upload": (20, EINVAL), "too-large": (30, EUNKNOWN), "overrun": (31, EUNKNOWN),
                "hash": (24, EINVAL), "key": (5, EUNKNOWN), "signature": (5, EUNKNOWN),
                "corrupt": (5, EUNKNOWN), "downgrade": (27, EBADSTATE), "pending": (28, EBADSTATE),
                "no-image": (8, EUNKNOWN), "active": (33, EUNKNOWN), "slot": (14, EINVAL)}
SMP_ERRORS = {"in-use": EBADSTATE, "no-bootloader": ENOTSUP}


def refusal(kind, why):
    """The SmpError that answers a refusal of this kind."""
    if kind in SMP_ERRORS:
        return SmpError(SMP_ERRORS[kind], rsn=why)
    rc, v1 = GROUP_ERRORS[kind]
    return SmpError(rc, GROUP, v1, why)


def version_text(version):
    major, minor, patch, build = version
    return f"{major}.{minor}.{patch}" + (f".{build}" if build else "")


def state(images):
    """The state read's body."""
    out = []
    for i in images:
        entry = {"image": 0, "slot": i.slot, "version": version_text(i.version), "hash": i.hash}
        entry.update({flag: True for flag in ("bootable", "pending", "confirmed", "active", "permanent")
                      if getattr(i, flag)})
        out.append(entry)
    return {"images": out, "splitStatus": 0}


class ImageGroup:
    """The group's handlers over ``image`` (a ``hal.Image``)."""

    def __init__(self, image):
        self.image = image
        self.size = None                # the open upload's length

    def handlers(self):
        return {(GROUP, STATE, smp.READ): self.state_read, (GROUP, STATE, smp.WRITE): self.state_write,
                (GROUP, UPLOAD, smp.WRITE): self.upload, (GROUP, ERASE, smp.WRITE): self.erase}

    def state_read(self, body):
        return state(self.image.images())

    def state_write(self, body):
        sha, confirm = body.get("hash"), bool(body.get("confirm", False))
        if sha is None:
            if not confirm:
                raise refusal("hash", "a test needs the image's hash")
            refused(self.image.confirm)
        elif not isinstance(sha, bytes) or len(sha) != 32:
            raise refusal("hash", "the hash is the image's SHA-256: 32 bytes")
        else:
            refused(lambda: self.image.select(sha, permanent=confirm))
        return state(self.image.images())

    def upload(self, body):
        off, data = body.get("off"), body.get("data", b"")
        if not isinstance(off, int) or off < 0:
            raise refusal("no-upload", "the chunk has no offset 'off'")
        if not isinstance(data, bytes):
            raise SmpError(EINVAL, rsn="'data' is a byte string")
        if off == 0:
            self._check_first(body, data)
            self.size = None
            size = body["len"]
            start = yield from refused_steps(lambda: self.image.upload(size, body.get("sha")))
            self.size = size
            if start == size:           # the slot holds this image already: checked, not sent
                yield from refused_steps(self.image.finish)
                self.size = None
                return {"off": size}
        if self.size is None:
            raise refusal("no-upload", "no upload is open: its first chunk (offset 0) opens it")
        written = yield from refused_steps(lambda: self.image.write(off, data))
        if written == self.size and off + len(data) == written:
            self.size = None
            yield from refused_steps(self.image.finish)
        return {"off": written}

    @staticmethod
    def _check_first(body, data):
        if body.get("image", 0) not in (0, 1):      # smpmgr's --slot 1: the free slot too
            raise refusal("slot", "the board has one image: 'image' 0 (or 1, the free slot)")
        sha = body.get("sha")
        if not isinstance(body.get("len"), int) or body["len"] <= 0:
            raise refusal("length", "the first chunk carries the image's length 'len' (> 0)")
        if len(data) < IMAGE_HEADER:
            raise refusal("header", "the first chunk holds less than an image header")
        if struct.unpack_from("<I", data)[0] != IMAGE_MAGIC:
            raise refusal("not-image", "not an MCUboot image (its header magic)")
        if sha is not None and (not isinstance(sha, bytes) or len(sha) > 32):
            raise refusal("hash", "'sha' is at most 32 bytes")

    def erase(self, body):
        slot = body.get("slot", 1)
        self.size = None
        yield from refused_steps(lambda: self.image.erase(slot))
        return {}


def refused(call):
    """``call()``, a refusal answered as SMP's error."""
    try:
        return call()
    except Exception as e:
        raise as_smp(e) from None


def refused_steps(start):
    """The hal.Image generator ``start()`` gives, run to its value; a refusal (from the
    call or any step) answered as SMP's error."""
    try:
        return (yield from start())
    except Exception as e:
        raise as_smp(e) from None


def as_smp(e):
    """The SmpError for a refusal; anything else as it is. A refusal is known by its
    shape, not its class: the image runs its own copy of ``hal`` (emulator.image_modules),
    and the bootloader raises its own ``hal.Refused`` — two programs, as on the board."""
    kind = getattr(e, "kind", None)
    if kind in hal.REFUSALS or kind in GROUP_ERRORS:
        return refusal(kind, str(e))
    return e
