"""``mrs logs report`` scores a logged ride as the bench scores its rides: the ISO 2631-1
check value on a pure tone, the same ride logged at 200 Hz and at 1 kHz, and the bench's
own index of that ride (taken on the plant's true saddle acceleration)."""
import numpy as np
import pytest

import hal
from firmware.app import main as firmware
from tools.bench import recording, scenarios
from tools.logs import ride_report, ridefile
from tools.logs.ridefile import RideFile


def tone_ride(rate_hz, f_hz, amp_ms2, seconds=20.0):
    n = int(seconds * rate_hz)
    dec = 1000 // rate_hz
    t = np.arange(n) * dec / 1000
    codes = np.zeros((n, 8), dtype=np.int16)
    saddle_g = 1.0 + amp_ms2 / ride_report.G * np.sin(2 * np.pi * f_hz * t)
    codes[:, hal.CH_SADDLE_Z] = np.round(saddle_g * hal.ACCEL_CODES_PER_G)
    zeros = np.zeros(n, dtype=np.int64)
    return RideFile(ride=1, start_tick=0, period_ns=1_000_000, rate_hz=rate_hz, version=(0, 7, 0),
                    ticks=np.arange(n) * dec, codes=codes, zero=np.zeros((n, 8), dtype=np.int32),
                    ma=zeros, dac=zeros, strategy=zeros, faults=zeros, pages=1, last=True)


@pytest.mark.parametrize("rate_hz", [200, 500, 1000])
def test_a_tone_at_6_3_hz_weighs_1_054(rate_hz):
    m = ride_report.indices(tone_ride(rate_hz, 6.3, 2.0))
    # ISO 2631-1's check value at 6.3 Hz; the first seconds are the filter settling
    assert m["wk_rms_saddle_ms2"] == pytest.approx(1.054 * 2.0 / np.sqrt(2), rel=0.02)
    assert m["peak_saddle_ms2"] == pytest.approx(2.0, rel=0.01)


def logged_ride(tmp_path, log_hz):
    sc = scenarios.SCENARIOS["iso-c-5"]
    tmp_path.mkdir()
    board = recording.board_for(tmp_path, sc, 1, recording.user_block(1, "skyhook", log_hz=log_hz))
    board.boot(firmware)
    rec = recording.Recording(board, sc, sc.duration_s)
    while not rec.complete:
        board.frame()
        rec.after_frame()
    ride = board.main_loop.__self__.logger.stop()
    board.run(0.05)
    data = b"".join(board.dataflash_chip.page(p) for p in ride.pages)
    board.close()
    return ridefile.decode(data), rec.indices()


def test_a_logged_ride_scores_like_the_bench_ride(tmp_path):
    slow, plant = logged_ride(tmp_path / "200", 200)
    fast, _ = logged_ride(tmp_path / "1000", 1000)
    a, b = ride_report.indices(slow), ride_report.indices(fast)
    assert a["wk_rms_saddle_ms2"] == pytest.approx(b["wk_rms_saddle_ms2"], rel=0.01)
    assert a["vdv_saddle"] == pytest.approx(b["vdv_saddle"], rel=0.02)
    # the sensor (its 30 Hz thermal low-pass, its ±2 g range) reads a little less than
    # the plant's true saddle acceleration
    assert 0.85 < a["wk_rms_saddle_ms2"] / plant["wk_rms_saddle_ms2"] < 1.0
