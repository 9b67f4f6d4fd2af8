"""``mrs logs`` end to end: rides logged in process on a board folder, then served by an
``mrs emulator`` process in app mode on a real pty; the tool run as a user runs it.
Downloads equal the chip's pages, are verified, survive a noisy line and an interrupt;
corrupt pages and bad input are one line each."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from emulator.board import EmulatedBoard
from firmware.app import main as firmware
from protocol import ridelog
from tests.emulators import Emulator
from tools.bench import recording, scenarios
from tools.errors import UserError
from tools.logs import ridefile, rides

ROOT = Path(__file__).resolve().parents[2]


def mrs(*args, timeout=120):
    p = subprocess.run([sys.executable, "-m", "tools.cli", *map(str, args)], cwd=ROOT,
                       capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    assert "Traceback" not in p.stderr, p.stderr
    return p


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """A board folder with ride 1 (2 s, stopped: complete) and ride 2 (20 s, cut by a
    power loss), logged at 200 Hz on iso-c-5."""
    folder = tmp_path_factory.mktemp("board")
    board = recording.board_for(folder, scenarios.SCENARIOS["iso-c-5"], 1, recording.user_block(1, "skyhook"))
    board.boot(firmware)
    log = board.main_loop.__self__.logger
    board.run(2.0)
    log.stop()
    board.run(0.1)
    log.start(board.main_loop.__self__.ticks)
    board.run(20.0)
    del board, log                                      # power lost mid-ride
    return folder


def chip_ride(folder, number):
    """A ride's pages read straight off the dump, found without the firmware's scan:
    every page whose CRC-32 holds, those of the ride in sequence order."""
    dump = (Path(folder) / "dataflash.bin").read_bytes()
    pages = [dump[i:i + ridelog.PAGE_SIZE] for i in range(0, len(dump), ridelog.PAGE_SIZE)]
    mine = sorted((ridelog.parse_scan(p).seq, p) for p in pages
                  if p[:4] == ridelog.MAGIC and ridelog.intact(p) and ridelog.parse_scan(p).ride == number
                  and ridelog.parse_scan(p).kind in (ridelog.KIND_RIDE, ridelog.KIND_SETUP))
    assert [ridelog.parse_scan(p).index for _, p in mine] == list(range(len(mine)))
    return b"".join(p for _, p in mine)


@pytest.fixture(scope="module")
def served(logged, tmp_path_factory):
    """The logged folder copied and served by an emulator in app mode (log_auto starts
    ride 3 at its boot)."""
    folder = tmp_path_factory.mktemp("served")
    shutil.copytree(logged, folder, dirs_exist_ok=True)
    e = Emulator(folder, "--mode", "app")
    yield e, folder
    e.stop()


def test_list_over_the_link_and_offline_agree(served, logged):
    e, _ = served
    p = mrs("logs", "list", "--port", e.url)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[0].split()[:3] == ["ride", "start", "duration"]
    assert "complete" in lines[1] and lines[1].split()[0] == "1"
    assert "cut (power loss or reset)" in lines[2] and lines[2].split()[0] == "2"
    assert "recording" in lines[3] and lines[3].split()[0] == "3"
    offline = mrs("logs", "list", "--board-dir", logged)
    assert offline.stdout.splitlines()[1:3] == lines[1:3] and offline.stderr == ""
    listed = {r["ride"]: r for r in json.loads(mrs("logs", "list", "--port", e.url, "--json").stdout)["rides"]}
    assert listed[1]["duration_s"] == pytest.approx(2.0, abs=0.006)   # stopped: every record kept
    assert 19.0 < listed[2]["duration_s"] <= 20.0       # the cut lost at most a page (~0.45 s)
    for n in (1, 2):
        assert listed[n]["bytes"] == len(chip_ride(logged, n))


def test_download_equals_the_chips_pages_and_is_verified(served, logged, tmp_path):
    e, _ = served
    p = mrs("logs", "download", "--port", e.url, "1", "2", "--out", tmp_path / "dl")
    assert p.returncode == 0, p.stderr
    assert p.stdout.count("CRC-32 verified") == 2
    for n in (1, 2):
        assert (tmp_path / "dl" / f"ride-{n:04d}.bin").read_bytes() == chip_ride(logged, n)
        npz = np.load(tmp_path / "dl" / f"ride-{n:04d}.npz")
        rf = ridefile.load(tmp_path / "dl" / f"ride-{n:04d}.bin")
        assert (npz["saddle_z_code"] == rf.codes[:, 4]).all() and len(npz["t_s"]) == len(rf.ticks)
    assert not list((tmp_path / "dl").glob("*.part"))


def test_an_interrupted_download_resumes_with_only_the_rest(served, logged, tmp_path):
    e, _ = served
    out = tmp_path / "dl"
    part = out / "ride-0002.bin.part"
    args = [sys.executable, "-m", "tools.cli", "logs", "download", "--port", e.url, "2",
            "--out", out, "--baud", "115200"]              # slow enough to be caught half-way
    # Ctrl-C as a rider's terminal sends it (a runner in the background ignores SIGINT,
    # and a child would inherit that)
    proc = subprocess.Popen([str(a) for a in args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    whole = len(chip_ride(logged, 2))
    deadline = time.monotonic() + 60
    while not (part.exists() and part.stat().st_size > whole // 3):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "Traceback" not in err and "run again to resume" in err
    kept = part.stat().st_size
    assert whole // 3 < kept < whole
    p = mrs("logs", "download", "--port", e.url, "2", "--out", out)
    assert p.returncode == 0, p.stderr
    assert f"resumed at {kept}" in p.stdout and f"{whole - kept} bytes fetched" in p.stdout
    assert (out / "ride-0002.bin").read_bytes() == chip_ride(logged, 2)


def test_a_noisy_line_still_gives_the_exact_bytes(logged, tmp_path):
    folder = tmp_path / "noisy"
    shutil.copytree(logged, folder)
    e = Emulator(folder, "--mode", "app", "--drop", "0.01", "--corrupt", "0.01")
    try:
        p = mrs("logs", "download", "--port", e.url, "1", "--out", tmp_path / "dl",
                "--timeout", "0.05", timeout=300)
    finally:
        e.stop()
    assert p.returncode == 0, p.stderr
    assert "CRC-32 verified" in p.stdout and "requests sent again" in p.stdout
    assert (tmp_path / "dl" / "ride-0001.bin").read_bytes() == chip_ride(logged, 1)


def test_a_corrupt_page_is_a_warning_and_the_rest_is_read(logged, tmp_path):
    folder = tmp_path / "flipped"
    shutil.copytree(logged, folder)
    r = rides.DumpRides(folder).ring.rides[2]
    chip_page = r.pages[3]
    dump = folder / "dataflash.bin"
    with open(dump, "r+b") as fh:                       # bits flipped in the payload
        fh.seek(chip_page * ridelog.PAGE_SIZE + 500)
        fh.write(b"\x5a\xa5")
    p = mrs("logs", "list", "--board-dir", folder)
    assert p.returncode == 0
    (warning,) = p.stderr.splitlines()
    assert f"ride 2: page 3 of {len(r.pages)} (chip page {chip_page}) corrupt" in warning
    p = mrs("logs", "download", "--board-dir", folder, "2", "--out", tmp_path / "dl")
    assert p.returncode == 0, p.stderr
    assert any("page 3: corrupt (CRC-32), skipped" in w for w in p.stderr.splitlines())
    rf = ridefile.load(tmp_path / "dl" / "ride-0002.bin")
    whole = ridefile.decode(chip_ride(logged, 2))
    assert len(rf.ticks) == len(whole.ticks) - ridelog.decode_page(
        chip_ride(logged, 2)[3 * 1056:4 * 1056]).head.records
    assert set(rf.ticks.tolist()) < set(whole.ticks.tolist())


def test_bad_input_is_one_line(served, logged, tmp_path):
    e, _ = served
    bin1 = tmp_path / "r1.bin"
    bin1.write_bytes(chip_ride(logged, 1))
    (tmp_path / "short.bin").write_bytes(bin1.read_bytes()[:-10])
    (tmp_path / "foreign.bin").write_bytes(os.urandom(2 * 1056))
    (tmp_path / "a-file").write_text("x")
    cases = [
        (["logs", "download", "--port", e.url, "9", "--out", tmp_path / "dl"], "ride 9 is not on"),
        (["logs", "export", tmp_path / "short.bin", "--format", "csv"], "not a whole number of 1056-byte pages"),
        (["logs", "export", tmp_path / "foreign.bin", "--format", "csv"], "no valid ride log page"),
        (["logs", "plot", tmp_path / "missing.bin", "--out", tmp_path / "x.png"], "cannot read"),
        (["logs", "download", "--board-dir", logged, "1", "--out", tmp_path / "a-file" / "sub"], "cannot create"),
        (["logs", "list", "--board-dir", tmp_path], "cannot read"),
        (["logs", "download", "--port", e.url, "--out", tmp_path / "dl"], "give --all"),
        (["logs", "erase", "--port", e.url, "1"], "give --yes"),
    ]
    for args, message in cases:
        p = mrs(*args)
        assert p.returncode == 2, (args, p.stderr)
        assert message in p.stderr and p.stderr.count("\n") == 1, (args, p.stderr)


def test_a_board_in_agent_mode_is_one_line(tmp_path):
    e = Emulator(tmp_path, "--mode", "agent")
    try:
        p = mrs("logs", "list", "--port", e.url)
    finally:
        e.stop()
    assert p.returncode == 2 and "in agent mode, not app (ride logs are served in app mode" in p.stderr
    assert p.stderr.count("\n") == 1


def test_erase_export_plot_and_report(logged, tmp_path):
    folder = tmp_path / "board"
    shutil.copytree(logged, folder)                     # it erases: a board of its own
    e = Emulator(folder, "--mode", "app")
    try:
        _erase_export_plot_and_report(e, tmp_path)
    finally:
        e.stop()


def _erase_export_plot_and_report(e, tmp_path):
    p = mrs("logs", "download", "--port", e.url, "2", "--out", tmp_path)
    assert p.returncode == 0, p.stderr
    ride = tmp_path / "ride-0002.bin"
    p = mrs("logs", "export", ride, "--format", "csv", "--out", tmp_path / "r.csv")
    assert p.returncode == 0
    rows = (tmp_path / "r.csv").read_text().splitlines()
    rf = ridefile.load(ride)
    assert len(rows) == 1 + len(rf.ticks)
    head = rows[0].split(",")
    first = dict(zip(head, rows[1].split(",")))
    assert int(first["saddle_z_code"]) == rf.codes[0, 4]
    assert float(first["saddle_z_g"]) == pytest.approx((rf.codes[0, 4] - rf.zero[0, 4]) / 4089, abs=1e-6)
    assert {dict(zip(head, r.split(",")))["strategy"] for r in rows[1:]} == {"skyhook"}   # the fixture's
    p = mrs("logs", "export", ride, "--format", "parquet", "--out", tmp_path / "r.parquet")
    pq = pytest.importorskip("pyarrow.parquet")
    assert p.returncode == 0 and set(pq.read_table(tmp_path / "r.parquet")["strategy"].to_pylist()) == {"skyhook"}
    p = mrs("logs", "export", ride, "--format", "npz", "--out", tmp_path / "r.npz")
    npz = np.load(tmp_path / "r.npz")
    assert p.returncode == 0 and {str(npz["strategies"][i]) for i in set(npz["strategy"])} == {"skyhook"}
    p = mrs("logs", "plot", ride, "--out", tmp_path / "r.png")
    assert p.returncode == 0 and (tmp_path / "r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    p = mrs("logs", "report", ride, "--json")
    assert p.returncode == 0
    m = json.loads(p.stdout)
    assert m["records"] == len(rf.ticks) and m["rate_hz"] == pytest.approx(200, rel=0.001)
    assert m["wk_rms_saddle_ms2"] > 0.5 and m["vdv_saddle"] > m["wk_rms_saddle_ms2"]
    p = mrs("logs", "erase", "--port", e.url, "3", "--yes")
    assert p.returncode == 2 and "ride 3 is being recorded: stop it first (mrs logs stop)" in p.stderr
    p = mrs("logs", "erase", "--port", e.url, "1", "--yes")
    assert p.returncode == 0 and "erased ride 1" in p.stdout
    listed = mrs("logs", "list", "--port", e.url).stdout
    assert [line.split()[0] for line in listed.splitlines()[1:]] == ["2", "3"]
    p = mrs("logs", "erase", "--port", e.url, "--all", "--yes")
    assert p.returncode == 0 and "erased every ride but ride 3 (being recorded)" in p.stdout
    p = mrs("logs", "stop", "--port", e.url)
    assert p.returncode == 0 and "ride 3 stopped" in p.stdout
    p = mrs("logs", "start", "--port", e.url)
    assert p.returncode == 0 and "recording ride 4" in p.stdout
    listed = mrs("logs", "list", "--port", e.url, "--json").stdout
    assert [(r["ride"], r["state"]) for r in json.loads(listed)["rides"]] == [(3, "complete"), (4, "recording")]


def test_parquet_without_pyarrow_is_one_line(tmp_path, monkeypatch, capsys, logged):
    from tools.cli import main
    bin1 = tmp_path / "r1.bin"
    bin1.write_bytes(chip_ride(logged, 1))
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    assert main(["logs", "export", str(bin1), "--format", "parquet"]) == 2
    err = capsys.readouterr().err
    assert "needs pyarrow: pip install '.[parquet]'" in err and err.count("\n") == 1


def test_a_board_folder_dump_is_the_same_board(logged, tmp_path):
    """The offline view rebuilds the very directory the firmware builds at boot."""
    shutil.copytree(logged, tmp_path, dirs_exist_ok=True)
    board = EmulatedBoard(tmp_path)
    board.boot(firmware)
    app = board.main_loop.__self__
    while not app.logger.ring.ready:
        board.frame()
    offline = rides.DumpRides(logged).ring.rides
    booted = {n: r.pages for n, r in app.logger.ring.rides.items() if r is not app.logger.recording}
    assert {n: r.pages for n, r in offline.items()} == booted and len(booted) == 2


def test_an_emulator_riding_a_scenario_logs_a_moving_bike(tmp_path):
    rode, still = tmp_path / "rode", tmp_path / "still"
    moving = Emulator(rode, "--mode", "app", "--scenario", "iso-c-5", "--loop")
    resting = Emulator(still, "--mode", "app")
    try:
        time.sleep(2.5)
        for e, out in ((moving, rode / "dl"), (resting, still / "dl")):
            p = mrs("logs", "download", "--port", e.url, "--all", "--out", out)
            assert p.returncode == 0, p.stderr
    finally:
        moving.stop()
        resting.stop()
    axle = [ridefile.load(out / "ride-0001.bin").g[:, 0] for out in (rode / "dl", still / "dl")]
    assert axle[0].std() > 0.3 > 0.02 > axle[1].std()   # g of the front axle: riding, at rest
    assert abs(np.median(axle[1]) - 1.0) < 0.05           # at rest it reads 1 g


def test_scenario_flags_are_checked(capsys, tmp_path):
    from tools.cli import main
    for args, message in ((["--mode", "agent", "--scenario", "iso-c-5"], "--scenario is for app mode"),
                          (["--loop"], "--loop goes with --scenario"),
                          (["--scenario", "nowhere"], "unknown scenario 'nowhere'")):
        assert main(["emulator", "--board-dir", str(tmp_path), *args]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1


def test_a_tampered_part_file_is_fetched_again_and_verified(served, logged, tmp_path):
    """A part file of the ride's whole length whose bytes are wrong (a disk's fault, a
    stale file) is no download: its CRC-32 is not the board's, so the ride is fetched
    again, and what is saved is the chip's."""
    e, _ = served
    out = tmp_path / "dl"
    out.mkdir()
    good = chip_ride(logged, 1)
    bad = bytearray(good)
    bad[len(bad) // 2] ^= 0x40
    (out / "ride-0001.bin.part").write_bytes(bytes(bad))
    p = mrs("logs", "download", "--port", e.url, "1", "--out", out)
    assert p.returncode == 0, p.stderr
    assert "CRC-32 verified" in p.stdout and f"{len(good)} bytes fetched" in p.stdout
    assert (out / "ride-0001.bin").read_bytes() == good and not (out / "ride-0001.bin.part").exists()


def test_wrong_bytes_under_good_frames_are_refused_after_one_refetch(logged, tmp_path):
    """The board's CRC-32 of a ride against bytes that changed on the chip after it was
    worked out: each frame's CRC-16 holds, the ride's CRC-32 does not. One more fetch,
    then one line, exit 2, and no ride file."""
    folder = tmp_path / "board"
    shutil.copytree(logged, folder)
    e = Emulator(folder, "--mode", "app")
    try:
        first = mrs("logs", "download", "--port", e.url, "1", "--out", tmp_path / "first")
        assert first.returncode == 0, first.stderr             # the board has its CRC-32 now
        pages = chip_ride(logged, 1)
        middle = pages[ridelog.PAGE_SIZE:2 * ridelog.PAGE_SIZE]
        dump = folder / "dataflash.bin"
        at = dump.read_bytes().index(middle) + 100             # a payload byte of the ride's 2nd page
        with open(dump, "r+b") as fh:                          # the emulator's chip maps this file
            fh.seek(at)
            byte = fh.read(1)[0]
            fh.seek(at)
            fh.write(bytes([byte ^ 0x01]))
        p = mrs("logs", "download", "--port", e.url, "1", "--out", tmp_path / "second")
        assert p.returncode == 2
        assert "CRC-32" in p.stderr and "twice" in p.stderr and len(p.stderr.strip().splitlines()) == 1
        assert not (tmp_path / "second" / "ride-0001.bin").exists()
    finally:
        e.stop()


def test_a_script_lists_and_downloads_without_argparse(tmp_path, served, logged):
    """The library under the command: list_rides and download_rides over a link, and
    on a board folder, give what mrs logs does."""
    from tools.logs import logs
    url = served[0].url
    where, entries, warnings = logs.list_rides(url)
    assert [e.ride for e in entries][:2] == [1, 2] and warnings == [] and where == url
    _, saved, _ = logs.download_rides(url, [1], tmp_path / "link")
    assert [s.fetched.path.name for s in saved] == ["ride-0001.bin"] and saved[0].npz.is_file()
    _, offline, _ = logs.download_rides(board_dir=logged, wanted=[1], out=tmp_path / "dump")
    assert offline[0].fetched.path.read_bytes() == saved[0].fetched.path.read_bytes()
    with pytest.raises(UserError, match="ride 9 is not on"):
        logs.download_rides(board_dir=logged, wanted=[9], out=tmp_path)
