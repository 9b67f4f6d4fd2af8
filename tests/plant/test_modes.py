"""(b) Small-amplitude dynamics against the hand-linearised model (tests/plant/linear_model.py).

The MR damper is pre-yield at micrometre amplitudes (Bouc-Wen z far below saturation), so
it acts as a stiff viscoelastic link: the linear modes are bounce and pitch of the frame
on the fork and the locked rear strut, the front wheel hop on tyre + fork, and the rear
wheel hop on tyre + pre-yield damper.
"""
import numpy as np
import pytest
from scipy.linalg import expm

import linear_model as LM
from emulator.plant import integrator
from emulator.plant import layout as L
from emulator.plant.ride import Ride
from emulator.plant.simulation import Plant, simulate


@pytest.fixture(scope="module")
def plant():
    return Plant(n=1, cmd=0.0)


def jacobian(P, s0, idx):
    def rates(s):
        return integrator.observe(s[None], P[None], np.zeros((1, L.NINPUT)), [0.0])[0][0]
    J = np.zeros((len(idx), len(idx)))
    for c, i in enumerate(idx):
        e = 1e-9
        sp, sm = s0.copy(), s0.copy()
        sp[i] += e
        sm[i] -= e
        J[:, c] = (rates(sp)[idx] - rates(sm)[idx]) / (2 * e)
    return J


def oscillatory(eig):
    return sorted((z for z in eig if z.imag > 1e-6), key=lambda z: z.imag)


def test_eigenvalues_of_the_plant_match_the_hand_linearisation(plant):
    P, s0 = plant.P[0], plant.S[0].copy()
    A = LM.matrix(P, s0)
    J = jacobian(P, s0, list(LM.STATES))
    analytic = oscillatory(np.linalg.eigvals(A))
    numeric = oscillatory(np.linalg.eigvals(J))
    assert len(analytic) == len(numeric) == 4
    for a, n in zip(analytic, numeric):
        assert abs(n - a) / abs(a) < 1e-5
    freqs = [z.imag / (2 * np.pi) for z in analytic]
    # bounce, pitch (a few Hz), front wheel hop (~27 Hz), rear wheel hop on the pre-yield damper
    assert 1.0 < freqs[0] < 5.0 and 3.0 < freqs[1] < 12.0
    assert 15.0 < freqs[2] < 45.0 and freqs[3] > 50.0


def test_small_free_vibration_follows_the_linear_model(plant):
    """A 1 µm push of the frame, released: the integrator's response against expm(A·t)."""
    P, s_eq = plant.P[0], plant.S[0].copy()
    A = LM.matrix(P, s_eq)
    idx = list(LM.STATES)
    x0 = np.zeros(len(idx))
    x0[0] = -1e-6
    x0[5] = 2e-6
    plant.S[0, idx] += x0
    t, obs, states = simulate(plant, Ride(), 0.4)
    got = states[:, 0, idx] - s_eq[idx]
    want = np.array([expm(A * tt) @ x0 for tt in t])
    for col in (0, 1, 2, 3):
        scale = np.abs(want[:, col]).max()
        assert np.abs(got[:, col] - want[:, col]).max() < 0.01 * scale, L.STATE_NAMES[idx[col]]
