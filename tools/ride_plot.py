"""``mrs logs plot``: a logged ride on one PNG — the vertical and the longitudinal
accelerations (g) over time, the coil current with the strategy beside it, and the
power spectral densities (Welch) of the saddle's and the axles' vertical accelerations,
where the wheel hop and the frame's modes show."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from scipy import signal  # noqa: E402

import hal  # noqa: E402
from tools.errors import UserError  # noqa: E402

G = 9.80665


def write(rf, path):
    t, g = rf.t, rf.g
    fig, ax = plt.subplots(4, 1, figsize=(11, 12), constrained_layout=True)
    for ch in range(0, 8, 2):
        ax[0].plot(t, g[:, ch], lw=0.6, label=hal.CHANNEL_NAMES[ch])
    ax[0].set(ylabel="vertical (g)", title=f"ride {rf.ride}: {rf.duration_s:.1f} s at {rf.rate_hz} Hz")
    for ch in range(1, 8, 2):
        ax[1].plot(t, g[:, ch], lw=0.6, label=hal.CHANNEL_NAMES[ch])
    ax[1].set(ylabel="longitudinal (g)")
    ax[2].plot(t, rf.ma, lw=0.6, color="tab:red")
    ax[2].set(ylabel="coil current (mA)", xlabel="t (s)")
    strat = ax[2].twinx()
    strat.step(t, rf.strategy, where="post", lw=0.8, color="tab:gray")
    strat.set_ylabel("strategy (index)")
    fs = rf.rate_hz
    nper = min(len(t), max(16, int(4 * fs)))
    for ch in (hal.CH_SADDLE_Z, hal.CH_FRONT_Z, hal.CH_REAR_Z):
        f, p = signal.welch((g[:, ch] - g[:, ch].mean()) * G, fs=fs, nperseg=nper)
        ax[3].loglog(f[1:], p[1:], lw=0.8, label=hal.CHANNEL_NAMES[ch])
    ax[3].set(xlabel="frequency (Hz)", ylabel="PSD ((m/s²)²/Hz)")
    for a in (ax[0], ax[1], ax[3]):
        a.legend(loc="upper right", fontsize=8)
        a.grid(alpha=0.3)
    try:
        fig.savefig(path, dpi=110)
    except OSError as e:
        raise UserError(f"{path}: cannot write ({e.strerror})") from None
    finally:
        plt.close(fig)
    return path
