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

Board revision 2 measures the strut's rate (``firmware.estimator``): there, while
pedalling, the current is g·|v| (g up to ``bob_gain``, mA per mm/s) instead of firm
held: the gain ramps up over ONSET_MS, and down at twice that rate while the coil's
running mean square (~0.5 s) is above firm_ma², the budget a held firm would spend (at
the table's highest gain, 2000, the rides' mean squares stay at 0.95-1.00 A²; ramped
down at the onset's own rate, standing overshot to 1.06). A Bouc-Wen damper's force
follows the current, so the coil's I² goes where the strut moves and the damper burns
the most. bob_gain 520 is the largest gain tried (370-700) that kept the mean square at
or below 0.99 A² seated at 60-110 rpm on boards 2 and 3. On the bench's board it burns
31.1-31.7 % less bob energy than passive-soft at 0.93-0.98 A² seated (firm held:
28.1-29.7 % at 1.00 A²) and 38.1 % at 0.92 A² standing at 70 rpm (firm held 43.4 %: a
standing rider's strut is held still by a held current, which a rate law lets go of near
v = 0); on board 4, 30.6-31.5 % and 33.4 %. Rev 1 (whose rate correlates 0.6-0.7 with
the strut's) holds firm, and so does ``bob_gain`` 0.

On the emulated G-Zero (bench seed 1) the bob envelope holds 4.1-10 mg at 60 rpm and
350 N, 6.1-11.7 at 75, 7.5-12.7 at 90, 10-16 at 110 and 7.1-14 standing at 70 rpm; the
rear axle's stays below 10 mg, its sensor's noise (9 mg standing still, where the bob
envelope reads 1.4-2.9 mg). An ISO 8608 class B road at 3 m/s gives 57-108 and 357 mg.
"""
from firmware.control.skyhook_cont import SkyhookCont
from firmware.dsp.first_order import HighPass, LowPass
from firmware.estimator import V_FRAC, Estimator
from firmware.fixed import div_pos, i32, widths
from firmware.sensing import G_MM

ROAD_START, ROAD_STOP = 3, 5
ONSET_MS = 100
MAX_MA = 2000               # the coil's intermittent rating (the limiter holds its mean)
DUTY_SHIFT = 9             # the budget's running mean: ~0.5 s at 1 kHz
# the rate in Q8 (bob moves the strut a few mm/s: whole mm/s would step the current by
# bob_gain), capped where any gain asks for the peak: g·|v| ≤ 2000·2001·2^8 < 2^31
RATE_Q = 8
RATE_CAP_Q8 = (MAX_MA + 1) << RATE_Q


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
        self.ma = 0                             # rev 1's last command: firm ramps up from it
        self.gain = params["bob_gain"]
        self.gain_rise = max(1, self.gain * period_ns // (ONSET_MS * 1_000_000))
        self.g = 0                              # the gain: up to bob_gain, down when over budget
        self.budget = self.firm * self.firm     # the coil's mean square while pedalling, mA² (0: none)
        self.duty = 0                           # its running mean, mA² (2^-DUTY_SHIFT a tick)
        self.estimator = Estimator(period_ns, params["leverage"], params["est_blend"])

    @widths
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
        if s.stroke_um is not None and self.gain:
            e = self.estimator.step(s)              # every tick: its filters stay settled
            if self.pedalling:
                g = self.g + self.gain_rise if self.duty < self.budget else self.g - 2 * self.gain_rise
                self.g = g = 0 if g < 0 else self.gain if g > self.gain else g
                vq = e.v_q >> (V_FRAC - RATE_Q)
                a = vq if vq > 0 else -vq
                ma = min(MAX_MA, i32(g * (a if a < RATE_CAP_Q8 else RATE_CAP_Q8)) >> RATE_Q)
            else:
                self.g = 0
                ma = self.sky.command(s)
            self.duty += (ma * ma - self.duty) >> DUTY_SHIFT
            return ma
        if self.pedalling:
            self.ma = min(self.firm, self.ma + self.rise)
        else:
            self.ma = self.sky.command(s)
        return self.ma
