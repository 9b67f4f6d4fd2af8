"""``mrs reset`` against ``mrs emulator`` on a real pty, and the emulator's stable link to
its pty in the board folder."""
import os

from protocol import commands as C
from protocol.commands import Cmd
from protocol.transport import Client
from tests.emulators import Emulator
from tests.tools.test_logs_cli import mrs

# the link's patience for an emulator that shares two busy cores with the rest of the
# suite (the default's 5 × 0.25 s once ran out there); what is tested is the reset
PATIENT = ("--timeout", "1", "--retries", "10")


def test_reset_into_the_bootloader_and_back_and_the_stable_link(tmp_path):
    folder = tmp_path / "board"
    e = Emulator(folder, "--mode", "app")
    try:
        link = folder / "tty"
        assert os.path.realpath(link) == os.path.realpath(e.url)
        with Client(str(link)) as client:                   # the same path at every start
            assert client.call(Cmd.PING, b"by link") == b"by link"
        p = mrs("reset", "--port", link, "--bootloader", *PATIENT)
        assert p.returncode == 0 and "runs its bootloader, 1.0.0" in p.stdout, p.stderr
        p = mrs("reset", "--port", link, "--bootloader", *PATIENT)    # there already: it stays
        assert p.returncode == 0 and "runs its bootloader, 1.0.0" in p.stdout, p.stderr
        p = mrs("logs", "list", "--port", link)             # the way out is said
        assert p.returncode == 2 and f"mrs reset --port {link} boots its application" in p.stderr, p.stderr
        p = mrs("reset", "--port", e.url, *PATIENT)
        assert p.returncode == 0 and "runs its application" in p.stdout, p.stderr
        with Client(e.url) as client:
            for _ in range(100):
                client.call(Cmd.PING, b"count me")
            before = C.LINK_STATS.unpack(client.call(Cmd.LINK_STATS))["rx_frames"]
        p = mrs("reset", "--port", e.url, *PATIENT)         # from the application, back into it
        assert p.returncode == 0 and "runs its application" in p.stdout, p.stderr
        with Client(e.url) as client:                       # a new boot counts from 0
            after = C.LINK_STATS.unpack(client.call(Cmd.LINK_STATS))["rx_frames"]
        assert before > 100 > after
    finally:
        e.stop()
    assert not os.path.lexists(folder / "tty")              # no link to a pty that is gone


def test_reset_of_an_agent_or_of_no_board_is_one_line(tmp_path):
    e = Emulator(tmp_path / "agent", "--mode", "agent")
    try:
        p = mrs("reset", "--port", e.url)
        assert p.returncode == 2 and "agent mode" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    finally:
        e.stop()
    p = mrs("reset", "--port", tmp_path / "ttyNONE")
    assert p.returncode == 2 and "no such port" in p.stderr
