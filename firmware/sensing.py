"""The sensor pipeline: ADC codes → accelerations → band-limited velocities.

Units (integers): acceleration in mm/s² (int32), velocity in mm/s (int32).

1. code → acceleration: a = (code − offset)·K / 2^12 with K = 9807·2^12 / 4089 (mm/s² per
   code, Q12, ``k_q12``: 4089 codes per g, hal.ACCEL_CODES_PER_G); gravity removed from the vertical
   axes by subtracting 9807 mm/s² (calibration made them read exactly 1 g at rest).
2. thermal-lag compensation on the unsprung sites (front and rear axle; the uncompensated
   values are kept too), where the wheel hop (~30 Hz) is as fast as the sensor: the
   lead-lag (1 + s/ωs)/(1 + s/ωp), ωs = 2π·30 Hz (the sensor's pole), ωp = 2π·150 Hz, by
   the bilinear transform, as a first-order DF-I section (``first_order.Section``) in
   Q12 (its gain reaches 3.7), on samples of 4 mm/s²; the saddle (sprung, ≤ 5 Hz) does
   not need it.
3. high-pass 2^−8 (0.62 Hz at 1 kHz) against sensor drift, then a leaky integrator
   (2^−9) to absolute vertical velocity: sprung (saddle) and rear unsprung (the only
   damper the board drives is the rear one; ``control.whole_bike`` makes the fork's rate
   itself, from the front axle and the bars).
4. the rear strut's relative velocity, frame minus wheel (positive = extending).

Board revision 2: the axles' ADXL326 read 1494 codes per g (hal.codes_per_g), and at 500 Hz they
need no lead-lag (a_front, a_rear are the raw values); CH_STROKE is the shock's stroke,
in µm from full extension (``stroke_um``; None on rev 1, which cannot measure it).
"""
import hal
from firmware.dsp.first_order import HighPass, Section
from firmware.dsp.integrator import LeakyIntegrator, dt_multiplier
from firmware.fixed import i32, sat16, widths

G_MM = 9807                                   # standard gravity, mm/s²
HP_SHIFT = 8
LEAK_SHIFT = 9
SENSOR_HZ, LEAD_POLE_HZ = 30, 150
PI_NUM, PI_DEN = 355, 113                     # π, to 8e-8
FRONT_Z, BARS_Z, SADDLE_Z, REAR_Z = hal.CH_FRONT_Z, hal.CH_BARS_Z, hal.CH_SADDLE_Z, hal.CH_REAR_Z


LEAD_Q = 12
LEAD_IN_SHIFT = 2


def k_q12(per_g):
    """mm/s² per code in Q12 for a part of ``per_g`` codes a g, rounded (0 for a channel
    that is no accelerometer)."""
    return 0 if per_g is None else (G_MM * 4096 * 2 + per_g) // (2 * per_g)


def lead_lag(tick_hz):
    """Q12 (b0, b1, a1) of (1 + s/ωs)/(1 + s/ωp) by the bilinear transform at tick_hz.

    With s = 2·fs·(1 − z⁻¹)/(1 + z⁻¹) and ω = 2π·f, 2·fs/ω = fs/(π·f) =: T:
    b0 = (1 + Ts)/(1 + Tp), b1 = (1 − Ts)/(1 + Tp), a1 = (1 − Tp)/(1 + Tp).
    Integer arithmetic at start-up (the tick rate is a parameter), rounded to Q12.
    """
    ts_num, ts_den = tick_hz * PI_DEN, PI_NUM * SENSOR_HZ
    tp_num, tp_den = tick_hz * PI_DEN, PI_NUM * LEAD_POLE_HZ
    den = (tp_den + tp_num) * ts_den          # (1 + Tp) over the common denominator

    def qn(num):
        return (2 * num * (1 << LEAD_Q) + den) // (2 * den)

    b0 = qn((ts_den + ts_num) * tp_den)
    b1 = qn((ts_den - ts_num) * tp_den)
    a1 = qn((tp_den - tp_num) * ts_den)
    return b0, b1, a1


class Signals:
    """This tick's estimates, updated in place by ``Pipeline.step``."""
    __slots__ = ("a_saddle", "a_front", "a_rear", "a_bars", "a_front_raw", "a_rear_raw",
                 "v_saddle", "v_rear", "v_rel", "stroke_um")

    def __init__(self):
        for name in self.__slots__:
            setattr(self, name, 0)
        self.stroke_um = None


class Pipeline:
    def __init__(self, offsets, period_ns, tick_hz, revision=1):
        self.offsets = list(offsets)
        self.revision = revision
        board = hal.BOARDS[revision]
        self.lead_lag, self.stroke_channel = board.lead_lag, board.stroke_channel
        self.k = [k_q12(hal.codes_per_g(revision, ch)) for ch in range(hal.ADC_CHANNELS)]
        dt_q = dt_multiplier(period_ns)
        lead = lead_lag(tick_hz)
        self.lead_front, self.lead_rear = Section(*lead, q=LEAD_Q), Section(*lead, q=LEAD_Q)
        self.hp_saddle, self.hp_rear = HighPass(HP_SHIFT), HighPass(HP_SHIFT)
        self.vel_saddle = LeakyIntegrator(LEAK_SHIFT, dt_q)
        self.vel_rear = LeakyIntegrator(LEAK_SHIFT, dt_q)
        self.signals = Signals()

    @widths
    def step(self, codes):
        s = self.signals
        o, k = self.offsets, self.k
        # step 1 on the four vertical axes, written out: a call (or a comprehension) a
        # tick costs more in the emulated board than the conversion
        a_s = ((i32((codes[SADDLE_Z] - o[SADDLE_Z]) * k[SADDLE_Z]) + 2048) >> 12) - G_MM
        s.a_front_raw = ((i32((codes[FRONT_Z] - o[FRONT_Z]) * k[FRONT_Z]) + 2048) >> 12) - G_MM
        s.a_rear_raw = ((i32((codes[REAR_Z] - o[REAR_Z]) * k[REAR_Z]) + 2048) >> 12) - G_MM
        s.a_bars = ((i32((codes[BARS_Z] - o[BARS_Z]) * k[BARS_Z]) + 2048) >> 12) - G_MM
        if self.lead_lag:
            # the sections work on int16 samples of 4 mm/s² (±131 m/s²)
            a_f = self.lead_front.step(sat16(s.a_front_raw >> LEAD_IN_SHIFT)) << LEAD_IN_SHIFT
            a_r = self.lead_rear.step(sat16(s.a_rear_raw >> LEAD_IN_SHIFT)) << LEAD_IN_SHIFT
        else:
            a_f, a_r = s.a_front_raw, s.a_rear_raw
        if self.stroke_channel is not None:
            s.stroke_um = hal.stroke_um(codes[self.stroke_channel])
        s.a_saddle, s.a_front, s.a_rear = a_s, a_f, a_r
        s.v_saddle = v_s = self.vel_saddle.step(self.hp_saddle.step(a_s))
        s.v_rear = v_r = self.vel_rear.step(self.hp_rear.step(a_r))
        s.v_rel = v_s - v_r
        return s
