"""Disturbance compensation from the front axle (seed §4.5): what hits the front wheel
reaches the rear wheel τ = wheelbase / speed later, so the rear is set *soft* in advance
for the ``HOLD_MS`` the hit lasts and the rear wheel swallows it instead of passing it
to the frame; the rest of the time the rear runs on-off skyhook.

A front hit is the front wheel moving faster than ``preview_mm_s``. The speed is the
``speed`` parameter, or 0 = estimated: the delay from a front hit to the next rear hit
(within the delays of 1.5 to 15 m/s) updates τ by exponential smoothing.
"""
from firmware.control.skyhook import Skyhook
from firmware.fixed import div_pos

HOLD_MS = 60
MIN_SPEED, MAX_SPEED = 1500, 15000           # mm/s, for the estimate


def reciprocal(wheelbase_mm, x, period_ns):
    """Ticks for a speed x in mm/s — and, the relation being symmetric, the speed in mm/s
    for a delay of x ticks: τ·v = wheelbase / period."""
    return div_pos(wheelbase_mm * 1_000_000_000, x * period_ns)


class Preview:
    def __init__(self, params, period_ns):
        self.sky = Skyhook(params, period_ns)
        self.soft = params["soft_ma"]
        self.threshold = params["preview_mm_s"]
        self.wheelbase, self.period_ns = params["wheelbase"], period_ns
        self.max_delay = reciprocal(self.wheelbase, MIN_SPEED, period_ns)
        self.min_delay = reciprocal(self.wheelbase, MAX_SPEED, period_ns)
        self.estimating = params["speed"] == 0
        self.tau = reciprocal(self.wheelbase, params["speed"] or 5000, period_ns)
        self.hold = div_pos(HOLD_MS * 1_000_000, period_ns)
        self.ring = [0] * (self.max_delay + 1)    # tick of each recent front hit, by slot
        self.n = 0
        self.soft_until = -1
        self.last_front_hit = -10 ** 9
        self.rear_was_hit = False
        self.front_was_hit = False

    def command(self, s):
        n = self.n = self.n + 1
        front_hit = s.v_front > self.threshold or s.v_front < -self.threshold
        if front_hit and not self.front_was_hit:
            self.last_front_hit = n
        self.front_was_hit = front_hit
        self.ring[n % len(self.ring)] = front_hit
        if self.estimating:
            rear_hit = s.v_rear > self.threshold or s.v_rear < -self.threshold
            if rear_hit and not self.rear_was_hit:
                delay = n - self.last_front_hit
                if self.min_delay <= delay <= self.max_delay:
                    self.tau = self.tau + ((delay - self.tau) >> 1)
            self.rear_was_hit = rear_hit
        if self.ring[(n - self.tau) % len(self.ring)]:
            self.soft_until = n + self.hold
        return self.soft if n <= self.soft_until else self.sky.command(s)

    @property
    def speed_mm_s(self):
        """The speed τ stands for (estimated or set)."""
        return reciprocal(self.wheelbase, self.tau, self.period_ns)
