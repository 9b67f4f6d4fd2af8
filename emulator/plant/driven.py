"""The bicycle's sprung body driven by its axles: the grey-box model of seed §4.4.1.

"The wheels' axis accelerations would be used as inputs, since the road displacement
cannot be measured, and the acceleration of the saddle would be the output." The
unsprung masses here do not obey eqs (2)-(3): their positions and velocities are the
inputs (the measured axle accelerations, integrated), written into the state at every
evaluation with zero rates, so the tyres and the road drop out and what is left is the
frame's heave and pitch, both struts with their stops, the MR damper (eqs 9-15) and its
driver — the plant's own equations (``bicycle.evaluate``) and its own Strang-split step
(``integrator.stepper``), so the model that is fitted is the model that is simulated.

Inputs ride in the road slots of the input vector: RF/RFD the front axle's position and
velocity, RR/RRD the rear's (rider forces zero: a rider who pedals is a disturbance the
model does not see). ``saddle`` runs N parameter rows over the same inputs and returns
the saddle's mean acceleration over every tick, as the board's sensors feel it
(``emulator.sensors.memsic``), and the bars' (seed: "additional
measurements of the accelerations z_1, z_4, z_r could be used as additional
information"), and the shock's stroke at the tick's end, as a rev-2 board's
potentiometer reads it.
"""
import numba
import numpy as np
from numba.extending import register_jitable

from emulator.plant import bicycle, integrator
from emulator.plant.jit import parallel_kernel
from emulator.plant.layout import NINPUT, NOUTPUT, NSTATE, RF, RFD, RR, RRD, VZ2, VZ3, Z2, Z3


@register_jitable(inline="always")
def _follow(s, inp):
    s[Z2] = inp[RF]
    s[VZ2] = inp[RFD]
    s[Z3] = inp[RR]
    s[VZ3] = inp[RRD]


@register_jitable(inline="always")
def evaluate(s, p, inp, cmd, ds, obs):
    _follow(s, inp)
    bicycle.evaluate(s, p, inp, cmd, ds, obs)
    ds[Z2] = 0.0
    ds[VZ2] = 0.0
    ds[Z3] = 0.0
    ds[VZ3] = 0.0


@register_jitable
def relative_velocity(s, p, inp):
    _follow(s, inp)
    return bicycle.bw_relative_velocity(s, p, inp)


steps = integrator.stepper(evaluate, relative_velocity)


@parallel_kernel
def _saddle(S0, P, U, scale, cmd, sub, h, out):
    ticks = cmd.shape[0]
    for j in numba.prange(S0.shape[0]):
        s = S0[j].copy()
        Uj = U.copy()
        for i in range(U.shape[0]):
            Uj[i, RF] = scale[j, 0] * U[i, RF] + s[Z2]
            Uj[i, RFD] = scale[j, 0] * U[i, RFD]
            Uj[i, RR] = scale[j, 1] * U[i, RR] + s[Z3]
            Uj[i, RRD] = scale[j, 1] * U[i, RRD]
        work = np.empty((5, NSTATE))
        inp = np.empty(NINPUT)
        obs = np.empty(NOUTPUT)
        before = np.empty(4)
        after = np.empty(4)
        for k in range(ticks):
            bicycle.site_velocities(s, P[j], before)
            steps(s, P[j], Uj[k * sub:(k + 1) * sub + 1], cmd[k], h, work, inp, obs)
            bicycle.site_velocities(s, P[j], after)
            out[j, k, 0] = (after[2] - before[2]) / (sub * h)
            out[j, k, 1] = (after[1] - before[1]) / (sub * h)
            out[j, k, 2] = bicycle.rear_stroke(s, P[j])[0]


def saddle(S0, P, U, cmd, substeps, h, scale=None):
    """The saddle's and the bars' mean accelerations over each of T ticks and the shock's
    stroke at each tick's end, (N, T, 3), for N bikes (rows of the
    start states S0 and parameters P) on the inputs U (T·substeps + 1, NINPUT), sampled
    on the step grid, with the driver command cmd (T,) volts held over each tick. U's
    axle positions are deviations from each bike's start (S0's, where its tyres put
    them at rest), its velocities absolute; ``scale`` (N, 2) multiplies each bike's
    front and rear axle inputs (a sensor's gain taken out), 1 by default."""
    out = np.empty((S0.shape[0], len(cmd), 3))
    scale = np.ones((S0.shape[0], 2)) if scale is None else scale
    _saddle(np.ascontiguousarray(S0, dtype=float), np.ascontiguousarray(P, dtype=float),
            np.ascontiguousarray(U, dtype=float), np.ascontiguousarray(scale, dtype=float),
            np.ascontiguousarray(cmd, dtype=float), substeps, h, out)
    return out
