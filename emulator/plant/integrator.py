"""Fixed-step integrator of the plant: Strang splitting of the stiff Bouc-Wen state.

One step of length h is  Z(h/2) ∘ M(h) ∘ Z(h/2):  M is classical RK4 on every state but
the Bouc-Wen z (held), Z is the exact solution of eq (10) for z with the relative velocity
held at its midpoint value (``mr_damper.bw_flow``; w depends on z through eq 11).
Consecutive half flows at the same state merge into one flow of h, so n steps cost n RK4
steps and n + 1 flows. The splitting is second order and unconditionally stable in z; what is left (tyres, bump stops, wheel hop at ~30 Hz) is
resolved by h = 0.5 ms (2 steps per 1 ms control tick): against ``scipy.integrate.solve_ivp``
(Radau, rtol 1e-9) the ride figures differ by < 0.1 % on a bump, on a random road and on a
bottoming drop, 1 ms gives up to 0.43 %, 0.25 ms < 0.02 % (tests/plant/test_reference.py).

``stepper(evaluate, relative_velocity)`` builds that step for a system (the bicycle, the
shock dyno) given its rate function and the velocity across its Bouc-Wen element with its
derivative in z (w is linear in z, eq 11). The step
works on one system's rows (1-D, compiled by numba in a loop over systems) and on all
systems at once (2-D rows, plain numpy: the reference path the tests compare with).

Shapes: state S (N, NSTATE), parameters P (N, NPARAM), inputs Ug (N, n+1, NINPUT) sampled
on the step grid and interpolated linearly within a step (each bike's inputs contiguous),
command (N,) volts held. A batch of at least PARALLEL_MIN bikes is spread over the cores.
"""
import numba
import numpy as np
from numba.extending import register_jitable

from emulator.plant import bicycle, mr_damper
from emulator.plant.jit import kernel, parallel_kernel
from emulator.plant.layout import NINPUT, NOUTPUT, NSTATE, ZBW

STEP_S = 5e-4
_C = (0.0, 0.5, 0.5, 1.0)  # RK4 nodes


def stepper(evaluate, relative_velocity):
    """The Strang-split RK4 step function of a system."""

    @register_jitable(inline="always")
    def rates(s, p, u0, u1, theta, cmd, ds, inp, obs):
        for i in range(NINPUT):
            inp[i] = u0[i] + theta * (u1[i] - u0[i])
        evaluate(s, p, inp, cmd, ds, obs)
        ds[ZBW] = 0.0

    @register_jitable(inline="always")
    def flow(s, p, u, h):
        # w depends on z itself (eq 11): hold it at its value at the flow's midpoint,
        # predicted by one flow with the start value, so that the flow stays second order
        z0 = s[ZBW]
        w0, dw_dz = relative_velocity(s, p, u)
        z1 = mr_damper.bw_flow(z0, w0, h, p)
        s[ZBW] = mr_damper.bw_flow(z0, w0 + 0.5 * dw_dz * (z1 - z0), h, p)

    @register_jitable
    def steps(s, p, ug, cmd, h, work, inp, obs):
        tmp = work[4]
        n = ug.shape[0] - 1  # ug: (n+1, NINPUT) for one system, (n+1, NINPUT, N) for rows
        flow(s, p, ug[0], 0.5 * h)
        for k in range(n):
            u0 = ug[k]
            u1 = ug[k + 1]
            for i in range(NSTATE):
                tmp[i] = s[i]
            # the four RK4 stages through one call site, so that the inlined rates are
            # compiled once: stage j is evaluated at t + c_j·h from s + c_j·h·k_(j-1)
            for j in range(4):
                rates(tmp, p, u0, u1, _C[j], cmd, work[j], inp, obs)
                if j < 3:
                    for i in range(NSTATE):
                        tmp[i] = s[i] + _C[j + 1] * h * work[j][i]
            for i in range(NSTATE):
                s[i] = s[i] + h / 6.0 * (work[0][i] + 2.0 * work[1][i] + 2.0 * work[2][i] + work[3][i])
            flow(s, p, u1, 0.5 * h if k == n - 1 else h)

    return steps


def numpy_path(steps, S, P, Ug, cmd, h):
    """Run a step function on all systems at once, rows = systems (the reference path)."""
    n = S.shape[0]
    s = S.T.copy()
    steps(s, P.T, Ug.transpose(1, 2, 0), np.asarray(cmd, dtype=float), h,
          np.empty((5, NSTATE, n)), np.empty((NINPUT, n)), np.empty((NOUTPUT, n)))
    S[:] = s.T


bike_steps = stepper(bicycle.evaluate, bicycle.bw_relative_velocity)


PARALLEL_MIN = 16
SCRATCH_ROWS = 7  # 5 RK4 rows, the interpolated inputs, the final rates


def scratch():
    """Work space of one call of ``advance`` for one system."""
    return np.empty((SCRATCH_ROWS, NSTATE))  # NSTATE ≥ NINPUT, NOUTPUT


@register_jitable
def bike_tick(s, p, ug, cmd, h, work, out):
    """One bike over the steps of ug, then its observables at the end into ``out``."""
    bike_steps(s, p, ug, cmd, h, work[:5], work[5], out)
    bicycle.evaluate(s, p, ug[ug.shape[0] - 1], cmd, work[6], out)


@kernel
def _advance_bikes(S, P, Ug, cmd, h, work, O):
    for j in range(S.shape[0]):
        bike_tick(S[j], P[j], Ug[j], cmd[j], h, work, O[j])


@parallel_kernel
def _advance_bikes_parallel(S, P, Ug, cmd, h, work, O):
    for j in numba.prange(S.shape[0]):
        bike_tick(S[j], P[j], Ug[j], cmd[j], h, np.empty_like(work), O[j])


@kernel
def _observe_bikes(S, P, inp, cmd, D, O):
    for j in range(S.shape[0]):
        bicycle.evaluate(S[j], P[j], inp[j], cmd[j], D[j], O[j])


def advance(S, P, Ug, cmd, h=STEP_S, work=None, out=None):
    """Compiled: advance every bike in place by Ug.shape[1] − 1 steps of h.

    Returns the observables (N, NOUTPUT) at the end, for the last inputs (into ``out``).
    """
    out = np.empty((S.shape[0], NOUTPUT)) if out is None else out
    work = scratch() if work is None else work
    (_advance_bikes_parallel if S.shape[0] >= PARALLEL_MIN else _advance_bikes)(S, P, Ug, cmd, h, work, out)
    return out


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
