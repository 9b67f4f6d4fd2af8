"""MCUboot's signed image format, read back (docs/image.md): what the bootloader checks
before it boots an image and what ``mrs image info`` shows.

An image is laid out as MCUboot's ``imgtool sign`` writes it (bootutil/image.h):

    header (32 bytes, padded to ``hdr_size``) · payload (``img_size`` bytes)
    · protected TLV area (magic 0x6908: SEC_CNT, the security counter)
    · TLV area (magic 0x6907: SHA256 of header + payload + protected TLVs,
      KEYHASH = SHA-256 of the signer's public key as DER SubjectPublicKeyInfo,
      ED25519 = the signature of that SHA-256)

``parse`` checks the layout and the hash and says what is wrong in one line
(``ImageError``); ``signed_by`` checks the signature against public keys. Building and
signing is imgtool's (``tools/deploy/image.py``): this module is the independent reader.
"""
import hashlib
import struct
from dataclasses import dataclass

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey

IMAGE_MAGIC = 0x96F3B83D
HEADER = struct.Struct("<IIHHIIBBHII")       # magic load_addr hdr_size ptlv_size img_size flags ver pad
TLV_INFO = struct.Struct("<HH")              # magic, total length (this header included)
TLV = struct.Struct("<BBH")                  # type, pad, length
TLV_INFO_MAGIC, TLV_PROT_INFO_MAGIC = 0x6907, 0x6908
KEYHASH, SHA256, ED25519, SEC_CNT = 0x01, 0x10, 0x24, 0x50


class ImageError(ValueError):
    """The bytes are not a whole, intact MCUboot image (the message says why)."""


@dataclass(frozen=True)
class Image:
    version: tuple          # (major, minor, revision, build)
    header_size: int
    payload: bytes
    security_counter: int   # 0 without a SEC_CNT TLV
    sha256: bytes           # of header + payload + protected TLVs, as its TLV says and checked
    key_hash: bytes         # SHA-256 of the signer's public key (b"" when unsigned)
    signature: bytes        # ED25519 over sha256 (b"" when unsigned)
    size: int               # bytes of the whole image, TLVs included

    @property
    def version_text(self):
        major, minor, revision, build = self.version
        return f"{major}.{minor}.{revision}" + (f"+{build}" if build else "")


def key_hash(public_key):
    """KEYHASH of an Ed25519 public key, as imgtool computes it."""
    der = public_key.public_bytes(serialization.Encoding.DER,
                                  serialization.PublicFormat.SubjectPublicKeyInfo)
    return hashlib.sha256(der).digest()


def length(data):
    """The whole image's length as its header and TLV areas give it (the image may be
    followed by anything); ImageError when those bytes are not there or not right."""
    return _layout(data)[-1]


def _layout(data):
    if len(data) < HEADER.size:
        raise ImageError(f"{len(data)} bytes: shorter than an image header ({HEADER.size})")
    magic, _, hdr_size, ptlv_size, img_size, _, *_ = HEADER.unpack_from(data)
    if magic != IMAGE_MAGIC:
        raise ImageError(f"no MCUboot image here (magic {magic:#010x}, not {IMAGE_MAGIC:#010x})")
    if hdr_size < HEADER.size:
        raise ImageError(f"header size {hdr_size} is smaller than the header")
    prot_at = hdr_size + img_size
    tlv_at = prot_at + ptlv_size
    if len(data) < tlv_at + TLV_INFO.size:
        raise ImageError(f"truncated: {len(data)} bytes, the header announces at least "
                         f"{tlv_at + TLV_INFO.size}")
    magic, total = TLV_INFO.unpack_from(data, tlv_at)
    if magic != TLV_INFO_MAGIC:
        raise ImageError(f"no TLV area after the payload (magic {magic:#06x})")
    if len(data) < tlv_at + total:
        raise ImageError(f"truncated: {len(data)} bytes, the TLVs end at {tlv_at + total}")
    return prot_at, tlv_at, tlv_at + total


def _tlvs(data, start, end, magic_expected):
    magic, total = TLV_INFO.unpack_from(data, start)
    if magic != magic_expected or start + total != end:
        raise ImageError(f"TLV area at {start} is malformed")
    out, at = {}, start + TLV_INFO.size
    while at < end:
        if at + TLV.size > end:
            raise ImageError(f"a TLV runs past its area at {at}")
        kind, _, length = TLV.unpack_from(data, at)
        at += TLV.size
        if at + length > end:
            raise ImageError(f"TLV {kind:#04x} runs past its area")
        out.setdefault(kind, bytes(data[at:at + length]))
        at += length
    return out


def parse(data):
    """The image in ``data`` (bytes from its header on), its hash checked."""
    prot_at, tlv_at, end = _layout(data)
    _, _, hdr_size, ptlv_size, img_size, _, major, minor, revision, build, _ = HEADER.unpack_from(data)
    protected = _tlvs(data, prot_at, tlv_at, TLV_PROT_INFO_MAGIC) if ptlv_size else {}
    tlvs = _tlvs(data, tlv_at, end, TLV_INFO_MAGIC)
    digest = tlvs.get(SHA256)
    if digest is None:
        raise ImageError("no SHA256 TLV")
    if hashlib.sha256(data[:tlv_at]).digest() != digest:
        raise ImageError("SHA-256 mismatch: the image is corrupt")
    counter = protected.get(SEC_CNT, bytes(4))
    if len(counter) != 4:
        raise ImageError("security counter TLV is not 4 bytes")
    return Image(version=(major, minor, revision, build), header_size=hdr_size,
                 payload=bytes(data[hdr_size:hdr_size + img_size]),
                 security_counter=struct.unpack("<I", counter)[0], sha256=digest,
                 key_hash=tlvs.get(KEYHASH, b""), signature=tlvs.get(ED25519, b""), size=end)


def signed_by(image, public_keys):
    """The key (of ``public_keys``, Ed25519PublicKey) whose signature the image carries,
    or None: unsigned, signed by another key, or a signature that does not verify."""
    if not image.signature:
        return None
    for key in public_keys:
        if key_hash(key) != image.key_hash:
            continue
        try:
            key.verify(image.signature, image.sha256)
        except InvalidSignature:
            return None
        return key
    return None


def load_public_key(pem):
    """An Ed25519 public key from PEM bytes (a private key's PEM gives its public half)."""
    try:
        key = serialization.load_pem_public_key(pem)
    except ValueError:
        key = serialization.load_pem_private_key(pem, password=None).public_key()
    if not isinstance(key, Ed25519PublicKey):
        raise ValueError("not an Ed25519 key")
    return key
