"""The exact Bouc-Wen flow (mr_damper.bw_flow) against a tight solve_ivp of eq (10)."""
import numpy as np
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from emulator.plant import layout as L, mr_damper
from emulator.plant.params import damper_vector, load_damper

SPENCER = damper_vector(load_damper("spencer1997"))


def params(beta_over_gamma):
    p = SPENCER.copy()
    p[L.P_BETA] = beta_over_gamma * p[L.P_GAMMA]
    return p


def ode(z0, w, h, p):
    sol = solve_ivp(lambda t, z: [mr_damper.bw_rate(z[0], w, p)], (0, h), [z0], method="Radau",
                    rtol=1e-12, atol=1e-15)
    return sol.y[0, -1]


def saturation(p):
    return np.sqrt(p[L.P_A] / (p[L.P_GAMMA] + p[L.P_BETA]))


@settings(max_examples=60, deadline=None)
@given(zf=st.floats(-1.0, 1.0), w=st.floats(-2.0, 2.0), h=st.floats(1e-7, 1e-3),
       ratio=st.sampled_from([1.0, 0.3, 0.0, -0.6]))
def test_flow_is_the_solution_of_eq_10(zf, w, h, ratio):
    p = params(ratio)
    z0 = zf * saturation(p)
    got = mr_damper.bw_flow(z0, w, h, p)
    want = ode(z0, w, h, p)
    assert abs(got - want) <= 1e-9 * saturation(p)


@settings(max_examples=60, deadline=None)
@given(zf=st.floats(-1.0, 1.0), w=st.floats(-2.0, 2.0), h1=st.floats(0, 1e-3), h2=st.floats(0, 1e-3))
def test_flow_composes_and_stays_inside_saturation(zf, w, h1, h2):
    p = SPENCER
    a = saturation(p)
    z = zf * a
    once = mr_damper.bw_flow(z, w, h1 + h2, p)
    twice = mr_damper.bw_flow(mr_damper.bw_flow(z, w, h1, p), w, h2, p)
    assert abs(once - twice) < 1e-12
    assert abs(once) <= a * (1 + 1e-12)


def test_rows_and_scalars_agree():
    z = np.linspace(-0.006, 0.006, 7)
    w = np.linspace(-1, 1, 7)
    rows = mr_damper.bw_flow(z, w, 1e-4, SPENCER)
    one = [mr_damper.bw_flow(a, b, 1e-4, SPENCER) for a, b in zip(z, w)]
    np.testing.assert_array_equal(rows, one)


def test_hysteretic_power_is_never_negative():
    z = np.linspace(-0.007, 0.007, 41)[:, None]
    w = np.linspace(-2, 2, 41)[None, :]
    for ratio in (1.0, 0.0, -1.0):
        p = params(ratio)
        alpha = p[L.P_ALA]
        assert (mr_damper.hysteretic_power(z, w, alpha, p) >= 0).all()
