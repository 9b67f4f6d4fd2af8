"""First-principle on-off control (seed §4.1): the damper switched on or off by the z4
(saddle) acceleration — firm while |a| exceeds ``onoff_on_mg``, soft again once it falls
below ``onoff_off_mg`` (hysteresis, so that noise does not chatter the coil)."""
from firmware.fixed import div_pos
from firmware.sensing import G_MM


class OnOff:
    def __init__(self, params, period_ns):
        self.soft, self.firm = params["soft_ma"], params["firm_ma"]
        self.on = div_pos(params["onoff_on_mg"] * G_MM, 1000)
        self.off = div_pos(params["onoff_off_mg"] * G_MM, 1000)
        self.firm_now = False

    def command(self, s):
        a = s.a_saddle if s.a_saddle >= 0 else -s.a_saddle
        if self.firm_now:
            self.firm_now = a >= self.off
        else:
            self.firm_now = a > self.on
        return self.firm if self.firm_now else self.soft
