"""(a) Static equilibrium: a bike dropped from its reference geometry settles where the
lever rule and the spring laws say (emulator.plant.equilibrium), and that state is at rest."""
import numpy as np
import pytest

from emulator.plant import integrator
from emulator.plant import layout as L
from emulator.plant.equilibrium import equilibrium
from emulator.plant.ride import Ride
from emulator.plant.simulation import Plant, simulate


@pytest.fixture(scope="module")
def settled():
    plant = Plant(n=1)
    eq = plant.S[0].copy()
    plant.S[:] = 0.0  # struts extended, tyres touching, frame level: released under gravity
    _, obs, states = simulate(plant, Ride(), 5.0)
    return plant.P[0], eq, states[-1, 0], obs[-1, 0]


def test_the_dropped_bike_settles_at_the_analytic_equilibrium(settled):
    p, eq, rest, obs = settled
    for i in (L.ZR, L.PHI, L.Z2, L.Z3):
        assert rest[i] == pytest.approx(eq[i], abs=1e-7)
    assert np.abs(rest[[L.VZR, L.VPHI, L.VZ2, L.VZ3]]).max() < 1e-5


def test_load_split_and_sag(settled):
    p, eq, rest, obs = settled
    g = p[L.P_G]
    total = (p[L.P_MR] + p[L.P_M2] + p[L.P_M3]) * g
    assert obs[L.O_TYRE_F] + obs[L.O_TYRE_R] == pytest.approx(total, rel=1e-6)
    # lever rule at the (small) equilibrium pitch: front share = rear arm / wheelbase span
    phi = eq[L.PHI]
    a1 = p[L.P_F_AX] * np.cos(phi) - p[L.P_F_AZ] * np.sin(phi)
    a4 = p[L.P_R_AX] * np.cos(phi) - p[L.P_R_AZ] * np.sin(phi)
    front = p[L.P_MR] * g * (-a4) / (a1 - a4) + p[L.P_M2] * g
    assert obs[L.O_TYRE_F] == pytest.approx(front, rel=1e-6)
    # sag: fork (F − preload)/k; rear from the wheel rate, the accumulator and the leverage
    assert obs[L.O_TRAVEL_F] == pytest.approx((front - p[L.P_M2] * g - p[L.P_PF]) / p[L.P_KF], rel=1e-5)
    lever = p[L.P_LEVER]
    f_shock = (obs[L.O_TYRE_R] - p[L.P_M3] * g) * lever
    stroke = (f_shock - p[L.P_PS] - p[L.P_K1] * p[L.P_X0]) / (p[L.P_KS] + p[L.P_K1])
    assert obs[L.O_TRAVEL_R] == pytest.approx(stroke * lever, rel=1e-5)
    assert 0.15 < obs[L.O_TRAVEL_F] / p[L.P_TRAVEL_F] < 0.30
    assert 0.15 < obs[L.O_TRAVEL_R] / p[L.P_TRAVEL_R] < 0.30


def test_equilibrium_has_zero_rates():
    plant = Plant(n=1)
    p = plant.P[0]
    for cmd in (0.0, 2.5, 5.0):
        s = equilibrium(p, cmd)
        d, _ = integrator.observe(s[None], p[None], np.zeros((1, L.NINPUT)), [cmd])
        assert np.abs(d[0, [L.VZR, L.VZ2, L.VZ3]]).max() < 1e-9
        assert abs(d[0, L.VPHI]) < 1e-9 and abs(d[0, L.Y]) < 1e-12
