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
``ESTIMATE_MG``. On a rough road onsets come faster than the delay, so a rear onset
cannot be paired with one front onset: each rear onset votes instead for its delay from
every recent front onset within the delays of 15 down to 1.5 m/s. The true delay gathers
votes road after road while chance pairings spread out; τ is the mean delay of the
three neighbouring bins that hold most votes (one bump is enough to set it), and the
votes are halved as they fill so that a change of speed wins in a few seconds.

A set speed is 1.5 to 20 m/s (``Param.least``): the ring of front hits is as long as the
delay at the slowest of them on the longest wheelbase (1 s), and slower than walking
pace a rider has nothing to preview.
"""
from firmware.control.skyhook_cont import SkyhookCont
from firmware.fixed import div_pos
from firmware.params import BY_NAME
from firmware.sensing import G_MM

HOLD_MS = 60
MIN_SPEED = BY_NAME["speed"].least           # mm/s, set or estimated
MAX_SPEED = 15000                            # mm/s, the fastest the estimate believes
ESTIMATE_MG = 4000
ONSETS = 32                                  # front onsets remembered
BIN = 2                                      # ticks per vote bin
FULL = 64                                    # votes in a bin before all are halved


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
        self.onsets = [-10 ** 9] * ONSETS         # ticks of the recent front onsets, a ring
        self.onset_n = 0
        bins = (self.max_delay - self.min_delay) // BIN + 1
        self.votes = [0] * (bins + 2)             # an empty bin at each end: windows of three
        self.delays = [0] * (bins + 2)            # the sum of the delays each bin holds
        self.best, self.most = 1, 0               # the window of most votes (the lowest such)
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
            self.onsets[self.onset_n % ONSETS] = n
            self.onset_n += 1
        if rear and not self.rear_was:
            self._vote(n)
        self.front_was, self.rear_was = front, rear

    def _vote(self, n):
        """A rear onset's votes. Runs in the tick: only the windows around the bins it
        voted in are looked at again (votes only grow between halvings, so the best
        window stays best unless one of those passes it); all of them after a halving."""
        votes, delays, lo = self.votes, self.delays, self.min_delay
        cast = []
        for f in self.onsets:
            delay = n - f
            if lo <= delay <= self.max_delay:
                b = 1 + (delay - lo) // BIN
                votes[b] += 1
                delays[b] += delay
                cast.append(b)
        if not cast:
            return
        if any(votes[b] >= FULL for b in cast):
            for b in range(len(votes)):             # each bin keeps its mean delay
                half = votes[b] >> 1
                delays[b] = div_pos(delays[b] * half, votes[b]) if votes[b] else 0
                votes[b] = half
            self.best, self.most = 1, 0
            self._look(range(1, len(votes) - 1))
        else:
            self._look(w for b in cast for w in (b - 1, b, b + 1) if 0 < w < len(votes) - 1)
        best, most = self.best, self.most
        if most:
            self.tau = div_pos(delays[best - 1] + delays[best] + delays[best + 1] + (most >> 1), most)
            self.estimated = True

    def _look(self, windows):
        """Take any of ``windows`` (three bins about each) that holds more votes than the
        best, or as many at a lower bin (so the best is the one a full scan finds)."""
        votes = self.votes
        for w in windows:
            v = votes[w - 1] + votes[w] + votes[w + 1]
            if v > self.most or (v == self.most and v and w < self.best):
                self.best, self.most = w, v

    @property
    def speed_mm_s(self):
        """The speed τ stands for (estimated or set)."""
        return reciprocal(self.wheelbase, self.tau, self.period_ns)
