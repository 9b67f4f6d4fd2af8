"""The firmware's estimator (firmware/estimator.py) against its float reference and the
plant's truth, on sensor traces of the emulated board of each revision, and its integer
widths at the table's bounds.

Quantization bound: x within lever·(1 µm code + 1) + 0.2 % of its peak (the Q10 lever,
the sag's 2^−8 state fraction), v within 1 % of its peak + 4 mm/s (dt in 2^−19 s, the
Q16 state, the measured rate's whole mm/s).
"""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import float_reference as ref
import hal
from emulator.board import EmulatedBoard
from emulator.plant import layout as L
from emulator.plant.ride import Ride
from emulator.plant.road import Iso8608
from firmware import control, fixed
from firmware.calibration import Calibration
from firmware.estimator import Estimator
from firmware.params import BY_NAME, Params
from firmware.sensing import Pipeline, Signals

PERIOD_NS = 1_000_434
LEVER = BY_NAME["leverage"].default / 1000


def record(folder, ride, seconds, revision, seed=3, code=800):
    """(codes (T, 8), the plant's shock stroke (T,), its rate (T,)) at each tick's start."""
    scans, stroke, rate = [], [], []

    def entry(b):
        def tick():
            scans.append(b.adc.scan())
            stroke.append(float(board.plant.obs[0, L.O_STROKE]))
            rate.append(float(board.plant.obs[0, L.O_STROKE_VEL]))
            b.dac.write(code)
        b.timer.start(1000, tick)
        return lambda: None

    board = EmulatedBoard(folder, ride=ride, seed=seed, revision=revision)
    board.boot(entry)
    board.run(seconds)
    return np.array(scans), np.array(stroke), np.array(rate)


def offsets(folder, revision):
    rest, _, _ = record(folder, Ride(speed_ms=0.0), 0.6, revision)
    cal = Calibration(revision)
    for codes in rest[:512]:
        cal.add(codes.tolist())
    offs, why = cal.result()
    assert why is None, why
    return offs


@pytest.fixture(scope="module")
def traces(tmp_path_factory):
    """Per revision: (revision, offsets, codes, the plant's stroke and its rate)."""
    out = {}
    for rev in (1, 2):
        offs = offsets(tmp_path_factory.mktemp("rest"), rev)
        codes, stroke, rate = record(tmp_path_factory.mktemp("ride"),
                                     Ride(road=Iso8608("D", seed=5), speed_ms=5.0), 4.0, rev)
        out[rev] = rev, offs, codes[1:], stroke[1:], rate[1:]     # before the first frame: no plant yet
    return out


def fixed_run(rev, offs, codes, leverage=BY_NAME["leverage"].default, blend=BY_NAME["est_blend"].default):
    was = fixed.checking(True)
    try:
        pipe = Pipeline(offs, PERIOD_NS, 1000, rev)
        est = Estimator(PERIOD_NS, leverage, blend)
        sig = {k: [] for k in ("a_saddle", "a_rear", "v_saddle", "v_rel", "stroke_um")}
        out = {k: [] for k in ("x", "v", "v_wheel")}
        for c in codes.tolist():
            s = pipe.step(c)
            est.step(s)
            for k in sig:
                sig[k].append(getattr(s, k))
            for k in out:
                out[k].append(getattr(est, k))
        if rev == 1:
            del sig["stroke_um"]
        return {k: np.array(v, dtype=float) for k, v in sig.items()}, {k: np.array(v) for k, v in out.items()}
    finally:
        fixed.checking(was)


# rev 1's estimate does not depend on the leverage or the crossover: one setting
@pytest.mark.parametrize("rev, leverage, blend", [(1, 2075, 3), (2, 2075, 3), (2, 3300, 0), (2, 1400, 8)])
def test_the_estimator_is_its_float_law_within_the_quantization_bound(traces, rev, leverage, blend):
    rev, offs, codes, _, _ = traces[rev]
    sig, got = fixed_run(rev, offs, codes, leverage, blend)
    want = ref.estimator(sig, leverage=leverage / 1000, blend=blend)
    lever = leverage / 1000
    assert np.abs(got["x"] - want["x"]).max() <= lever * 2 + 0.002 * np.abs(want["x"]).max()
    assert np.abs(got["v"] - want["v"]).max() <= 0.01 * np.abs(want["v"]).max() + 4
    assert np.array_equal(got["v_wheel"], sig["v_saddle"] - got["v"])
    if rev == 2:                  # what the float law is held to: x and v move with the ride
        assert np.abs(want["x"]).max() > 2000 and np.abs(want["v"]).max() > 300


def law_ride(rev, offs, codes, strategy, p, signals):
    """(the ``signals`` of each tick, float arrays; the strategy's commands) of a trace,
    in checking mode."""
    was = fixed.checking(True)
    try:
        pipe, law = Pipeline(offs, PERIOD_NS, 1000, rev), control.make(strategy, p, PERIOD_NS)
        sig, got = {k: [] for k in signals}, []
        for c in codes.tolist():
            s = pipe.step(c)
            got.append(law.command(s))
            for k in sig:
                sig[k].append(getattr(s, k))
    finally:
        fixed.checking(was)
    return {k: np.array(v, dtype=float) for k, v in sig.items()}, np.array(got)


def estimate_bounds(e):
    """The bound of x, and v moved by its bound: every sign, and just either side of 0
    where the bound reaches it."""
    bx, bv = LEVER * 2 + 0.002 * np.abs(e["x"]).max(), 0.01 * np.abs(e["v"]).max() + 4
    near = np.abs(e["v"]) <= bv
    return bx, [e["v"] + sv * bv for sv in (-1, 0, 1)] + [np.where(near, edge, e["v"]) for edge in (-1e-9, 1e-9)]


def test_on_rev2_the_observer_is_its_float_law_within_the_estimators_bound(traces):
    """The strategy's current against ``ref.observer`` over x and v moved by the bound
    above (every sign combination, and v just either side of 0 where the bound reaches
    it: the law is linear in x and v between its switch), ± 1 mA: the k_x term's scale
    and sign included."""
    rev, offs, codes, _, _ = traces[2]         # rev 1's is the velocity law of test_strategies
    p = Params()
    sig, got = law_ride(rev, offs, codes, "observer", p, ("a_saddle", "a_rear", "v_saddle", "v_rel", "stroke_um"))
    e = ref.estimator(sig, leverage=LEVER, blend=p["est_blend"])
    bx, vs = estimate_bounds(e)
    outs = [ref.observer_law(dict(e, x=e["x"] + sx * bx, v=v, v_wheel=sig["v_saddle"] - v), sig["v_saddle"], p.values)
            for sx in (-1, 0, 1) for v in vs]
    lo, hi = np.min(outs, axis=0), np.max(outs, axis=0)
    assert not ((got < lo - 1) | (got > hi + 1)).any()
    assert np.count_nonzero(got > p["soft_ma"]) > 200            # the law works on this ride


@pytest.mark.parametrize("rev", (1, 2))
def test_the_estimate_follows_the_plants_strut(traces, rev):
    """At the wheel: x = −L·(stroke − its mean), v = −L·stroke rate. Rev 2 measures the
    stroke; rev 1 has only its accelerometers, whose rate still follows the strut's
    (0.74 here); its x stays at the sag."""
    rev, offs, codes, stroke, rate = traces[rev]
    _, got = fixed_run(rev, offs, codes)
    skip = 1000                                  # the sag and the filters settle
    x_true = -LEVER * (stroke - stroke[skip:].mean()) * 1e6
    v_true = -LEVER * rate * 1000
    cv = np.corrcoef(got["v"][skip:], v_true[skip:])[0, 1]
    if rev == 2:
        assert np.corrcoef(got["x"][skip:], x_true[skip:])[0, 1] > 0.98 and cv > 0.95
        assert np.sqrt(np.mean((got["v"][skip:] - v_true[skip:]) ** 2)) < 0.3 * v_true[skip:].std()
    else:
        assert cv > 0.6 and not got["x"].any()


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(-10_000, 66_000), st.integers(-170_000, 170_000),
                          st.integers(-200_000, 200_000), st.integers(-4096, 4096),
                          st.integers(-8192, 8192)), min_size=2, max_size=40),
       st.sampled_from((100, 1000, 2000)), st.sampled_from((0, 3, 8)), st.booleans(), st.booleans())
def test_the_estimator_and_the_observer_fit_int32_at_every_bound(samples, tick_hz, blend, rev2, high):
    """A proof of widths: checking mode raises WidthError on any intermediate past int32
    (the command's range is the clamp's)."""
    p = Params()
    for name in ("obs_k_x", "obs_k_v", "obs_k_s", "obs_k_w"):
        p.set(name, BY_NAME[name].max if high else BY_NAME[name].min)
    p.set("leverage", BY_NAME["leverage"].max)
    p.set("est_blend", blend)
    p.set("firm_ma", 2000)
    period_ns = 1_000_000_000 // tick_hz
    law = control.make("observer", p, period_ns)
    was = fixed.checking(True)
    try:
        for stroke, a_s, a_r, v_s, v_rel in samples:
            s = Signals()
            s.a_saddle, s.a_rear, s.v_saddle, s.v_rel = a_s, a_r, v_s, v_rel
            s.stroke_um = stroke if rev2 else None
            assert p["soft_ma"] <= law.command(s) <= 2000
    finally:
        fixed.checking(was)
