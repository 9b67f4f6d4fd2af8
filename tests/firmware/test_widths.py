"""``fixed.widths``: the width declarations compile away outside checking mode and come
back in it, with the same bits out and the source's own lines in a traceback."""
import traceback

import pytest
from hypothesis import given, settings, strategies as st

from firmware import fixed
from firmware.control.observer import Observer
from firmware.dsp.first_order import FRAC, HighPass, LowPass, Section
from firmware.dsp.integrator import VEL_FRAC, LeakyIntegrator
from firmware.fixed import i32, widths
from firmware.params import Params
from firmware.sensing import Pipeline


@widths
def _overflowing(x):
    y = i32(x * x)
    return 1 // (y - y) if x < 0 else y


class _Probe:
    @widths
    def step(self, x):
        return i32(x) // (x - x)


def _calls(fn):
    return {name for name in fn.__code__.co_names if name in fixed.DECLARATIONS}


def test_declarations_compile_away_and_come_back():
    was = fixed.checking(False)
    try:
        assert _calls(LowPass.step) == set() and _calls(Section.step) == set()
        assert not {"sat16", "shr_round"} & set(Section.step.__code__.co_names)   # inline
        assert _overflowing(1 << 20) == 1 << 40            # no WidthError: nothing checks
        fixed.checking(True)
        assert _calls(LowPass.step) == {"i32"} and _calls(Section.step) == {"i16", "i32"}
        with pytest.raises(fixed.WidthError):
            _overflowing(1 << 20)
    finally:
        fixed.checking(was)


@pytest.mark.parametrize("fn, arg, failing", [(_overflowing, -3, "1 // (y - y)"),
                                              (_Probe().step, 5, "i32(x) // (x - x)")])
def test_the_plain_code_keeps_the_source_lines_and_columns(fn, arg, failing):
    was = fixed.checking(False)
    try:
        assert _calls(fn) == set()                      # the plain code is what runs
        with pytest.raises(ZeroDivisionError) as err:
            fn(arg)
    finally:
        fixed.checking(was)
    frame = traceback.extract_tb(err.value.__traceback__)[-1]
    source = open(__file__).read().splitlines()[frame.lineno - 1]
    assert frame.filename == __file__ and failing in frame.line
    assert frame.colno == source.index(failing)         # the carets under the source's own text


def test_what_it_cannot_compile_away_is_refused():
    k = 3

    def scaled(x):
        return i32(x * k)
    with pytest.raises(TypeError, match="closure"):
        widths(scaled)

    def twice(f):
        return f

    def decorated():
        @widths
        @twice
        def f(x):
            return i32(x)
        return f
    with pytest.raises(TypeError, match="only decorator"):
        decorated()

    class Private:
        @staticmethod
        def make():
            class Inner:
                __slot = 1

                def step(self, x):
                    return i32(x + self.__slot)
            return Inner
    with pytest.raises(TypeError, match="change names"):
        widths(Private.make().step)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-2**20, 2**20), min_size=1, max_size=80), st.integers(1, 12),
       st.integers(1, 14), st.integers(-2**15, 2**15 - 1), st.integers(-2**15, 2**15 - 1))
def test_the_inlined_rounding_and_saturation_against_the_helpers(xs, m, q, b0, a1):
    """The filters' shr_round/sat16/sat32, inlined by widths, against the helpers, on
    inputs that reach the saturations (int16 sections of Q1-Q14, an integrator driven past
    its ±4 m/s state)."""
    low, high, sec, leak = LowPass(m), HighPass(m), Section(b0, 0, a1, q=q), LeakyIntegrator(2, 2000)
    ref_low = ref_sec_x = ref_sec_y = ref_leak = 0
    for x in xs:
        ref_low += ((x << FRAC) - ref_low) >> m
        assert low.step(x) == fixed.shr_round(ref_low, FRAC) and low.state == ref_low
        assert high.step(x) == x - fixed.shr_round(ref_low, FRAC)
        x16 = fixed.sat16(x)
        ref_sec_y = fixed.sat16(fixed.shr_round(b0 * x16 - a1 * ref_sec_y, q))
        assert sec.step(x16) == ref_sec_y
        ref_leak = fixed.sat32(ref_leak - (ref_leak >> 2) + x * 2000)
        assert leak.step(x) == fixed.shr_round(ref_leak, VEL_FRAC) and leak.state == ref_leak


def _ride(codes_seq, revision):
    offsets = [0, 0, 0, 0, 4089, 0, 0, 0]
    pipe = Pipeline(offsets, 1_000_000, 1000, revision)
    law = Observer(Params(), 1_000_000)
    hp, sec = HighPass(6), Section(7000, -3000, -2000, q=12)
    out = []
    for codes in codes_seq:
        s = pipe.step(list(codes))
        out.append((s.a_front, s.v_saddle, s.v_rel, law.command(s), hp.step(codes[0]),
                    sec.step(codes[2] >> 2)))
    return out


codes = st.lists(st.integers(-9000, 9000), min_size=8, max_size=8)


@settings(max_examples=40, deadline=None)
@given(st.lists(codes, min_size=1, max_size=60), st.sampled_from((1, 2)))
def test_the_same_bits_with_and_without_the_declarations(seq, revision):
    if revision == 2:
        seq = [c[:1] + [abs(c[1]) * 3] + c[2:] for c in seq]     # a stroke code
    was = fixed.checking(False)
    try:
        plain = _ride(seq, revision)
        fixed.checking(True)
        declared = _ride(seq, revision)
    finally:
        fixed.checking(was)
    assert plain == declared
