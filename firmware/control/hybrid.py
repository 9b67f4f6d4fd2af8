"""Hybrid skyhook-groundhook: I = soft + α·I_sky + (1 − α)·I_ground, α = hybrid_alpha/1000,
each part the continuous law of its own module where it is passive, clipped to
[soft, firm]."""
from firmware.fixed import clamp, div_pos


class Hybrid:
    def __init__(self, params, period_ns):
        self.soft, self.firm = params["soft_ma"], params["firm_ma"]
        self.sky, self.ground = params["sky_gain"], params["ground_gain"]
        self.alpha = params["hybrid_alpha"]

    def command(self, s):
        v, w, r = s.v_saddle, s.v_rear, s.v_rel
        sky = div_pos(self.sky * (v if v > 0 else -v), 1000) if (v > 0) == (r > 0) and v and r else 0
        ground = div_pos(self.ground * (w if w > 0 else -w), 1000) if (w > 0) != (r > 0) and w and r else 0
        blend = div_pos(self.alpha * sky + (1000 - self.alpha) * ground, 1000)
        return clamp(self.soft + blend, self.soft, self.firm)
