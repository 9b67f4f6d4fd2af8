"""``mrs logs plot``: a logged ride on one PNG — the frame's vertical accelerations
(saddle, bars), the axles' (where a ±2 g sensor saturates on hits), the longitudinal
ones, the coil current with the strategy beside it, and the power spectral densities
(Welch) of the saddle's and the axles' vertical accelerations, where the wheel hop and
the frame's modes show. A channel keeps its colour in every panel. A rev-2 board's log
adds a panel of the shock's stroke (mm from full extension), which its CH_STROKE carries
in place of the front longitudinal axis."""
from scipy import signal

import hal
from firmware.params import STRATEGIES
from tools import figures

G = 9.80665
COLOURS = dict(zip(hal.SITES, ("tab:orange", "tab:green", "tab:blue", "tab:red")))


def _colour(ch):
    return COLOURS[hal.SITES[ch // 2]]


def write(rf, path):
    t, g = rf.t, rf.g
    stroke = rf.stroke_mm
    longitudinal = [ch for ch in (hal.CH_FRONT_X, hal.CH_BARS_X, hal.CH_SADDLE_X, hal.CH_REAR_X)
                    if stroke is None or ch != hal.CH_STROKE]
    n = 5 if stroke is None else 6
    fig, ax = figures.subplots(n, 1, figsize=(11, 14 + 2.5 * (n - 5)), constrained_layout=True)
    names = hal.channel_names(rf.revision)
    panels = ((0, (hal.CH_SADDLE_Z, hal.CH_BARS_Z), "frame, vertical (g)"),
              (1, (hal.CH_FRONT_Z, hal.CH_REAR_Z), "axles, vertical (g)"),
              (2, longitudinal, "longitudinal (g)"))
    for row, channels, label in panels:
        for ch in channels:
            ax[row].plot(t, g[:, ch], lw=0.5, color=_colour(ch), label=names[ch])
        ax[row].set(ylabel=label)
    ax[0].set_title(f"ride {rf.ride}: {rf.duration_s:.1f} s at {rf.rate_hz} Hz")
    if stroke is not None:
        ax[3].plot(t, stroke, lw=0.6, color=_colour(hal.CH_REAR_Z))
        ax[3].set(ylabel="shock stroke (mm)")
        ax[3].grid(alpha=0.3)
    coil, psd = n - 2, n - 1
    ax[coil].plot(t, rf.ma, lw=0.6, color="tab:purple")
    ax[coil].set(ylabel="coil current (mA)")
    used = sorted(set(rf.strategy.tolist()))
    strat = ax[coil].twinx()
    strat.step(t, rf.strategy, where="post", lw=1.0, color="tab:gray")
    strat.set_yticks(used, [STRATEGIES[s] if s < len(STRATEGIES) else str(s) for s in used])
    strat.set_ylim(min(used) - 0.5, max(used) + 0.5)
    strat.set_ylabel("strategy", color="tab:gray")
    for a in ax[:psd]:
        a.set_xlim(t[0], t[-1])
    ax[coil].set_xlabel("t (s)")
    fs = rf.rate_hz
    nper = min(len(t), max(16, int(4 * fs)))
    for ch in (hal.CH_SADDLE_Z, hal.CH_FRONT_Z, hal.CH_REAR_Z):
        f, p = signal.welch((g[:, ch] - g[:, ch].mean()) * G, fs=fs, nperseg=nper)
        ax[psd].loglog(f[1:], p[1:], lw=0.8, color=_colour(ch), label=hal.CHANNEL_NAMES[ch])
    ax[psd].set(xlabel="frequency (Hz)", ylabel="PSD ((m/s²)²/Hz)")
    for a in (ax[0], ax[1], ax[2], ax[psd]):
        a.legend(loc="upper right", fontsize=8)
        a.grid(alpha=0.3)
    return figures.save(fig, path)
