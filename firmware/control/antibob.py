"""Anti-bob: seated pedalling rocks the frame at twice the cadence (1-4 Hz) while the
road stays smooth; then the damper goes firm, so pedalling energy is not burnt in the
strut. Otherwise it runs the continuous skyhook.

Pedalling is detected from two envelopes (first-order filters, shifts): the saddle's
vertical acceleration band-passed to ~0.6-10 Hz and rectified, and the rear axle's
high-frequency content (above ~20 Hz, the road). It starts when the bob envelope rises
above ``bob_mg`` while the road envelope is below ``ROAD_START`` times it, and stops when
the bob envelope falls below half of ``bob_mg`` — slow strokes ripple the envelope, and
a law that let go at every ripple would jerk the frame between soft and firm — or at
once when the road envelope reaches ``ROAD_STOP`` times ``bob_mg``, so a rough road is
not mistaken for pedalling (the gap between the two keeps a road envelope that hovers
at one of them, as it decays after a jolt, from flapping the damper).

On the emulated G-Zero (bench seed 1) the bob envelope holds 4.8-12 mg at 60 rpm and
350 N, 6.1-11 at 75, 7.4-13 at 90, 10-14 at 110 and 7.1-15 standing at 70 rpm; the rear
axle's stays below 27 mg. Standing still the sensors' noise gives 2 and 8 mg, an ISO
8608 class B road at 3 m/s 57-80 and 250 mg.
"""
from firmware.control.skyhook_cont import SkyhookCont
from firmware.dsp.first_order import HighPass, LowPass
from firmware.fixed import div_pos
from firmware.sensing import G_MM

ROAD_START, ROAD_STOP = 3, 5


class AntiBob:
    def __init__(self, params, period_ns):
        self.sky = SkyhookCont(params, period_ns)
        self.firm = params["firm_ma"]
        self.threshold = div_pos(params["bob_mg"] * G_MM, 1000)
        self.band_hp, self.band_lp = HighPass(8), LowPass(4)
        self.env = LowPass(8)
        self.road_hp, self.road_env = HighPass(3), LowPass(8)
        self.pedalling = False

    def command(self, s):
        b = self.band_lp.step(self.band_hp.step(s.a_saddle))
        bob = self.env.step(b if b > 0 else -b)
        r = self.road_hp.step(s.a_rear)
        road = self.road_env.step(r if r > 0 else -r)
        th = self.threshold
        if road >= ROAD_STOP * th or bob < th >> 1:
            self.pedalling = False
        elif bob > th and road < ROAD_START * th:
            self.pedalling = True
        return self.firm if self.pedalling else self.sky.command(s)
