"""The fixed-point pipeline and every strategy against their float references
(tests/firmware/float_reference.py) on sensor traces recorded from the emulated board.

Quantization bound, documented: the fixed pipeline's velocities stay within 2 % of the
trace's peak + 6 mm/s of the float pipeline's, the saddle's acceleration within 0.5 % +
8 mm/s² (code scaling in Q12), the axles' lead-lagged accelerations within 0.5 % +
20 mm/s² (their 4 mm/s² input steps times the section's high-frequency gain of 3.7, and
its Q12 coefficients); 2^−8 filter states and dt in 2^−19 s stay below that. A strategy's fixed-point current must then lie within the
range its float law gives over signals moved by ± that bound (every sign combination),
± 1 mA for the integer gains' rounding: switching laws may switch differently only
where a signal is within the bound of its threshold. (Anti-bob's detector envelopes are
held to 3 % of their peak + 15 mm/s² the same way.)
"""
import itertools

import numpy as np
import pytest
from hypothesis import given, strategies as st

import float_reference as ref
from emulator.board import EmulatedBoard
from emulator.plant.ride import Ride
from emulator.plant.rider import Pedalling
from emulator.plant.road import HalfSineBump, Iso8608
from firmware import control, fixed
from firmware.calibration import Calibration
from firmware.params import BY_NAME, STRATEGIES, Params
from firmware.sensing import Pipeline, Signals

PERIOD_NS = 1_000_434
RIDES = {
    "bump": Ride(road=HalfSineBump(0.05, 0.3, 2.0), speed_ms=5.0),
    "iso-c": Ride(road=Iso8608("C", seed=5), speed_ms=5.0),
    "pedalling": Ride(speed_ms=4.0, rider=Pedalling(cadence_rpm=90)),
}


def record(folder, ride, seconds, seed=3, code=800):
    scans = []

    def recorder(board):
        def tick():
            scans.append(board.adc.scan())
            board.dac.write(code)
        board.timer.start(1000, tick)
        return lambda: None

    board = EmulatedBoard(folder, ride=ride, seed=seed)
    board.boot(recorder)
    board.run(seconds)
    return np.array(scans)


def calibrated(tmp_path_factory):
    """The offsets a calibration at rest gives (the bench's board, seed 3)."""
    rest = record(tmp_path_factory.mktemp("rest"), Ride(speed_ms=0.0), 0.6)
    cal = Calibration()
    for codes in rest[:512]:
        cal.add(codes.tolist())
    return cal.offsets()


@pytest.fixture(scope="module")
def traces(tmp_path_factory):
    return calibrated(tmp_path_factory), {name: record(tmp_path_factory.mktemp(name), ride, 2.5)
                                          for name, ride in RIDES.items()}


def fixed_run(codes, offsets, strategy, params):
    was = fixed.checking(True)
    try:
        pipe = Pipeline(offsets, PERIOD_NS, 1000)
        law = control.make(strategy, params, PERIOD_NS) if strategy else None
        sig, out = {k: [] for k in ref.pipeline(codes[:2], offsets)}, []
        for c in codes.tolist():
            s = pipe.step(c)
            for k in sig:
                sig[k].append(getattr(s, k))
            if law:
                out.append(law.command(s))
        return {k: np.array(v) for k, v in sig.items()}, np.array(out)
    finally:
        fixed.checking(was)


def bounds(s):
    fixed_part = {"a_saddle": 8, "a_front": 20, "a_rear": 20}
    return {k: (0.02 if k.startswith("v") else 0.005) * np.abs(v).max() + fixed_part.get(k, 6)
            for k, v in s.items()}


@pytest.mark.parametrize("ride", RIDES)
def test_pipeline_within_its_quantization_bound(traces, ride):
    offsets, recorded = traces
    codes = recorded[ride]
    got, _ = fixed_run(codes, offsets, None, None)
    want = ref.pipeline(codes, offsets)
    b = bounds(want)
    for k in want:
        assert np.abs(got[k] - want[k]).max() <= b[k], k


def params_for(ride):
    p = Params()
    p.set("speed", 5000 if ride != "pedalling" else 4000)
    return p


# the signals each law reads
USES = {"passive-soft": (), "passive-medium": (), "passive-firm": (), "onoff": ("a_saddle",),
        "skyhook": ("v_saddle", "v_rel"), "skyhook-cont": ("v_saddle", "v_rel"),
        "groundhook": ("v_rear", "v_rel"), "hybrid": ("v_saddle", "v_rear", "v_rel"),
        "preview": ("a_front", "v_saddle", "v_rel"),
        "antibob": ("env_bob", "env_road", "v_saddle", "v_rel"),
        "clipped-optimal": ("v_saddle", "v_rel", "a_saddle", "a_rear"), "identify": (),
        "shaped": ("a_saddle",), "observer": ("v_saddle", "v_rel"),
        "whole-bike": ("v_saddle", "v_rel", "a_saddle", "a_bars", "a_front_raw")}


def variants(x, b):
    """A signal moved to the edges of its bound, and to 0 where the bound reaches it."""
    return (x, x - b, x + b, np.where(np.abs(x) <= b, 0.0, x))


@pytest.mark.parametrize("strategy", STRATEGIES)
@pytest.mark.parametrize("ride", RIDES)
def test_strategy_matches_its_float_law(traces, ride, strategy):
    offsets, recorded = traces
    codes = recorded[ride]
    params = params_for(ride)
    _, got = fixed_run(codes, offsets, strategy, params)
    s = ref.pipeline(codes, offsets)
    b = bounds(s)
    b["v_rel"] = b["v_saddle"] + b["v_rear"]
    if strategy == "antibob":
        env = ref.antibob_envelopes(s)
        s.update(env)
        b.update({k: 0.03 * np.abs(v).max() + 15 for k, v in env.items()})
    law = ref.LAWS[strategy]
    uses = USES[strategy]
    outs = []
    for choice in itertools.product(*(variants(s[k], b[k]) for k in uses)):
        moved = dict(s)
        moved.update(zip(uses, choice))
        outs.append(law(moved, params.values))
    lo, hi = np.min(outs, axis=0), np.max(outs, axis=0)
    outside = (got < lo - 1) | (got > hi + 1)
    assert not outside.any(), f"{outside.sum()} ticks outside, first at {np.argmax(outside)}"


@pytest.mark.parametrize("ride", RIDES)
def test_antibob_envelopes_within_their_bound(traces, ride):
    offsets, recorded = traces
    codes = recorded[ride]
    pipe = Pipeline(offsets, PERIOD_NS, 1000)
    law = control.make("antibob", params_for(ride), PERIOD_NS)
    got = {"env_bob": [], "env_road": []}
    for c in codes.tolist():
        law.command(pipe.step(c))
        got["env_bob"].append(law.env.value)
        got["env_road"].append(law.road_env.value)
    want = ref.antibob_envelopes(ref.pipeline(codes, offsets))
    for k, v in want.items():
        assert np.abs(np.array(got[k]) - v).max() <= 0.03 * np.abs(v).max() + 15, k


@given(st.integers(-4096, 4096), st.integers(-4096, 4096), st.integers(-170_000, 170_000),
       st.integers(-131_072, 131_072), st.sampled_from((-1, 1)), st.sampled_from((-1, 1)))
def test_clipped_optimal_fits_int32_at_every_gain_bound(v_s, v_r, a_s, a_r, sign_v, sign_a):
    """The pipeline's output ranges (velocities from ±2^31 / 2^19, the saddle from ±65535
    codes of offset, the axle from the section's int16·4) at the table's extreme gains."""
    p = Params()
    for name, sign in (("co_v_saddle", sign_v), ("co_v_rel", -sign_v), ("co_a_saddle", sign_a),
                       ("co_a_rear", -sign_a)):
        p.set(name, BY_NAME[name].max if sign > 0 else BY_NAME[name].min)
    p.set("firm_ma", 2000)
    s = Signals()
    s.v_saddle, s.v_rear, s.v_rel, s.a_saddle, s.a_rear = v_s, v_r, v_s - v_r, a_s, a_r
    was = fixed.checking(True)
    try:
        ma = control.make("clipped-optimal", p, PERIOD_NS).command(s)
    finally:
        fixed.checking(was)
    assert p["soft_ma"] <= ma <= 2000
    want = ref.clipped_optimal({k: np.array([getattr(s, k)]) for k in Signals.__slots__}, p.values)[0]
    assert abs(ma - want) <= 1
