"""Groundhook: damping that holds the rear *wheel* to the ground — the ideal force −c·v_wheel
on the wheel is passive when the wheel velocity and the strut's compression rate agree
(v_wheel·v_rel < 0); there I = soft + ground_gain·|v_wheel|, clipped to [soft, firm]."""
from firmware.fixed import clamp, div_pos


class Groundhook:
    def __init__(self, params, period_ns):
        self.soft, self.firm = params["soft_ma"], params["firm_ma"]
        self.gain = params["ground_gain"]

    def command(self, s):
        v, r = s.v_rear, s.v_rel
        if (v > 0 and r < 0) or (v < 0 and r > 0):
            return clamp(self.soft + div_pos(self.gain * (v if v > 0 else -v), 1000), self.soft, self.firm)
        return self.soft
