"""Ride-quality indices of a bench run (docs/results.md; the seed's "necessity of the
discussion of the various performance indices").

- ISO 2631-1 frequency weighting Wk (vertical, seated): band limits 0.4 and 100 Hz
  (Butterworth, Q = 1/√2), a-v transition f3 = f4 = 12.5 Hz with Q4 = 0.63, upward step
  f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91 (ISO 2631-1:1997 Annex A); applied by
  the bilinear transform with the poles and zeros prewarped; Wk-weighted RMS, VDV
  (fourth-power vibration dose value, m/s^1.75), peak and crest factor of the saddle;
- front and rear wheel travel, max and RMS; bottom-outs (entries into the bump stop) and
  time in it; tyre contact-loss time and dynamic tyre-load RMS (both tyres);
- energy dissipated in the damper while pedalling (bob loss) and coil energy i²R.
"""
import numpy as np
from scipy import signal

from emulator.plant import layout as L

KEYS = ("wk_rms_saddle_ms2", "vdv_saddle", "peak_saddle_ms2", "crest_factor",
        "front_travel_max_m", "front_travel_rms_m", "rear_travel_max_m", "rear_travel_rms_m",
        "bottom_outs", "bottom_out_s", "contact_loss_s", "tyre_load_rms_n", "bob_energy_j",
        "coil_energy_j")


def wk_analog():
    """Numerator and denominator (polynomials in s) of ISO 2631-1 Wk."""
    w = lambda f: 2 * np.pi * f  # noqa: E731
    w1, w2, w3, w4, w5, w6 = w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35)
    q1, q4, q5, q6 = 1 / np.sqrt(2), 0.63, 0.91, 0.91
    num = np.polymul([1, 0, 0], [w2 ** 2])                            # high-pass × low-pass
    den = np.polymul([1, w1 / q1, w1 ** 2], [1, w2 / q1, w2 ** 2])
    num = np.polymul(num, [w4 ** 2 / w3, w4 ** 2])                    # a-v transition
    den = np.polymul(den, [1, w4 / q4, w4 ** 2])
    num = np.polymul(num, [1, w5 / q5, w5 ** 2])                      # upward step, 1/2 → 1
    den = np.polymul(den, [1, w6 / q6, w6 ** 2])
    return num, den


def wk_digital(fs):
    """Second-order sections of Wk at sample rate fs (bilinear, prewarped zeros/poles)."""
    z, p, k = signal.tf2zpk(*wk_analog())
    warp = lambda r: 2 * fs * np.tan(np.abs(r) / (2 * fs)) * r / np.abs(r) if np.abs(r) > 0 else r  # noqa: E731
    zw = np.array([warp(r) for r in z])
    pw = np.array([warp(r) for r in p])
    # keep the gain at 6.3 Hz (the plateau) equal to the analog one
    f0 = 2j * np.pi * 6.3
    ka = np.abs(k * np.prod(f0 - z) / np.prod(f0 - p))
    kw = np.abs(np.prod(f0 - zw) / np.prod(f0 - pw))
    zd, pd, kd = signal.bilinear_zpk(zw, pw, ka / kw, fs)
    return signal.zpk2sos(zd, pd, kd)


def wk_filter(acc, fs):
    return signal.sosfilt(wk_digital(fs), acc)


def saddle(a, fs):
    """The comfort indices of a saddle acceleration (m/s², gravity removed) at fs:
    Wk-weighted RMS, VDV (m/s^1.75), peak and crest factor."""
    aw = wk_filter(a, fs)
    rms = float(np.sqrt(np.mean(aw ** 2)))
    return {"wk_rms_saddle_ms2": rms,
            "vdv_saddle": float((np.sum(aw ** 4) * (1.0 / fs)) ** 0.25),
            "peak_saddle_ms2": float(np.abs(a).max()),
            "crest_factor": float(np.abs(aw).max() / rms) if rms > 0 else 0.0}


def indices(obs, states, fs, travel_f, travel_r, engage, pedalling):
    """The indices of one run: obs (T, NOUTPUT) and states (T, NSTATE) sampled at fs."""
    dt = 1.0 / fs
    cf, cr = obs[:, L.O_TRAVEL_F], obs[:, L.O_TRAVEL_R]
    in_stop = (cf > travel_f - engage) | (cr > travel_r - engage)
    entries = int(np.count_nonzero(in_stop[1:] & ~in_stop[:-1]) + in_stop[0])
    tyres = obs[:, [L.O_TYRE_F, L.O_TYRE_R]]
    lost = (tyres <= 0.0).any(axis=1)
    e = states[-1] - states[0]
    return {
        **saddle(obs[:, L.O_ACC_SADDLE], fs),
        "front_travel_max_m": float(cf.max()), "front_travel_rms_m": float(np.sqrt(np.mean(cf ** 2))),
        "rear_travel_max_m": float(cr.max()), "rear_travel_rms_m": float(np.sqrt(np.mean(cr ** 2))),
        "bottom_outs": entries,
        "bottom_out_s": float(np.count_nonzero(in_stop) * dt),
        "contact_loss_s": float(np.count_nonzero(lost) * dt),
        "tyre_load_rms_n": float(np.sqrt(np.mean(np.std(tyres, axis=0) ** 2))),
        "bob_energy_j": float(e[L.E_MR]) if pedalling else 0.0,
        "coil_energy_j": float(e[L.E_COIL]),
    }
