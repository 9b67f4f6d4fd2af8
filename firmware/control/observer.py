"""Observer: a clipped linear feedback of the estimated strut state (``firmware.estimator``)
— the family that ``benchmarks/ceiling.py`` searched on the true states, on what the
board can estimate of them:

    d = k_x·x + k_v·v + k_s·v_saddle + k_w·v_wheel

x and v the strut's extension (past the sag) and rate at the wheel, v_saddle the frame's
velocity, v_wheel the rear wheel's. As for clipped-optimal, d is the force wanted on the
frame as a current, which the damper can give only while its own force has that sign
(d·v > 0): there I = soft + |d|, clipped to [soft, firm]; elsewhere soft. Skyhook is
k_s > 0 alone, groundhook k_w < 0, balance logic k_x > 0.

Gains: obs_k_x in µA per mm (mA per m), the others in µA per mm/s (mA per m/s). The
defaults were found by ``benchmarks/tune_gains.py --strategy observer --board rev2``
(``mrs sweep --optimize`` on boards 2-3, the roads' seeds shifted: neither is what the
bench scores). On rev 1, whose x stays at the sag, the law is d = (k_v − k_w)·v +
(k_s + k_w)·v_saddle. The estimator's own parameters are ``leverage`` and ``est_blend``. d is summed in µA: at
the table's bounds (±32000, ±5000) and the estimator's ranges (|x| ≤ 300 mm: the
potentiometer's 75 mm times the leverage's bound of 4, taken in 8 µm; |v| ≤ 16 m/s)
every product stays below 1.2·10⁹ and the sum below 1.5·10⁹ (int32).
"""
from firmware.estimator import Estimator
from firmware.fixed import clamp, div_pos, i32, widths


class Observer:
    def __init__(self, params, period_ns):
        self.soft, self.firm = params["soft_ma"], params["firm_ma"]
        self.k_x, self.k_v = params["obs_k_x"], params["obs_k_v"]
        self.k_s, self.k_w = params["obs_k_s"], params["obs_k_w"]
        self.estimator = Estimator(period_ns, params["leverage"], params["est_blend"])

    @widths
    def command(self, s):
        e = self.estimator.step(s)
        v = e.v
        p = i32(self.k_x * (e.x >> 3))                  # x in 8 µm: k_x·x/1000 = p/125
        d_x = div_pos(p, 125) if p >= 0 else -div_pos(-p, 125)
        d = i32(i32(self.k_v * v) + i32(self.k_s * s.v_saddle) + i32(self.k_w * e.v_wheel) + d_x)
        if (d > 0 and v > 0) or (d < 0 and v < 0):
            return clamp(self.soft + div_pos(d if d > 0 else -d, 1000), self.soft, self.firm)
        return self.soft
