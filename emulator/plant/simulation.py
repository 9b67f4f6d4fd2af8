"""N bikes advanced tick by tick: the plant as the emulated board and the benches see it.

A ``Plant`` holds the state and parameter rows of N bikes of one design (sweeps overwrite
rows of ``P``), starts them at static equilibrium and advances them one control tick at a
time (``substeps`` integrator steps of ``tick_s / substeps``) with the damper command held
over the tick, as the DAC holds it. ``simulate`` runs whole rides and samples the
observables once per tick.
"""
import numpy as np

from emulator.plant import integrator, layout as L
from emulator.plant.equilibrium import equilibrium
from emulator.plant.params import bike_damper, load_bike, load_damper, vector

TICK_S = 1e-3
SUBSTEPS = 2


class Plant:
    def __init__(self, bike="g-zero", damper=None, n=1, tick_s=TICK_S, substeps=SUBSTEPS,
                 cmd=0.0, compiled=True):
        self.bike = load_bike(bike)
        self.damper = load_damper(damper) if damper else bike_damper(self.bike)
        self.wheelbase_m = self.bike["geometry.wheelbase_m"]
        self.P = np.tile(vector(self.bike, self.damper), (n, 1))
        self.tick_s, self.substeps = tick_s, substeps
        self.h = tick_s / substeps
        self.compiled = compiled
        self.S = np.empty((n, L.NSTATE))
        self.obs = np.empty((n, L.NOUTPUT))
        self._work = integrator.scratch()
        self.rest(cmd)

    @property
    def n(self):
        return self.S.shape[0]

    def rest(self, cmd=0.0):
        """Put every bike at static equilibrium on a flat road at height 0."""
        for j in range(self.n):
            self.S[j] = equilibrium(self.P[j], cmd)

    def tick(self, ug, cmd):
        """Advance one tick: ug (N, substeps+1, NINPUT) inputs on the step grid, cmd (N,) V.

        Returns the observables (N, NOUTPUT) at the end of the tick (a buffer reused by
        the next tick).
        """
        if self.compiled:
            return integrator.advance(self.S, self.P, ug, cmd, self.h, self._work, self.obs)
        integrator.advance_numpy(self.S, self.P, ug, cmd, self.h)
        self.obs[:] = self.observe(ug[:, -1], cmd)
        return self.obs

    def observe(self, inp, cmd):
        """Observables (N, NOUTPUT) at the current state for inputs inp (N, NINPUT)."""
        return integrator.observe(self.S, self.P, inp, cmd)[1]


def ride_inputs(plant, ride, ticks):
    """Inputs on the integrator grid for ``ticks`` ticks: (N, ticks·substeps + 1, NINPUT).

    One ride for all bikes (broadcast), or a list of N rides.
    """
    t = np.arange(ticks * plant.substeps + 1) * plant.h
    rides = ride if isinstance(ride, (list, tuple)) else [ride]
    u = np.stack([r.inputs(t, plant.wheelbase_m) for r in rides])
    return np.ascontiguousarray(np.broadcast_to(u, (plant.n, len(t), L.NINPUT)))


def simulate(plant, ride, duration_s, cmd=0.0):
    """Run every bike for ``duration_s``; returns (t, observables (T, N, NOUTPUT), states).

    ``cmd`` is a constant, a (N,) array, or a function (tick, observables) → (N,) array
    called once per tick (closed loop). Sample 0 is the start; sample k follows tick k.
    """
    ticks = int(round(duration_s / plant.tick_s))
    u = ride_inputs(plant, ride, ticks)
    sub = plant.substeps
    if callable(cmd):
        law = cmd
    else:
        held = np.broadcast_to(np.asarray(cmd, dtype=float), (plant.n,)).copy()
        law = lambda k, obs: held  # noqa: E731
    obs = np.empty((ticks + 1, plant.n, L.NOUTPUT))
    states = np.empty((ticks + 1, plant.n, L.NSTATE))
    c = law(0, None)
    obs[0] = plant.observe(u[:, 0], c)
    states[0] = plant.S
    for k in range(ticks):
        c = law(k, obs[k])
        obs[k + 1] = plant.tick(u[:, k * sub:(k + 1) * sub + 1], c)
        states[k + 1] = plant.S
    return np.arange(ticks + 1) * plant.tick_s, obs, states
