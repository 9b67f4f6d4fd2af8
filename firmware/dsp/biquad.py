"""A second-order IIR section in direct form I and a cascade of them: the shape of
CMSIS-DSP's ``arm_biquad_cascade_df1_q15`` — Q15 coefficients with a post-shift of 1,
that is Q14 (a1 of a resonant pole pair reaches ±2, which Q15 cannot hold):

    y[n] = (b0·x[n] + b1·x[n−1] + b2·x[n−2] − a1·y[n−1] − a2·y[n−2]) / 2^14

Samples int16, each product int32, the sum an int32 accumulator (declared: checking mode
proves on a trace that it never leaves int32 — ``mrs design shape`` runs its worst-case
input through this code), shifted down and saturated to int16: the next section's input
and this one's state. The bits shifted out are kept and added to the next sum (fraction
saving, first-order error feedback): the rounding error then reaches the output through
(1 − z⁻¹)/A(z) instead of 1/A(z), whose gain near a pole pair of a few Hz at a 1 kHz tick
(A(1) ≈ 0.001) would otherwise make the error hundreds of steps. Coefficients as
``scipy.signal`` gives a section (b0, b1, b2, 1, a1, a2), each times 2^14, rounded.
"""
from firmware.fixed import i16, i32, sat16, widths

Q = 14
FRACTION = (1 << Q) - 1


class Biquad:
    __slots__ = ("b0", "b1", "b2", "a1", "a2", "x1", "x2", "y1", "y2", "frac")

    def __init__(self, b0, b1, b2, a1, a2):
        self.b0, self.b1, self.b2, self.a1, self.a2 = b0, b1, b2, a1, a2
        self.x1 = self.x2 = self.y1 = self.y2 = self.frac = 0

    @widths
    def step(self, x):
        acc = i32(self.b0 * i16(x) + self.frac)
        acc = i32(acc + self.b1 * self.x1)
        acc = i32(acc + self.b2 * self.x2)
        acc = i32(acc - self.a1 * self.y1)
        acc = i32(acc - self.a2 * self.y2)
        y = sat16(acc >> Q)
        self.frac = acc & FRACTION if y == acc >> Q else 0
        self.x2, self.x1 = self.x1, x
        self.y2, self.y1 = self.y1, y
        return y


class Cascade:
    """Sections in series; ``step`` takes an int16 sample, returns the last section's."""
    __slots__ = ("sections",)

    def __init__(self, coefficients):
        self.sections = tuple(Biquad(*c) for c in coefficients)

    def step(self, x):
        for s in self.sections:
            x = s.step(x)
        return x
