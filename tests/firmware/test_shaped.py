"""The shaped strategy's Q14 cascade against its float reference (scipy's sosfilt) on a
recorded sensor trace, within the quantisation bound worked out from the coefficients:
the input's truncation to 8 mm/s² steps (< 1 step) through the whole cascade, and each
section's rounding (< 1 step, fraction saved) through (1 − z⁻¹)/A(z) and the sections
after it (l1 norms of the impulse responses), times sh_gain, plus 1 mA for the current's
rounding."""
import numpy as np
import pytest
from scipy import signal

import float_reference as ref
from emulator.plant.ride import Ride
from emulator.plant.road import Iso8608
from firmware import control, fixed
from firmware.control.shaped import NAMES
from firmware.params import Params
from firmware.sensing import Pipeline
from test_strategies import PERIOD_NS, calibrated, record

# two designs of mrs design shape (K = 30ω·s/(s² + 0.5ω·s + ω²), ω = 2π·4 Hz): one band
# 2-6 Hz with two sections; bands 1-3 and 5-9 Hz with three
DESIGNS = {
    "two": (300.0, [(1495, -2394, 916, -31795, 15429), (11225, -22190, 10995, -32460, 16105),
                    (16384, 0, 0, 0, 0)]),
    "three": (300.0, [(16236, -32302, 16076, -32361, 15983), (16388, -32604, 16226, -32505, 16140),
                      (16381, -32604, 16225, -32641, 16259)]),
}


@pytest.fixture(scope="module")
def trace(tmp_path_factory):
    road = Ride(road=Iso8608("C", seed=8), speed_ms=5.0)
    return calibrated(tmp_path_factory), record(tmp_path_factory.mktemp("road"), road, 3.0)


def sos_of(coefficients):
    return np.array([[b0, b1, b2, 1 << 14, a1, a2] for b0, b1, b2, a1, a2 in coefficients], float) / (1 << 14)


@pytest.mark.parametrize("design", DESIGNS)
def test_shaped_follows_its_float_law_within_the_quantisation_bound(trace, design):
    offsets, codes = trace
    gain, coefficients = DESIGNS[design]
    p = Params()
    p.set("firm_ma", 2000)
    p.set("sh_gain", int(gain * 10))
    for names, coeffs in zip(NAMES, coefficients):
        for n, v in zip(names, coeffs):
            p.set(n, v)
    was = fixed.checking(True)
    try:
        pipe = Pipeline(offsets, PERIOD_NS, 1000)
        law = control.make("shaped", p, PERIOD_NS)
        got, a_saddle = [], []
        for c in codes.tolist():
            s = pipe.step(c)
            a_saddle.append(s.a_saddle)
            got.append(law.command(s))
    finally:
        fixed.checking(was)
    got = np.array(got)
    want = ref.shaped({"a_saddle": np.array(a_saddle, float)}, p.values)
    sos = sos_of(coefficients)
    imp = np.r_[1.0, np.zeros(8191)]
    after = [np.abs(signal.sosfilt(sos[j + 1:], signal.lfilter([1, -1], [1, *sos[j, 4:]], imp))
                    if j + 1 < len(sos) else signal.lfilter([1, -1], [1, *sos[j, 4:]], imp)).sum()
             for j in range(len(sos))]
    steps = np.abs(signal.sosfilt(sos, imp)).sum() + sum(after)
    bound = gain * 10 * steps / 1250 + 1
    inside = (want > p["soft_ma"]) & (want < p["firm_ma"])
    assert inside.mean() > 0.3                      # the law does move the current
    assert np.abs(got - want).max() <= bound, (np.abs(got - want).max(), bound)


def test_the_current_is_bias_minus_gain_times_the_filtered_acceleration():
    """Units, independently of the float law: pass-through sections, 1 m/s² in and
    sh_gain 10.0 mA per m/s² give bias − 10 mA; −1 m/s², bias + 10 mA."""
    p = Params()
    p.set("firm_ma", 2000)
    p.set("sh_gain", 100)                           # 0.1 mA per m/s² a unit
    law = control.make("shaped", p, PERIOD_NS)
    s = type("S", (), {})()
    for a, want in ((1000, 490), (-1000, 510), (0, 500)):
        s.a_saddle = a
        for _ in range(3):
            got = law.command(s)
        assert got == want, (a, got)


def test_a_section_saturates_at_int16_and_does_not_wrap():
    """A section of gain ~2 on a large input: its output holds at ±32767 (sat16), never
    wraps to the other sign, and its kept fraction does not carry the overflow."""
    from firmware.dsp.biquad import Biquad
    was = fixed.checking(True)
    try:
        q = Biquad(32767, 0, 0, 0, 0)
        outs = [q.step(30000) for _ in range(5)] + [q.step(-30000) for _ in range(5)] + [q.step(100)]
    finally:
        fixed.checking(was)
    assert outs[:5] == [32767] * 5 and outs[5:10] == [-32768] * 5
    assert outs[10] == (32767 * 100) >> 14          # 199: no fraction left from a clipped sum
