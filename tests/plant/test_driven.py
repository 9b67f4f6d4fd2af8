"""The grey-box model's structure is the plant's: driven by the plant's own axle motion,
the frame gives the plant's saddle and bars mean accelerations over each tick and the shock's
stroke at its end (only the linear interpolation of the axles within a tick differs)."""
import numpy as np

from emulator.plant import bicycle, driven, layout as L
from emulator.plant.ride import Ride
from emulator.plant.road import Iso8608
from emulator.plant.simulation import Plant, simulate


def test_driven_by_the_plants_axles_the_frame_moves_as_the_plants():
    plant = Plant()
    cmds = np.repeat(np.random.default_rng(1).choice([0.5, 3.0], size=300), 10)
    t, obs, states = simulate(plant, Ride(road=Iso8608("C", seed=5), speed_ms=5.0), 2.5,
                              cmd=lambda k, o: cmds[k:k + 1])
    S = states[:, 0]
    ticks = len(t) - 1
    grid = np.arange(plant.substeps * ticks + 1) * plant.h
    U = np.zeros((len(grid), L.NINPUT))
    for slot, col, rest in ((L.RF, L.Z2, True), (L.RFD, L.VZ2, False), (L.RR, L.Z3, True), (L.RRD, L.VZ3, False)):
        U[:, slot] = np.interp(grid, t, S[:, col] - (S[0, col] if rest else 0.0))
    other = plant.P.copy()
    other[0, L.P_MR] *= 1.1
    out = driven.saddle(np.vstack([S[:1], S[:1]]), np.vstack([plant.P, other]), U, cmds[:ticks], plant.substeps, plant.h)
    v = np.empty((len(S), 4))
    for row, s in zip(v, S):
        bicycle.site_velocities(s, plant.P[0], row)
    mean = np.diff(v, axis=0) / (plant.substeps * plant.h)
    # the sites are the plant's observed ones: their tick means against the trapezoid of
    # the observed accelerations at the tick's ends — close but for the rear axle, whose
    # damper transients the ends miss (0.4, 1.5, 2.8 and 12.7 % rms here)
    off = {}
    for site, o in enumerate((L.O_ACC_FRONT_AXLE, L.O_ACC_BARS, L.O_ACC_SADDLE, L.O_ACC_REAR_AXLE)):
        ends = (obs[1:, 0, o] + obs[:-1, 0, o]) / 2
        off[site] = np.std(mean[:, site] - ends) / np.std(ends)
    assert max(off[0], off[1], off[2]) < 0.05 and off[3] > 0.05
    for k, site in enumerate((2, 1)):                                   # saddle, bars
        want = mean[:, site]
        assert np.std(out[0, :, k] - want) < 0.02 * np.std(want)     # VAF > 99.96 %
        assert np.std(out[1, :, k] - want) > 0.05 * np.std(want)   # it does depend on the row
    stroke = obs[1:, 0, L.O_STROKE]                                     # the potentiometer's
    assert np.std(out[0, :, 2] - stroke) < 0.02 * np.std(stroke)
    assert np.std(out[1, :, 2] - stroke) > 0.05 * np.std(stroke)


def test_the_scale_multiplies_each_axles_inputs():
    """Inputs divided by (1.05, 0.95) and the scale (1.05, 0.95): the same ride as the
    inputs at scale 1; the scale swapped between the axles: another."""
    plant = Plant()
    ticks = 400
    grid = np.arange(2 * ticks + 1) * plant.h
    U = np.zeros((len(grid), L.NINPUT))
    U[:, L.RF] = 0.01 * np.sin(2 * np.pi * 3 * grid)
    U[:, L.RFD] = 0.01 * 2 * np.pi * 3 * np.cos(2 * np.pi * 3 * grid)
    U[:, L.RR] = 0.008 * np.sin(2 * np.pi * 5 * grid)
    U[:, L.RRD] = 0.008 * 2 * np.pi * 5 * np.cos(2 * np.pi * 5 * grid)
    scaled = U.copy()
    scaled[:, [L.RF, L.RFD]] /= 1.05
    scaled[:, [L.RR, L.RRD]] /= 0.95
    S0, cmd = plant.S[:1], np.full(ticks, 1.0)
    plain = driven.saddle(S0, plant.P, U, cmd, 2, plant.h)
    same = driven.saddle(S0, plant.P, scaled, cmd, 2, plant.h, np.array([[1.05, 0.95]]))
    swapped = driven.saddle(S0, plant.P, scaled, cmd, 2, plant.h, np.array([[0.95, 1.05]]))
    assert np.allclose(same, plain, rtol=1e-9, atol=1e-9)
    assert np.abs(swapped - plain).max() > 0.01 * np.abs(plain).max()
