"""The bench's report: report.md opens with one picture — scenario × strategy, the Wk RMS
change against the scenario's best passive setting as a diverging heatmap, the rides that
bottomed out marked — then the indices of every pair and one PNG per scenario (saddle
acceleration and rear travel over time, the Wk-weighted acceleration PSD, damper force
against stroke velocity): the best passive setting and the best semi-active strategy drawn
strongly, the others faint behind them. Beside each PNG, ``review-SCENARIO.html``: the
scenario's rides on the review page ``mrs logs review`` draws (``tools.review.page``), a
strategy a ride, the best passive and best semi-active ones drawn when it opens."""
import matplotlib
import numpy as np
from matplotlib.colors import TwoSlopeNorm
from scipy import signal

from tools import figures
from tools.review import page as review_page

from tools.bench import metrics
from tools.bench.suite import PASSIVE, best, verdict

OVERVIEW = "overview.png"
SPAN_MIN, SPAN_MAX = 5.0, 30.0          # % of the heatmap's colour scale

COLUMNS = (("wk_rms_saddle_ms2", "Wk RMS m/s²", "{:.3f}"), ("vdv_saddle", "VDV m/s^1.75", "{:.2f}"),
           ("peak_saddle_ms2", "peak m/s²", "{:.1f}"), ("crest_factor", "crest", "{:.1f}"),
           ("front_travel_max_m", "front max mm", "{:.1f}"), ("rear_travel_max_m", "rear max mm", "{:.1f}"),
           ("rear_travel_rms_m", "rear RMS mm", "{:.1f}"), ("bottom_outs", "bottom-outs", "{:d}"),
           ("bottom_out_s", "in stop s", "{:.3f}"), ("contact_loss_s", "air s", "{:.3f}"),
           ("tyre_load_rms_n", "tyre RMS N", "{:.0f}"), ("bob_energy_j", "bob J", "{:.2f}"),
           ("coil_energy_j", "coil J", "{:.2f}"))
MM = {"front_travel_max_m", "rear_travel_max_m", "rear_travel_rms_m"}


def write(results, out, seed, bike="g-zero", board="rev1"):
    lines = ["# MTB MRS bench report", "",
             f"Firmware in the loop on the emulated board (seed {seed}, bike {bike}, board {board}), "
             "indices after the "
             "first 0.5 s. Wk: ISO 2631-1 weighting of the saddle's vertical acceleration.", ""]
    grid = changes(results)
    if grid is not None:
        overview(*grid, out / OVERVIEW)
        lines += [f"![Wk RMS against the best passive setting]({OVERVIEW})", "",
                  "Each cell: the Wk RMS change against the scenario's best passive setting "
                  "(blue is better); ▲ n: the ride bottomed out n times.", ""]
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
        page = f"review-{name}.html"
        review_page.write(review(rows), out / page)
        lines += ["", f"![{name}]({png})", "", f"Every strategy's ride, to zoom and compare: [{page}]({page})", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


def changes(results):
    """(scenarios, strategies, change, bottom-outs): the Wk RMS of every pair relative to
    its scenario's best passive setting (−0.1: 10 % lower), NaN where a pair was not
    ridden; None when no scenario had a passive setting ridden to compare with."""
    names = list(dict.fromkeys(r.scenario for r in results))
    strategies = list(dict.fromkeys(r.strategy for r in results))
    change = np.full((len(names), len(strategies)), np.nan)
    bottoms = np.zeros(change.shape, dtype=int)
    for i, name in enumerate(names):
        rows = [r for r in results if r.scenario == name]
        base = best(rows, passive=True)
        if base is None:
            continue
        for r in rows:
            j = strategies.index(r.strategy)
            change[i, j] = r.metrics["wk_rms_saddle_ms2"] / base.metrics["wk_rms_saddle_ms2"] - 1
            bottoms[i, j] = r.metrics["bottom_outs"]
    return None if np.isnan(change).all() else (names, strategies, change, bottoms)


def overview(names, strategies, change, bottoms, path):
    # passive-firm can be +200 % on a rough road; the scale is for the strategies' few
    # per cent, the colours saturate beyond ±SPAN_MAX and the cells still say the number
    span = min(max(float(np.nanmax(np.abs(change))) * 100, SPAN_MIN), SPAN_MAX)
    fig, ax = figures.subplots(figsize=(1.0 + 0.8 * len(strategies), 1.4 + 0.42 * len(names)),
                               constrained_layout=True)
    image = ax.imshow(change * 100, cmap="RdBu_r", norm=TwoSlopeNorm(0.0, -span, span), aspect="auto")
    for (i, j), c in np.ndenumerate(change):
        if np.isnan(c):
            continue
        mark = f"\n▲ {bottoms[i, j]}" if bottoms[i, j] else ""
        text = "best\npassive" if c == 0 and strategies[j] in PASSIVE else f"{c * 100:+.1f}"
        ax.text(j, i, text + mark, ha="center", va="center", fontsize=7,
                color="white" if abs(c * 100) > 0.6 * span else "black")
    ax.set_xticks(range(len(strategies)), strategies, rotation=40, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    fig.colorbar(image, ax=ax, label="Wk RMS change (%)", extend="both")
    ax.set_title("Wk RMS change against the best passive setting (▲ n: bottom-outs)", fontsize=9)
    figures.save(fig, path, dpi=90)


def review(rows):
    """A scenario's rides as a review page: a strategy a ride."""
    strong = emphasis(rows)
    series = {"saddle acceleration": ("m/s²", lambda r: r.acc),
              "rear wheel travel": ("mm", lambda r: r.travel * 1000),
              "shock compression rate": ("m/s", lambda r: r.stroke_vel),
              "damper force": ("N (eq 9: + extends)", lambda r: r.force)}
    plots = [review_page.Plot(name, "t (s)", unit, [(i, r.t, get(r)) for i, r in enumerate(rows)])
             for name, (unit, get) in series.items()]
    hist, vel, psd = [], [], []
    for i, r in enumerate(rows):
        counts, edges = np.histogram(r.travel * 1000, bins=20)
        hist.append((i, (edges[:-1] + edges[1:]) / 2, counts / len(r.travel) * 100))
        counts, edges = np.histogram(np.clip(r.stroke_vel, -2, 2), bins=np.linspace(-2, 2, 41))
        vel.append((i, (edges[:-1] + edges[1:]) / 2, counts / len(r.stroke_vel) * 100))
        fs = 1.0 / (r.t[1] - r.t[0])
        f, pxx = signal.welch(metrics.wk_filter(r.acc, fs), fs=fs, nperseg=min(len(r.acc), 2048))
        psd.append((i, f[1:], pxx[1:]))
    info = [{key: fmt.format(r.metrics[key] * 1000 if key in MM else r.metrics[key]) for key, label, fmt in COLUMNS
             if key in ("wk_rms_saddle_ms2", "vdv_saddle", "rear_travel_max_m", "bottom_outs", "coil_energy_j")}
            for r in rows]
    labels = {key: label for key, label, _ in COLUMNS}
    return review_page.Review(
        title=f"Bench: {rows[0].scenario}",
        rides=[{"label": r.strategy, "info": {labels[k]: v for k, v in row.items()}} for r, row in zip(rows, info)],
        series=plots,
        histograms=[review_page.Plot("rear wheel travel", "mm", "time (%)", hist),
                    review_page.Plot("shock compression rate", "m/s", "time (%)", vel)],
        spectra=[review_page.Plot("Wk-weighted saddle acceleration PSD", "f (Hz)", "(m/s²)²/Hz", psd)],
        diff={"strategy": [r.strategy for r in rows]},
        selected=tuple(i for i, r in enumerate(rows) if strong[r.strategy]) or (0,))


def emphasis(rows):
    """strategy → True for the best passive setting and the best semi-active strategy,
    the two lines a reader compares; False for the rest, drawn faint."""
    strong = {r.strategy for r in (best(rows, passive=True), best(rows, passive=False)) if r}
    return {r.strategy: r.strategy in strong for r in rows}


def plt_colour(i):
    """A colour of its own for each of up to 20 strategies, in the order they were ridden:
    the ten of tab10, then their lighter shades."""
    return f"C{i}" if i < 10 else matplotlib.colormaps["tab20"]((2 * i - 19) % 20)


def plot(rows, path):
    fig, ax = figures.subplots(2, 2, figsize=(13, 8), constrained_layout=True)
    top = 0.0
    strong = emphasis(rows)
    colour = {r.strategy: plt_colour(i) for i, r in enumerate(rows)}
    for r in sorted(rows, key=lambda r: strong[r.strategy]):       # the strong ones on top
        fs = 1.0 / (r.t[1] - r.t[0])
        look = dict(lw=1.1, alpha=1.0) if strong[r.strategy] else dict(lw=0.5, alpha=0.25)
        look["color"] = colour[r.strategy]
        ax[0, 0].plot(r.t, r.acc, label=r.strategy, **look)
        ax[0, 1].plot(r.t, r.travel * 1000, label=r.strategy, **look)
        aw = metrics.wk_filter(r.acc, fs)
        f, pxx = signal.welch(aw, fs=fs, nperseg=min(len(aw), 2048))
        ax[1, 0].loglog(f[1:], pxx[1:], label=r.strategy, **look)
        top = max(top, pxx.max())
        ax[1, 1].plot(r.stroke_vel, r.force, ".", ms=1.5 if strong[r.strategy] else 0.8,
                      alpha=look["alpha"], color=look["color"], label=r.strategy)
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
