"""The identify strategy's excitation against independent references: scipy's own
maximal-length shift register, np.sin, and the spectrum it is meant to have."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import signal

import float_reference as ref
from firmware import fixed
from firmware.control.identify import TAPS, Identify, sine_q15
from firmware.params import Params
from firmware.sensing import Signals

PERIOD_NS = 1_000_434


def commands(params, n):
    was = fixed.checking(True)
    try:
        law = Identify(params, PERIOD_NS)
        s = Signals()
        return np.array([law.command(s) for _ in range(n)])
    finally:
        fixed.checking(was)


def params(**values):
    p = Params()
    for k, v in values.items():
        p.set(k, v)
    return p


@pytest.mark.parametrize("bits", sorted(TAPS))
def test_every_register_is_maximal_length(bits):
    """Period exactly 2^n − 1 with 2^(n−1) ones: the taps are a primitive polynomial's."""
    law = Identify(params(), PERIOD_NS)
    law.bits, law.taps, law.register, law.hold = bits, TAPS[bits], (1 << bits) - 1, 1
    period = (1 << bits) - 1
    seq = [law._prbs() > 0 for _ in range(2 * period)]
    assert seq[:period] == seq[period:]
    assert sum(seq[:period]) == 1 << (bits - 1)
    assert all(seq[:period] != seq[d:period + d] for d in range(1, period) if period % d == 0)


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 2000), st.integers(10, 5000))
def test_the_prbs_covers_its_band(lo, hi):
    """What the band promises, stated as time: a bit is held no longer than 1/(2.25·f_hi)
    (the sinc² of the bit rate 3 dB down at f_hi or beyond, unless one tick is already
    too long), and a period lasts at least 1/f_lo (or the longest register's)."""
    law = Identify(params(id_lo_hz=lo, id_hi_hz=hi), PERIOD_NS)
    tick_s = PERIOD_NS * 1e-9
    lo_hz, hi_hz = min(lo, hi) / 10, max(lo, hi) / 10
    assert law.hold == 1 or law.hold * tick_s <= 1 / (2.25 * hi_hz)
    assert ((1 << law.bits) - 1) * law.hold * tick_s >= 1 / lo_hz * 0.999 or law.bits == max(TAPS)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 200), st.integers(10, 5000), st.integers(0, 1000), st.integers(0, 2000))
def test_prbs_is_scipys_sequence(lo, hi, amp, mean):
    p = params(id_lo_hz=lo, id_hi_hz=hi, id_amp_ma=amp, id_mean_ma=mean)
    got = commands(p, 3000)
    want = ref.identify({"a_saddle": np.zeros(3000)}, p.values)
    assert np.array_equal(got, want)


@settings(max_examples=15, deadline=None)
@given(st.integers(1, 100), st.integers(100, 4000), st.integers(30, 1000))
def test_multisine_follows_its_float_reference(lo, hi, amp):
    p = params(id_signal=1, id_lo_hz=lo, id_hi_hz=hi, id_amp_ma=amp, id_mean_ma=1000)
    got = commands(p, 3000)
    want = ref.identify({"a_saddle": np.zeros(3000)}, p.values)
    assert np.abs(got - want).max() <= 1.5


def test_sine_table_within_its_interpolation_bound():
    phases = np.random.default_rng(3).integers(0, 1 << 32, 20000)
    got = np.array([sine_q15(int(x)) for x in phases])
    want = 32767 * np.sin(2 * np.pi * phases / 2 ** 32)
    assert np.abs(got - want).max() <= 3.5    # (π/128)²/8 of 32767 = 2.47, table and output rounding


@pytest.mark.parametrize("kind", [0, 1])
def test_power_lies_in_the_band(kind):
    """Default band 0.5-30 Hz: PRBS flat within 3 dB over it; the multisine's power all in it."""
    p = params(id_signal=kind)
    x = commands(p, 60000).astype(float)
    # bins of 1 Hz: each holds several of the PRBS's lines (0.28 Hz apart here)
    f, pxx = signal.welch(x - x.mean(), fs=1e9 / PERIOD_NS, nperseg=1024)
    band = (f >= 0.5) & (f <= 30)
    if kind == 0:
        level = pxx[band & (f >= 1)]
        assert 10 * np.log10(level.max() / level.min()) < 3.5
    else:
        assert pxx[(f >= 0.4) & (f <= 32)].sum() / pxx[f > 0].sum() > 0.95
    assert abs(x.mean() - 500) < 25 and x.min() >= 100 and x.max() <= 900
    assert x.std() > 200                            # it swings (±400 mA), not a held mean


def test_after_its_length_the_mean_is_held():
    p = params(id_length_s=2)
    got = commands(p, 2500)
    ticks = 2 * 10 ** 9 // PERIOD_NS
    assert len(set(got[:ticks])) == 2 and set(got[ticks:]) == {500}
