"""Anti-bob: seated pedalling rocks the frame at twice the cadence (1-4 Hz) while the
road stays smooth; then the damper goes firm, so pedalling energy is not burnt in the
strut. Otherwise it runs the continuous skyhook.

Pedalling is detected from two envelopes (first-order filters, shifts): the saddle's
vertical acceleration band-passed to ~0.6-10 Hz and rectified, above ``bob_mg``, and the
rear axle's high-frequency content (above ~20 Hz, the road) below ``ROAD_FACTOR`` times
that level — so a rough road is not mistaken for pedalling. (On the emulated G-Zero at
90 rpm the bob envelope is ~10 mg and the rear axle's ~16 mg; standing still, 2 and 8 mg
of sensor noise; an ISO 8608 class B road at 3 m/s, 116 and 233 mg.)
"""
from firmware.control.skyhook_cont import SkyhookCont
from firmware.dsp.first_order import HighPass, LowPass
from firmware.fixed import div_pos
from firmware.sensing import G_MM

ROAD_FACTOR = 5


class AntiBob:
    def __init__(self, params, period_ns):
        self.sky = SkyhookCont(params, period_ns)
        self.firm = params["firm_ma"]
        self.threshold = div_pos(params["bob_mg"] * G_MM, 1000)
        self.band_hp, self.band_lp = HighPass(8), LowPass(4)
        self.env = LowPass(8)
        self.road_hp, self.road_env = HighPass(3), LowPass(8)

    def command(self, s):
        b = self.band_lp.step(self.band_hp.step(s.a_saddle))
        bob = self.env.step(b if b > 0 else -b)
        r = self.road_hp.step(s.a_rear)
        road = self.road_env.step(r if r > 0 else -r)
        if bob > self.threshold and road < ROAD_FACTOR * self.threshold:
            return self.firm
        return self.sky.command(s)

    @property
    def pedalling(self):
        return self.env.value > self.threshold and self.road_env.value < ROAD_FACTOR * self.threshold
