"""The plant's equations integrated by ``scipy.integrate.solve_ivp`` (Radau, tight tolerances).

The independent reference for the fixed-step integrator: the same rate function (eq 10
included as an ODE, no splitting, no exact flow), an implicit adaptive solver, and the
inputs evaluated exactly at every time it asks for, not interpolated on a grid.
"""
import numpy as np
from scipy.integrate import solve_ivp

from emulator.plant import bicycle, dyno
from emulator.plant.jit import kernel
from emulator.plant.layout import NOUTPUT


@kernel
def _bike(s, p, inp, cmd, ds, obs):
    bicycle.evaluate(s, p, inp, cmd, ds, obs)


@kernel
def _dyno(s, p, inp, cmd, ds, obs):
    dyno.evaluate(s, p, inp, cmd, ds, obs)


_CALLS = {bicycle.evaluate: _bike, dyno.evaluate: _dyno}


def solve(evaluate, s0, p, inputs_at, cmd, t, rtol=1e-9, atol=1e-12):
    """States (len(t), NSTATE) and observables (len(t), NOUTPUT) at the times t.

    ``inputs_at(t)`` gives the input vector (NINPUT,) at a scalar time.
    """
    call = _CALLS[evaluate]
    obs = np.empty(NOUTPUT)
    cmd = float(cmd)

    def rhs(tt, y):
        ds = np.empty_like(y)
        call(y, p, inputs_at(tt), cmd, ds, obs)
        return ds

    # Radau's finite-difference Jacobian overflows harmlessly on the stiff Bouc-Wen row
    with np.errstate(over="ignore"):
        sol = solve_ivp(rhs, (t[0], t[-1]), np.asarray(s0, dtype=float), method="Radau",
                        t_eval=t, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    states = sol.y.T
    out = np.empty((len(t), NOUTPUT))
    ds = np.empty(states.shape[1])
    for k, tt in enumerate(t):
        call(states[k].copy(), p, inputs_at(tt), cmd, ds, out[k])
    return states, out
