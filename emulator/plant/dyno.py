"""The virtual shock dyno: the damper alone, driven through a prescribed stroke.

Like a real damper dyno, it strokes the shock as x = a·sin(2πft) from rest (every damper
state zero, the command held from t = 0) and records the force of eq (9). The system is
the damper's part of the bike's state (y, z, u, driver output) stepped by the same
Strang-split integrator, with x and ẋ as inputs. One dyno run holds one damper per
command voltage, advanced together.
"""
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

from emulator.plant import integrator, mr_damper, wonder_box
from emulator.plant import layout as L
from emulator.plant.jit import kernel
from emulator.plant.params import damper_vector, load_damper

X_IN, XD_IN = 0, 1


@register_jitable
def evaluate(s, p, inp, cmd, ds, obs):
    """Rates of the damper states at stroke x = inp[X_IN], velocity inp[XD_IN]."""
    x = inp[X_IN]
    xd = inp[XD_IN]
    alpha, c0, c1 = mr_damper.coefficients(s[L.U], p)
    yd = mr_damper.inner_rate(x, xd, s[L.Y], s[L.ZBW], alpha, c0, c1, p)
    out, out_rate = wonder_box.drive(s, p, cmd)
    w = xd - yd
    for i in range(L.NSTATE):
        ds[i] = 0.0 * s[i]
    ds[L.Y] = yd
    ds[L.ZBW] = mr_damper.bw_rate(s[L.ZBW], w, p)
    ds[L.U] = -p[L.P_ETA] * (s[L.U] - out)
    ds[L.DRV] = out_rate
    ds[L.E_MR] = c0 * w * w + c1 * yd * yd + mr_damper.hysteretic_power(s[L.ZBW], w, alpha, p)
    ds[L.E_COIL] = wonder_box.coil_power(out, p)
    f = mr_damper.force(x, yd, c1, p)
    obs[L.O_DAMPER_F] = f
    obs[L.O_STROKE] = x
    obs[L.O_STROKE_VEL] = xd
    obs[L.O_DRIVE] = out
    obs[L.O_DAMPER_W] = f * xd


@register_jitable
def relative_velocity(s, p, inp):
    return mr_damper.relative_velocity(inp[X_IN], inp[XD_IN], s[L.Y], s[L.ZBW], s[L.U], p)


dyno_steps = integrator.stepper(evaluate, relative_velocity)


@kernel
def _run(S, P, Ug, cmd, h, F):
    """Step every damper through Ug, recording the force after each step into F."""
    work = np.empty((5, L.NSTATE))
    inp = np.empty(L.NINPUT)
    obs = np.zeros(L.NOUTPUT)
    ds = np.empty(L.NSTATE)
    for j in range(S.shape[0]):
        for k in range(Ug.shape[1] - 1):
            dyno_steps(S[j], P[j], Ug[j, k:k + 2], cmd[j], h, work, inp, obs)
            evaluate(S[j], P[j], Ug[j, k + 1], cmd[j], ds, obs)
            F[k + 1, j] = obs[L.O_DAMPER_F]


def stroke_inputs(freq_hz, amplitude_m, t):
    """Inputs (len(t), NINPUT) of the sinusoidal stroke."""
    w = 2.0 * np.pi * freq_hz
    u = np.zeros((len(t), L.NINPUT))
    u[:, X_IN] = amplitude_m * np.sin(w * t)
    u[:, XD_IN] = amplitude_m * w * np.cos(w * t)
    return u


@dataclass
class DynoResult:
    damper: str
    freq_hz: float
    amplitude_m: float
    volts: list
    t: np.ndarray          # (T,) s
    x: np.ndarray          # (T,) m, extension
    xd: np.ndarray         # (T,) m/s
    force: np.ndarray      # (T, len(volts)) N
    last: slice            # the samples of the last cycle

    def runs(self):
        f = self.force[self.last]
        return [{"volts": v, "f_max_n": float(f[:, i].max()), "f_min_n": float(f[:, i].min()),
                 "f_pp_n": float(f[:, i].max() - f[:, i].min())} for i, v in enumerate(self.volts)]


def steps_per_cycle(freq_hz):
    """Integration steps per stroke cycle: at most the bike's step and at least 2000 a cycle."""
    return max(2000, int(np.ceil(1.0 / (freq_hz * integrator.STEP_S))))


def stroke(damper, t, x, xd, volts, state=None, compiled=True):
    """Move a damper through x(t), ẋ(t) at each command; returns (forces (T, n), states).

    ``state`` (n, NSTATE) continues an earlier stroke; by default every damper starts at rest.
    """
    n = len(volts)
    P = np.tile(damper_vector(damper), (n, 1))
    start = np.zeros((n, L.NSTATE)) if state is None else state
    S = start.copy()
    u = np.zeros((len(t), L.NINPUT))
    u[:, X_IN], u[:, XD_IN] = x, xd
    Ug = np.ascontiguousarray(np.broadcast_to(u, (n, len(t), L.NINPUT)))
    cmd = np.asarray(volts, dtype=float)
    h = t[1] - t[0]
    F = np.zeros((len(t), n))
    if compiled:
        _run(S, P, Ug, cmd, h, F)
    else:
        obs = np.zeros((L.NOUTPUT, n))
        ds = np.empty((L.NSTATE, n))
        for k in range(len(t) - 1):
            integrator.numpy_path(dyno_steps, S, P, Ug[:, k:k + 2], cmd, h)
            evaluate(S.T, P.T, Ug[:, k + 1].T, cmd, ds, obs)
            F[k + 1] = obs[L.O_DAMPER_F]
    ds = np.empty(L.NSTATE)
    obs = np.zeros(L.NOUTPUT)
    for j in range(n):  # the force at t[0], from the starting state
        evaluate(start[j], P[j], Ug[j, 0], cmd[j], ds, obs)
        F[0, j] = obs[L.O_DAMPER_F]
    return F, S


def run(damper, freq_hz, amplitude_m, volts, cycles=3, compiled=True):
    """Stroke the damper ``cycles`` times at each command voltage, from rest."""
    d = damper if hasattr(damper, "values") else load_damper(damper)
    per = steps_per_cycle(freq_hz)
    t = np.arange(cycles * per + 1) / (freq_hz * per)
    u = stroke_inputs(freq_hz, amplitude_m, t)
    volts = [float(v) for v in volts]
    F, _ = stroke(d, t, u[:, X_IN], u[:, XD_IN], volts, compiled=compiled)
    return DynoResult(d.name, freq_hz, amplitude_m, volts, t, u[:, X_IN], u[:, XD_IN], F,
                      slice((cycles - 1) * per, cycles * per + 1))
