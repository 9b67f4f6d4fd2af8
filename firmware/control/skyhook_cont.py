"""Continuous skyhook, clipped: where the skyhook force is passive (frame velocity and
extension rate of one sign) the current grows with the frame velocity,
I = soft + sky_gain·|v_frame| (sky_gain in mA per m/s = µA per mm/s), clipped to
[soft, firm]; elsewhere soft."""
from firmware.fixed import clamp, div_pos


class SkyhookCont:
    def __init__(self, params, period_ns):
        self.soft, self.firm, self.gain = params["soft_ma"], params["firm_ma"], params["sky_gain"]

    def command(self, s):
        v, r = s.v_saddle, s.v_rel
        if (v > 0 and r > 0) or (v < 0 and r < 0):
            return clamp(self.soft + div_pos(self.gain * (v if v > 0 else -v), 1000), self.soft, self.firm)
        return self.soft
