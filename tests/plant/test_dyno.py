"""The virtual shock dyno: datasheet points of the RD-1005-3, response time, and (e) loops
against scipy's Radau on the same equations."""
import numpy as np
import pytest

from emulator.plant import dyno, reference
from emulator.plant import layout as L
from emulator.plant.params import damper_vector, load_damper

AMPLITUDE = 0.01  # the datasheet's speeds as peak velocities of a 10 mm sinusoidal stroke


def at_speed(v_ms):
    return v_ms / (2 * np.pi * AMPLITUDE)


def test_rd1005_meets_the_lord_datasheet():
    on = dyno.run("rd1005", at_speed(0.05), AMPLITUDE, [2.5]).runs()[0]     # 2.5 V → 1 A
    off = dyno.run("rd1005", at_speed(0.20), AMPLITUDE, [0.0]).runs()[0]
    assert on["f_pp_n"] > 2224.0
    assert off["f_pp_n"] < 667.0


def test_rd1005_responds_within_15_ms():
    """0 → 1 A command step at a steady 5 cm/s: 90 % of the force change in < 15 ms."""
    d = load_damper("rd1005")
    t = np.arange(0, 0.4, 1e-5)
    x, xd = -0.02 + 0.05 * t, np.full_like(t, 0.05)
    f_off, state = dyno.stroke(d, t, x, xd, [0.0])
    f_on, _ = dyno.stroke(d, t, x + 0.05 * t[-1], xd, [2.5], state=state)
    f0, f1 = f_off[-1, 0], f_on[-1, 0]
    assert f1 - f0 > 500
    reached = np.argmax(f_on[:, 0] - f0 >= 0.9 * (f1 - f0))
    assert 0.0 < t[reached] < 0.015


def test_force_rises_with_the_command():
    runs = dyno.run("rd1005", 1.59, 0.005, [0, 1.25, 2.5, 5.0]).runs()
    pp = [r["f_pp_n"] for r in runs]
    assert pp == sorted(pp) and pp[-1] > 3 * pp[0]


@pytest.mark.parametrize("damper,freq,amp,volts", [
    ("spencer1997", 2.5, 0.015, 1.5),
    ("rd1005", 1.59, 0.005, 2.5),
    ("rd1005", 5.0, 0.01, 0.0),
])
def test_loops_match_radau(damper, freq, amp, volts):
    d = load_damper(damper)
    res = dyno.run(d, freq, amp, [volts], cycles=2)
    p = damper_vector(d)
    w = 2 * np.pi * freq

    def inputs(tt):
        u = np.zeros(L.NINPUT)
        u[dyno.X_IN], u[dyno.XD_IN] = amp * np.sin(w * tt), amp * w * np.cos(w * tt)
        return u

    t = res.t[res.last]
    _, ref = reference.solve(dyno.evaluate, np.zeros(L.NSTATE), p, inputs, volts,
                             np.concatenate([[0.0], t]))
    f_ref = ref[1:, L.O_DAMPER_F]
    got = res.runs()[0]
    scale = f_ref.max() - f_ref.min()
    assert got["f_max_n"] == pytest.approx(f_ref.max(), abs=0.01 * scale)
    assert got["f_min_n"] == pytest.approx(f_ref.min(), abs=0.01 * scale)
    assert got["f_pp_n"] == pytest.approx(scale, rel=0.01)


def test_compiled_and_numpy_dyno_agree():
    a = dyno.run("spencer1997", 3.0, 0.01, [0.0, 2.0], cycles=1)
    b = dyno.run("spencer1997", 3.0, 0.01, [0.0, 2.0], cycles=1, compiled=False)
    np.testing.assert_allclose(a.force, b.force, rtol=1e-9, atol=1e-7)
