"""Grey-box identification of the bike and its damper from ride logs (seed §4.4.1).

The model is the plant's own (``emulator.plant.driven``): the frame driven by the axles,
the wheel-axle accelerations as inputs, the saddle's acceleration as the output, the
coil command as logged (each record's DAC code, held until the next). The chosen
parameters are fitted by bounded nonlinear least squares — scipy's ``least_squares``,
trust-region reflective — on the saddle's and the bars' accelerations (the seed's
"additional measurements"), in units of their start values.

From a log to the model's inputs:
- a segment is a run of records without a gap (a corrupt page skipped) of at least
  MIN_SEGMENT_S; a record is scored unless a vertical channel (front axle, saddle, rear
  axle) reads beyond the MEMSIC's ±2 g full scale (SAT_G) or the fault word is set from
  GUARD_S before it to SETTLE_S after it (a clipped axle spoils its integrals until the
  high-pass forgets it, a clipped saddle is no measurement): those are left out and
  counted (on rough roads the axle sensors saturate often);
- the sensors' first-order response (SENSOR_HZ, the datasheet's bandwidth) is undone on
  the axles (its exact inverse at the log rate) and applied to the model's saddle;
- a sensor feels each record's mean acceleration over the record (its velocity's change:
  ``emulator.sensors.memsic``), so in each segment the axles' velocities are the running
  sums of their records and their positions the velocities' trapezoid integrals, each
  high-passed (HIGHPASS_HZ, zero phase) against the offsets' drift. Nothing is low-passed:
  the damper's Bouc-Wen hysteresis turns on the strut's velocity, and the model driven by
  the plant's own axle motion low-passed at 50 Hz, or delayed by half a record (what the
  trapezoid rule makes of record means), missed the spring rate by 13 % and c0 by 50 %.
  The model starts at its static equilibrium and its first SETTLE_S is not scored;
- measured and modelled accelerations are compared band-passed to SCORE_LOW_HZ ..
  SCORE_HZ (zero phase): the frame's modes and the comfort band lie there, while outside
  it the residual is the high-passed integrals' small errors (below) and what they do to
  the damper's Bouc-Wen hysteresis (above): on the plant's own motion, noise-free, VAF
  99.93 % unfiltered, 99.998 % in the band, at the true parameters.

The sensors' sensitivities (each part within ±5 %) are fitted beside the parameters,
relative to the saddle's: the front and rear axles' scale the inputs, the bars' its
output. Left in, a 2 % error of an axle's made a 2 % error of the strut's travel — a
small difference of two large motions — and biased the spring rate by tens of per cent.

A fit reports each parameter with a 95 % confidence interval from the Jacobian at the
solution (s²·(JᵀJ)⁻¹; the residuals are not white, so read it as a lower bound), and
refuses — rather than return numbers — when the data cannot identify a parameter: its
interval wider than IDENTIFIABLE of its value, or JᵀJ singular (no excitation: a bike
at rest; a parameter the saddle does not feel given the axles: the tyres).
"""
import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import integrate, optimize, signal

import hal
from emulator.plant import driven, layout as L
from emulator.plant.equilibrium import equilibrium
from emulator.plant.params import BIKE_SCHEMA, DAMPER_SCHEMA, POSITIVE, vector
from tools.logs import ridefile
from tools.errors import UserError

G = 9.80665                      # the sensor's g (the pipeline's 9807 mm/s²)
SAT_G = 2.0                      # MEMSIC MXA2312A full scale
SENSOR_HZ = 30.0
GUARD_S = 0.05
MIN_SEGMENT_S = 2.0
SETTLE_S = 0.5
HIGHPASS_HZ = 0.3
SCORE_HZ = 10.0
SCORE_LOW_HZ = 1.0
STEP_S = 5e-4                    # the plant's integration step
IDENTIFIABLE = 0.25
GAIN_SPAN = 0.1
MIN_SCORED = 2000
CHANNELS = (hal.CH_FRONT_Z, hal.CH_BARS_Z, hal.CH_SADDLE_Z, hal.CH_REAR_Z)


@dataclass
class Segment:
    """A run of records without a gap: the model's inputs, the measured saddle, and
    which of its records (after the first) are scored."""
    t0: float
    front: tuple                 # (position, velocity) of the front axle, m and m/s
    rear: tuple
    volts: np.ndarray            # the W-Box command of each record
    saddle: np.ndarray           # measured saddle acceleration, m/s² (gravity removed), scored form
    bars: np.ndarray             # the bars' likewise
    scored: np.ndarray           # (len − 1,) bool: records 1.. that count


@dataclass
class Data:
    rate_hz: float
    segments: list
    records: int
    saturated: int               # records with a sensor beyond full scale

    @property
    def scored(self):
        return int(sum(s.scored.sum() for s in self.segments))

    @property
    def left_out(self):
        return self.records - self.scored


def _runs(mask):
    """(start, stop) of the runs of True in a boolean array."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return list(zip(edges[::2], edges[1::2]))


def _integrated(acc, fs):
    """Velocity and position from the records' mean accelerations, each integral high-passed."""
    sos = signal.butter(2, HIGHPASS_HZ, "highpass", fs=fs, output="sos")
    pad = min(len(acc) - 1, int(3 * fs / HIGHPASS_HZ))
    v = signal.sosfiltfilt(sos, np.concatenate(([0.0], np.cumsum(acc[1:]) / fs)), padlen=pad)
    z = signal.sosfiltfilt(sos, integrate.cumulative_trapezoid(v, dx=1 / fs, initial=0), padlen=pad)
    return z, v


def _spread(mask, before, after):
    """``mask`` widened by ``before`` records ahead of each True and ``after`` behind."""
    kernel = np.ones(before + after + 1)
    return np.convolve(mask.astype(float), kernel)[before:before + len(mask)] > 0


def _scoring(saddle, fs, axis=-1):
    """An acceleration as it is scored: zero-phase band-passed to SCORE_LOW_HZ .. SCORE_HZ."""
    sos = signal.butter(4, (SCORE_LOW_HZ, SCORE_HZ), "bandpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, saddle, axis=axis)


def data_of(rides):
    """The segments of ride files (``tools.logs.ridefile.RideFile``), all at one log rate."""
    fs = ridefile.record_hz(rides)
    decimation = round(1e9 / rides[0].period_ns / fs)
    alpha = 1.0 - np.exp(-2 * np.pi * SENSOR_HZ / fs)
    settle, guard = int(round(SETTLE_S * fs)), int(round(GUARD_S * fs))
    rest = np.array([1.0 if ch % 2 == 0 else 0.0 for ch in range(8)])
    segments, records, saturated = [], 0, 0
    for rf in rides:
        g = rf.g
        records += len(g)
        sat = (np.abs(g[:, CHANNELS]) >= SAT_G).any(axis=1)
        saturated += int(sat.sum())
        # a clipped axle makes its integrals wrong until the high-pass forgets it, a
        # clipped saddle is no measurement: neither is scored for SETTLE_S after it
        unscored = _spread(sat | (rf.faults != 0), guard, settle)
        # a corrupt page skipped leaves a gap in the ticks: the integrals start again
        whole = np.ones(len(g), dtype=bool)
        whole[1:][np.diff(rf.ticks) != decimation] = False
        for a, b in _runs(whole):
            if b - a < MIN_SEGMENT_S * fs:
                continue
            acc = (g[a:b] - rest) * G
            axles = []
            for ch in (hal.CH_FRONT_Z, hal.CH_REAR_Z):
                y = acc[:, ch]
                true = np.empty_like(y)
                true[0] = y[0]
                true[1:] = (y[1:] - (1 - alpha) * y[:-1]) / alpha
                axles.append(_integrated(true, fs))
            scored = ~unscored[a + 1:b]
            scored[:settle] = False
            volts = rf.dac[a:b] * hal.DAC_VREF_V / hal.DAC_FULL_SCALE
            segments.append(Segment(float(rf.t[a]), axles[0], axles[1], volts,
                                    _scoring(acc[:, hal.CH_SADDLE_Z], fs),
                                    _scoring(acc[:, hal.CH_BARS_Z], fs), scored))
    return Data(fs, segments, records, saturated)


@dataclass
class Model:
    """The bike and damper with ``free`` parameters (``section.key`` names of their files)."""
    bike: object
    damper: object
    free: list

    def __post_init__(self):
        valid = list(BIKE_SCHEMA) + list(DAMPER_SCHEMA)
        for name in self.free:
            if name not in valid:
                raise UserError(f"--free {name}: no such parameter; valid: {', '.join(valid)}")
        if len(set(self.free)) != len(self.free):
            raise UserError("--free names a parameter twice")

    def start(self):
        return np.array([self._set(name)[name] for name in self.free])

    def _set(self, name):
        return self.bike if name in BIKE_SCHEMA else self.damper

    def sets(self, values):
        """(bike, damper) ParamSets with the free parameters at ``values``."""
        bike, damper = dict(self.bike.values), dict(self.damper.values)
        for name, v in zip(self.free, values):
            (bike if name in BIKE_SCHEMA else damper)[name] = float(v)
        return (dataclasses.replace(self.bike, values=bike),
                dataclasses.replace(self.damper, values=damper))

    def row(self, values):
        return vector(*self.sets(values))

    def limits(self, name):
        """(min, max) of a parameter as its file gives them, or None."""
        return self._set(name).limits.get(name)

    def rule(self, name):
        return (BIKE_SCHEMA if name in BIKE_SCHEMA else DAMPER_SCHEMA)[name]


def simulate(rows, data, gains=None):
    """The model's saddle and bars accelerations (as the sensors read them, scored form)
    for each parameter row, every segment: a list of (N, T−1, 2) arrays matching
    segment.saddle[1:] and segment.bars[1:]. ``gains`` (N, 3): the front axle's, rear
    axle's and bars' sensors' sensitivities relative to the saddle's (1 by default)."""
    gains = np.ones((len(rows), 3)) if gains is None else np.asarray(gains, dtype=float)
    fs = data.rate_hz
    sub = max(1, int(round(1 / fs / STEP_S)))
    h = 1 / fs / sub
    alpha = 1.0 - np.exp(-2 * np.pi * SENSOR_HZ / fs)
    starts = np.array([equilibrium(p) for p in rows])
    out = []
    for seg in data.segments:
        n = len(seg.saddle)
        t = np.arange(n) / fs
        tg = np.arange((n - 1) * sub + 1) * h
        U = np.zeros((len(tg), L.NINPUT))
        for (z, v), zs, vs in ((seg.front, L.RF, L.RFD), (seg.rear, L.RR, L.RRD)):
            U[:, zs] = np.interp(tg, t, z)
            U[:, vs] = np.interp(tg, t, v)
        a = driven.saddle(starts, rows, U, seg.volts[:-1], sub, h, 1.0 / gains[:, :2])
        a[:, :, 1] *= gains[:, 2:3]
        out.append(_scoring(signal.lfilter([alpha], [1, -(1 - alpha)], a, axis=1), fs, axis=1))
    return out


def _measured(seg):
    return np.stack((seg.saddle[1:], seg.bars[1:]), axis=-1)[seg.scored]


def residuals(rows, data, gains=None):
    """(N, scored, 2) model minus measurement, saddle and bars, on the scored records."""
    sims = simulate(rows, data, gains)
    return np.concatenate([sim[:, seg.scored] - _measured(seg) for sim, seg in zip(sims, data.segments)],
                          axis=1)


def vaf(rows, data, gains=None):
    """Variance accounted for (%) of the saddle's acceleration, per row."""
    y = np.concatenate([seg.saddle[1:][seg.scored] for seg in data.segments])
    r = residuals(rows, data, gains)[:, :, 0]
    return 100.0 * (1.0 - r.var(axis=1) / y.var())


@dataclass
class Fit:
    names: list
    start: np.ndarray          # physical units, as are the rest
    value: np.ndarray
    ci95: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    rms: float
    evaluations: int
    vaf_fit: float
    gains: np.ndarray          # front axle, rear axle, bars sensors against the saddle's


def fit(model, data, bounds=None):
    """Fit the free parameters; ``bounds`` {name: (lo, hi)} in physical units (default:
    the file's min and max, else half to twice the start). UserError when the data
    cannot identify them."""
    if data.scored < MIN_SCORED:
        raise UserError(f"{data.scored} usable samples of {data.records} (need {MIN_SCORED}): ride "
                        f"longer, or on a smoother road ({data.saturated} records had a sensor "
                        f"beyond ±{SAT_G:g} g)")
    start = model.start()
    bounds = bounds or {}
    lo, hi = np.empty(len(start)), np.empty(len(start))
    for i, name in enumerate(model.free):
        if start[i] == 0:
            raise UserError(f"--free {name}: its start value is 0; only non-zero values are fitted")
        b = bounds.get(name) or model.limits(name) or sorted((start[i] / 2, start[i] * 2))
        if not b[0] <= start[i] <= b[1] or b[0] == b[1]:
            raise UserError(f"--bound {name}={b[0]:g}:{b[1]:g} excludes its start value {start[i]:g}")
        if model.rule(name) == POSITIVE and b[0] <= 0:
            raise UserError(f"--bound {name}={b[0]:g}:{b[1]:g}: it must stay positive")
        lo[i], hi[i] = b
    scale = start.copy()
    n_free = len(start)
    count = [0]

    def rows(thetas):
        return np.array([model.row(th[:n_free] * scale) for th in thetas])

    def run(thetas):
        thetas = np.asarray(thetas)
        return residuals(rows(thetas), data, thetas[:, n_free:]).reshape(len(thetas), -1)

    def fun(th):
        count[0] += 1
        return run([th])[0]

    def jac(th):
        step = 1e-4 * np.maximum(np.abs(th), 1.0)
        r = run([th] + [th + step[i] * np.eye(len(th))[i] for i in range(len(th))])
        return ((r[1:] - r[0]) / step[:, None]).T

    tlo, thi = lo / scale, hi / scale
    tlo, thi = np.minimum(tlo, thi), np.maximum(tlo, thi)
    # the sensors' sensitivities relative to the saddle's, nuisance parameters: each part
    # is within ±5 % (MXA2312A), so one relative to another within ±10 %
    tlo = np.concatenate((tlo, [1 - GAIN_SPAN] * 3))
    thi = np.concatenate((thi, [1 + GAIN_SPAN] * 3))
    res = optimize.least_squares(fun, np.ones(n_free + 3), jac=jac, bounds=(tlo, thi),
                                 method="trf", x_scale="jac", xtol=1e-8, ftol=1e-10)
    J = jac(res.x)
    m, n = J.shape
    s2 = float(res.fun @ res.fun) / max(1, m - n)
    sv = np.linalg.svd(J, compute_uv=False)
    value = res.x[:n_free] * scale
    gains = res.x[n_free:]
    if sv[-1] <= 1e-9 * sv[0]:
        raise UserError("the data cannot identify " + ", ".join(model.free) + ": the saddle's "
                        "acceleration does not depend on them independently (no excitation, "
                        "or a parameter the axle inputs hide)")
    cov = s2 * np.linalg.inv(J.T @ J)
    ci = 1.96 * np.sqrt(np.diag(cov))[:n_free] * np.abs(scale)
    weak = [f"{name} (±{c / abs(v):.0%})" for name, v, c in zip(model.free, value, ci)
            if c > IDENTIFIABLE * abs(v)]
    if weak:
        raise UserError(f"the data cannot identify {', '.join(weak)}: its 95 % interval is wider "
                        f"than {IDENTIFIABLE:.0%} of the value (excite the suspension: ride, and "
                        "the identify strategy on the coil)")
    return Fit(list(model.free), start, value, ci, lo, hi, float(np.sqrt(res.fun @ res.fun / m)),
               count[0], float(vaf(rows([res.x]), data, [gains])[0]), gains)


def at_bounds(fit):
    """The names of the parameters the fit left on a bound: the optimum lies beyond it,
    or the model cannot tell that parameter from another."""
    span = fit.upper - fit.lower
    return [n for n, v, lo, hi, w in zip(fit.names, fit.value, fit.lower, fit.upper, span)
            if min(v - lo, hi - v) <= 1e-3 * w]
