"""Disturbance compensation from the front axle (seed §4.5): what hits the front wheel
reaches the rear wheel τ = wheelbase / speed later, so the rear is set *soft* in advance
for the ``HOLD_MS`` the hit lasts and the rear wheel swallows it instead of passing it
to the frame; the rest of the time the rear runs the continuous skyhook.

A hit is an axle's vertical acceleration beyond ``preview_mg`` (the wheel's velocity would
keep the band-limited integrator's memory of a bump for far longer than the bump). The
speed is the ``speed`` parameter, or 0 = estimated from the front-to-rear delay. A front
hit shakes the rear axle through the frame too, for a few hundred ms and as hard as the
obstacle will, so the estimate looks at each axle *relative to the frame point above it*
(front axle − bars, rear axle − saddle, as the sensors read them, without the lead-lag
that would also boost the shaking), which only the obstacle itself drives beyond
``ESTIMATE_MG``: the delay from such a front onset to the next such rear onset, within
the delays of 15 down to 1.5 m/s, sets τ the first time and smooths it after.
"""
from firmware.control.skyhook_cont import SkyhookCont
from firmware.fixed import div_pos
from firmware.sensing import G_MM

HOLD_MS = 60
MIN_SPEED, MAX_SPEED = 1500, 15000           # mm/s, for the estimate
ESTIMATE_MG = 4000


def reciprocal(wheelbase_mm, x, period_ns):
    """Ticks for a speed x in mm/s — and, the relation being symmetric, the speed in mm/s
    for a delay of x ticks: τ·v = wheelbase / period."""
    return div_pos(wheelbase_mm * 1_000_000_000, x * period_ns)


class Preview:
    def __init__(self, params, period_ns):
        self.sky = SkyhookCont(params, period_ns)
        self.soft = params["soft_ma"]
        self.threshold = div_pos(params["preview_mg"] * G_MM, 1000)
        self.wheelbase, self.period_ns = params["wheelbase"], period_ns
        self.max_delay = reciprocal(self.wheelbase, MIN_SPEED, period_ns)
        self.min_delay = reciprocal(self.wheelbase, MAX_SPEED, period_ns)
        self.estimating = params["speed"] == 0
        self.tau = reciprocal(self.wheelbase, params["speed"] or 5000, period_ns)
        self.hold = div_pos(HOLD_MS * 1_000_000, period_ns)
        self.ring = [0] * (self.max_delay + 1)    # tick of each recent front hit, by slot
        self.n = 0
        self.soft_until = -1
        self.estimate_th = div_pos(ESTIMATE_MG * G_MM, 1000)
        self.front_onset = -10 ** 9
        self.front_was = self.rear_was = True
        self.estimated = False

    def command(self, s):
        n = self.n = self.n + 1
        th = self.threshold
        front_hit = s.a_front > th or s.a_front < -th
        self.ring[n % len(self.ring)] = front_hit
        if self.estimating:
            self._estimate(n, s.a_front_raw - s.a_bars, s.a_rear_raw - s.a_saddle)
        if self.ring[(n - self.tau) % len(self.ring)]:
            self.soft_until = n + self.hold
        return self.soft if n <= self.soft_until else self.sky.command(s)

    def _estimate(self, n, front_rel, rear_rel):
        th = self.estimate_th
        front = front_rel > th or front_rel < -th
        rear = rear_rel > th or rear_rel < -th
        if front and not self.front_was:
            self.front_onset = n
        if rear and not self.rear_was:
            delay = n - self.front_onset
            if self.min_delay <= delay <= self.max_delay:
                self.tau = self.tau + ((delay - self.tau) >> 1) if self.estimated else delay
                self.estimated = True
                self.front_onset = -10 ** 9
        self.front_was, self.rear_was = front, rear

    @property
    def speed_mm_s(self):
        """The speed τ stands for (estimated or set)."""
        return reciprocal(self.wheelbase, self.tau, self.period_ns)
