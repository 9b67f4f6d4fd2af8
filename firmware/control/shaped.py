"""Shaped: the controller C(z) that ``mrs design shape`` finds by shaping the disturbance
rejection T = 1/(1 + K·C) of seed §4.3 (eq 18) on an identified K(s), run as a cascade
of SECTIONS Q14 biquads (``firmware.dsp.biquad``) on the saddle's acceleration:

    I = sh_bias_ma − sh_gain · C₁(z)·a_saddle,   clipped to [soft, firm]

C₁ is C with its gain taken out (the sections' coefficients sh1_b0 … sh3_a2, Q14;
a section left at b0 = 1, the rest 0, passes its input on); sh_gain in 0.1 mA per m/s²
(the ``co_a_saddle`` scale). The input goes in as int16 samples of IN_MM mm/s²
(±262 m/s², beyond the pipeline's ±170); the output leaves in the same unit, so
I = bias − sh_gain·y·IN_MM / 10 000 (in mA, the division rounded to nearest).
Negative feedback: a saddle moving up (positive) asks for less current when C₁ > 0.
"""
from firmware.dsp.biquad import Cascade
from firmware.fixed import clamp, div_pos, i32, sat16, widths

SECTIONS = 3
IN_SHIFT = 3
IN_MM = 1 << IN_SHIFT
COEFFS = ("b0", "b1", "b2", "a1", "a2")
NAMES = tuple(tuple(f"sh{k + 1}_{c}" for c in COEFFS) for k in range(SECTIONS))
DIVISOR = 10_000 // IN_MM                 # 1250: 0.1 mA·m/s² per (mA per LSB)


class Shaped:
    def __init__(self, params, period_ns):
        self.soft, self.firm = params["soft_ma"], params["firm_ma"]
        self.bias, self.gain = params["sh_bias_ma"], params["sh_gain"]
        self.cascade = Cascade([tuple(params[n] for n in names) for names in NAMES])

    @widths
    def command(self, s):
        y = self.cascade.step(sat16(s.a_saddle >> IN_SHIFT))
        p = i32(self.gain * y)
        half = DIVISOR // 2
        d = div_pos(p + half, DIVISOR) if p >= 0 else -div_pos(half - p, DIVISOR)
        return clamp(self.bias - d, self.soft, self.firm)
