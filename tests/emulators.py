"""``mrs emulator`` as a process on a real pseudo-terminal, and the in-process rides a
ride through it must equal, for the tests that drive the link end to end."""
import functools
import subprocess
import sys
from pathlib import Path

from firmware.app import main as firmware
from tools.bench import recording, scenarios

ROOT = Path(__file__).resolve().parents[1]


class Emulator:
    def __init__(self, tmp, *args):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "tools.cli", "emulator", "--board-dir", str(tmp), *args],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        assert " on " in line, line + self.proc.stderr.read()
        self.url = line.split(" on ")[1].strip()

    def stop(self):
        """Stop it; what it said on stderr."""
        self.proc.terminate()
        _, err = self.proc.communicate(timeout=20)
        assert self.proc.returncode == 0, err
        assert "Traceback" not in err, err
        return err


@functools.cache
def in_process(name, strategy, seed, duration, revision=1):
    """The indices and DAC writes of the bench's ride of that scenario in process."""
    writes = []

    def instrument(board):
        write = board.dac.write

        def logged(code, power_down=0):
            writes.append((code, power_down))
            write(code, power_down)
        board.dac.write = logged
    rec = recording.ride(scenarios.SCENARIOS[name], strategy, seed, duration,
                         recording.user_block(seed, strategy, revision=revision), instrument,
                         revision=revision)
    return rec.indices(), writes


def logged_ride(folder, name, strategy, seed, duration):
    """The bench's ride of that scenario in process in a board folder of its own, the
    firmware logging as it does by default; the board (closed) and its ride's pages."""
    folder.mkdir()
    board = recording.board_for(folder, scenarios.SCENARIOS[name], seed, recording.user_block(seed, strategy))
    board.boot(firmware)
    rec = recording.Recording(board, scenarios.SCENARIOS[name], duration)
    while not rec.complete:
        board.frame()
        rec.after_frame()
    pages = list(board.main_loop.__self__.logger.ring.rides[1].pages)
    board.close()
    return board, pages
