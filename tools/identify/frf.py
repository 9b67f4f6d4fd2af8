"""The black-box experiment of seed §4.3 (Fig. 4): the frequency response from the W-Box
command to the saddle's acceleration, and a rational K(s) fitted to it.

- H1 estimate, H = S_uy / S_uu (Welch's averaged cross and auto spectra, Hann windows,
  half overlap: scipy.signal.csd and welch), with the magnitude-squared coherence
  γ² = |S_uy|² / (S_uu·S_yy): where γ² is near 1 the output is the input's doing; noise
  and the road's own excitation lower it (H1 is unbiased by output noise).
- K(s) = B(s)/A(s), A monic, by Sanathanan-Koerner iterations (Levy's linearised least
  squares, each pass weighted by 1/|A| of the pass before) on the points of the band
  whose coherence reaches MIN_COHERENCE, weighted by γ²/(1 − γ²), the inverse of
  H1's variance (Bendat & Piersol); frequencies scaled by the band's top for
  conditioning. Poles found in the right half plane are reflected (a stable K).
"""
from dataclasses import dataclass

import numpy as np
from scipy import signal

MIN_COHERENCE = 0.5
SK_PASSES = 8


@dataclass
class Response:
    f: np.ndarray                # Hz
    h: np.ndarray                # complex, output unit per input unit
    coherence: np.ndarray


def estimate(u, y, fs, resolution_hz):
    """H1 and coherence of y against u at about ``resolution_hz`` between lines."""
    nperseg = int(2 ** np.ceil(np.log2(fs / resolution_hz)))
    nperseg = min(nperseg, len(u))
    u = u - u.mean()
    y = y - y.mean()
    f, suy = signal.csd(u, y, fs=fs, nperseg=nperseg)
    _, suu = signal.welch(u, fs=fs, nperseg=nperseg)
    _, syy = signal.welch(y, fs=fs, nperseg=nperseg)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = suy / suu
        coh = np.abs(suy) ** 2 / (suu * syy)
    return Response(f, h, np.nan_to_num(coh))


@dataclass
class Rational:
    num: np.ndarray              # highest power first, in s (rad/s)
    den: np.ndarray

    def __call__(self, f):
        s = 2j * np.pi * np.asarray(f)
        return np.polyval(self.num, s) / np.polyval(self.den, s)


def fit(resp, band, nb, na):
    """K(s) of numerator order nb, denominator order na (monic) over ``band`` (Hz)."""
    lo, hi = band
    use = (resp.f >= lo) & (resp.f <= hi) & (resp.coherence >= MIN_COHERENCE)
    if use.sum() < nb + na + 1:
        inband = (resp.f >= lo) & (resp.f <= hi)
        raise ValueError(f"{use.sum()} of {inband.sum()} lines in {lo:g}-{hi:g} Hz with coherence ≥ "
                         f"{MIN_COHERENCE} (median {np.median(resp.coherence[inband]):.2f}): too few for "
                         f"{nb + na + 1} coefficients — the road, not the coil, moves the saddle")
    w0 = 2 * np.pi * hi
    s = 2j * np.pi * resp.f[use] / w0
    h = resp.h[use]
    g = np.clip(resp.coherence[use], 0, 0.999)
    weight = np.sqrt(g / (1 - g))
    prev = np.ones(len(s), dtype=complex)
    for _ in range(SK_PASSES):
        # B(s) − H·(A(s) − s^na) = H·s^na: unknowns b_nb..b_0, a_(na−1)..a_0
        cols = [s ** k for k in range(nb, -1, -1)] + [-h * s ** k for k in range(na - 1, -1, -1)]
        M = np.array(cols).T * (weight / np.abs(prev))[:, None]
        rhs = h * s ** na * weight / np.abs(prev)
        x, *_ = np.linalg.lstsq(np.vstack([M.real, M.imag]), np.concatenate([rhs.real, rhs.imag]),
                                rcond=None)
        b, a = x[:nb + 1], np.concatenate(([1.0], x[nb + 1:]))
        prev = np.polyval(a, s)
    poles = np.roots(a)
    poles = np.where(poles.real > 0, -poles.conj(), poles)
    a = np.real(np.poly(poles))
    # back from s/w0 to s: coefficient of s^k divided by w0^k, then A made monic again
    b = b / w0 ** np.arange(nb, -1, -1)
    a = a / w0 ** np.arange(na, -1, -1)
    return Rational(b / a[0], a / a[0])
