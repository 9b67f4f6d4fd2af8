"""Float references of the firmware's sensor pipeline and control laws (tests only).

The same equations as firmware/sensing.py and firmware/control/*, written in floating
point with the exact constants (9807/4089 mm/s² per code, the bilinear lead-lag, 2^−m
filters, dt), so that the fixed-point code can be held to a quantization bound.
"""
import numpy as np
from scipy import signal

import hal

G = 9807.0
PER_CODE = G / hal.ACCEL_CODES_PER_G


def ema(x, m):
    return signal.lfilter([2.0 ** -m], [1, -(1 - 2.0 ** -m)], x)


def pipeline(codes, offsets, period_s=1.000434e-3, tick_hz=1000):
    """Float signals (dict of arrays, mm/s² and mm/s) from ADC code traces (T, 8)."""
    codes = np.asarray(codes, dtype=float)

    def accel(ch):
        return (codes[:, ch] - offsets[ch]) * PER_CODE - G

    ws, wp = 2 * np.pi * 30, 2 * np.pi * 150
    b, a = signal.bilinear([1 / ws, 1], [1 / wp, 1], tick_hz)

    def velocity(acc):
        hp = acc - ema(acc, 8)
        return leaky(hp, period_s, 9)

    a_s = accel(hal.CH_SADDLE_Z)
    a_f = signal.lfilter(b, a, accel(hal.CH_FRONT_Z))
    a_r = signal.lfilter(b, a, accel(hal.CH_REAR_Z))
    v_s, v_r = velocity(a_s), velocity(a_r)
    return {"a_saddle": a_s, "a_front": a_f, "a_rear": a_r, "a_bars": accel(hal.CH_BARS_Z),
            "a_front_raw": accel(hal.CH_FRONT_Z), "a_rear_raw": accel(hal.CH_REAR_Z),
            "v_saddle": v_s, "v_rear": v_r, "v_rel": v_s - v_r}


def skyhook(s, p):
    on = s["v_saddle"] * s["v_rel"] > 0
    return np.where(on, p["firm_ma"], p["soft_ma"])


def skyhook_cont(s, p):
    on = s["v_saddle"] * s["v_rel"] > 0
    i = p["soft_ma"] + p["sky_gain"] * np.abs(s["v_saddle"]) / 1000
    return np.where(on, np.clip(i, p["soft_ma"], p["firm_ma"]), p["soft_ma"])


def groundhook(s, p):
    on = s["v_rear"] * s["v_rel"] < 0
    i = p["soft_ma"] + p["ground_gain"] * np.abs(s["v_rear"]) / 1000
    return np.where(on, np.clip(i, p["soft_ma"], p["firm_ma"]), p["soft_ma"])


def hybrid(s, p):
    sky = np.where(s["v_saddle"] * s["v_rel"] > 0, p["sky_gain"] * np.abs(s["v_saddle"]) / 1000, 0)
    ground = np.where(s["v_rear"] * s["v_rel"] < 0, p["ground_gain"] * np.abs(s["v_rear"]) / 1000, 0)
    a = p["hybrid_alpha"] / 1000
    return np.clip(p["soft_ma"] + a * sky + (1 - a) * ground, p["soft_ma"], p["firm_ma"])


def onoff(s, p):
    on, off = p["onoff_on_mg"] * G / 1000, p["onoff_off_mg"] * G / 1000
    firm, out = False, []
    for a in np.abs(s["a_saddle"]):
        firm = a >= off if firm else a > on
        out.append(p["firm_ma"] if firm else p["soft_ma"])
    return np.array(out)


def passive(level):
    return lambda s, p: np.full(len(s["v_saddle"]), p[level])


def preview(s, p, period_s=1.000434e-3, hold_s=0.060):
    """Rear soft for hold_s once a front hit (|a_front| > threshold) is τ old, τ set by the
    speed parameter (the estimate is tested separately); continuous skyhook otherwise."""
    tau = int(p["wheelbase"] / 1000 / (p["speed"] / 1000) / period_s)
    hit = np.abs(s["a_front"]) > p["preview_mg"] * G / 1000
    hold = int(hold_s * 1e9) // int(period_s * 1e9)
    sky = skyhook_cont(s, p)
    out, soft_until = [], -1
    for n in range(len(hit)):
        if n >= tau and hit[n - tau]:
            soft_until = n + hold
        out.append(p["soft_ma"] if n <= soft_until else sky[n])
    return np.array(out)


def clipped_optimal(s, p):
    d = ((p["co_v_saddle"] * s["v_saddle"] + p["co_v_rel"] * s["v_rel"]) / 1000
         + (p["co_a_saddle"] * s["a_saddle"] + p["co_a_rear"] * s["a_rear"]) / 10000)   # mA
    return np.where(d * s["v_rel"] > 0, np.clip(p["soft_ma"] + np.abs(d), p["soft_ma"], p["firm_ma"]),
                    p["soft_ma"])


def estimator(s, period_s=1.000434e-3, leverage=2.075, blend=3):
    """The strut's state (x µm, v mm/s, v_wheel mm/s) as firmware/estimator.py estimates
    it: from the stroke (rev 2, ``s["stroke_um"]``) or from v_rel alone (rev 1)."""
    if "stroke_um" not in s:
        return {"x": np.zeros_like(s["v_rel"]), "v": s["v_rel"], "v_wheel": s["v_saddle"] - s["v_rel"]}
    stroke = np.asarray(s["stroke_um"], dtype=float)
    a = 2.0 ** -12
    sag = signal.lfilter([a], [1, -(1 - a)], stroke, zi=[(1 - a) * stroke[0]])[0]
    x = leverage * (sag - stroke)
    x_prev = np.concatenate([[leverage * (stroke[0] - stroke[0])], x[:-1]])
    v_meas = (x - x_prev) / period_s / 1000
    a_rel = np.asarray(s["a_saddle"] - s["a_rear"], dtype=float)
    v = np.empty_like(x)
    vh = 0.0
    for n in range(len(x)):
        vh += a_rel[n] * period_s
        vh += (v_meas[n] - vh) * 2.0 ** -blend
        v[n] = vh
    return {"x": x, "v": v, "v_wheel": s["v_saddle"] - v}


def observer_law(e, v_saddle, p):
    """The observer's current from the estimator's x, v, v_wheel (``estimator``)."""
    d = (p["obs_k_x"] * e["x"] / 1000 + p["obs_k_v"] * e["v"] + p["obs_k_s"] * v_saddle
         + p["obs_k_w"] * e["v_wheel"]) / 1000                                              # mA
    return np.where(d * e["v"] > 0, np.clip(p["soft_ma"] + np.abs(d), p["soft_ma"], p["firm_ma"]),
                    p["soft_ma"])


def observer(s, p):
    return observer_law(estimator(s, leverage=p["leverage"] / 1000, blend=p["est_blend"]), s["v_saddle"], p)


def leaky(a, period_s=1.000434e-3, shift=8):
    """``dsp.integrator.LeakyIntegrator``: v ← v·(1 − 2^−shift) + a·dt."""
    return signal.lfilter([period_s], [1, -(1 - 2.0 ** -shift)], a)


def whole_bike_law(e, v_saddle, v_pitch, v_fork, p):
    """Whole-bike's current from the estimator's x, v, v_wheel and the two rates."""
    d = (p["wb_k_x"] * 10 * e["x"] / 1000 + p["wb_k_v"] * e["v"] + p["wb_k_s"] * v_saddle
         + p["wb_k_w"] * e["v_wheel"] + p["wb_k_p"] * v_pitch + p["wb_k_f"] * v_fork) / 1000   # mA
    over = np.abs(d) - p["wb_dead_ma"]
    on = (d * e["v"] > 0) & (over > 0)
    return np.where(on, np.clip(p["soft_ma"] + over, p["soft_ma"], p["firm_ma"]), p["soft_ma"])


def whole_bike(s, p):
    e = estimator(s, leverage=p["leverage"] / 1000, blend=p["est_blend"])
    return whole_bike_law(e, s["v_saddle"], leaky(s["a_bars"] - s["a_saddle"]),
                          leaky(s["a_front_raw"] - s["a_bars"]), p)


def antibob_envelopes(s):
    """The pedalling detector's two envelopes (mm/s²): saddle band 0.6-10 Hz, rear axle
    above ~20 Hz."""
    band = ema(s["a_saddle"] - ema(s["a_saddle"], 8), 4)
    return {"env_bob": ema(np.abs(band), 8),
            "env_road": ema(np.abs(s["a_rear"] - ema(s["a_rear"], 3)), 8)}


def antibob(s, p, period_s=1.000434e-3):
    """Firm while pedalling: from the bob envelope above the threshold (the road's below
    3 times it) until the bob envelope falls below half of it or the road's reaches 5
    times it (Schmitt triggers); the firm current reached in a straight line over 100 ms
    from the last skyhook command."""
    env = s if "env_bob" in s else antibob_envelopes(s)
    th = p["bob_mg"] * G / 1000
    sky = skyhook_cont(s, p)
    rise = max(1, int(p["firm_ma"] * period_s / 0.1))       # whole mA a tick, as the firmware stores it
    on, ma, out = False, 0.0, np.empty(len(sky))
    for k, (bob, road) in enumerate(zip(env["env_bob"], env["env_road"])):
        on = False if road >= 5 * th or bob < th / 2 else True if bob > th and road < 3 * th else on
        ma = min(p["firm_ma"], ma + rise) if on else sky[k]
        out[k] = ma
    return out


def identify(s, p, period_s=1.000434e-3):
    """The excitation: a PRBS from scipy's own shift register (max_len_seq) with the
    firmware's taps, or the Schroeder multisine from np.sin, at mean ± amplitude."""
    from firmware.control.identify import TAPS, TONES
    n = len(s["a_saddle"])
    lo, hi = sorted((p["id_lo_hz"], p["id_hi_hz"]))
    amp = p["id_amp_ma"]
    if p["id_signal"] == 0:
        # a bit at most 1/(2.25·hi) long, a period at least 1/lo (the band in 0.1 Hz)
        hold = max(1, int(np.floor(40 / (9 * hi * period_s) + 1e-9)))
        bits = next((b for b in TAPS if (2 ** b - 1) * hold * period_s >= 10 / lo - 1e-12), max(TAPS))
        seq = signal.max_len_seq(bits, taps=list(TAPS[bits]), length=n // hold + 1)[0]
        swing = np.where(np.repeat(seq, hold)[:n] == 1, amp, -amp)
    else:
        k = np.arange(TONES)
        f = np.floor(100 * (lo / 10) ** ((TONES - 1 - k) / (TONES - 1))
                     * (hi / 10) ** (k / (TONES - 1)) + 1e-6) / 100
        phase = -np.pi * (k + 1) * k / TONES
        t = np.arange(n)[:, None] * period_s
        swing = np.clip(amp // 3 * np.sin(2 * np.pi * f * t + phase).sum(axis=1), -amp, amp)
    length = p["id_length_s"] / period_s if p["id_length_s"] else n
    return np.where(np.arange(n) < length, np.clip(p["id_mean_ma"] + swing, 0, 2000),
                    p["id_mean_ma"])


def shaped(s, p):
    """The biquad cascade in float (scipy's sosfilt) with the parameters' coefficients."""
    sos = [[p[f"sh{k}_{c}"] / 2 ** 14 for c in ("b0", "b1", "b2")] + [1.0] +
           [p[f"sh{k}_{c}"] / 2 ** 14 for c in ("a1", "a2")] for k in (1, 2, 3)]
    y = signal.sosfilt(sos, s["a_saddle"] / 8)
    return np.clip(p["sh_bias_ma"] - p["sh_gain"] * y / 1250, p["soft_ma"], p["firm_ma"])


LAWS = {"passive-soft": passive("soft_ma"), "passive-medium": passive("medium_ma"),
        "passive-firm": passive("firm_ma"), "onoff": onoff, "skyhook": skyhook,
        "skyhook-cont": skyhook_cont, "groundhook": groundhook, "hybrid": hybrid,
        "preview": preview, "antibob": antibob, "clipped-optimal": clipped_optimal,
        "identify": identify, "shaped": shaped, "observer": observer,
        "whole-bike": whole_bike}
