"""Identify: the coil excited for the black-box experiment of seed §4.3 (Fig. 4) — the
W-Box command is the input, the saddle's acceleration the output, while the rider rides
(``mrs identify frf`` estimates K(s) from the ride log; ``mrs identify grey`` fits the
model of §4.4.1 to it). Log at the tick rate (``log_hz`` = ``tick_hz``) so that the log
holds every command.

The current is id_mean_ma ± id_amp_ma (clipped to 0..2000 mA) for id_length_s seconds
(0: until the strategy changes), then id_mean_ma. id_signal chooses the signal, its band
is id_lo_hz .. id_hi_hz:

- 0, PRBS: a maximal-length sequence of an n-bit linear feedback shift register
  (s[i+n] = s[i] xor s[i+t] ... for the taps t of a primitive polynomial
  x^n + sum x^t + 1, Xilinx XAPP052's table), each bit held ``hold`` ticks. Its power
  falls as sinc²(f/fc) of the bit rate fc = 1/(hold·T), 3 dB down at 0.443·fc, so
  hold·T ≤ 1/(2.25·id_hi_hz) keeps the band within 3 dB (T Timer B's actual period);
  n is the least for which one period (2^n − 1)·hold ticks lasts 1/id_lo_hz, so that
  the sequence's lines are no coarser than the band's low edge.
- 1, multisine: TONES sines geometrically spaced from id_lo_hz to id_hi_hz with
  Schroeder's phases −π·k(k−1)/K (a low crest factor), each of amplitude
  id_amp_ma/3, their sum clipped to ±id_amp_ma; phase accumulators of 32 bits and a
  quarter-wave Q15 sine table with linear interpolation.

Integers only; the frequencies are in 0.1 Hz as the parameters give them.
"""
from firmware.fixed import clamp, i32, widths

TAPS = {3: (2,), 4: (3,), 5: (3,), 6: (5,), 7: (6,), 8: (6, 5, 4), 9: (5,), 10: (7,),
        11: (9,), 12: (6, 4, 1), 13: (4, 3, 1), 14: (5, 3, 1), 15: (14,), 16: (15, 13, 4)}
PRBS, MULTISINE = 0, 1
TONES = 8
# sin(π/2 · i/64) in Q15, i = 0..64: the quarter wave
QUARTER = (0, 804, 1608, 2410, 3212, 4011, 4808, 5602, 6393, 7179, 7962, 8739, 9512,
           10278, 11039, 11793, 12539, 13279, 14010, 14732, 15446, 16151, 16846, 17530,
           18204, 18868, 19519, 20159, 20787, 21403, 22005, 22594, 23170, 23731, 24279,
           24811, 25329, 25832, 26319, 26790, 27245, 27683, 28105, 28510, 28898, 29268,
           29621, 29956, 30273, 30571, 30852, 31113, 31356, 31580, 31785, 31971, 32137,
           32285, 32412, 32521, 32609, 32678, 32728, 32757, 32767)
TURN = 1 << 32
NS_PER_S = 1_000_000_000


def sine_q15(phase):
    """sin(2π·phase / 2^32) in Q15: the quarter-wave table, interpolated on the phase's
    next 24 bits."""
    quadrant = phase >> 30
    within = phase & 0x3FFFFFFF
    if quadrant & 1:
        within = 0x40000000 - within
    i = within >> 24
    frac = within & 0xFFFFFF
    lo = QUARTER[i]
    hi = QUARTER[i + 1] if i < 64 else QUARTER[64]
    v = lo + (((hi - lo) * frac + (1 << 23)) >> 24)
    return -v if quadrant & 2 else v


def power(base, n):
    """base^n for n ≥ 0, by multiplication (start-up constants: no width is declared)."""
    out = 1
    for _ in range(n):
        out *= base
    return out


def iroot(x, n):
    """The integer n-th root of x ≥ 0, rounded down (bisection)."""
    lo, hi = 0, 1
    while power(hi, n) <= x:
        hi *= 2
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if power(mid, n) <= x:
            lo = mid
        else:
            hi = mid
    return lo


def prbs_shape(period_ns, lo_dhz, hi_dhz):
    """(hold ticks, register bits) for a band lo..hi in 0.1 Hz at Timer B's period: a bit
    at most 1/(2.25·hi) long, a period at least 1/lo."""
    hold = max(1, 40 * NS_PER_S // (9 * hi_dhz * period_ns))
    per = lo_dhz * period_ns
    ticks_needed = (10 * NS_PER_S + per - 1) // per          # rounded up, on non-negatives
    for n in TAPS:
        if ((1 << n) - 1) * hold >= ticks_needed:
            return hold, n
    return hold, max(TAPS)


def tone_centi_hz(lo_dhz, hi_dhz):
    """The TONES frequencies in 0.01 Hz, geometric from lo to hi (0.1 Hz each):
    f_k = (lo^(K−1−k)·hi^k)^(1/(K−1)), as integer roots."""
    m = TONES - 1
    return tuple(iroot(power(10 * lo_dhz, m - k) * power(10 * hi_dhz, k), m) for k in range(TONES))


class Identify:
    def __init__(self, params, period_ns):
        self.mean, self.amp = params["id_mean_ma"], params["id_amp_ma"]
        lo, hi = params["id_lo_hz"], params["id_hi_hz"]
        lo, hi = min(lo, hi), max(lo, hi)
        self.left = params["id_length_s"] * NS_PER_S // period_ns or -1
        self.signal = params["id_signal"]
        self.hold, self.bits = prbs_shape(period_ns, lo, hi)
        self.taps = TAPS[self.bits]
        self.register = (1 << self.bits) - 1          # all ones, as scipy's max_len_seq
        self.held = 0
        self.bit = 1
        self.steps = tuple(f * period_ns * TURN // (100 * NS_PER_S) for f in tone_centi_hz(lo, hi))
        self.phases = [(TURN - k * (k + 1) * TURN // (2 * TONES)) % TURN for k in range(TONES)]
        self.tone_amp = self.amp // 3

    def _prbs(self):
        if self.held == 0:
            r = self.register
            self.bit = r & 1
            new = self.bit
            for t in self.taps:
                new ^= (r >> t) & 1
            self.register = (r >> 1) | (new << (self.bits - 1))
        self.held = self.held + 1 if self.held + 1 < self.hold else 0
        return self.amp if self.bit else -self.amp

    @widths
    def _multisine(self):
        total = 0
        for k in range(TONES):
            total = i32(total + sine_q15(self.phases[k]))
            self.phases[k] = (self.phases[k] + self.steps[k]) % TURN
        return clamp((i32(total * self.tone_amp) + (1 << 14)) >> 15, -self.amp, self.amp)

    def command(self, s):
        if self.left == 0:
            return self.mean
        if self.left > 0:
            self.left -= 1
        swing = self._prbs() if self.signal == PRBS else self._multisine()
        return clamp(self.mean + swing, 0, 2000)
