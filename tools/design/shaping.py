"""Frequency-response shaping (seed §4.3, eq 18): a controller C(s) for an identified
K(s) such that the disturbance rejection T = 1/(1 + K·C) is small over chosen bands,
then C as the firmware runs it — a cascade of Q14 biquads at the tick rate.

C(s) = k · Π (s² + 2ζz·ωz·s + ωz²) / (s² + 2ζp·ωp·s + ωp²), ``sections`` of them
("depending on the number and values of the C(s) controller parameters the disturbance
rejection of the system could be adjusted throughout optimization"). The search:
minimise Σ w_j · max over band j of |T| in dB ("the whole ω band could be divided into
segments with corresponding weights"), subject to |T| ≤ ``peak`` at every frequency
of a wide grid (the waterbed: rejection in the bands costs amplification elsewhere) and
the closed loop's poles left of −``margin`` and |C| within what ``sh_gain`` can give
(C_MAX); SLSQP from a plain gain at several loop gains and from random shapes, the best
feasible point kept.

Realisation: Tustin's transform at the tick rate (the bands lie far below its warping);
zeros and poles paired into sections (scipy's zpk2sos); the gain taken
out into ``sh_gain`` (0.1 mA per m/s²), each section scaled so that the cascade up to
it has a unit peak gain (no node outgrows the input) with its numerator inside Q14's ±2;
coefficients rounded to Q14.
The result is checked again: the quantised C(z)'s poles inside the unit circle, the
closed loop with K discretised (ZOH) stable, |T| of the quantised C against the bound,
and the firmware's own cascade in checking mode on a worst-case input (the sign of each
section's impulse response at full scale: the l1 bound of every accumulator).
"""
from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal

from firmware import fixed
from firmware.control import shaped
from firmware.dsp.biquad import Q, Cascade
from firmware.params import BY_NAME

GRID = np.logspace(np.log10(0.05), np.log10(400.0), 400)
# a pole or zero pair damped less than this, at a few Hz and a 1 kHz tick, sits so close to
# z = 1 that Q14's rounding moves it visibly (ζ 0.07 at 7 Hz: |T| 6.2 dB in float, 9.9 in Q14)
ZETA_MIN = 0.2
QUANT_DB = 0.5            # what Q14 may add to the |T| peak before a design is refused
C_MAX = BY_NAME["sh_gain"].max / 10 / 1000      # A per m/s²: the most sh_gain can give


@dataclass
class Design:
    sos: np.ndarray              # (sections, 6) discrete, gain taken out
    gain: float                  # A per m/s²: C(z) = gain · Π sos
    coefficients: list           # Q14 (b0, b1, b2, a1, a2) per section
    sh_gain: int                 # 0.1 mA per m/s²


def _pair(wn, zeta):
    return np.array([1.0, 2 * zeta * wn, wn * wn])


def controller(x, sections):
    """(num, den) of C(s) from the search vector [log k, (log ωz, ζz, log ωp, ζp)…]."""
    num, den = np.array([np.exp(x[0])]), np.array([1.0])
    for i in range(sections):
        lz, zz, lp, zp = x[1 + 4 * i:5 + 4 * i]
        num = np.polymul(num, _pair(np.exp(lz), zz))
        den = np.polymul(den, _pair(np.exp(lp), zp))
    return num, den


def rejection(kn, kd, cn, cd, f, delay_s=0.0):
    """|T(j2πf)| of K = kn/kd with C = cn/cd, the loop delayed by ``delay_s``."""
    s = 2j * np.pi * np.asarray(f)
    kc = np.polyval(kn, s) * np.polyval(cn, s) / (np.polyval(kd, s) * np.polyval(cd, s)) * np.exp(-s * delay_s)
    return np.abs(1.0 / (1.0 + kc))


def closed_poles(kn, kd, cn, cd):
    return np.roots(np.polyadd(np.polymul(kd, cd), np.polymul(kn, cn)))


def search(kn, kd, bands, peak_db, sections, fs, margin=1.0, starts=12, seed=0):
    """The C(s) search for a loop sampled at ``fs`` (its zero-order hold delays it by half
    a tick: counted in |T|); returns (x, achieved dB per band, |T| peak dB)."""
    delay = 0.5 / fs
    grids = [np.logspace(np.log10(lo), np.log10(hi), 40) for lo, hi, _ in bands]
    weights = np.array([w for _, _, w in bands])
    peak = 10 ** (peak_db / 20)

    def cost(x):
        # the band's maximum of |T| in dB, smoothed as a p-norm so that SLSQP has a gradient
        cn, cd = controller(x, sections)
        return sum(w * 20 * np.log10(np.mean(rejection(kn, kd, cn, cd, g, delay) ** 8) ** (1 / 8))
                   for w, g in zip(weights, grids))

    def constraints(x):
        cn, cd = controller(x, sections)
        t = rejection(kn, kd, cn, cd, GRID, delay)
        c = np.abs(np.polyval(cn, 2j * np.pi * GRID) / np.polyval(cd, 2j * np.pi * GRID))
        poles = closed_poles(kn, kd, cn, cd)
        return np.concatenate((peak - t, C_MAX - c, [-poles.real.max() - margin]))

    lo_f, hi_f = min(b[0] for b in bands), max(b[1] for b in bands)
    rng = np.random.default_rng(seed)
    box = [(-12.0, 8.0)] + [(np.log(2 * np.pi * lo_f / 4), np.log(2 * np.pi * hi_f * 4)), (ZETA_MIN, 2.0)] * (2 * sections)
    centre = 2 * np.pi * np.sqrt(lo_f * hi_f)
    k_centre = abs(np.polyval(kn, 1j * centre) / np.polyval(kd, 1j * centre))
    # a plain gain first (each section a pole-zero pair that cancels), at loop gains 0.3-10
    # in the bands' centre, then random shapes
    plain = [np.concatenate(([np.log(m / k_centre)], [np.log(centre), 0.7] * (2 * sections)))
             for m in (0.3, 1.0, 3.0, 10.0, 30.0)]
    best, best_cost = None, np.inf
    for i in range(len(plain) + starts):
        x0 = plain[i] if i < len(plain) else np.array([rng.uniform(a, b) for a, b in box])
        x0 = np.clip(x0, [b[0] for b in box], [b[1] for b in box])
        tried = [x0]
        try:
            tried.append(optimize.minimize(cost, x0, method="SLSQP", bounds=box,
                                           constraints=[{"type": "ineq", "fun": constraints}],
                                           options={"maxiter": 300, "ftol": 1e-6}).x)
        except (ValueError, np.linalg.LinAlgError):
            pass
        for x in tried:          # SLSQP can leave the feasible set: its start competes too
            c = cost(x)
            if np.all(constraints(x) >= -1e-6) and c < best_cost:
                best, best_cost = x, c
    if best is None:
        return None
    cn, cd = controller(best, sections)
    achieved = [20 * np.log10(rejection(kn, kd, cn, cd, g, delay).max()) for g in grids]
    return best, achieved, 20 * np.log10(rejection(kn, kd, cn, cd, GRID, delay).max())


def realise(x, sections, fs):
    """The search vector as the firmware's Q14 cascade at ``fs``; None when its gain is
    beyond what sh_gain holds."""
    cn, cd = controller(x, sections)
    zd, pd, kd = signal.bilinear_zpk(*signal.tf2zpk(cn, cd), fs)
    sos = signal.zpk2sos(zd, pd, kd)
    gain = 1.0
    for j, row in enumerate(sos):
        # the cascade up to each section at unit peak gain (no node outgrows the input),
        # each numerator within Q14's ±2
        _, h = signal.sosfreqz(sos[:j + 1], worN=2048, fs=fs)
        m = np.abs(h).max()
        row[:3] /= m
        gain *= m
        m = max(1.0, np.abs(row[:3]).max() / 1.99)
        row[:3] /= m
        gain *= m
    row = BY_NAME["sh_gain"]
    # what sh_gain cannot hold (or its rounding) goes into the first section's numerator
    wanted = gain * 1000 * 10
    sh = int(np.clip(round(wanted), row.min, row.max))
    if sh == 0 or np.abs(sos[0, :3]).max() * wanted / sh >= 1.99:
        return None
    sos[0, :3] *= wanted / sh
    gain = sh / 10 / 1000
    coefficients = [tuple(int(round(v * (1 << Q))) for v in (r[0], r[1], r[2], r[4], r[5])) for r in sos]
    if any(not fixed.INT16_MIN <= v <= fixed.INT16_MAX for c in coefficients for v in c):
        return None
    while len(coefficients) < shaped.SECTIONS:
        coefficients.append((1 << Q, 0, 0, 0, 0))
    return Design(sos, gain, coefficients, sh)


def q14_sos(design):
    """The cascade as its Q14 coefficients stand, in scipy's (b0, b1, b2, 1, a1, a2) rows."""
    return np.array([[b0, b1, b2, 1 << Q, a1, a2] for b0, b1, b2, a1, a2 in design.coefficients],
                    float) / (1 << Q)


def quantised_response(design, f, fs):
    """C(e^{jωT}) of the Q14 coefficients and the integer gain (A per m/s²)."""
    _, h = signal.sosfreqz(q14_sos(design), worN=np.asarray(f), fs=fs)
    return h * design.sh_gain / 10 / 1000


def discrete_rejection(kn, kd, design, f, fs, quantised=True):
    """|T| with K discretised (ZOH) at fs and C(z) as realised (Q14) or as designed."""
    kz = signal.cont2discrete((kn, kd), 1 / fs, method="zoh")
    _, hk = signal.freqz(np.ravel(kz[0]), kz[1], worN=np.asarray(f), fs=fs)
    if quantised:
        hc = quantised_response(design, f, fs)
    else:
        _, hc = signal.sosfreqz(design.sos, worN=np.asarray(f), fs=fs)
        hc = hc * design.gain
    return np.abs(1 / (1 + hk * hc))


def stable(kn, kd, design, fs):
    """The quantised C(z)'s poles and the closed loop's (K by ZOH) inside the unit circle."""
    cz, cp, ck = signal.sos2zpk(q14_sos(design))
    if np.any(np.abs(cp) >= 1):
        return False
    cn, cd = signal.zpk2tf(cz, cp, ck * design.sh_gain / 10 / 1000)
    kz = signal.cont2discrete((kn, kd), 1 / fs, method="zoh")
    kn_d, kd_d = np.ravel(kz[0]), np.ravel(kz[1])
    char = np.polyadd(np.polymul(kd_d, cd), np.polymul(kn_d, cn))
    return bool(np.all(np.abs(np.roots(char)) < 1))


def linear_range(design):
    """The largest saddle acceleration (m/s²) no section's output saturates int16 for,
    whatever its waveform: 32767 input steps over the largest l1 norm of a section's
    output's impulse response."""
    sos = q14_sos(design)
    imp = np.r_[1.0, np.zeros(16383)]
    l1 = max(np.abs(signal.sosfilt(sos[:j + 1], imp)).sum() for j in range(len(sos)))
    return fixed.INT16_MAX / l1 * shaped.IN_MM / 1000


def headroom(design, full_scale_mm=170_000):
    """Run the firmware's cascade in checking mode on worst-case inputs at the pipeline's
    full scale (the sign of each section's impulse response: the l1 worst case of every
    accumulator); raises fixed.WidthError if an int32 overflows, else returns how many
    section outputs saturated int16 (by design: sat16)."""
    x_max = full_scale_mm >> shaped.IN_SHIFT
    sos = q14_sos(design)
    saturated = 0
    was = fixed.checking(True)
    try:
        for j in range(len(sos)):
            imp = signal.sosfilt(sos[:j + 1], np.r_[1.0, np.zeros(4095)])
            worst = (x_max * np.sign(imp[::-1])).astype(int)
            cascade = Cascade(design.coefficients)
            for v in worst.tolist():
                cascade.step(v)
                saturated += sum(abs(s.y1) >= fixed.INT16_MAX for s in cascade.sections)
    finally:
        fixed.checking(was)
    return saturated
