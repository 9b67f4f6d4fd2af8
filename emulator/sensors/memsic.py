"""MEMSIC ±2 g two-axis thermal accelerometers at the four sites, into the ADS8345.

Each sensor (MXA2312A-class, docs/board.md) measures *specific force* (acceleration minus
gravity) along two axes fixed to the frame: Z (up) and X (forward). At a site whose
vertical acceleration is a and with the frame pitched nose-up by φ, the specific force is
(a + g) upwards, so  f_Z = (a + g)·cos φ,  f_X = (a + g)·sin φ  — +1 g on Z at rest, −1 g
upside down. The unsprung sites (fork, rear axle) are taken to pitch with the frame.

The thermal element responds to the motion over the whole tick, not to the instant
the ADC samples it: its input is each site's mean acceleration over the tick (its
velocity's change, ``bicycle.site_velocities``, divided by the tick). Sampled at the tick's
end instead, the broadband transients of the damper's hysteresis on the 3 kg rear axle
aliased: the samples integrated to the axle's velocity with a 6 % rms error.

The chain per axis, once per control tick: white noise of density ``noise_g_rthz``
(0.75 mg/√Hz) → the thermal sensor's first-order low-pass (~30 Hz) → per-unit gain and
offset errors (seeded: the same seed gives the same sensors) → saturation of the sensing
element (±``saturation_g``) → 312 mV/g about COM = 2.5 V, clipped to the output rails →
volts at the ADC input.
"""
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

from emulator.plant import layout as L
from emulator.plant.jit import kernel

# sites in hal.board channel order: front axle, bars, saddle, rear axle — two axes each
SITE_OUTPUTS = (L.O_ACC_FRONT_AXLE, L.O_ACC_BARS, L.O_ACC_SADDLE, L.O_ACC_REAR_AXLE)
NOISE_BLOCK = 1024


@dataclass(frozen=True)
class SensorSpec:
    mv_per_g: float = 312.0          # MXA2312A sensitivity
    com_v: float = 2.5               # zero-g output, = the ADC's COM
    bandwidth_hz: float = 30.0       # thermal response, first order (estimate of the shape)
    noise_g_rthz: float = 0.75e-3    # MXA2312A noise density
    saturation_g: float = 2.5        # the ±2 g element saturates a little beyond (estimate)
    rail_low_v: float = 0.05         # output stage rails (estimate)
    rail_high_v: float = 4.95
    offset_sigma_g: float = 0.03     # unit-to-unit zero-g offset (estimate) …
    offset_max_g: float = 0.1        # … clipped here
    gain_sigma: float = 0.02         # unit-to-unit sensitivity error (estimate) …
    gain_max: float = 0.05           # … clipped here


MXA2312A = SensorSpec()

# the sensors' numbers, one row each of an (NROWS, 8) array so that a compiled frame
# takes them as one argument: low-pass state, gain, offset, output volts, then each
# channel's constants (a board may carry parts of two kinds: ``emulator.sensors.adxl326``)
LP, GAIN, OFFSET, VOLTS, ALPHA, SAT, V_PER_G, COM, RAIL_LO, RAIL_HI = range(10)
NROWS = 10


@register_jitable
def sense(sens, acc, phi, g, noise):
    """Advance the 8 axes one tick from the four sites' mean accelerations ``acc``
    (m/s², SITE_OUTPUTS order); volts into sens[VOLTS]."""
    cz = np.cos(phi) / g
    cx = np.sin(phi) / g
    for k in range(4):
        a = acc[k] + g
        for axis in range(2):
            i = 2 * k + axis
            force = a * (cz if axis == 0 else cx)
            sens[LP, i] += sens[ALPHA, i] * (force + noise[i] - sens[LP, i])
            f = sens[LP, i] * sens[GAIN, i] + sens[OFFSET, i]
            f = min(max(f, -sens[SAT, i]), sens[SAT, i])
            sens[VOLTS, i] = min(max(sens[COM, i] + f * sens[V_PER_G, i], sens[RAIL_LO, i]),
                                 sens[RAIL_HI, i])


@kernel
def _update(sens, acc, phi, g, noise):
    sense(sens, acc, phi, g, noise)


def sites(obs):
    """The four sites' accelerations among the plant's observables (a board at rest:
    the instant's is the tick's mean)."""
    return np.asarray(obs)[list(SITE_OUTPUTS)]


class Accelerometers:
    """The eight axes of one board: state, unit tolerances and noise stream. ``spec`` is
    one part's for all eight, or eight (in channel order) for a board of mixed parts."""

    def __init__(self, tick_s, seed=0, spec=MXA2312A):
        specs = spec if isinstance(spec, tuple) else (spec,) * 8
        self.specs = specs
        rng = np.random.default_rng([seed, 0x4D454D53])

        def each(field):
            return np.array([getattr(s, field) for s in specs])
        self.sens = np.zeros((NROWS, 8))
        self.sens[OFFSET] = np.clip(rng.normal(0, each("offset_sigma_g"), 8), -each("offset_max_g"),
                                    each("offset_max_g"))
        self.sens[GAIN] = np.clip(1 + rng.normal(0, each("gain_sigma"), 8), 1 - each("gain_max"),
                                  1 + each("gain_max"))
        self.sens[VOLTS] = each("com_v")
        self.sens[ALPHA] = 1.0 - np.exp(-2 * np.pi * each("bandwidth_hz") * tick_s)
        self.sens[SAT] = each("saturation_g")
        self.sens[V_PER_G] = each("mv_per_g") / 1000.0
        self.sens[COM] = each("com_v")
        self.sens[RAIL_LO], self.sens[RAIL_HI] = each("rail_low_v"), each("rail_high_v")
        self.noise_sigma = each("noise_g_rthz") * np.sqrt(0.5 / tick_s)
        self._rng = rng
        self._noise = np.empty((0, 8))
        self._k = 0

    @property
    def volts(self):
        return self.sens[VOLTS]

    def noise_block(self):
        """(block, row) of this tick's noise (g) in the seeded stream, drawn a block at a time."""
        if self._k == len(self._noise):
            self._noise = self._rng.standard_normal((NOISE_BLOCK, 8)) * self.noise_sigma
            self._k = 0
        self._k += 1
        return self._noise, self._k - 1

    def settle(self, acc, phi, g):
        """Start the low-pass at its steady value for the sites' accelerations ``acc``."""
        c, s = np.cos(phi) / g, np.sin(phi) / g
        for k, a in enumerate(acc):
            self.sens[LP, 2 * k] = (a + g) * c
            self.sens[LP, 2 * k + 1] = (a + g) * s

    def update(self, acc, phi, g):
        """Advance one tick with the sites' mean accelerations; returns the 8 ADC input volts."""
        block, row = self.noise_block()
        _update(self.sens, np.asarray(acc, dtype=float), phi, g, block[row])
        return self.volts
