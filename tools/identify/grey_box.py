"""Grey-box identification of the bike and its damper from ride logs (seed §4.4.1).

The model is the plant's own (``emulator.plant.driven``): the frame driven by the axles,
the wheel-axle accelerations as inputs, the saddle's acceleration as the output, the
coil command as logged (each record's DAC code, held until the next). The chosen
parameters are fitted by bounded nonlinear least squares — scipy's ``least_squares``,
trust-region reflective — on the saddle's and the bars' accelerations (the seed's
"additional measurements") and, on a board with a stroke sensor (revision 2), the
shock's stroke, each in units of its measured spread; the parameters in units of their
start values. The board's revision is the log's, and each channel's part (hal.BOARDS)
gives its full scale, bandwidth and tolerance (FULL_SCALE_G, BANDWIDTH_HZ,
GAIN_TOLERANCE).

From a log to the model's inputs:
- a segment is a run of records without a gap (a corrupt page skipped) of at least
  MIN_SEGMENT_S; a record is scored unless a vertical channel (front axle, bars, saddle,
  rear axle) reads beyond its part's full scale, a stroke sensor beyond its track, or the
  fault word is set, from
  GUARD_S before it to SETTLE_S after it (a clipped axle spoils its integrals until the
  high-pass forgets it, a clipped saddle is no measurement): those are left out and
  counted (on rough roads the axle sensors saturate often);
- the sensors' first-order response (their datasheets' bandwidth) is undone on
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

The sensors' sensitivities (each part within its tolerance) are fitted beside the parameters,
relative to the saddle's: the front and rear axles' scale the inputs, the bars' its
output. Left in, a 2 % error of an axle's made a 2 % error of the strut's travel — a
small difference of two large motions — and biased the spring rate by tens of per cent.

A fit reports each parameter with a 95 % interval: the Jacobian's sandwich over blocks
of BLOCK_S of residuals (``block_covariance``: the residuals are coloured, and the plain
s²·(JᵀJ)⁻¹ understates the scatter a hundredfold), widened by what the parameters kept
at their start may do and, where the stroke was measured, by the model's own error
(``fit``). A parameter whose interval is wider than IDENTIFIABLE of its value is not
pinned: it keeps its start value and the rest is fitted again. The fit refuses — rather
than return numbers — when nothing can be pinned, or JᵀJ is singular (no excitation: a
bike at rest; a parameter the saddle does not feel given the axles: the tyres).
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
# each part's full scale and first-order bandwidth, from their datasheets (docs/board.md):
# the MEMSIC MXA2312A ±2 g at 30 Hz, the ADXL326 ±16 g at 500 Hz (its 0.01 µF)
FULL_SCALE_G = {hal.MEMSIC_2G.name: 2.0, hal.ADXL326_16G.name: 16.0}
BANDWIDTH_HZ = {hal.MEMSIC_2G.name: 30.0, hal.ADXL326_16G.name: 500.0}
GAIN_TOLERANCE = {hal.MEMSIC_2G.name: 0.05, hal.ADXL326_16G.name: 0.10}
GUARD_S = 0.05
MIN_SEGMENT_S = 2.0
SETTLE_S = 0.5
HIGHPASS_HZ = 0.3
SCORE_HZ = 10.0
SCORE_LOW_HZ = 1.0
STEP_S = 5e-4                    # the plant's integration step
IDENTIFIABLE = 0.25
MIN_SCORED = 2000
BLOCK_S = 1.0
# a parameter is wanted to far below its interval (of 1 % at best): steps of 1e-5 of the start
# value end the search, and a fit still wandering after MAX_STEPS steps is taken where it is
XTOL = 1e-5
MAX_STEPS = 60
MIN_RIDE_S = 10.0
MAX_FAULTED = 0.1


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
    stroke: np.ndarray = None    # the shock's stroke (m), scored form, on a board that has the sensor


@dataclass
class Data:
    rate_hz: float
    segments: list
    records: int
    saturated: int               # records with a sensor beyond full scale
    revision: int = 1            # the board's (hal.BOARDS)

    @property
    def outputs(self):
        """The measurements compared: saddle and bars, and the stroke where it was logged."""
        return 3 if self.segments and self.segments[0].stroke is not None else 2

    @property
    def scored(self):
        return int(sum(s.scored.sum() for s in self.segments))

    @property
    def left_out(self):
        return self.records - self.scored


def runs(mask):
    """(start, stop) of the runs of True in a boolean array."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return list(zip(edges[::2], edges[1::2]))


def highpassed(x, fs, highpass_hz=HIGHPASS_HZ):
    """``x`` high-passed at ``highpass_hz``: a 2nd-order Butterworth forward and back (zero
    phase), padded by an odd extension of 3/highpass_hz."""
    sos = signal.butter(2, highpass_hz, "highpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, x, padlen=min(len(x) - 1, int(3 * fs / highpass_hz)))


def integrated(acc, fs, highpass_hz=HIGHPASS_HZ):
    """Velocity and position from the records' mean accelerations, each integral
    ``highpassed`` at ``highpass_hz`` against the offsets' drift."""
    v = highpassed(np.concatenate(([0.0], np.cumsum(acc[1:]) / fs)), fs, highpass_hz)
    z = highpassed(integrate.cumulative_trapezoid(v, dx=1 / fs, initial=0), fs, highpass_hz)
    return z, v


def _spread(mask, before, after):
    """``mask`` widened by ``before`` records ahead of each True and ``after`` behind."""
    kernel = np.ones(before + after + 1)
    return np.convolve(mask.astype(float), kernel)[before:before + len(mask)] > 0


def _scoring(saddle, fs, axis=-1):
    """An acceleration as it is scored: zero-phase band-passed to SCORE_LOW_HZ .. SCORE_HZ."""
    sos = signal.butter(4, (SCORE_LOW_HZ, SCORE_HZ), "bandpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, saddle, axis=axis)


def _revision(rides):
    revisions = sorted({rf.revision for rf in rides})
    if len(revisions) > 1:
        raise UserError(f"rides of boards of revisions {' and '.join(map(str, revisions))}: the "
                        "channels differ, identify each board's rides on their own")
    return revisions[0]


MODEL_CHANNELS = (hal.CH_FRONT_Z, hal.CH_BARS_Z, hal.CH_SADDLE_Z, hal.CH_REAR_Z)


def check(rides, names, board=None, channels=MODEL_CHANNELS, stroke=True):
    """What a ride must hold to be identified from, each missing thing a one-line
    UserError: the board revision a user claims (``board``, or None), records enough,
    no sensor fault (the firmware then holds the coil at its fail-safe current, and the
    faulty channel reads nothing), every one of ``channels`` alive (the model's by
    default), and with ``stroke`` a board's stroke sensor too."""
    for rf, name in zip(rides, names):
        if board is not None and rf.revision != board:
            raise UserError(f"{name}: logged on a rev{rf.revision} board, not the rev{board} --board says")
        if rf.duration_s < MIN_RIDE_S:
            raise UserError(f"{name}: {rf.duration_s:.1f} s of records; identification needs at least "
                            f"{MIN_RIDE_S:g} s of riding with the identify strategy")
        if (line := ridefile.failsafe(rf, name, MAX_FAULTED)) is not None:
            raise UserError(f"{line}; mend it and ride again")
        pot = hal.BOARDS[rf.revision].stroke_channel
        for ch in tuple(channels) + ((pot,) if pot is not None and stroke else ()):
            codes = rf.codes[:, ch].astype(int)
            railed = (np.abs(codes) >= hal.RAIL).mean()
            if railed > MAX_FAULTED or codes.std() == 0:
                what = f"at the ADC's rail for {railed:.0%} of the ride" if railed > MAX_FAULTED else \
                    f"one code ({codes[0]}) the whole ride"
                raise UserError(f"{name}: {hal.channel_names(rf.revision)[ch]} reads {what}: its sensor "
                                "is disconnected, and the model needs it")


def undo_lag(y, alpha):
    """The exact inverse at the log rate of a sensor's first-order response."""
    true = np.empty_like(y)
    true[0] = y[0]
    true[1:] = (y[1:] - (1 - alpha) * y[:-1]) / alpha
    return true


def data_of(rides):
    """The segments of ride files (``tools.logs.ridefile.RideFile``), all at one log rate
    and of one board revision; on a board with a stroke sensor each segment holds the
    shock's measured stroke too (``Segment.stroke``)."""
    fs = ridefile.record_hz(rides)
    revision = _revision(rides)
    parts = hal.BOARDS[revision].parts
    pot = hal.BOARDS[revision].stroke_channel
    full = np.array([FULL_SCALE_G[parts[ch].name] for ch in MODEL_CHANNELS])
    decimation = round(1e9 / rides[0].period_ns / fs)
    settle, guard = int(round(SETTLE_S * fs)), int(round(GUARD_S * fs))
    rest = np.array([1.0 if ch % 2 == 0 else 0.0 for ch in range(8)])
    segments, records, saturated = [], 0, 0
    for rf in rides:
        g = rf.g
        records += len(g)
        sat = (np.abs(g[:, MODEL_CHANNELS]) >= full).any(axis=1)
        if pot is not None:
            sat |= np.abs(rf.codes[:, pot].astype(int)) >= parts[pot].implausible
        saturated += int(sat.sum())
        # a clipped axle makes its integrals wrong until the high-pass forgets it, a
        # clipped saddle is no measurement: neither is scored for SETTLE_S after it
        unscored = _spread(sat | (rf.faults != 0), guard, settle)
        # a corrupt page skipped leaves a gap in the ticks: the integrals start again
        whole = np.ones(len(g), dtype=bool)
        whole[1:][np.diff(rf.ticks) != decimation] = False
        for a, b in runs(whole):
            if b - a < MIN_SEGMENT_S * fs:
                continue
            acc = (g[a:b] - rest) * G

            def axle(ch):
                alpha = 1.0 - np.exp(-2 * np.pi * BANDWIDTH_HZ[parts[ch].name] / fs)
                return integrated(undo_lag(acc[:, ch], alpha), fs)

            scored = ~unscored[a + 1:b]
            scored[:settle] = False
            volts = rf.dac[a:b] * hal.DAC_VREF_V / hal.DAC_FULL_SCALE
            stroke = None if pot is None else _scoring(rf.stroke_mm[a:b] * 1e-3, fs)
            segments.append(Segment(float(rf.t[a]), axle(hal.CH_FRONT_Z), axle(hal.CH_REAR_Z), volts,
                                    _scoring(acc[:, hal.CH_SADDLE_Z], fs),
                                    _scoring(acc[:, hal.CH_BARS_Z], fs), scored, stroke))
    return Data(fs, segments, records, saturated, revision)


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
    alpha = 1.0 - np.exp(-2 * np.pi * BANDWIDTH_HZ[hal.BOARDS[data.revision].parts[hal.CH_SADDLE_Z].name] / fs)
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
        a[:, :, :2] = signal.lfilter([alpha], [1, -(1 - alpha)], a[:, :, :2], axis=1)
        out.append(_scoring(a[:, :, :data.outputs], fs, axis=1))
    return out


def _measured(seg):
    columns = (seg.saddle[1:], seg.bars[1:]) + (() if seg.stroke is None else (seg.stroke[1:],))
    return np.stack(columns, axis=-1)[seg.scored]


def residuals(rows, data, gains=None):
    """(N, scored, outputs) model minus measurement — saddle, bars and (rev 2) stroke — on
    the scored records, each output in units of its measured spread, so that the stroke
    (metres) weighs as much as an acceleration."""
    sims = simulate(rows, data, gains)
    measured = [_measured(seg) for seg in data.segments]
    spread = np.concatenate(measured).std(axis=0)
    return np.concatenate([(sim[:, seg.scored] - m) / spread
                           for sim, seg, m in zip(sims, data.segments, measured)], axis=1)


def vaf(rows, data, gains=None):
    """Variance accounted for (%) of the saddle's acceleration, per row."""
    r = residuals(rows, data, gains)[:, :, 0]
    return 100.0 * (1.0 - r.var(axis=1))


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
    pinned: np.ndarray         # bool: identified; else kept at its start (its interval too wide)
    systematic: np.ndarray = None   # the model's own error in each interval (``fit``), where checked


def gain_spans(revision):
    """How far the front axle's, rear axle's and bars' sensitivities may lie from the
    saddle's (relative): the sum of the two parts' tolerances (the MXA2312A ±5 %, the
    ADXL326 ±10 %: 51-63 mV/g)."""
    parts = hal.BOARDS[revision].parts
    return tuple(GAIN_TOLERANCE[parts[ch].name] + GAIN_TOLERANCE[parts[hal.CH_SADDLE_Z].name]
                 for ch in (hal.CH_FRONT_Z, hal.CH_REAR_Z, hal.CH_BARS_Z))


def fit(model, data, bounds=None):
    """Fit the free parameters; ``bounds`` {name: (lo, hi)} in physical units (default:
    the file's min and max, else half to twice the start). UserError when the data
    cannot identify them.

    Where the stroke was measured, the fit is checked against itself: fitted again
    without the stroke, from where it ended, a right model would land within the
    intervals, and how far it lands instead is the model's own error, which no scatter
    of the residuals shows. That distance joins each pinned parameter's interval (in
    quadrature) and is kept as ``Fit.systematic``."""
    result = _fit(model, data, bounds)
    if data.outputs < 3:
        return result
    pinned = [n for n, p in zip(result.names, result.pinned) if p]
    at = model.sets(result.value)
    limits = {n: (lo, hi) for n, lo, hi, p in zip(result.names, result.lower, result.upper, result.pinned) if p}
    blind = dataclasses.replace(data, segments=[dataclasses.replace(s, stroke=None) for s in data.segments])
    try:
        other = _fit(Model(*at, pinned), blind, limits)
    except UserError:
        return result                       # the accelerations alone pin nothing: no check
    moved = {n: abs(v - w) for n, v, w, p in zip(other.names, result.value[result.pinned], other.value,
                                                 other.pinned) if p}
    systematic = np.array([moved.get(n, 0.0) for n in result.names])
    return dataclasses.replace(result, ci95=np.hypot(result.ci95, systematic), systematic=systematic,
                               evaluations=result.evaluations + other.evaluations)


def _fit(model, data, bounds=None):
    """``fit`` without the stroke check: one search, and another without what it could
    not pin."""
    if data.scored < MIN_SCORED:
        raise UserError(f"{data.scored} usable samples of {data.records} (need {MIN_SCORED}): ride "
                        f"longer, or on a smoother road ({data.saturated} records had a sensor "
                        "beyond its full scale)")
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
    # the sensors' sensitivities relative to the saddle's, nuisance parameters: one part
    # against another within the sum of their tolerances
    span = np.array(gain_spans(data.revision))
    tlo = np.concatenate((tlo, 1 - span))
    thi = np.concatenate((thi, 1 + span))
    res = optimize.least_squares(fun, np.ones(n_free + 3), jac=jac, bounds=(tlo, thi),
                                 method="trf", x_scale="jac", xtol=XTOL, ftol=1e-8, max_nfev=MAX_STEPS)
    J = jac(res.x)
    m, n = J.shape
    sv = np.linalg.svd(J, compute_uv=False)
    value = res.x[:n_free] * scale
    gains = res.x[n_free:]
    if sv[-1] <= 1e-9 * sv[0]:
        raise UserError("the data cannot identify " + ", ".join(model.free) + ": the saddle's "
                        "acceleration does not depend on them independently (no excitation, "
                        "or a parameter the axle inputs hide)")
    cov = block_covariance(J, res.fun, int(round(BLOCK_S * data.rate_hz)) * data.outputs)
    ci = 1.96 * np.sqrt(np.diag(cov))[:n_free] * np.abs(scale)
    result = Fit(list(model.free), start, value, ci, lo, hi, float(np.sqrt(res.fun @ res.fun / m)),
                 count[0], float(vaf(rows([res.x]), data, [gains])[0]), gains, np.ones(n_free, dtype=bool))
    weak = ci > IDENTIFIABLE * np.abs(value)
    if weak.all():
        raise UserError("the data cannot identify " + ", ".join(
            f"{name} (±{c / abs(v):.0%})" for name, v, c in zip(model.free, value, ci))
            + f": each 95 % interval is wider than {IDENTIFIABLE:.0%} of the value (excite the "
            "suspension: ride, and the identify strategy on the coil)")
    if not weak.any():
        return result
    # what the rides cannot pin keeps its start value, and the rest is fitted again
    # without it: left free, it would soak up the model's errors and bias the others
    kept = [name for name, w in zip(model.free, weak) if not w]
    rest = _fit(dataclasses.replace(model, free=kept), data, {k: v for k, v in bounds.items() if k in kept})
    at = {name: i for i, name in enumerate(rest.names)}
    pick = [at.get(name) for name in model.free]
    pinned = np.array([k is not None and rest.pinned[k] for k in pick])
    theta = np.concatenate(([1.0 if k is None else rest.value[k] / scale[i] for i, k in enumerate(pick)],
                            rest.gains))
    # a kept parameter is only known to lie within its bounds: its spread there (a
    # uniform's, (hi − lo)/√12) moves the pinned ones as the Jacobian says, and their
    # intervals take that in beside the data's own scatter
    J = jac(theta)
    columns = np.concatenate((np.flatnonzero(pinned), np.arange(n_free, n_free + 3)))
    off = np.flatnonzero(~pinned)
    Jp, Jk = J[:, columns], J[:, off]
    cov = block_covariance(Jp, fun(theta), int(round(BLOCK_S * data.rate_hz)) * data.outputs)
    push = np.linalg.solve(Jp.T @ Jp, Jp.T @ Jk)
    spread = (thi[off] - tlo[off]) / np.sqrt(12.0)
    cov = cov + push @ np.diag(spread ** 2) @ push.T
    ci_pinned = 1.96 * np.sqrt(np.diag(cov))[:pinned.sum()] * np.abs(scale[pinned])
    ci_all = ci.copy()
    ci_all[pinned] = ci_pinned
    return Fit(list(model.free), start, theta[:n_free] * scale, ci_all, lo, hi, rest.rms,
               count[0] + rest.evaluations, rest.vaf_fit, rest.gains, pinned)


def block_covariance(J, r, rows):
    """The parameters' covariance robust to coloured residuals: the sandwich
    (JᵀJ)⁻¹·(Σ_b J_bᵀ r_b r_bᵀ J_b)·(JᵀJ)⁻¹ over blocks of ``rows`` consecutive residuals
    (a cluster-robust estimate, blocks as clusters, scaled by G/(G − 1) for G blocks).
    Within a block the residuals may correlate as they like; blocks far longer than the
    residuals' correlation time are nearly independent."""
    inv = np.linalg.inv(J.T @ J)
    blocks = np.arange(len(r)) // rows
    scores = np.zeros((blocks[-1] + 1, J.shape[1]))
    np.add.at(scores, blocks, J * r[:, None])
    g = len(scores)
    return inv @ (scores.T @ scores) @ inv * g / max(1, g - 1)


def at_bounds(fit):
    """The names of the parameters the fit left on a bound: the optimum lies beyond it,
    or the model cannot tell that parameter from another."""
    span = fit.upper - fit.lower
    return [n for n, v, lo, hi, w, p in zip(fit.names, fit.value, fit.lower, fit.upper, span, fit.pinned)
            if p and min(v - lo, hi - v) <= 1e-3 * w]
