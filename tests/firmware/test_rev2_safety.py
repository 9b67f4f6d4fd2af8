"""Board revision 2 in the firmware's calibration and sensor monitor: its ±16 g axles may
read what would be a fault on rev 1, its potentiometer is only ever railed, and a
calibration belongs to the revision it was made on."""
import pytest
from hypothesis import given, strategies as st

import hal
from firmware import calibration, safety
from firmware.safety import CONFIRM_TICKS, FAULT_IMPLAUSIBLE, FAULT_RAILED, FAULT_STUCK, SensorMonitor
from test_safety_params import RamNvm

STROKE_REST = -18000                     # the potentiometer at about 20 mm of stroke


def live2(k):
    """Healthy rev-2 codes: 1 g on the vertical axes in each part's codes, 0 on X, a
    little noise on the accelerometers; the potentiometer still."""
    codes = []
    for ch in range(8):
        per_g = hal.ACCEL16_CODES_PER_G if ch in hal.AXLE16_CHANNELS else hal.ACCEL_CODES_PER_G
        codes.append((per_g if ch % 2 == 0 else 0) + (k * 7 + ch * 3) % 11)
    codes[hal.CH_STROKE] = STROKE_REST
    return codes


def test_the_adxl326_scale_is_the_data_sheets():
    # 57 mV/g at 3 V, ×2 onto COM, 32768 codes in 2.5 V
    assert hal.ACCEL16_CODES_PER_G == 1494 and hal.ACCEL16_MV_PER_G == 2 * 57


def test_rev2_calibration_zeroes_the_axles_and_leaves_the_potentiometer_absolute():
    cal = calibration.Calibration(2)
    for k in range(calibration.SAMPLES):
        cal.add(live2(k % 3))             # the potentiometer holds its code: no "stuck"
    offsets, why = cal.result()
    assert why is None
    assert offsets[hal.CH_STROKE] == 0
    # the rest are each channel's mean noise, rounded: 1 g taken off in its own part's codes
    noise = [[((k % 3) * 7 + ch * 3) % 11 for k in range(calibration.SAMPLES)] for ch in range(8)]
    want = [round(sum(n) / len(n) + 1e-9) for n in noise]
    assert [o for ch, o in enumerate(offsets) if ch != hal.CH_STROKE] == \
        [w for ch, w in enumerate(want) if ch != hal.CH_STROKE]


@pytest.mark.parametrize("code, why", [(32500, "stroke railed"), (-32700, "stroke discon.")])
def test_rev2_calibration_refuses_a_railed_potentiometer(code, why):
    cal = calibration.Calibration(2)
    for k in range(calibration.SAMPLES):
        codes = live2(k)
        codes[hal.CH_STROKE] = code
        cal.add(codes)
    assert cal.result() == (None, why)


def test_a_calibration_is_the_revisions_it_was_made_on():
    nvm = RamNvm()
    calibration.save(nvm, [5] * 8, 1)
    assert calibration.load(nvm, 1) == [5] * 8 and calibration.load(nvm, 2) is None
    calibration.save(nvm, [0, 0, 3, 3, 3, 3, 2, 2], 2)
    assert calibration.load(nvm, 2) == [0, 0, 3, 3, 3, 3, 2, 2] and calibration.load(nvm, 1) is None


def run(monitor, codes, ticks):
    for _ in range(ticks):
        monitor.check(list(codes))
    return monitor.faults


def test_an_axle_at_13_g_is_a_reading_on_rev2_and_a_fault_on_rev1():
    codes = live2(0)
    codes[hal.CH_REAR_Z] = 20000                       # 13.4 g on the ADXL326
    assert run(SensorMonitor(calibration.expected(2)[:1] + (0,) * 7, 2), codes, 3) == 0
    rev1 = [c if ch != hal.CH_STROKE else 0 for ch, c in enumerate(codes)]
    assert run(SensorMonitor([4089, 0] * 4, 1), rev1, 3) & FAULT_IMPLAUSIBLE


def test_rev2_axle_past_its_saturation_is_implausible():
    codes = live2(0)
    codes[hal.CH_FRONT_Z] = 31000
    m = SensorMonitor([0] * 8, 2)
    assert run(m, codes, CONFIRM_TICKS - 1) == 0
    assert run(m, codes, 1) == FAULT_IMPLAUSIBLE | (1 << hal.CH_FRONT_Z)


def test_the_potentiometer_may_hold_its_code_but_not_sit_on_a_rail():
    m = SensorMonitor([0] * 8, 2)
    for k in range(50):                                # a bike standing: the stroke still
        m.check(live2(k))
    assert m.faults == 0
    codes = live2(0)
    codes[hal.CH_STROKE] = -32768                      # its wiper off the track
    assert run(m, codes, CONFIRM_TICKS) == FAULT_RAILED | (1 << hal.CH_STROKE)


def test_a_stuck_axle_is_still_caught_on_rev2():
    m = SensorMonitor([0] * 8, 2)
    codes = live2(0)
    assert run(m, codes, safety.STUCK_TICKS) & FAULT_STUCK


def counts_outside(codes, revision):
    m = SensorMonitor([0] * 8, revision)
    implausible, _ = safety.limits(revision)
    m.check(codes)
    assert m.bad == [0 if -lim < c < lim else 1 for c, lim in zip(codes, implausible)]


@given(st.lists(st.integers(-32768, 32767), min_size=8, max_size=8), st.sampled_from((1, 2)))
def test_a_tick_counts_exactly_the_channels_outside_their_windows(codes, revision):
    counts_outside(codes, revision)


# the windows' edges either side, and the ADC's negative end of scale (a 16-bit |−32768|)
EDGES = [(codes, rev) for rev in (1, 2) for lim in sorted(set(safety.limits(rev)[0]))
         for codes in ([lim] * 8, [-lim] * 8, [lim - 1] * 8, [1 - lim] * 8, [-32768] * 8)]


@pytest.mark.parametrize("codes, revision", EDGES)
def test_at_the_windows_edges(codes, revision):
    counts_outside(codes, revision)
