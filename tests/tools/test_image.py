"""Signed images: imgtool's own ``verify`` accepts every image ``mrs image build`` makes,
the build is reproducible, ``protocol.mcuboot`` reads the same fields as imgtool, and no
flipped bit or cut gives an image that passes as another one. ``mrs keygen`` and
``mrs image info`` as a user runs them."""
import hashlib
import io
import shutil
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from imgtool import keys as imgtool_keys
from imgtool.image import Image as ImgtoolImage
from imgtool.image import VerifyResult

from firmware import version
from protocol import mcuboot
from tests.tools.test_logs_cli import mrs
from tools.deploy import image

ROOT = Path(__file__).resolve().parents[2]
IMGTOOL = Path(sys.executable).with_name("imgtool")


def dev_key():
    return imgtool_keys.load(str(image.DEV_KEY))


def variant(tmp_path, edits=(), name="variant"):
    """A copy of the firmware's packages with ``edits`` [(file, old, new)] applied: the
    source of an image that behaves differently."""
    root = tmp_path / name
    for package in image.PACKAGES:
        shutil.copytree(ROOT / package, root / package, ignore=shutil.ignore_patterns("__pycache__"))
    for rel, old, new in edits:
        path = root / rel
        text = path.read_text()
        assert old in text, (rel, old)
        path.write_text(text.replace(old, new))
    return root


@pytest.fixture(scope="module")
def built():
    return image.build(dev_key(), "1.2.3+4", security_counter=7)


def test_imgtool_verifies_what_mrs_builds_and_reads_the_same_fields(built, tmp_path):
    path = tmp_path / "fw.img"
    path.write_bytes(built)
    p = subprocess.run([str(IMGTOOL), "verify", "-k", str(image.DEV_KEY), str(path)],
                       capture_output=True, text=True)
    assert p.returncode == 0 and "Image was correctly validated" in p.stdout, p.stdout + p.stderr
    result, semver, digest, _ = ImgtoolImage.verify(str(path), dev_key())
    assert result == VerifyResult.OK
    img = mcuboot.parse(built)
    assert img.version == (1, 2, 3, 4) == tuple(semver) and img.sha256 == digest
    assert img.security_counter == 7 and img.size == len(built)
    public = mcuboot.load_public_key(image.public_path(image.DEV_KEY).read_bytes())
    assert mcuboot.signed_by(img, [public]) is public
    assert img.key_hash == hashlib.sha256(dev_key().get_public_bytes()).digest()


def test_the_payload_is_the_firmware_and_what_it_imports(built):
    names = zipfile.ZipFile(io.BytesIO(mcuboot.parse(built).payload)).namelist()
    assert names == sorted(names)
    firmware_files = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "firmware").rglob("*.py"))
    assert set(firmware_files) <= set(names)
    assert {"hal/__init__.py", "protocol/device.py", "protocol/frame.py"} <= set(names)
    assert "protocol/mcuboot.py" not in names and "protocol/transport.py" not in names
    assert not any(n.startswith(("tools/", "emulator/")) for n in names)
    versioned = zipfile.ZipFile(io.BytesIO(mcuboot.parse(built).payload)).read("firmware/version.py")
    assert b"MAJOR, MINOR, PATCH = 1, 2, 3\n" in versioned


def test_the_same_source_and_key_give_the_same_bytes(built, tmp_path):
    assert image.build(dev_key(), "1.2.3+4", security_counter=7) == built
    copy = variant(tmp_path)
    assert image.build(dev_key(), "1.2.3+4", security_counter=7, root=copy) == built
    (copy / "firmware" / "app.py").write_text((copy / "firmware" / "app.py").read_text() + "\n")
    assert image.build(dev_key(), "1.2.3+4", security_counter=7, root=copy) != built
    assert image.build(dev_key(), "1.2.3+5", security_counter=7) != built


def accepted_as(data, keys):
    """The image ``data`` passes for, or None when it is refused."""
    try:
        img = mcuboot.parse(data)
    except mcuboot.ImageError:
        return None
    return img if mcuboot.signed_by(img, keys) is not None else None


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_no_flipped_bit_passes_for_another_image(built, data):
    public = mcuboot.load_public_key(image.public_path(image.DEV_KEY).read_bytes())
    original = mcuboot.parse(built)
    at = data.draw(st.integers(0, len(built) - 1))
    bit = data.draw(st.integers(0, 7))
    flipped = bytearray(built)
    flipped[at] ^= 1 << bit
    img = accepted_as(bytes(flipped), [public])
    # accepted only if the flip hit a byte nobody reads (a TLV's pad): then it is the same image
    assert img is None or (img.payload, img.version, img.sha256, img.security_counter) == \
        (original.payload, original.version, original.sha256, original.security_counter)


def test_flips_in_header_payload_and_signature_are_refused_and_cuts_too(built):
    public = mcuboot.load_public_key(image.public_path(image.DEV_KEY).read_bytes())
    img = mcuboot.parse(built)
    signature_at = built.index(img.signature)
    for at in (0, 20, 28, img.header_size + 100, len(built) - 200, signature_at + 5):
        flipped = bytearray(built)
        flipped[at] ^= 0x10
        assert accepted_as(bytes(flipped), [public]) is None, at
    for cut in (10, 40, len(built) // 2, len(built) - 1):
        with pytest.raises(mcuboot.ImageError):
            mcuboot.parse(built[:cut])
    other = imgtool_keys.Ed25519.generate()
    foreign = image.build(other, "1.2.3")
    assert accepted_as(foreign, [public]) is None
    assert accepted_as(foreign, [mcuboot.load_public_key(other.get_public_pem())]) is not None


def encrypted(tmp_path):
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric import ed25519
    path = tmp_path / "locked.pem"
    path.write_bytes(ed25519.Ed25519PrivateKey.generate().private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
        serialization.BestAvailableEncryption(b"secret")))
    return path


def test_keygen_build_info_as_a_user_runs_them(tmp_path):
    key = tmp_path / "team.pem"
    p = mrs("keygen", "--out", key)
    assert p.returncode == 0, p.stderr
    assert stat.S_IMODE(key.stat().st_mode) == 0o600 and (tmp_path / "team.pub.pem").is_file()
    again = mrs("keygen", "--out", key)
    assert again.returncode == 2 and "exists" in again.stderr and len(again.stderr.splitlines()) == 1
    fw = tmp_path / "fw.img"
    p = mrs("image", "build", "--key", key, "--security-counter", "3", "--out", fw)
    assert p.returncode == 0, p.stderr
    here = f"{version.MAJOR}.{version.MINOR}.{version.PATCH}"
    p = mrs("image", "info", fw, "--key", tmp_path / "team.pub.pem")
    assert p.returncode == 0, p.stderr
    assert f"version       {here}" in p.stdout and "sec. counter  3" in p.stdout
    assert f"sha256        {mcuboot.parse(fw.read_bytes()).sha256.hex()}" in p.stdout
    assert "signature     valid" in p.stdout
    p = mrs("image", "info", fw, "--key", image.DEV_KEY)
    assert p.returncode == 1 and "NOT valid" in p.stdout
    (tmp_path / "cut.img").write_bytes(fw.read_bytes()[:1000])
    for args, words in ((("image", "info", tmp_path / "cut.img"), "truncated"),
                        (("image", "info", tmp_path / "none.img"), "no such file"),
                        (("image", "build", "--key", tmp_path / "fw.img", "--out", tmp_path / "x"), "not an Ed25519 PEM"),
                        (("image", "build", "--key", key, "--version", "one", "--out", tmp_path / "x"), "X.Y.Z"),
                        (("image", "build", "--key", key, "--version", "300.0.0", "--out", tmp_path / "x"),
                         "255.255"),
                        (("image", "build", "--key", key, "--version", "1.0.0+99999999999", "--out",
                          tmp_path / "x"), "4294967295"),
                        (("image", "build", "--key", key, "--out", tmp_path), "cannot write"),
                        (("image", "build", "--key", key, "--out", tmp_path / "no" / "x.img"), "cannot write"),
                        (("image", "build", "--key", encrypted(tmp_path), "--out", tmp_path / "x"),
                         "encrypted"),
                        (("keygen", "--out", tmp_path / "no" / "k.pem"), "no such folder")):
        p = mrs(*args)
        assert p.returncode == 2 and words in p.stderr and len(p.stderr.splitlines()) == 1, (args, p.stderr)
