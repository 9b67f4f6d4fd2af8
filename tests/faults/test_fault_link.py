"""The serial line's faults, on a real pty to an ``mrs emulator`` in app mode whose line
drops and corrupts bytes (0.2 % of them each way): parameter round trips and ride downloads must
come out exact, however many requests had to be sent again; and a host that vanishes
(killed, no goodbye) in the middle of a download leaves a board that answers the next
host, which resumes the download to the exact bytes."""
import os
import random
import signal
import subprocess
import sys
import time

import pytest

from firmware.params import TABLE
from protocol import commands as C
from protocol.commands import Cmd
from protocol.transport import Client
from tests.faults.boards import logging_board
from tests.faults.ledger import PLAN
from tests.firmware.test_logger import ride_bytes
from tests.emulators import ROOT, Emulator
from tests.tools.test_logs_cli import mrs
from tools.field.parameters import BoardParams

TUNABLE = [p for p in TABLE if p.name not in ("strategy", "tick_hz", "watchdog", "log_auto")]


def served(folder, seconds, *line):
    """(emulator, ride 1's bytes): a board with ride 1 (``seconds`` at 1 kHz) on its chip,
    served in app mode over a line with ``line``'s impairments."""
    board, app = logging_board(folder, 1)
    board.run(seconds)
    app.logger.stop()
    board.run(0.2)
    data = ride_bytes(board, app.logger.ring.rides[1])
    board.close()
    return Emulator(folder, "--mode", "app", *line), data


@pytest.fixture(scope="module")
def noisy(tmp_path_factory):
    e, data = served(tmp_path_factory.mktemp("noisy") / "board", 2.0, "--drop", "0.002", "--corrupt", "0.002")
    yield e, data
    e.stop()


@pytest.fixture(scope="module")
def long_ride(tmp_path_factory):
    e, data = served(tmp_path_factory.mktemp("long") / "board", 10.0)
    yield e, data
    e.stop()


def test_parameters_and_downloads_on_a_line_that_drops_and_corrupts(noisy, tmp_path, ledger):
    e, data = noisy
    rng = random.Random("line")
    resent = 0
    with Client(e.url, timeout_s=0.2, retries=20) as client:
        board = BoardParams(client)
        rows = {r.name: r for r in board.rows()}
        for k in range(PLAN["line drop and corruption"] - 1):
            p = rng.choice(TUNABLE)
            value = rng.choice([v for v in (rng.randint(p.min, p.max), p.min, p.max) if p.allows(v)])
            was = client.link.resent_frames
            board.set(rows[p.name], value)
            got = C.PARAM_VALUE.unpack(client.call(Cmd.PARAM_GET, C.PARAM_ID.pack(id=p.id)))
            assert got == {"id": p.id, "value": value}, (k, p.name)
            ledger.write("line drop and corruption", True,
                         outcome="exact" + (", requests sent again" if client.link.resent_frames > was else ""))
        resent = client.link.resent_frames
    p = mrs("logs", "download", "--port", e.url, "1", "--out", tmp_path, "--timeout", "0.2", timeout=300)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "ride-0001.bin").read_bytes() == data
    assert resent > 0 and "requests sent again" in p.stdout        # the line was noisy indeed
    ledger.write("line drop and corruption", True, outcome="download exact, CRC-32 verified")


def test_a_host_that_vanishes_mid_download(long_ride, tmp_path, ledger):
    """Killed at 921600 baud (the board left at that rate: the next host, coming at once at
    115200, must find it there) and at 115200."""
    e, data = long_ride
    rng = random.Random("vanish")
    for k in range(PLAN["host vanishes mid-transfer"]):
        out = tmp_path / str(k)
        part = out / "ride-0001.bin.part"
        baud = ("921600", "115200")[k % 2]
        proc = subprocess.Popen(
            [sys.executable, "-m", "tools.cli", "logs", "download", "--port", e.url, "1", "--out", str(out),
             "--baud", baud], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        at = rng.uniform(0.1, 0.7) * len(data)
        deadline = time.monotonic() + 120
        while not (part.exists() and part.stat().st_size >= at):
            assert proc.poll() is None and time.monotonic() < deadline, k
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)               # gone: no goodbye, the line left as it was
        proc.wait()
        kept = part.stat().st_size
        p = mrs("logs", "download", "--port", e.url, "1", "--out", out, timeout=300)
        assert p.returncode == 0, (k, baud, p.stderr)
        assert (out / "ride-0001.bin").read_bytes() == data, k
        assert f"resumed at {kept}" in p.stdout, (k, p.stdout)
        ledger.write("host vanishes mid-transfer", True,    # the board's time is not ours to see
                     outcome=f"killed at {baud} baud: the next host resumed and verified")
