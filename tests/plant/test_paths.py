"""The compiled path against the pure-numpy path, and N bikes against N single bikes."""
import numpy as np

from emulator.plant import integrator
from emulator.plant import layout as L
from emulator.plant.ride import Ride
from emulator.plant.rider import Pedalling
from emulator.plant.road import HalfSineBump, Iso8608
from emulator.plant.simulation import Plant, ride_inputs


def sweep(n):
    plant = Plant(n=n)
    plant.P[:, L.P_KS] *= np.linspace(0.8, 1.2, n)
    plant.P[:, L.P_MR] += np.linspace(-10, 10, n)
    plant.rest()
    rides = [Ride(road=Iso8608("D", seed=j), speed_ms=4.0 + j, rider=Pedalling()) for j in range(n - 1)]
    rides.append(Ride(road=HalfSineBump(0.1, 0.3, 0.3), speed_ms=6.0))
    return plant, ride_inputs(plant, rides, 400), np.linspace(0.0, 5.0, n)


def test_compiled_and_numpy_paths_agree():
    plant, u, cmd = sweep(4)
    S, P = plant.S.copy(), plant.P
    for k in range(400):  # tick by tick on both paths: a call's ends are half flows
        integrator.advance(plant.S, P, u[:, 2 * k:2 * k + 3], cmd, plant.h)
        integrator.advance_numpy(S, P, u[:, 2 * k:2 * k + 3], cmd, plant.h)
    scale = np.abs(S).max(axis=0) + 1e-12
    assert (np.abs(plant.S - S) / scale).max() < 1e-9


def test_a_batch_is_its_bikes_run_alone():
    plant, u, cmd = sweep(3)
    alone = []
    for j in range(3):
        S = plant.S[j:j + 1].copy()
        integrator.advance(S, plant.P[j:j + 1], u[j:j + 1], cmd[j:j + 1], plant.h)
        alone.append(S[0])
    integrator.advance(plant.S, plant.P, u, cmd, plant.h)
    np.testing.assert_array_equal(plant.S, np.array(alone))
