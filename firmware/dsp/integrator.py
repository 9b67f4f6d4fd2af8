"""Leaky integrator: band-limited integration of acceleration to velocity.

    v[n] = v[n-1] − v[n-1]/2^k + a[n]·dt        (state in mm/s · 2^VEL_FRAC, int32)

The leak makes it a first-order low-pass with corner fs/(2π·2^k) and gain 1/s above
it: a constant sensor bias gives a bounded velocity offset instead of a ramp. The
acceleration is in mm/s²; dt enters as the constant multiplier ``dt_q`` = dt·2^VEL_FRAC
(dt in s; 524 for 1 ms, 0.06 % from exact), computed once from the tick period. The state
spans ±4 m/s (2^31 / 2^19 mm/s) and saturates there: no frame or wheel moves that fast,
but a broken sensor swinging rail to rail (±8 g for tens of ms) would drive it past.
The output is mm/s.
"""
from firmware.fixed import i32, sat32, shr_round, widths

VEL_FRAC = 19


def dt_multiplier(period_ns):
    """(a in mm/s²)·dt_q = velocity increment in (mm/s)·2^VEL_FRAC, for a tick period."""
    return (period_ns * (1 << VEL_FRAC) + 500_000_000) // 1_000_000_000


class LeakyIntegrator:
    __slots__ = ("k", "dt_q", "state")

    def __init__(self, leak_shift, dt_q):
        self.k, self.dt_q, self.state = leak_shift, dt_q, 0

    @widths
    def step(self, a_mm_s2):
        s = self.state
        s = self.state = sat32(s - (s >> self.k) + i32(a_mm_s2 * self.dt_q))
        return shr_round(s, VEL_FRAC)          # mm/s

    def reset(self):
        self.state = 0
