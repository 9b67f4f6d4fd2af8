"""Karnopp's on-off skyhook: the damper can only push against the strut's motion, so it
is firm when that push has the sign of the ideal skyhook force −c·v_frame, i.e. when the
frame velocity and the strut's extension rate agree in sign, and soft otherwise."""


class Skyhook:
    def __init__(self, params, period_ns):
        self.soft, self.firm = params["soft_ma"], params["firm_ma"]

    def command(self, s):
        v, r = s.v_saddle, s.v_rel
        return self.firm if (v > 0 and r > 0) or (v < 0 and r < 0) else self.soft
