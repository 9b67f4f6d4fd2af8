"""Calibration refuses what is not a live sensor on a bike at rest, names the channel and
keeps the old offsets; no offset it can save, or load, ever overflows the pipeline."""
import binascii
import struct

import pytest
from hypothesis import given, settings, strategies as st

import hal
from emulator.board import EmulatedBoard
from firmware import calibration, fixed
from firmware.app import main as firmware
from emulator.sensors.memsic import OFFSET
from firmware.sensing import Pipeline
from tools.bench import scenarios


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A user block with a good calibration made at rest."""
    folder = tmp_path_factory.mktemp("cal")
    board = EmulatedBoard(folder, seed=5)
    board.boot(firmware)
    app = board.main_loop.__self__
    app.request_calibration()
    board.run(0.6)
    assert app.calibration_message == "calibrated" and app.calibrated
    board.close()
    return (folder / "userblock.bin").read_bytes(), app.offsets


def calibrate(tmp_path, block, fault=None, channel=2, ride=None):
    (tmp_path / "userblock.bin").write_bytes(block)
    board = EmulatedBoard(tmp_path, ride=ride, seed=5)
    board.boot(firmware)
    app = board.main_loop.__self__
    if fault:
        board.inject_fault(channel, fault)
    board.run(0.05)
    app.request_calibration()
    board.run(0.6)
    return board, app


@pytest.mark.parametrize("fault,why", [("railed", "bars_z railed"), ("disconnected", "bars_z discon."),
                                       ("stuck", "bars_z stuck"), ("noisy", "bars_z noisy")])
def test_a_broken_sensor_is_refused_by_name_and_the_old_offsets_stay(tmp_path, good, fault, why):
    block, offsets = good
    board, app = calibrate(tmp_path, block, fault)
    assert app.calibration_message == why and len(why) <= hal.LCD_COLS
    assert calibration.load(board.nvm) == offsets == app.offsets
    assert (tmp_path / "userblock.bin").read_bytes() == block
    board.run(0.1)                                      # the tick goes on, on the old offsets


def test_a_moving_bike_is_refused(tmp_path, good):
    block, offsets = good
    board, app = calibrate(tmp_path, block, ride=scenarios.SCENARIOS["iso-c-5"].ride())
    assert app.calibration_message == "bike moving" and calibration.load(board.nvm) == offsets


def test_a_sensor_mounted_wrong_is_refused(tmp_path, good):
    block, offsets = good
    (tmp_path / "userblock.bin").write_bytes(block)
    board = EmulatedBoard(tmp_path, seed=5)
    board.sensors.sens[OFFSET, hal.CH_REAR_X] += 0.4       # 0.4 g off: mounted wrong
    board.boot(firmware)
    app = board.main_loop.__self__
    app.request_calibration()
    board.run(0.6)
    assert app.calibration_message == "rear_x offset" and calibration.load(board.nvm) == offsets


def test_a_stored_offset_out_of_range_does_not_load(tmp_path):
    """An older firmware saved whatever it measured (a railed channel: 28622)."""
    offsets = [10, -20, 28622, 0, 5, 5, 5, 5]
    body = struct.pack("<8h", *offsets)
    block = bytearray(b"\xff" * hal.NVM_SIZE)
    block[calibration.NVM_OFFSETS[0]:calibration.NVM_OFFSETS[0] + calibration.RECORD.size] = \
        struct.pack("<I", 0x4D524331) + body + struct.pack("<I", binascii.crc32(body))
    (tmp_path / "userblock.bin").write_bytes(bytes(block))
    board = EmulatedBoard(tmp_path)
    board.boot(firmware)
    app = board.main_loop.__self__
    assert not app.calibrated and app.offsets == [0] * 8 and app.calibration_message == "not calibrated"
    board.run(0.1)
    assert app.overruns == 0
    good = [10, -20, 1000, 0, 5, 5, 5, 5]                # the same record, in range: it loads
    body = struct.pack("<8h", *good)
    block[calibration.NVM_OFFSETS[0]:calibration.NVM_OFFSETS[0] + calibration.RECORD.size] = \
        struct.pack("<I", 0x4D524331) + body + struct.pack("<I", binascii.crc32(body))
    (tmp_path / "userblock.bin").write_bytes(bytes(block))
    assert calibration.load(EmulatedBoard(tmp_path).nvm) == good


@settings(max_examples=100, deadline=None)
@given(st.lists(st.integers(-calibration.MAX_OFFSET, calibration.MAX_OFFSET), min_size=8, max_size=8),
       st.lists(st.tuples(st.lists(st.integers(-0x8000, 0x7FFF), min_size=8, max_size=8),
                          st.integers(1, 120)), min_size=1, max_size=8))
def test_no_loadable_offset_overflows_the_pipeline(offsets, runs):
    """Every offset a record can hold and load, against any codes held for up to 120
    ticks at a time (a broken sensor swinging rail to rail): every intermediate inside
    its declared width (checking mode)."""
    was = fixed.checking(True)
    try:
        pipe = Pipeline(offsets, 1_000_434, 1000)
        for codes, ticks in runs:
            for _ in range(ticks):
                pipe.step(codes)
    finally:
        fixed.checking(was)


def test_the_thresholds_of_a_calibration():
    """Synthetic scans at and around each limit (no board): what is refused and why."""
    def result(scans):
        cal = calibration.Calibration()
        for codes in scans:
            cal.add(codes)
        return cal.result()

    rest = [4089 if ch % 2 == 0 else 0 for ch in range(8)]

    def with_ch(ch, values):
        return [[v if c == ch else rest[c] + (i % 3) for c in range(8)] for i, v in enumerate(values)]
    n = calibration.SAMPLES
    assert result(with_ch(0, [4089 + (i % 3) for i in range(n)]))[1] is None
    assert result(with_ch(3, [31999 if i == 7 else 1 for i in range(n)]))[1] is None
    assert result(with_ch(3, [32000 if i == 7 else 1 for i in range(n)]))[1] == "bars_x railed"
    assert result(with_ch(5, [-32000 if i == 7 else 1 for i in range(n)]))[1] == "saddle_x discon."
    # a square wave of ±a has an rms of a: just under and just over the noise limit
    quiet = calibration.NOISY_RMS - 2
    loud = calibration.NOISY_RMS + 2
    assert result(with_ch(1, [quiet if i % 2 else -quiet for i in range(n)]))[1] is None
    assert result(with_ch(1, [loud if i % 2 else -loud for i in range(n)]))[1] == "front_x noisy"
    offset = calibration.MAX_OFFSET
    assert result(with_ch(6, [4089 + offset + (i % 3) - 1 for i in range(n)]))[0] is not None
    assert result(with_ch(6, [4089 + offset + 2 + (i % 3) for i in range(n)]))[1] == "rear_z offset"
