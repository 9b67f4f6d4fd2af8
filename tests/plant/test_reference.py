"""(d) The fixed-step plant against scipy's Radau (rtol 1e-9) on the same equations.

RMS saddle acceleration, peak rear travel and peak damper force, sampled at the 1 kHz
control tick, within 1 % on a bump, on an ISO 8608 class C road, and on a large bump that
bottoms the rear out and throws the rear wheel off the ground.
"""
import numpy as np
import pytest

from emulator.plant import bicycle, reference
from emulator.plant import layout as L
from emulator.plant.ride import Ride
from emulator.plant.road import HalfSineBump, Iso8608
from emulator.plant.simulation import Plant, simulate


def figures(obs):
    return {"rms_saddle": np.sqrt(np.mean(obs[:, L.O_ACC_SADDLE] ** 2)),
            "peak_rear_travel": obs[:, L.O_TRAVEL_R].max(),
            "peak_damper_force": np.abs(obs[:, L.O_DAMPER_F]).max()}


CASES = {
    "bump 50 mm at 5 m/s, 1 A": (Ride(road=HalfSineBump(0.05, 0.3, 0.5), speed_ms=5.0), 1.0, 2.5),
    "ISO 8608 C at 5 m/s, 0.4 A": (Ride(road=Iso8608("C", seed=1), speed_ms=5.0), 1.5, 1.0),
    "bump 120 mm at 6 m/s, 0 A": (Ride(road=HalfSineBump(0.12, 0.25, 0.5), speed_ms=6.0), 1.0, 0.0),
}


@pytest.mark.parametrize("name", CASES)
def test_ride_figures_within_one_percent_of_radau(name):
    ride, duration, cmd = CASES[name]
    plant = Plant(n=1)
    s0, p = plant.S[0].copy(), plant.P[0].copy()
    t, obs, _ = simulate(plant, ride, duration, cmd)
    _, ref = reference.solve(bicycle.evaluate, s0, p, lambda tt: ride.inputs(tt, plant.wheelbase_m),
                             cmd, t)
    got, want = figures(obs[:, 0]), figures(ref)
    for key in want:
        assert got[key] == pytest.approx(want[key], rel=0.01), key
    if "120" in name:
        assert (ref[:, L.O_TYRE_R] == 0).sum() > 50  # the rear wheel was in the air
        assert want["peak_rear_travel"] > p[L.P_TRAVEL_R]  # and the strut hit its bump stop
