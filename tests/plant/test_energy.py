"""(c) Energy balance over a ride: work in = change of stored energy + dissipated.

Work in is the road's work on the tyres, the rider's on the bike and the field's on the
Bouc-Wen element (α changing with the command); dissipation is the fork, the tyres and the
MR damper (viscous and hysteretic). Each is integrated from its own power formula, so a
sign or lever-arm error anywhere in eqs (1)-(15) would leave a residual.
"""
import numpy as np
import pytest

from emulator.plant import bicycle
from emulator.plant import layout as L
from emulator.plant.ride import Ride
from emulator.plant.rider import Braking, Pedalling
from emulator.plant.road import HalfSineBump, Iso8608
from emulator.plant.simulation import Plant, simulate


def balance(plant, ride, duration, cmd):
    s0 = plant.S[0].copy()
    t, obs, states = simulate(plant, ride, duration, cmd)
    s1 = states[-1, 0]
    u0, u1 = ride.inputs(np.array([0.0, t[-1]]), plant.wheelbase_m)
    p = plant.P[0]
    stored = (bicycle.stored_energy(s1, p, u1[L.RF], u1[L.RR])
              - bicycle.stored_energy(s0, p, u0[L.RF], u0[L.RR]))
    work = s1[L.E_ROAD] + s1[L.E_RIDER] + s1[L.E_FIELD]
    dissipated = s1[L.E_DISS]
    gross = np.abs(work) + dissipated
    return work, stored, dissipated, gross


def switching(k, obs):
    return np.array([5.0 if (k // 150) % 2 else 0.5])


@pytest.mark.parametrize("ride,duration", [
    (Ride(road=HalfSineBump(0.08, 0.3, 0.5), speed_ms=5.0, rider=Pedalling()), 1.5),
    (Ride(road=Iso8608("D", seed=3), speed_ms=8.0, rider=Braking()), 1.5),
])
def test_work_in_equals_stored_plus_dissipated(ride, duration):
    work, stored, dissipated, gross = balance(Plant(n=1), ride, duration, switching)
    assert dissipated > 1.0
    assert abs(work - stored - dissipated) < 0.005 * gross


def test_gravity_moment_of_eq_4_balances_too():
    """With the reference point off the centre of mass (r_mg > 0) eq (4)'s gravity term acts."""
    plant = Plant(n=1)
    plant.P[0, L.P_G_AX], plant.P[0, L.P_G_AZ] = 0.05, 0.02
    plant.rest()
    ride = Ride(road=HalfSineBump(0.05, 0.3, 0.5), speed_ms=4.0, rider=Pedalling(standing=True))
    work, stored, dissipated, gross = balance(plant, ride, 1.5, 2.5)
    assert abs(work - stored - dissipated) < 0.005 * gross
