"""The emulated board: boots a firmware it is given, runs it in simulated time on the chip
models and the plant, resets it by watchdog; its HAL devices end to end."""
import ast
from pathlib import Path

import numpy as np
import pytest

import hal
from emulator.board import EmulatedBoard
from emulator.plant import layout as L
from emulator.plant.ride import Ride
from emulator.plant.road import HalfSineBump, Iso8608

ROOT = Path(__file__).resolve().parents[1]


class Recorder:
    """A test firmware: scans the ADC every tick, commands a fixed DAC code, kicks the
    watchdog from its main loop for ``kick_ticks`` ticks (forever by default)."""

    def __init__(self, code=0, kick_ticks=None, rate=1000):
        self.code, self.kick_ticks, self.rate = code, kick_ticks, rate
        self.scans, self.periods, self.boots = [], [], 0

    def __call__(self, board):
        self.boots += 1
        self.reset_cause = board.watchdog.reset_cause()
        ticks = [0]

        def tick():
            self.scans.append(board.adc.scan())
            board.dac.write(self.code)
            ticks[0] += 1

        self.periods.append(board.timer.start(self.rate, tick))
        board.watchdog.start(0)

        def main_loop():
            if self.kick_ticks is None or ticks[0] < self.kick_ticks:
                board.watchdog.kick()
        return main_loop


def test_boots_and_ticks_at_the_quantized_period(tmp_path):
    fw = Recorder()
    board = EmulatedBoard(tmp_path)
    board.boot(fw)
    board.run(0.5)
    assert fw.periods == [1_000_434]
    assert board.timer.ticks() == len(fw.scans) == round(0.5 / 1.000434e-3)


def test_accelerometer_chain_reads_one_g_on_the_vertical_axes_at_rest(tmp_path):
    fw = Recorder()
    board = EmulatedBoard(tmp_path, seed=7)
    board.boot(fw)
    board.run(0.3)
    codes = np.array(fw.scans[-100:]).mean(axis=0)
    g = codes / hal.ACCEL_CODES_PER_G
    assert np.all(np.abs(g[0::2] - 1.0) < 0.16)   # unit gain ±5 %, offset ±0.1 g
    assert np.all(np.abs(g[1::2]) < 0.12)         # the frame pitches a little under sag


def test_dac_code_reaches_the_coil(tmp_path):
    fw = Recorder(code=2048)                       # 2.5 V into the W-Box → 1.0 A
    board = EmulatedBoard(tmp_path)
    board.boot(fw)
    board.run(0.1)
    assert board.dac_chip.vout == pytest.approx(2.5)
    assert board.plant.S[0, L.DRV] == pytest.approx(1.0, rel=1e-3)
    assert board.plant.S[0, L.U] == pytest.approx(1.0, rel=1e-3)


def test_runs_are_deterministic_for_a_seed(tmp_path):
    ride = Ride(road=Iso8608("C", seed=2), speed_ms=5.0)
    runs = []
    for k, seed in enumerate((11, 11, 12)):
        fw = Recorder(code=1000)
        board = EmulatedBoard(tmp_path / str(k), ride=ride, seed=seed)
        board.boot(fw)
        board.run(0.5)
        runs.append(np.array(fw.scans))
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_the_bump_shows_on_the_front_then_the_rear_axle(tmp_path):
    fw = Recorder()
    speed = 4.0
    board = EmulatedBoard(tmp_path, ride=Ride(road=HalfSineBump(0.04, 0.3, 0.4), speed_ms=speed))
    board.boot(fw)
    board.run(1.0)
    z = np.array(fw.scans)
    front = np.argmax(np.abs(z[:, hal.CH_FRONT_Z] - z[0, hal.CH_FRONT_Z]))
    rear = np.argmax(np.abs(z[:, hal.CH_REAR_Z] - z[0, hal.CH_REAR_Z]))
    assert 100 < front < 200                       # the bump spans 0.4-0.7 m: 100-175 ms
    assert (rear - front) * 1e-3 == pytest.approx(1.07 / speed, abs=0.01)   # wheelbase delay


def test_watchdog_resets_a_firmware_that_stops_kicking(tmp_path):
    fw = Recorder(kick_ticks=100)                  # stops kicking after ~0.1 s; timeout 0.25 s
    board = EmulatedBoard(tmp_path)
    board.boot(fw)
    board.run(0.3)
    assert fw.boots == 1
    board.run(0.1)
    assert fw.boots == 2 and board.watchdog_resets == 1 and fw.reset_cause
    assert board.now() == pytest.approx(0.4, abs=0.002)


def test_dataflash_nvm_lcd_and_buttons_through_the_hal(tmp_path):
    board = EmulatedBoard(tmp_path)
    board.boot(lambda b: (lambda: None))
    df = board.dataflash
    assert df.ident() == hal.DF_ID and df.status() & 0x80
    df.write_buffer(0, 0, b"ride 1")
    df.program(0, 17)
    assert not df.status() & 0x80                  # busy programming
    board.run(0.05)
    assert df.read_page(17, 0, 6) == b"ride 1"
    board.nvm.write(100, b"calib")
    board.lcd.init()
    board.lcd.write(0, 0, "MRS ready")
    board.lcd.write(1, 10, "1000Hz")
    assert board.lcd_text() == ["MRS ready       ", "          1000Hz"]
    board.press(hal.BTN_OK, hold_s=0.2)
    board.run(0.05)
    assert board.buttons.read() == hal.BTN_OK
    board.close()
    again = EmulatedBoard(tmp_path)
    assert again.nvm.read(100, 5) == b"calib"
    assert again.dataflash_chip.page(17)[:6] == b"ride 1"


def imports(package):
    for path in (ROOT / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                yield path, [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                yield path, [(node.module or "").split(".")[0]]


def test_layering():
    ours = {"hal", "firmware", "emulator", "protocol", "tools"}
    for path, names in imports("emulator"):
        assert "firmware" not in names and "tools" not in names, path
    for path, names in imports("hal"):
        assert not ours & set(names) - {"hal"}, path


@pytest.mark.parametrize("name, size", [("userblock.bin", 4096), ("dataflash.bin", 8192 * 1056),
                                        ("dataflash.wear", 4 * (2 * 8192 + 33 + 1)),
                                        ("flash.bin", 512 * 1024)])
def test_a_board_file_of_the_wrong_size_is_refused_not_wiped(tmp_path, name, size):
    """A truncated or foreign file in a board folder stops the board with one line naming
    it; its bytes stay as they were (issue: they used to be overwritten with 0xFF)."""
    from emulator import bootloader
    from emulator.board_files import BoardFileError
    from tests.tools.test_logs_cli import mrs
    keep = bytes(range(256)) * 3 + b"rides"
    (tmp_path / name).write_bytes(keep)
    with pytest.raises(BoardFileError, match=name):
        board = EmulatedBoard(tmp_path)
        bootloader.flash_of(board)
    assert (tmp_path / name).read_bytes() == keep
    p = mrs("emulator", "--mode", "app", "--board-dir", tmp_path)
    assert p.returncode == 2 and name in p.stderr and len(p.stderr.splitlines()) == 1, p.stderr
    assert (tmp_path / name).read_bytes() == keep
    whole = (keep * (size // len(keep) + 1))[:size]       # the right size: taken as it is
    if name == "dataflash.wear":                          # … with a page-size word it knows
        whole = whole[:-4] + bytes(4)
    (tmp_path / name).write_bytes(whole)
    board = EmulatedBoard(tmp_path)
    bootloader.flash_of(board)
    board.close()
    assert (tmp_path / name).read_bytes() == whole


def test_no_flipped_bit_in_the_dataflash_page_size_word_is_obeyed(tmp_path):
    """One flipped bit must not reconfigure the emulated chip (the firmware would then
    refuse to log at all): the word is a mark, every one-bit change of 0 or of the mark is
    refused, naming the file and leaving it as it was."""
    from emulator.board_files import BoardFileError
    from emulator.chips.at45db642d import POWER_OF_TWO
    EmulatedBoard(tmp_path).close()
    wear = tmp_path / "dataflash.wear"
    data = bytearray(wear.read_bytes())
    for word in (0, POWER_OF_TWO):
        for bit in range(32):
            data[-4:] = (word ^ (1 << bit)).to_bytes(4, "little")
            wear.write_bytes(bytes(data))
            with pytest.raises(BoardFileError, match="dataflash.wear: its page-size word"):
                EmulatedBoard(tmp_path)
            assert wear.read_bytes() == bytes(data)
    data[-4:] = POWER_OF_TWO.to_bytes(4, "little")
    wear.write_bytes(bytes(data))
    assert EmulatedBoard(tmp_path).dataflash_chip.page_size == 1024
