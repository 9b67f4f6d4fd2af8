"""Clipped-optimal: a linear feedback of the pipeline's estimates, tuned on the comfort
index, clipped to what a semi-active damper can do (seed §4.2: "throughout a chosen index
optimization another control law can be derived"; docs/firmware.md).

    d = g_vs·v_saddle + g_vr·v_rel + g_as·a_saddle + g_ar·a_rear

d is the force wanted on the frame, as a current and with the sign of skyhook's
c·v_frame (skyhook-cont is d = sky_gain·v_saddle); the damper can give it only while its
own force has that sign, d·v_rel > 0. There I = soft + |d|, clipped to [soft, firm];
elsewhere soft. The a_saddle term is the acceleration-driven damper of Savaresi's SH-ADD
mix. Gains: co_v_saddle, co_v_rel in µA per mm/s; co_a_saddle, co_a_rear in 0.1 mA per
m/s² (= 0.1 µA per mm/s²). The defaults minimise the bench's Wk-weighted saddle
acceleration over ISO C and D roads at 3, 5 and 8 m/s whose seeds are not the bench's
(``benchmarks/tune_gains.py``).

d is summed in 0.1 µA. Widths: the pipeline's ranges (|v_saddle| ≤ 4.1 m/s, |v_rel| ≤
8.2 m/s, |a_saddle| ≤ 170 m/s², |a_rear| ≤ 131 m/s²) at the table's gain bounds (±5000,
±3000) keep every product and the sum in int32 (at most 1.5·10⁹; tested).
"""
from firmware.fixed import clamp, div_pos, i32, widths


class ClippedOptimal:
    def __init__(self, params, period_ns):
        self.soft, self.firm = params["soft_ma"], params["firm_ma"]
        self.g_vs, self.g_vr = params["co_v_saddle"], params["co_v_rel"]
        self.g_as, self.g_ar = params["co_a_saddle"], params["co_a_rear"]

    @widths
    def command(self, s):
        r = s.v_rel
        d = i32(10 * i32(i32(self.g_vs * s.v_saddle) + i32(self.g_vr * r)))
        d = i32(d + i32(self.g_as * s.a_saddle))
        d = i32(d + i32(self.g_ar * s.a_rear))
        if (d > 0 and r > 0) or (d < 0 and r < 0):
            return clamp(self.soft + div_pos(d if d > 0 else -d, 10_000), self.soft, self.firm)
        return self.soft
