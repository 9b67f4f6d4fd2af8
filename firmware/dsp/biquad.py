"""Biquad in direct form I with a 32-bit accumulator.

    y[n] = (b0·x[n] + b1·x[n-1] + b2·x[n-2] − a1·y[n-1] − a2·y[n-2]) / 2^q

Coefficients are Qq int16 (q = 14 by default, so |a1| < 2 fits; a section with more gain
takes a smaller q), samples int16, each product int32 and the
running sum an int32 accumulator (declared: the checking mode proves it never overflows
on the test traces); the output is rounded half up and saturated to int16. Direct form I
keeps the state as past inputs and outputs (all int16), so no internal node can overflow
on its own — the classic choice for fixed-point second-order sections.
"""
from firmware.fixed import i16, i32, sat16, shr_round


class Biquad:
    __slots__ = ("b0", "b1", "b2", "a1", "a2", "q", "x1", "x2", "y1", "y2")

    def __init__(self, b0, b1, b2, a1, a2, q=14):
        self.q = q
        self.b0, self.b1, self.b2 = i16(b0), i16(b1), i16(b2)
        self.a1, self.a2 = i16(a1), i16(a2)
        self.x1 = self.x2 = self.y1 = self.y2 = 0

    def step(self, x):
        acc = i32(self.b0 * i16(x))
        acc = i32(acc + self.b1 * self.x1)
        acc = i32(acc + self.b2 * self.x2)
        acc = i32(acc - self.a1 * self.y1)
        acc = i32(acc - self.a2 * self.y2)
        y = sat16(shr_round(acc, self.q))
        self.x2, self.x1 = self.x1, x
        self.y2, self.y1 = self.y1, y
        return y

    def reset(self, x=0, y=0):
        self.x1 = self.x2 = x
        self.y1 = self.y2 = y
