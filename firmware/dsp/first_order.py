"""First-order low-pass and high-pass filters on int32 signals, coefficient 2^−m.

Low-pass (exponential smoothing): y += (x − y)·2^−m, i.e. α = 2^−m, corner
fc = −fs·ln(1 − 2^−m)/(2π) (0.62 Hz at 1 kHz for m = 8): a shift, no multiplier, which
is what a Rabbit does in a 1 kHz loop. High-pass: the complement, y = x − lowpass(x).

The state keeps ``FRAC`` extra fraction bits so that small inputs are not lost to
rounding (a 1 mm/s² step through 2^−8 would otherwise never move the state).
"""
from firmware.fixed import i32, shr_round

FRAC = 8


class LowPass:
    __slots__ = ("m", "state")

    def __init__(self, shift, initial=0):
        self.m = shift
        self.state = i32(initial << FRAC)

    def step(self, x):
        s = self.state
        s = i32(s + ((i32(x << FRAC) - s) >> self.m))
        self.state = s
        return shr_round(s, FRAC)

    @property
    def value(self):
        return shr_round(self.state, FRAC)


class HighPass:
    __slots__ = ("low",)

    def __init__(self, shift, initial=0):
        self.low = LowPass(shift, initial)

    def step(self, x):
        return x - self.low.step(x)
