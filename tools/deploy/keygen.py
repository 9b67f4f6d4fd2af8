"""``mrs keygen``: an Ed25519 signing key in imgtool's format (MCUboot's ``imgtool keygen
-t ed25519``), and its public key beside it for ``mrs image info --key`` and the board.

    mrs keygen --out KEY.pem
"""
import os
from pathlib import Path

from imgtool import keys as imgtool_keys

from protocol import mcuboot
from tools.deploy.image import public_path
from tools.errors import UserError


def register(sub):
    k = sub.add_parser("keygen", help="make an Ed25519 signing key (imgtool's format)",
                       description="Write a new Ed25519 private key (PKCS#8 PEM, mode 0600) and "
                                   "its public key beside it as KEY.pub.pem.")
    k.add_argument("--out", required=True, metavar="KEY.pem")
    k.set_defaults(run=lambda args: print(keygen(args.out)))


def keygen(out: os.PathLike | str) -> str:
    """Write a new key to ``out`` (mode 0600) and its public key beside it; never over
    an existing file. Returns the line that names both and the key's hash."""
    out = Path(out)
    pub = public_path(out)
    for path in (out, pub):
        if path.exists():
            raise UserError(f"{path} exists: not overwriting a key")
    if not out.parent.is_dir():
        raise UserError(f"{out.parent}: no such folder")
    key = imgtool_keys.Ed25519.generate()
    try:
        fd = os.open(out, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.close(fd)
        key.export_private(str(out))
        os.chmod(out, 0o600)
        key.export_public(str(pub))
    except OSError as e:
        raise UserError(f"{e.filename or out}: cannot write the key ({e.strerror})") from None
    return (f"{out}: Ed25519 private key (keep it secret); {pub}: its public key "
            f"(key hash {mcuboot.key_hash(mcuboot.load_public_key(pub.read_bytes())).hex()[:16]})")
