"""``mrs deploy`` as a user runs it, against ``mrs emulator --mode app`` on a real pty:
a deployed image with another version and another default strategy runs; an image left
on test and reset before it confirms itself is reverted; refusals are one line, exit 2,
and the old image goes on; a noisy line still deploys; ``--trust`` admits a team key."""
import time
import zlib

import pytest

from protocol import commands as C
from protocol import mcuboot
from protocol.commands import Cmd, Mode
from protocol.transport import Client
from tests.emulators import Emulator
from tests.tools.test_image import dev_key, variant
from tests.tools.test_logs_cli import mrs
from tools import port
from tools.deploy import deploy, image
from tools.errors import UserError


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("images")
    groundhook = variant(tmp, [("firmware/params.py", 'STRATEGIES.index("skyhook")',
                                'STRATEGIES.index("groundhook")')], "groundhook")
    broken = variant(tmp, [("firmware/app.py", "from firmware.health import Health\n",
                            "from firmware.health import Health\nfrom firmware import not_in_the_image\n")],
                     "broken")
    paths = {}
    for name, data in (("new", image.build(dev_key(), "0.9.0", security_counter=2, root=groundhook)),
                       ("broken", image.build(dev_key(), "0.9.0", security_counter=2, root=broken)),
                       ("next", image.build(dev_key(), "0.9.5", security_counter=2)),
                       ("old", image.build(dev_key(), "0.6.0", security_counter=1)),
                       ("unsigned", image.build(None, "0.9.2"))):
        paths[name] = tmp / f"{name}.img"
        paths[name].write_bytes(data)
    new = paths["new"].read_bytes()
    for name, at in (("flipped", 5000), ("badsig", new.index(mcuboot.parse(new).signature) + 9)):
        flipped = bytearray(new)
        flipped[at] ^= 0x04
        paths[name] = tmp / f"{name}.img"
        paths[name].write_bytes(bytes(flipped))
    team = tmp / "team.pem"
    assert mrs("keygen", "--out", team).returncode == 0
    paths["team"] = tmp / "team.img"
    assert mrs("image", "build", "--key", team, "--version", "0.9.7", "--security-counter", "2",
               "--out", paths["team"]).returncode == 0
    paths["team_pub"] = image.public_path(team)
    return paths


def running(url):
    with Client(url) as client:
        info = C.INFO.unpack(client.call(Cmd.INFO))
    assert info["mode"] == Mode.APP
    return info["fw_major"], info["fw_minor"], info["fw_patch"]


def param(url, name):
    p = mrs("param", "get", name, "--port", url)
    assert p.returncode == 0, p.stderr
    return p.stdout.split(" = ")[1].strip()


def test_deploy_runs_the_new_image_and_a_test_boot_reverts(tmp_path, images):
    e = Emulator(tmp_path / "board", "--mode", "app")
    try:
        assert running(e.url) == (0, 7, 0) and param(e.url, "strategy") == "skyhook"
        p = mrs("deploy", "--port", e.url, images["new"])
        assert p.returncode == 0, p.stderr
        assert "Hash of data verified." in p.stdout and "0.9.0 in slot B, confirmed" in p.stdout
        assert "compressed" in p.stdout and "KB/s effective at 921600 baud" in p.stdout
        assert running(e.url) == (0, 9, 0) and param(e.url, "strategy") == "groundhook"
        p = mrs("deploy", "--port", e.url, "--status")
        assert p.returncode == 0, p.stderr
        lines = p.stdout.splitlines()
        assert lines[0].split() == ["slot", "version", "flags", "hash"]     # as smpmgr's state read
        assert lines[1].split()[:4] == ["A", "0.7.0", "bootable", "confirmed"]
        assert lines[2].split()[:5] == ["B", "0.9.0", "bootable", "confirmed", "active"]
        p = mrs("deploy", "--port", e.url, images["next"], "--test")
        assert p.returncode == 0 and "on test" in p.stdout, p.stderr
        p = mrs("deploy", "--port", e.url, "--status")       # no reset: it stays on test
        row = p.stdout.splitlines()[1].split()
        assert row[:2] == ["A", "0.9.5"] and "active" in row and "confirmed" not in row, p.stdout
        assert running(e.url) == (0, 9, 5)
        with Client(e.url) as client:                   # reset before it confirms itself
            client.call(Cmd.RESET, C.RESET.pack(target=C.RESET_BOOT))
            time.sleep(0.5)                             # the firmware's reset: 0.25 s of watchdog
            info = deploy.wait_for(client, Mode.APP, "application")
        assert (info["fw_major"], info["fw_minor"], info["fw_patch"]) == (0, 9, 0)
        assert param(e.url, "strategy") == "groundhook"
    finally:
        e.stop()


def test_refusals_are_one_line_and_the_old_image_runs_on(tmp_path, images):
    e = Emulator(tmp_path / "board", "--mode", "app")
    try:
        assert mrs("deploy", "--port", e.url, images["new"], "--permanent").returncode == 0
        team_hash = mcuboot.key_hash(mcuboot.load_public_key(images["team_pub"].read_bytes())).hex()[:16]
        for name, words in (("unsigned", "AUTH_FAILED (the image carries no signature"),
                            ("team", f"AUTH_FAILED (no key this board trusts signed it (the image names key "
                                     f"hash {team_hash})"),
                            ("badsig", "AUTH_FAILED (its signature does not verify with the key it names, "
                                       "which this board trusts"),
                            ("old", "AUTH_FAILED (a downgrade: its security counter 1 is below the "
                                    "confirmed image's 2; --allow-downgrade"),
                            ("flipped", "SHA-256 mismatch")):     # this one mrs refuses itself
            p = mrs("deploy", "--port", e.url, images[name])
            assert p.returncode == 2 and words in p.stderr, (name, p.stderr)
            assert len(p.stderr.strip().splitlines()) == 1
            assert name == "flipped" or "old image still runs" in p.stderr
            assert running(e.url) == (0, 9, 0), name
        p = mrs("deploy", "--port", e.url, images["broken"])    # the same version, and it cannot start
        assert p.returncode == 2 and "did not boot the new image" in p.stderr, p.stdout + p.stderr
        assert running(e.url) == (0, 9, 0) and param(e.url, "strategy") == "groundhook"
        p = mrs("deploy", "--port", e.url, images["old"], "--allow-downgrade")
        assert p.returncode == 0, p.stderr
        assert running(e.url) == (0, 6, 0)
        cut = tmp_path / "cut.img"
        cut.write_bytes(images["new"].read_bytes()[:20000])
        for args, words in (((cut,), "truncated"), ((tmp_path / "none.img",), "no such file"),
                            ((), "give FW.img"), ((images["new"], "--baud", "1000"), "valid rates")):
            p = mrs("deploy", "--port", e.url, *args)
            assert p.returncode == 2 and words in p.stderr and len(p.stderr.splitlines()) == 1, p.stderr
    finally:
        e.stop()
    p = mrs("deploy", "--port", str(tmp_path / "ttyNONE"), images["new"])
    assert p.returncode == 2 and "no such port" in p.stderr


def test_a_noisy_line_still_deploys_and_trust_admits_a_team_key(tmp_path, images):
    e = Emulator(tmp_path / "board", "--mode", "app", "--drop", "0.01", "--corrupt", "0.01",
                 "--trust", images["team_pub"])
    try:
        p = mrs("deploy", "--port", e.url, images["team"], "--timeout", "0.05", timeout=300)
        assert p.returncode == 0, p.stderr
        assert "Hash of data verified." in p.stdout and "0.9.7 in slot B, confirmed" in p.stdout
    finally:
        e.stop()
    said = Emulator(tmp_path / "board", "--mode", "app").stop()      # the team's key not given
    assert "warning: slot B's image cannot boot: it is signed by key hash" in said and "--trust" in said, said
    said = Emulator(tmp_path / "board", "--mode", "app", "--trust", images["team_pub"]).stop()
    assert "warning" not in said, said


def test_an_agent_board_is_not_deployed_to(tmp_path, images):
    e = Emulator(tmp_path / "board", "--mode", "agent")
    try:
        p = mrs("deploy", "--port", e.url, images["new"])
        assert p.returncode == 2 and "agent mode" in p.stderr and len(p.stderr.splitlines()) == 1
    finally:
        e.stop()
    p = mrs("emulator", "--mode", "app", "--board-dir", tmp_path / "b2", "--trust", tmp_path / "no.pem")
    assert p.returncode == 2 and "no such key file" in p.stderr and len(p.stderr.splitlines()) == 1


def test_a_board_that_stored_other_bytes_is_not_activated(tmp_path, images, monkeypatch):
    """BL_END answers the SHA-256 of what the board stored; the host compares it with its
    file's. Here the host sends one image while holding another of the same size (the
    bytes a bad cable or a broken board would have swapped under good frames): the
    board's hash is not the file's, nothing is activated and the old image runs on."""
    e = Emulator(tmp_path / "board", "--mode", "app")
    try:
        assert mrs("deploy", "--port", e.url, images["new"], "--permanent").returncode == 0
        sent = images["next"].read_bytes()
        held = bytearray(sent)
        held[5000] ^= 0x04
        with Client(e.url, timeout_s=port.timeout_for(115200), retries=port.RETRIES) as client:
            deploy.into_bootloader(client)
            active, _ = deploy.slots(client)
            compress = zlib.compress                    # the stream carries ``sent``, the host holds ``held``
            monkeypatch.setattr(deploy.zlib, "compress", lambda data, level: compress(sent, level))
            with pytest.raises(UserError, match="not the file's: not activated"):
                deploy.write(client, 1 - active, bytes(held), baud=115200,
                             permanent=False, allow_downgrade=False, progress=False)
            monkeypatch.undo()
            deploy.boot_application(client)
        assert running(e.url) == (0, 9, 0)
    finally:
        e.stop()


def test_a_refused_downgrade_is_not_listed_as_valid(tmp_path, images):
    """After the board refused an older image (a lower security counter, no
    --allow-downgrade), its slot holds that image whole and signed — and one the board
    would not activate: --status lists it bad, never valid."""
    e = Emulator(tmp_path / "board", "--mode", "app")
    try:
        assert mrs("deploy", "--port", e.url, images["new"], "--permanent").returncode == 0
        p = mrs("deploy", "--port", e.url, images["old"])
        assert p.returncode == 2 and "AUTH_FAILED" in p.stderr
        p = mrs("deploy", "--port", e.url, "--status")
        assert p.returncode == 0, p.stderr
        (refused,) = [line for line in p.stdout.splitlines() if " 0.6.0 " in line]
        (running_row,) = [line for line in p.stdout.splitlines() if " 0.9.0 " in line]
        assert "bootable" not in refused and "pending" not in refused, p.stdout
        assert " confirmed active " in running_row, p.stdout
    finally:
        e.stop()


def test_a_script_deploys_a_file_without_argparse(tmp_path, images):
    e = Emulator(tmp_path / "board", "--mode", "app")
    try:
        done = deploy.deploy_file(e.url, images["next"], permanent=True, baud=115200)
        assert done.how == "permanent" and done.size == images["next"].stat().st_size
        assert 0 < done.sent < done.size and done.write_s > done.erase_s >= 0
        assert running(e.url) == (0, 9, 5)
        with pytest.raises(UserError, match="a downgrade: its security counter 1 is below"):
            deploy.deploy_file(e.url, images["old"])
        assert running(e.url) == (0, 9, 5)
    finally:
        e.stop()
