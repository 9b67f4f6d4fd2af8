"""The bench's report: report.md with the indices of every pair and one PNG per scenario
(saddle acceleration and rear travel over time, the Wk-weighted acceleration PSD, damper
force against stroke velocity), strategies overlaid."""
from scipy import signal

from tools import figures, metrics
from tools.suite import verdict

COLUMNS = (("wk_rms_saddle_ms2", "Wk RMS m/s²", "{:.3f}"), ("vdv_saddle", "VDV m/s^1.75", "{:.2f}"),
           ("peak_saddle_ms2", "peak m/s²", "{:.1f}"), ("crest_factor", "crest", "{:.1f}"),
           ("front_travel_max_m", "front max mm", "{:.1f}"), ("rear_travel_max_m", "rear max mm", "{:.1f}"),
           ("rear_travel_rms_m", "rear RMS mm", "{:.1f}"), ("bottom_outs", "bottom-outs", "{:d}"),
           ("bottom_out_s", "in stop s", "{:.3f}"), ("contact_loss_s", "air s", "{:.3f}"),
           ("tyre_load_rms_n", "tyre RMS N", "{:.0f}"), ("bob_energy_j", "bob J", "{:.2f}"),
           ("coil_energy_j", "coil J", "{:.2f}"))
MM = {"front_travel_max_m", "rear_travel_max_m", "rear_travel_rms_m"}


def write(results, out, seed):
    lines = ["# MTB MRS bench report", "",
             f"Firmware in the loop on the emulated board (seed {seed}), indices after the "
             "first 0.5 s. Wk: ISO 2631-1 weighting of the saddle's vertical acceleration.", ""]
    for name in dict.fromkeys(r.scenario for r in results):
        rows = [r for r in results if r.scenario == name]
        png = f"{name}.png"
        plot(rows, out / png)
        lines += [f"## {name}", "", verdict(rows), "",
                  "| strategy | " + " | ".join(c[1] for c in COLUMNS) + " |",
                  "|---|" + "---:|" * len(COLUMNS)]
        for r in rows:
            cells = [fmt.format(r.metrics[k] * 1000 if k in MM else r.metrics[k]) for k, _, fmt in COLUMNS]
            lines.append(f"| {r.strategy} | " + " | ".join(cells) + " |")
        lines += ["", f"![{name}]({png})", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


def plot(rows, path):
    fig, ax = figures.subplots(2, 2, figsize=(13, 8), constrained_layout=True)
    top = 0.0
    for r in rows:
        fs = 1.0 / (r.t[1] - r.t[0])
        ax[0, 0].plot(r.t, r.acc, lw=0.7, label=r.strategy)
        ax[0, 1].plot(r.t, r.travel * 1000, lw=0.7, label=r.strategy)
        aw = metrics.wk_filter(r.acc, fs)
        f, pxx = signal.welch(aw, fs=fs, nperseg=min(len(aw), 2048))
        ax[1, 0].loglog(f[1:], pxx[1:], lw=0.8, label=r.strategy)
        top = max(top, pxx.max())
        ax[1, 1].plot(r.stroke_vel, r.force, ".", ms=1, label=r.strategy)
    ax[0, 0].set(xlabel="t (s)", ylabel="saddle acceleration (m/s²)", title="saddle")
    ax[0, 1].set(xlabel="t (s)", ylabel="rear wheel travel (mm)", title="rear travel")
    ax[1, 0].set(xlabel="f (Hz)", ylabel="PSD ((m/s²)²/Hz)", title="Wk-weighted saddle acceleration",
                 xlim=(0.5, 100), ylim=(top * 1e-5, top * 3))
    ax[1, 1].set(xlabel="shock compression rate (m/s)", ylabel="damper force f (N, eq 9: + extends)",
                 title="damper force – velocity")
    for a in ax.flat:
        a.grid(True, alpha=0.3)
    ax[0, 1].legend(fontsize=7, ncol=2)
    fig.suptitle(rows[0].scenario)
    figures.save(fig, path, dpi=90)
