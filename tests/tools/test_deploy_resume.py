"""``mrs deploy`` as a flasher: a transfer cut at half goes on where the slot stopped
(fewer bytes on the wire, the same image booted), an image the slot holds whole is not
sent again, ``--no-reset`` leaves the board in its bootloader with the image activated,
``--erase-slot`` empties the free slot and ``--json`` speaks in lines a script reads."""
import json
import time

import pytest

from protocol import commands as C
from protocol import mcuboot
from protocol.transport import LinkError
from tests.emulators import Emulator
from tests.tools.test_deploy import images, running  # noqa: F401 — the images fixture
from tests.tools.test_logs_cli import mrs
from tools.deploy import deploy as deploy_module
from tools.errors import UserError

pytestmark = pytest.mark.timeout(600)


def test_a_cut_transfer_resumes_and_an_image_the_slot_holds_is_not_sent(tmp_path, images, monkeypatch):
    e = Emulator(tmp_path / "board", "--mode", "app")
    try:
        real = deploy_module.chunks.transfer

        def cut_at_half(client, start, end, request, answered, *rest):
            def counted(offset, n, payload):
                if offset > end // 2:
                    raise LinkError("the cable came out")
                return answered(offset, n, payload)
            return real(client, start, end, request, counted, *rest)
        monkeypatch.setattr(deploy_module.chunks, "transfer", cut_at_half)
        with pytest.raises(UserError, match="the cable came out"):
            deploy_module.deploy_file(e.url, images["new"])
        monkeypatch.setattr(deploy_module.chunks, "transfer", real)
        whole = len(__import__("zlib").compress(images["new"].read_bytes(), 9))
        done = deploy_module.deploy_file(e.url, images["new"])
        size = images["new"].stat().st_size
        assert 0 < done.start < size and done.sent < 0.75 * whole, (done, whole)
        assert running(e.url) == (0, 9, 0)
        same = deploy_module.deploy_file(e.url, images["new"])     # the file it runs: slot A kept
        assert same.sent == 0 and same.slot == 1 and "nothing written" in same.how, same
        p = mrs("deploy", "--port", e.url, "--status")
        assert [line.split()[1] for line in p.stdout.splitlines()[1:]] == ["0.7.0", "0.9.0"], p.stdout

        def cut_after(payload):                     # BL_END answered, then the cable is pulled
            raise LinkError("the cable came out")
        monkeypatch.setattr(C.BL_ENDED, "unpack", cut_after)
        with pytest.raises(UserError, match="the cable came out"):
            deploy_module.deploy_file(e.url, images["next"])
        monkeypatch.undo()
        again = deploy_module.deploy_file(e.url, images["next"])
        assert again.sent == 0 and again.start == images["next"].stat().st_size, again
        assert running(e.url) == (0, 9, 5)
    finally:
        e.stop()


def test_no_reset_erase_slot_status_and_json(tmp_path, images):
    e = Emulator(tmp_path / "board", "--mode", "app")
    try:
        p = mrs("deploy", "--port", e.url, images["new"], "--json", "--no-reset")
        assert p.returncode == 0, p.stderr
        events = [json.loads(line) for line in p.stdout.splitlines()]
        assert events[-1]["event"] == "done" and events[-2]["sent"] == events[-2]["total"]
        assert all(ev["event"] == "progress" for ev in events[:-1]) and len(events) > 5
        p = mrs("deploy", "--port", e.url, "--status")
        assert p.returncode == 0, p.stderr
        rows = {line.split()[0]: line for line in p.stdout.splitlines()[1:]}
        assert "pending" in rows["B"] and "active" not in rows["B"]     # in the bootloader, not booted
        assert mcuboot.parse(images["new"].read_bytes()).sha256.hex() in rows["B"]
        p = mrs("reset", "--port", e.url)
        assert p.returncode == 0, p.stderr
        assert running(e.url) == (0, 9, 0)
        p = mrs("deploy", "--port", e.url, "--erase-slot")     # on test: erasing would revert it
        assert p.returncode == 2 and "on test" in p.stderr, p.stdout + p.stderr
        time.sleep(6)                                           # the firmware confirms itself (5 s)
        p = mrs("deploy", "--port", e.url, "--erase-slot")
        assert p.returncode == 0 and "slot A erased" in p.stdout, p.stdout + p.stderr
        p = mrs("deploy", "--port", e.url, "--status")
        assert [line.split()[0] for line in p.stdout.splitlines()[1:]] == ["B"], p.stdout
    finally:
        e.stop()


def test_a_wrong_port_is_one_line_for_every_new_option(tmp_path):
    for args in (["--status"], ["--erase-slot"], [str(tmp_path / "fw.img"), "--json"]):
        p = mrs("deploy", "--port", str(tmp_path / "no-such-port"), *args)
        assert p.returncode == 2 and len(p.stderr.splitlines()) == 1 and "Traceback" not in p.stderr, p.stderr


def test_status_reads_alike_from_bl_status_when_smp_is_not_heard(tmp_path):
    """A board whose UART runs at another rate than SMP is asked at: BL_STATUS (the link
    searches the rates) gives the same rows as the SMP state read."""
    e = Emulator(tmp_path / "board", "--mode", "app")
    fast = Emulator(tmp_path / "fast", "--mode", "app", "--baud", "921600")
    try:
        rows = [mrs("deploy", "--port", board.url, "--status").stdout.splitlines() for board in (e, fast)]
    finally:
        e.stop()
        fast.stop()
    assert rows[0] == rows[1] and len(rows[0]) == 2, rows
    assert rows[0][1].split()[:5] == ["A", "0.7.0", "bootable", "confirmed", "active"]
