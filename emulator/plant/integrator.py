"""Fixed-step integrator of the plant: Strang splitting of the stiff Bouc-Wen state.

One step of length h is  Z(h/2) ∘ M(h) ∘ Z(h/2):  M is classical RK4 on every state but
the Bouc-Wen z (held), Z is the exact solution of eq (10) for z with the relative velocity
held at its midpoint value (``mr_damper.bw_flow``; w depends on z through eq 11).
Consecutive half flows at the same state merge into one flow of h, so n steps cost n RK4
steps and n + 1 flows. The splitting is second order and unconditionally stable in z; what is left (tyres, bump stops, wheel hop at ~30 Hz) is
resolved by h = 0.5 ms (2 steps per 1 ms control tick): against ``scipy.integrate.solve_ivp``
(Radau, rtol 1e-9) the ride figures differ by < 0.1 % on a bump, on a random road and on a
bottoming drop, 1 ms gives up to 0.4 %, 0.25 ms < 0.01 % (tests/plant/test_reference.py).

``stepper(evaluate, relative_velocity)`` builds that step for a system (the bicycle, the
shock dyno) given its rate function and the velocity across its Bouc-Wen element. The step
works on one system's rows (1-D, compiled by numba in a loop over systems) and on all
systems at once (2-D rows, plain numpy: the reference path the tests compare with).

Shapes: state S (N, NSTATE), parameters P (N, NPARAM), inputs Ug (n+1, N, NINPUT) sampled
on the step grid and interpolated linearly within a step, command (N,) volts held.
"""
import numpy as np
from numba.extending import register_jitable

from emulator.plant import bicycle, mr_damper
from emulator.plant.jit import kernel
from emulator.plant.layout import NINPUT, NOUTPUT, NSTATE, ZBW

STEP_S = 5e-4


def stepper(evaluate, relative_velocity):
    """The Strang-split RK4 step function of a system."""

    @register_jitable
    def rates(s, p, u0, u1, theta, cmd, ds, inp, obs):
        for i in range(NINPUT):
            inp[i] = u0[i] + theta * (u1[i] - u0[i])
        evaluate(s, p, inp, cmd, ds, obs)
        ds[ZBW] = 0.0

    @register_jitable
    def flow(s, p, u, h):
        # w depends on z itself (through ẏ, eq 11): hold it at the flow's midpoint value,
        # predicted by one flow at the start value, so that the flow stays second order
        z0 = s[ZBW] * 1.0  # a copy when s holds rows (numpy path), not a view
        z1 = mr_damper.bw_flow(z0, relative_velocity(s, p, u), h, p)
        s[ZBW] = 0.5 * (z0 + z1)
        w = relative_velocity(s, p, u)
        s[ZBW] = mr_damper.bw_flow(z0, w, h, p)

    @register_jitable
    def steps(s, p, ug, cmd, h, work, inp, obs):
        k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
        n = ug.shape[0] - 1
        flow(s, p, ug[0], 0.5 * h)
        for k in range(n):
            u0 = ug[k]
            u1 = ug[k + 1]
            rates(s, p, u0, u1, 0.0, cmd, k1, inp, obs)
            for i in range(NSTATE):
                tmp[i] = s[i] + 0.5 * h * k1[i]
            rates(tmp, p, u0, u1, 0.5, cmd, k2, inp, obs)
            for i in range(NSTATE):
                tmp[i] = s[i] + 0.5 * h * k2[i]
            rates(tmp, p, u0, u1, 0.5, cmd, k3, inp, obs)
            for i in range(NSTATE):
                tmp[i] = s[i] + h * k3[i]
            rates(tmp, p, u0, u1, 1.0, cmd, k4, inp, obs)
            for i in range(NSTATE):
                s[i] = s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            flow(s, p, u1, 0.5 * h if k == n - 1 else h)

    return steps


def numpy_path(steps, S, P, Ug, cmd, h):
    """Run a step function on all systems at once, rows = systems (the reference path)."""
    n = S.shape[0]
    s = S.T.copy()
    steps(s, P.T, Ug.transpose(0, 2, 1), np.asarray(cmd, dtype=float), h,
          np.empty((5, NSTATE, n)), np.empty((NINPUT, n)), np.empty((NOUTPUT, n)))
    S[:] = s.T


bike_steps = stepper(bicycle.evaluate, bicycle.bw_relative_velocity)


@kernel
def _advance_bikes(S, P, Ug, cmd, h):
    work = np.empty((5, NSTATE))
    inp = np.empty(NINPUT)
    obs = np.empty(NOUTPUT)
    for j in range(S.shape[0]):
        bike_steps(S[j], P[j], Ug[:, j, :], cmd[j], h, work, inp, obs)


@kernel
def _observe_bikes(S, P, inp, cmd, D, O):
    for j in range(S.shape[0]):
        bicycle.evaluate(S[j], P[j], inp[j], cmd[j], D[j], O[j])


def advance(S, P, Ug, cmd, h=STEP_S):
    """Compiled: advance every bike in place by Ug.shape[0] − 1 steps of h."""
    _advance_bikes(S, P, Ug, cmd, h)


def advance_numpy(S, P, Ug, cmd, h=STEP_S):
    """Pure numpy: the same step on all bikes at once."""
    numpy_path(bike_steps, S, P, Ug, cmd, h)


def observe(S, P, inp, cmd):
    """(state derivatives, observables) of every bike at inputs inp (N, NINPUT)."""
    D = np.empty_like(S)
    O = np.empty((S.shape[0], NOUTPUT))
    _observe_bikes(S, P, np.ascontiguousarray(inp, dtype=float),
                   np.ascontiguousarray(cmd, dtype=float), D, O)
    return D, O
