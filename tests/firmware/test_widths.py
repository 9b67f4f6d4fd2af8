"""``fixed.widths``: the width declarations compile away outside checking mode and come
back in it, with the same bits out and the source's own lines in a traceback."""
import traceback

import pytest
from hypothesis import given, settings, strategies as st

from firmware import fixed
from firmware.control.observer import Observer
from firmware.dsp.first_order import HighPass, LowPass, Section
from firmware.fixed import i32, widths
from firmware.params import Params
from firmware.sensing import Pipeline


@widths
def _overflowing(x):
    y = i32(x * x)
    return 1 // (y - y) if x < 0 else y


def _calls(fn):
    return {name for name in fn.__code__.co_names if name in fixed.DECLARATIONS}


def test_declarations_compile_away_and_come_back():
    was = fixed.checking(False)
    try:
        assert _calls(LowPass.step) == set() and _calls(Section.step) == set()
        assert _overflowing(1 << 20) == 1 << 40            # no WidthError: nothing checks
        fixed.checking(True)
        assert _calls(LowPass.step) == {"i32"} and _calls(Section.step) == {"i16", "i32"}
        with pytest.raises(fixed.WidthError):
            _overflowing(1 << 20)
    finally:
        fixed.checking(was)


def test_the_plain_code_keeps_the_source_lines():
    was = fixed.checking(False)
    try:
        with pytest.raises(ZeroDivisionError) as err:
            _overflowing(-3)
    finally:
        fixed.checking(was)
    frame = traceback.extract_tb(err.value.__traceback__)[-1]
    assert frame.filename == __file__ and frame.line == "return 1 // (y - y) if x < 0 else y"


def test_a_closure_is_refused():
    k = 3

    def scaled(x):
        return i32(x * k)
    with pytest.raises(TypeError, match="closure"):
        widths(scaled)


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
