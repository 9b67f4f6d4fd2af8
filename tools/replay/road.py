"""The road under each wheel, reconstructed from a ride log: the bike model inverted.

No road sensor exists, but the bike is one. Each wheel's road is where its axle is plus
how far its tyre is squashed (seed eqs (2)-(3), the tyre a spring-damper, docs/plant.md):

    road = z_axle + p,   k_t·p + c_t·ṗ = F_tyre,   F_tyre = m_u·a_axle + F_strut

and the struts' forces come from the frame, which the bars' and the saddle's
accelerometers weigh: their two readings give the frame's heave and pitch accelerations
(seed eqs (7)-(8) at small angles), and eqs (1) and (4) then give the front and rear
strut forces on the frame — no spring rate, no damper model and no coil current needed.
Everything is a deviation from rest (gravity and the static loads balance).

The choice, argued in docs/replay.md: this deconvolution against an RTS smoother over
the whole model. The smoother would need the MR damper's hysteresis and its current
inside a Kalman filter (a nonlinear one) and tuned noise models; the frame as a force
balance needs only masses, the pitch inertia, the two sensor sites and the tyre, and
it is exact for the plant's equations up to the small-angle terms. What it cannot see:

- below HIGHPASS_HZ: the axles' positions are the accelerations integrated twice, and
  the sensors' offsets and noise drift them; the road's long waves are high-passed away
  (the bike rides them rigidly; the replay is scored from 0.5 Hz, docs/replay.md);
- a wheel in the air: its tyre force is zero and the road beneath unknown (the axle's
  path is what is written);
- a sensor beyond its saturation: its clipped runs are restored by a cubic through the
  records either side (``declipped``), which gives back most of the area the integrals
  would lose, not the peak's shape.

The sensors' first-order response (their datasheets' bandwidth) is undone on every
channel, as the identification does (``tools.identify.grey_box``). A log below
ALIASED_BELOW_HZ on a board with the shock's potentiometer takes the rear axle's path
from the frame and the stroke instead of the rear axle's sensor (``reconstruct``).
"""
from dataclasses import dataclass

import numpy as np
from scipy import interpolate, signal

import hal
from emulator.plant import layout as L
from tools.identify.grey_box import BANDWIDTH_HZ, FULL_SCALE_G, G, integrated, runs, undo_lag
from tools.logs import ridefile
from tools.errors import UserError

HIGHPASS_HZ = 0.1
LOWPASS_HZ = 100.0           # above it the undone 30 Hz lag amplifies the MEMSIC's noise, and the
                             # tyre filters the road away
MIN_RIDE_S = 5.0
MAX_FAULTED = 0.1
CHANNELS = (hal.CH_FRONT_Z, hal.CH_BARS_Z, hal.CH_SADDLE_Z, hal.CH_REAR_Z)
PLATEAU_G = 0.01
DECLIP_SIDE = 4
ALIASED_BELOW_HZ = 500           # the rear axle's hysteresis transients alias below (docs/replay.md)
MIN_LAG_S_PER_M = 1 / 20.0       # the speeds searched: 0.5 to 20 m/s, the bench's range
MAX_LAG_S_PER_M = 1 / 0.5


@dataclass
class Roads:
    """Each wheel's road over the log's time (m, deviations), and what limits it."""
    t: np.ndarray
    front: np.ndarray
    rear: np.ndarray
    rate_hz: float
    saturated: float         # share of records with a channel beyond its full scale
    airborne: float          # share of records with a tyre force of zero or less
    rear_by_stroke: bool = False    # the rear axle's path: the frame's rear point plus the shock's travel


def check(rf, name):
    """What a ride must hold to be replayed, each missing thing one line."""
    if rf.duration_s < MIN_RIDE_S:
        raise UserError(f"{name}: {rf.duration_s:.1f} s of records; a replay needs at least {MIN_RIDE_S:g} s "
                        "of riding")
    if (line := ridefile.failsafe(rf, name, MAX_FAULTED)) is not None:
        raise UserError(f"{line}; the road cannot be told from a sensor that reads nothing")
    if np.any(np.diff(rf.ticks) <= 0):
        raise UserError(f"{name}: its records' ticks do not increase")


def declipped(g, full_g, side=DECLIP_SIDE):
    """A channel (g) with its clipped runs restored: a sensor driven past its saturation
    holds its extreme reading, and the integrals lose the area beyond it — the axle's
    velocity steps and its position drifts for seconds (on ISO D at 5 m/s the rear
    wheel's road 43 % off, 14 % restored). A clipped run is a plateau at the ride's top
    or bottom reading: two records or more within PLATEAU_G of it, beyond half the part's
    full scale ``full_g`` (one record there is a peak, not a clip). It is replaced by the
    cubic through ``side`` records either side, never below what was read."""
    g = np.array(g, dtype=float)
    clipped = np.zeros(len(g), dtype=bool)
    for sign in (1.0, -1.0):
        top = float((sign * g).max())
        at = sign * g >= top - PLATEAU_G
        if at.sum() >= 2 and top > 0.5 * full_g:
            clipped |= at
    for a, b in runs(clipped):
        around = np.r_[max(0, a - side):a, b:min(len(g), b + side)]
        if len(around) < 4:
            continue
        fill = interpolate.CubicSpline(around, g[around])(np.arange(a, b))
        sign = np.sign(g[a])
        g[a:b] = sign * np.maximum(sign * fill, sign * g[a:b])
    return g


def reconstruct(rf, p):
    """Roads under the wheels of ride file ``rf`` on the bike of parameter vector ``p``
    (``emulator.plant.params.vector``). Records lost to corrupt pages (counted in the
    log's warnings already) are filled at the ride's mean reading."""
    fs = rf.record_hz
    parts = hal.BOARDS[rf.revision].parts
    step = round(1e9 / rf.period_ns / fs)
    # a gap of skipped pages: the records on their own ticks, the hole at the ride's mean
    # (held, its acceleration would be integrated twice into a drift)
    index = (rf.ticks - rf.ticks[0]) // step
    n = int(index[-1]) + 1
    acc = np.empty((n, 4))
    clipped = np.empty((n, 4), dtype=bool)
    for k, ch in enumerate(CHANNELS):
        col = np.full(n, float(np.mean(rf.g[:, ch])))
        col[index] = rf.g[:, ch]
        clipped[:, k] = np.abs(col) >= FULL_SCALE_G[parts[ch].name]
        col = declipped(col, FULL_SCALE_G[parts[ch].name])
        alpha = 1.0 - np.exp(-2 * np.pi * BANDWIDTH_HZ[parts[ch].name] / fs)
        acc[:, k] = undo_lag((col - col.mean()) * G, alpha)
    saturated = float(clipped.any(axis=1).mean())
    a_front, a_bars, a_saddle, a_rear = acc.T
    # below ALIASED_BELOW_HZ the rear axle's transients alias and its integrals drift
    # (ISO C at 5 m/s, 200 Hz: 422 % off); where the shock's stroke is measured, the rear
    # axle is the frame's rear point (the saddle's site) plus the strut's travel (9.0 %)
    pot = hal.BOARDS[rf.revision].stroke_channel
    by_stroke = pot is not None and fs < ALIASED_BELOW_HZ
    if by_stroke:
        stroke = np.full(n, float(np.mean(rf.stroke_mm)))
        stroke[index] = rf.stroke_mm
        travel = (stroke - stroke.mean()) * 1e-3 * p[L.P_LEVER]
    # the frame: heave and pitch from the two sites (eqs 7-8), then the struts' forces
    # on it from eqs (1) and (4) (static loads balance: deviations only)
    f_ax, r_ax = p[L.P_F_AX], p[L.P_R_AX]
    pitch = (a_bars - a_saddle) / (f_ax - r_ax)
    heave = a_saddle - r_ax * pitch
    front_strut = (p[L.P_J] * pitch - r_ax * p[L.P_MR] * heave) / (f_ax - r_ax)
    rear_strut = p[L.P_MR] * heave - front_strut
    # the tyres' static loads: a tyre force below minus its static load is a wheel in the air
    weight = p[L.P_MR] * p[L.P_G]
    front_static = weight * (p[L.P_G_AX] - r_ax) / (f_ax - r_ax)
    statics = (front_static + p[L.P_M2] * p[L.P_G], weight - front_static + p[L.P_M3] * p[L.P_G])
    roads, air = [], np.zeros(n, dtype=bool)
    for a, strut, m, static in ((a_front, front_strut, p[L.P_M2], statics[0]),
                                (a_rear, rear_strut, p[L.P_M3], statics[1])):
        tyre = m * a + strut
        air |= tyre <= -static
        # k·p + c·ṗ = F: the tyre's deflection, its first-order response exact at fs
        tau = p[L.P_CT] / p[L.P_KT]
        decay = np.exp(-1.0 / (fs * tau)) if tau > 0 else 0.0
        deflection = signal.lfilter([1 - decay], [1, -decay], tyre / p[L.P_KT])
        if by_stroke and a is a_rear:
            z = integrated(a_saddle, fs, HIGHPASS_HZ)[0] + travel
        else:
            z = integrated(a, fs, HIGHPASS_HZ)[0]
        roads.append(z + deflection)
    sos = signal.butter(4, (HIGHPASS_HZ, min(LOWPASS_HZ, 0.45 * fs)), "bandpass", fs=fs, output="sos")
    front, rear = (signal.sosfiltfilt(sos, r) for r in roads)
    return Roads(np.arange(n) / fs, front, rear, fs, saturated, float(air.mean()), by_stroke)



def speed(roads, wheelbase_m):
    """The speed the rider rode at (m/s): the rear wheel meets the front's road one
    wheelbase later, so the lag that best lines the two roads up is wheelbase / speed
    (their cross-correlation's peak, refined by a parabola through its three top lags).
    Returns (speed, the correlation at the peak)."""
    fs = roads.rate_hz
    sos = signal.butter(4, (1.0, 20.0), "bandpass", fs=fs, output="sos")
    a, b = (signal.sosfiltfilt(sos, r) for r in (roads.front, roads.rear))
    lo = max(1, int(np.floor(wheelbase_m * MIN_LAG_S_PER_M * fs)))
    hi = min(len(a) // 2, int(np.ceil(wheelbase_m * MAX_LAG_S_PER_M * fs)))
    if hi <= lo + 2:
        raise UserError(f"a ride of {len(a) / fs:.1f} s is too short to tell the speed (the rear wheel "
                        f"meets the front's road up to {wheelbase_m * MAX_LAG_S_PER_M:.1f} s later)")
    n = 1 << int(np.ceil(np.log2(2 * len(a))))
    xc = np.fft.irfft(np.fft.rfft(b, n) * np.conj(np.fft.rfft(a, n)), n)[:hi + 2]
    k = lo + int(np.argmax(xc[lo:hi + 1]))
    y0, y1, y2 = xc[k - 1], xc[k], xc[k + 1]
    shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2) if y0 - 2 * y1 + y2 != 0 else 0.0
    lag = (k + shift) / fs
    # over the stretch both wheels rode at that lag: a short ride's ends do not count against it
    peak = float(xc[k] / np.sqrt(np.sum(a[:len(a) - k] ** 2) * np.sum(b[k:] ** 2)))
    return wheelbase_m / lag, peak


def profile(roads, speed_ms, wheelbase_m, both=True):
    """The road along the trail: heights on a grid of speed/rate from the rear wheel's
    start (x = −wheelbase) to the front's end (the front wheel at x = 0 at t = 0); where
    both wheels rode a point (``both``) their two readings are averaged. Returns (x, z)."""
    dx = speed_ms / roads.rate_hz
    x = np.arange(-wheelbase_m, speed_ms * roads.t[-1], dx)
    front = np.interp(x, speed_ms * roads.t, roads.front, left=np.nan, right=np.nan)
    rear = np.interp(x, speed_ms * roads.t - wheelbase_m, roads.rear, left=np.nan, right=np.nan)
    if not both:
        rear = np.where(np.isnan(front), rear, np.nan)
    both_read = np.stack([front, rear])
    known = ~np.isnan(both_read).all(axis=0)
    return x[known], np.nanmean(both_read[:, known], axis=0)
