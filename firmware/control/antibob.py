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

The firm current is reached over ONSET_MS from the skyhook's: a step to firm while the
strut moves jolts the frame (standing at 70 rpm, anti-bob switching on as the ride's
start died away peaked at 1.13 m/s² on the saddle, passive-soft at 0.75).

On the emulated G-Zero (bench seed 1) the bob envelope holds 4.1-10 mg at 60 rpm and
350 N, 6.1-11.7 at 75, 7.5-12.7 at 90, 10-16 at 110 and 7.1-14 standing at 70 rpm; the
rear axle's stays below 10 mg, its sensor's noise (9 mg standing still, where the bob
envelope reads 1.4-2.9 mg). An ISO 8608 class B road at 3 m/s gives 57-108 and 357 mg.
"""
from firmware.control.skyhook_cont import SkyhookCont
from firmware.dsp.first_order import HighPass, LowPass
from firmware.fixed import div_pos
from firmware.sensing import G_MM

ROAD_START, ROAD_STOP = 3, 5
ONSET_MS = 100


class AntiBob:
    def __init__(self, params, period_ns):
        self.sky = SkyhookCont(params, period_ns)
        self.firm = params["firm_ma"]
        self.threshold = div_pos(params["bob_mg"] * G_MM, 1000)
        self.band_hp, self.band_lp = HighPass(8), LowPass(4)
        self.env = LowPass(8)
        self.road_hp, self.road_env = HighPass(3), LowPass(8)
        self.pedalling = False
        self.rise = max(1, self.firm * period_ns // (ONSET_MS * 1_000_000))
        self.ma = 0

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
        if self.pedalling:
            self.ma = min(self.firm, self.ma + self.rise)
        else:
            self.ma = self.sky.command(s)
        return self.ma
