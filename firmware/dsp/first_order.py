"""First-order filters: low-pass and high-pass on int32 signals with coefficient 2^−m,
and a general first-order section with Qq coefficients.

Low-pass (exponential smoothing): y += (x − y)·2^−m, i.e. α = 2^−m, corner
fc = −fs·ln(1 − 2^−m)/(2π) (0.62 Hz at 1 kHz for m = 8): a shift, no multiplier, which
is what a Rabbit does in a 1 kHz loop. High-pass: the complement, y = x − lowpass(x).

The state keeps ``FRAC`` extra fraction bits so that small inputs are not lost to
rounding (a 1 mm/s² step through 2^−8 would otherwise never move the state).
"""
from firmware.fixed import i16, i32, sat16, shr_round, widths

FRAC = 8


class _Smoothing:
    """The state both filters keep: the low-pass of the input, Q``FRAC``."""
    __slots__ = ("m", "state")

    def __init__(self, shift, initial=0):
        self.m = shift
        self.state = i32(initial << FRAC)


class LowPass(_Smoothing):
    __slots__ = ()

    @widths
    def step(self, x):
        s = self.state
        s = self.state = i32(s + ((i32(x << FRAC) - s) >> self.m))
        return shr_round(s, FRAC)

    @property
    def value(self):
        return shr_round(self.state, FRAC)


class HighPass(_Smoothing):
    """x minus its low-pass."""
    __slots__ = ()

    @widths
    def step(self, x):
        s = self.state
        s = self.state = i32(s + ((i32(x << FRAC) - s) >> self.m))
        return x - shr_round(s, FRAC)


class Section:
    """A first-order IIR section in direct form I with a 32-bit accumulator:

        y[n] = (b0·x[n] + b1·x[n-1] − a1·y[n-1]) / 2^q

    Coefficients Qq int16 (take a smaller q for more gain), samples int16, each product
    int32 and the running sum an int32 accumulator (declared: the checking mode proves it
    never overflows on the test traces); the output is rounded half up and saturated to
    int16. Direct form I keeps the state as the past input and output (both int16), so no
    internal node can overflow on its own.
    """
    __slots__ = ("b0", "b1", "a1", "q", "x1", "y1")

    def __init__(self, b0, b1, a1, q=14):
        self.q = q
        self.b0, self.b1, self.a1 = i16(b0), i16(b1), i16(a1)
        self.x1 = self.y1 = 0

    @widths
    def step(self, x):
        acc = i32(self.b0 * i16(x))
        acc = i32(acc + self.b1 * self.x1)
        acc = i32(acc - self.a1 * self.y1)
        y = sat16(shr_round(acc, self.q))
        self.x1, self.y1 = x, y
        return y
