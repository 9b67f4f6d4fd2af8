"""``mrs image``: signed firmware images in MCUboot's format (keys: ``mrs keygen``).

    mrs image build --key KEY.pem [--version X.Y.Z[+B]] [--security-counter N] --out FW.img
    mrs image info FW.img [--key KEY.pem|PUB.pem]

The payload is the firmware as the board runs it: the ``firmware`` package and the
modules of ``hal`` and ``protocol`` it imports (followed through their imports), as a
zip of sources (docs/image.md). The zip is reproducible — sorted names, a fixed date,
fixed modes — and Ed25519 signatures are deterministic, so the same source and key give
the same bytes. imgtool (MCUboot's own tool) makes the header and TLVs and signs;
``protocol.mcuboot`` reads them back independently.
"""
import ast
import contextlib
import io
import tempfile
import zipfile
from pathlib import Path

from imgtool import image as imgtool_image
from imgtool import keys as imgtool_keys
from imgtool.version import decode_version

from firmware import version as fw_version
from protocol import mcuboot
from tools.errors import UserError

ROOT = Path(__file__).resolve().parents[2]
DEV_KEY = Path(__file__).resolve().parent / "keys" / "dev-ed25519.pem"
PACKAGES = ("firmware", "hal", "protocol")
VERSION_FILE = "firmware/version.py"
HEADER_SIZE = 0x20
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def register(sub):
    p = sub.add_parser("image", help="build or inspect a signed firmware image",
                       description="Signed firmware images in MCUboot's format.")
    isub = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    b = isub.add_parser("build", help="zip the firmware's sources and sign them")
    b.add_argument("--key", required=True, metavar="KEY.pem", help="Ed25519 private key")
    b.add_argument("--version", metavar="X.Y.Z[+B]",
                   help=f"default: firmware/version.py ({version_text()})")
    b.add_argument("--security-counter", type=int, default=0, metavar="N",
                   help="anti-rollback counter (default 0)")
    b.add_argument("--out", required=True, metavar="FW.img")
    b.set_defaults(run=build_command)
    i = isub.add_parser("info", help="what an image holds, and whether its signature is good")
    i.add_argument("image", metavar="FW.img")
    i.add_argument("--key", metavar="KEY.pem", help="check the signature against this key "
                                                   "(private or public PEM)")
    i.set_defaults(run=info_command)


def version_text():
    return f"{fw_version.MAJOR}.{fw_version.MINOR}.{fw_version.PATCH}"


# --- the payload -----------------------------------------------------------------------
def _imports(path, module):
    """The project modules ``module`` (its source at ``path``) imports."""
    tree = ast.parse(path.read_bytes(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parent + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in found if m.split(".")[0] in PACKAGES}


def _source(root, module):
    """(path in the zip, file) of a project module, or None when it is not one."""
    rel = Path(*module.split("."))
    for candidate in (rel / "__init__.py", rel.with_suffix(".py")):
        if (root / candidate).is_file():
            return candidate.as_posix(), root / candidate
    return None


def sources(root=ROOT):
    """{path in the zip: bytes}: every module of ``firmware`` and what they import of the
    project, with the ``__init__`` of each package on the way."""
    todo = [".".join(p.relative_to(root).with_suffix("").parts).removesuffix(".__init__")
            for p in sorted((root / "firmware").rglob("*.py"))]
    out, seen = {}, set()
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        found = _source(root, module)
        if found is None:
            continue                # a name imported from a module, not a module
        name, path = found
        out[name] = path.read_bytes()
        parts = module.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))
        todo.extend(_imports(path, module))
    return dict(sorted(out.items()))


def payload(root=ROOT, version=None):
    """The zip of ``sources``: deflated, reproducible. ``version`` (major, minor, patch)
    is written into the image's ``firmware/version.py``, so that INFO reports it."""
    files = sources(root)
    if version is not None:
        files[VERSION_FILE] = _versioned(files[VERSION_FILE], version)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in files.items():
            info = zipfile.ZipInfo(name, ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            info.create_system = 3
            z.writestr(info, data, compresslevel=9)
    return buf.getvalue()


def _versioned(source, version):
    lines = source.decode().splitlines(keepends=True)
    at = [i for i, line in enumerate(lines) if line.startswith("MAJOR, MINOR, PATCH = ")]
    if len(at) != 1:
        raise UserError(f"{VERSION_FILE}: no single 'MAJOR, MINOR, PATCH = ' line to set the version in")
    lines[at[0]] = "MAJOR, MINOR, PATCH = {}, {}, {}\n".format(*version)
    return "".join(lines).encode()


# --- keys and images -------------------------------------------------------------------
def load_key(path):
    """An imgtool Ed25519 private key, or a UserError that says what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such key file")
    try:
        key = imgtool_keys.load(str(path))
    except Exception as e:  # noqa: BLE001 — imgtool raises bare Exceptions for keys it does not take
        first = (str(e).splitlines() or [type(e).__name__])[0]
        raise UserError(f"{path}: not an Ed25519 PEM key ({first})") from None
    if key is None:
        raise UserError(f"{path}: the key is encrypted; give an unencrypted PEM (as mrs keygen writes)")
    if not isinstance(key, imgtool_keys.Ed25519):
        raise UserError(f"{path}: not an Ed25519 private key (make one with 'mrs keygen')")
    return key


def build(key, version=None, security_counter=0, root=ROOT):
    """The signed image's bytes (``key``: an imgtool Ed25519 key)."""
    text = version or version_text()
    try:
        semver = decode_version(text)
    except ValueError:
        raise UserError(f"--version {text}: expected X.Y.Z or X.Y.Z+BUILD") from None
    if semver.major > 255 or semver.minor > 255 or semver.revision > 65535 \
            or (semver.build or 0) > 0xFFFFFFFF:
        raise UserError(f"--version {text}: at most 255.255.65535+4294967295 (the header's fields)")
    if not 0 <= security_counter <= 0xFFFFFFFF:
        raise UserError(f"--security-counter {security_counter}: 0 to 4294967295")
    img = imgtool_image.Image(version=semver, header_size=HEADER_SIZE, pad_header=True,
                              security_counter=security_counter)
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "firmware.zip"
        raw.write_bytes(payload(root, (semver.major, semver.minor, semver.revision)))
        with contextlib.redirect_stdout(io.StringIO()):      # imgtool narrates its signing
            img.load(str(raw))
            img.create(key, "hash", None)
    return bytes(img.payload)


def dev_image():
    """The factory image: this source tree signed with the development key."""
    return build(imgtool_keys.load(str(DEV_KEY)))


def public_path(key_path):
    key_path = Path(key_path)
    return key_path.with_name(key_path.name.removesuffix(".pem") + ".pub.pem")


def build_command(args):
    key = load_key(args.key)
    data = build(key, args.version, args.security_counter)
    try:
        Path(args.out).write_bytes(data)
    except OSError as e:
        raise UserError(f"{args.out}: cannot write the image ({e.strerror})") from None
    image = mcuboot.parse(data)
    print(f"{args.out}: {image.version_text}, {len(data)} bytes, security counter "
          f"{image.security_counter}, sha256 {image.sha256.hex()[:16]}")
    return 0


def read_image(path):
    """The bytes and parsed image of an image file; a UserError when it is not one."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such file")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise UserError(f"{path}: cannot read ({e.strerror})") from None
    try:
        return data, mcuboot.parse(data)
    except mcuboot.ImageError as e:
        raise UserError(f"{path}: {e}") from None


def public_key(path):
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such key file")
    try:
        return mcuboot.load_public_key(path.read_bytes())
    except (ValueError, TypeError):
        raise UserError(f"{path}: not an Ed25519 PEM key") from None


def info_command(args):
    key = public_key(args.key) if args.key is not None else None
    data, image = read_image(args.image)
    print(f"image         {args.image}")
    print(f"version       {image.version_text}")
    print(f"size          {len(data)} bytes (payload {len(image.payload)}, header {image.header_size}, "
          f"TLVs {len(data) - image.header_size - len(image.payload)}: hashes, key hash, signature)")
    print(f"sha256        {image.sha256.hex()}")
    print(f"signer        {image.key_hash.hex() if image.key_hash else '(unsigned)'}")
    print(f"sec. counter  {image.security_counter}")
    if args.key is None:
        print("signature     not checked (give --key)")
        return 0
    good = mcuboot.signed_by(image, [key]) is not None
    print(f"signature     {'valid' if good else 'NOT valid'} for {args.key}")
    return 0 if good else 1
