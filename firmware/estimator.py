"""The strut's state from the board's sensors: its extension and rate, and the wheel's
velocity, for laws on the state (``control.observer``). Integers only.

Units (at the wheel, as the rest of the pipeline: the shock's own motion times the
leverage L = ``leverage``/1000, wheel travel over shock stroke): x in µm, extended past
the static sag positive; v in mm/s, extending positive; the wheel's velocity in mm/s.

Board revision 2 measures the stroke (``sensing.Signals.stroke_um``). The sag is its slow
mean (a 2^−12 low-pass: 39 mHz at 1 kHz, so a ride's pedalling and the rider's shifts of
weight do not move it), x = L·(sag − stroke). The rate is a complementary filter of the
potentiometer's difference and the relative acceleration, saddle minus rear axle:

    v̂ ← v̂ + (a_saddle − a_rear)·dt;   v̂ ← v̂ + (Δx/dt − v̂)·2^−b

— below the crossover fs/(2π·2^b) (``est_blend``) the difference, whose noise is the
potentiometer's (4.5 µm rms, about 4 of its 1.14 µm codes) over a millisecond; above it
the accelerometers, whose bias and lag the difference removes. The crossover and the
leverage are designed on the host (``mrs design estimator``, ``tools.design.estimator_design``):
for the G-Zero b = 4, 10 Hz, where the rate's error on its design rides is least
(7.9 and 16.3 mm/s on ISO C and D at 5 m/s; 8.2 and 18.1 at 20 Hz, 9.1 and 17.9 at 5 Hz).

Board revision 1 has no stroke sensor: v is the pipeline's v_rel (saddle minus rear axle,
each integrated: it correlates 0.6-0.75 with the strut's rate), and x stays 0, at the
sag: v_rel's integral, leaky at 0.3-5 Hz and high-passed or not, correlated at most 0.15
with the extension on an ISO D road (RMS errors of 6-25 mm against its 3.8 mm spread),
so a law given it would act on noise.

Widths: Δx is held to ±8 mm a tick (so the measured rate to ±16 m/s at 2 kHz, the
fastest tick) and the state v̂ to ±32 m/s (Q16 in int32); at the table's bounds every
product fits an int32 at 100-2000 Hz (tested in checking mode).
"""
from firmware.dsp.first_order import FRAC
from firmware.dsp.integrator import VEL_FRAC, dt_multiplier
from firmware.fixed import i32, sat32, shr_round, widths

SAG_SHIFT = 12
V_FRAC = 16
DX_MAX_UM = 8000


class Estimator:
    __slots__ = ("lever_q10", "blend", "dt_q", "rate_q", "sag", "v_q", "x", "v", "v_wheel")

    def __init__(self, period_ns, leverage_milli, blend_shift):
        self.lever_q10 = (leverage_milli * 1024 + 500) // 1000
        self.blend = blend_shift
        self.dt_q = dt_multiplier(period_ns)                    # mm/s² → (mm/s)·2^19 a tick
        self.rate_q = (1_000_000 << 16) // period_ns            # µm a tick → (mm/s)·2^16
        self.sag = None
        self.v_q = 0
        self.x = self.v = self.v_wheel = 0

    @widths
    def step(self, s):
        """Update from this tick's ``sensing.Signals``; returns self (x, v, v_wheel)."""
        if s.stroke_um is None:
            self.v = s.v_rel
        else:
            stroke = s.stroke_um
            sq = self.sag
            if sq is None:                          # the first tick: the sag where the shock is
                sq = i32(stroke << FRAC)
            # the sag's low-pass (``first_order.LowPass``, inline: once a tick, every tick)
            self.sag = sq = i32(sq + ((i32(stroke << FRAC) - sq) >> SAG_SHIFT))
            x = i32((shr_round(sq, FRAC) - stroke) * self.lever_q10) >> 10
            dx = x - self.x                         # the last tick's x (0 before the first)
            dx = -DX_MAX_UM if dx < -DX_MAX_UM else DX_MAX_UM if dx > DX_MAX_UM else dx
            self.x = x
            v_meas = i32(dx * self.rate_q) >> 16
            vq = sat32(self.v_q + (i32((s.a_saddle - s.a_rear) * self.dt_q) >> (VEL_FRAC - V_FRAC)))
            self.v_q = vq = sat32(vq + ((i32(v_meas << V_FRAC) - vq) >> self.blend))
            self.v = shr_round(vq, V_FRAC)
        self.v_wheel = s.v_saddle - self.v
        return self
