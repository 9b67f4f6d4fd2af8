"""Whole-bike: a piecewise-affine law on six estimated states, both struts and both ends
of the frame, with a dead zone — outside the clipped linear family of ``observer`` and
``clipped-optimal`` (docs/results.md, "A law outside the family"):

    d = k_x·x + k_v·v + k_s·v_saddle + k_w·v_wheel + k_p·v_pitch + k_f·v_fork
    I = soft + max(|d| − dead, 0)   where d·v > 0,   clipped to [soft, firm]; else soft

x, v, v_wheel are the rear strut's (``firmware.estimator``, as ``control.observer``),
v_saddle the frame's velocity at the saddle. v_pitch is the bars' velocity relative to
the saddle (the frame's pitch rate times the distance between them) and v_fork the front
axle's relative to the bars (the fork's rate, compressing positive), each a leaky
integral of the difference of two accelerometers (``dsp.integrator``, 2^LEAK_SHIFT ticks:
0.26 s at 1 kHz, the rate it was tuned at; the corner moves with the tick rate). The fork's rate is what the front wheel has just met, a wheelbase
before the rear does. The dead zone is the nonlinearity: a small |d| asks for nothing
where the clipped linear law asks for a little current (``benchmarks/law_family.py``
measures what each part is worth).

Gains: wb_k_x in 10 µA per mm (its optimum lies past the ±32 000 µA/mm an int16 gives in
µA per mm), the others in µA per mm/s; wb_dead_ma in mA. The defaults were tuned by
``benchmarks/tune_gains.py --strategy whole-bike --board rev2`` on boards and roads the
bench does not score. d is summed in µA: the extension in 8 µm (|x| ≤ 300 mm: 37 500)
times the gain's ±32 000 is below 1.2·10⁹, and 2·⌊p/25⌋ is k_x·x in µA (the 10 µA and
8 µm over 1000, to 2 µA); the five rates (|v| ≤ 32 m/s, the estimator's state, |v_wheel|
≤ 37 m/s; the integrators' ±4 m/s) at ±5000 add at most 4.1·10⁸ (int32;
tests/firmware/test_whole_bike.py). On rev 1, whose x stays at the sag and whose v is the
pipeline's v_rel, the same law runs on what it has.
"""
from firmware.dsp.integrator import VEL_FRAC, dt_multiplier
from firmware.estimator import Estimator
from firmware.fixed import clamp, div_pos, i32, sat32, shr_round, widths

LEAK_SHIFT = 8


class WholeBike:
    def __init__(self, params, period_ns):
        self.soft, self.firm, self.dead = params["soft_ma"], params["firm_ma"], params["wb_dead_ma"]
        self.k = tuple(params[f"wb_k_{k}"] for k in "xvswpf")
        self.estimator = Estimator(period_ns, params["leverage"], params["est_blend"])
        self.dt_q = dt_multiplier(period_ns)
        self.pitch_q = self.fork_q = 0

    @widths
    def command(self, s):
        e = self.estimator.step(s)
        # the two leaky integrals (``dsp.integrator.LeakyIntegrator``, inline: a call a tick
        # costs the emulated board more than the arithmetic)
        q = self.pitch_q
        self.pitch_q = q = sat32(q - (q >> LEAK_SHIFT) + i32((s.a_bars - s.a_saddle) * self.dt_q))
        v_pitch = shr_round(q, VEL_FRAC)
        q = self.fork_q
        self.fork_q = q = sat32(q - (q >> LEAK_SHIFT) + i32((s.a_front_raw - s.a_bars) * self.dt_q))
        v_fork = shr_round(q, VEL_FRAC)
        v = e.v
        k_x, k_v, k_s, k_w, k_p, k_f = self.k
        p = i32(k_x * (e.x >> 3))
        d_x = 2 * div_pos(p, 25) if p >= 0 else -2 * div_pos(-p, 25)
        d = i32(i32(k_v * v) + i32(k_s * s.v_saddle) + i32(k_w * e.v_wheel))
        d = i32(d + i32(k_p * v_pitch) + i32(k_f * v_fork) + d_x)
        if (d > 0 and v > 0) or (d < 0 and v < 0):
            over = div_pos(d if d > 0 else -d, 1000) - self.dead
            return clamp(self.soft + over, self.soft, self.firm) if over > 0 else self.soft
        return self.soft
