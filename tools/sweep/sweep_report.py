"""A sweep's report (``DIR/report.md``): per strategy and scenario, the chosen index
against each swept parameter — mean and spread (standard deviation) over the board seeds,
the other parameters held at the best setting's values, one PNG per parameter — and the
best setting with its margin over the runner-up (in the index's units and in units of
the best setting's spread: a margin under one spread is within the boards' scatter).
Every index is one to lower: the best setting has the least mean.
"""
from collections import defaultdict
from pathlib import Path

import numpy as np

from tools.bench import scenarios


def _settings(rows, names):
    """{setting (values of ``names``): [rows over seeds]}."""
    out = defaultdict(list)
    for r in rows:
        out[tuple(r[n] for n in names)].append(r)
    return out


def best_settings(rows, names, index):
    """Per (strategy, scenario): (best setting, its mean, its spread, runner-up mean or None)."""
    out = {}
    for group in dict.fromkeys((r["strategy"], r["scenario"]) for r in rows):
        mine = [r for r in rows if (r["strategy"], r["scenario"]) == group]
        stats = sorted((float(np.mean([r[index] for r in rs])), float(np.std([r[index] for r in rs])), s)
                       for s, rs in _settings(mine, names).items())
        mean, spread, setting = stats[0]
        out[group] = (setting, mean, spread, stats[1][0] if len(stats) > 1 else None)
    return out


def _plot(path, rows, names, k, best, index, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    others = [i for i in range(len(names)) if i != k]
    at_best = [r for r in rows if all(r[names[i]] == best[i] for i in others)]
    by_x = _settings(at_best, [names[k]])
    xs = sorted(x for (x,) in by_x)
    means = [np.mean([r[index] for r in by_x[(x,)]]) for x in xs]
    spreads = [np.std([r[index] for r in by_x[(x,)]]) for x in xs]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.errorbar(xs, means, yerr=spreads, marker="o", capsize=3)
    ax.axvline(best[k], color="0.6", lw=0.8, ls="--")
    ax.set_xlabel(names[k])
    ax.set_ylabel(f"{index} (mean ± sd over seeds)")
    held = ", ".join(f"{names[i]}={best[i]:g}" for i in others)
    ax.set_title(title + (f"\n{held}" if held else ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write(folder, rows, names, index, summary):
    """report.md and its PNGs in ``folder``; returns the report's path."""
    folder = Path(folder)
    lines = ["# Sweep", "", summary, ""]
    if not rows:
        lines.append("No ride finished.")
    for (strategy, scenario), (setting, mean, spread, runner) in best_settings(rows, names, index).items():
        mine = [r for r in rows if (r["strategy"], r["scenario"]) == (strategy, scenario)]
        seeds = sorted({r["seed"] for r in mine})
        lines += [f"## {scenario}, {strategy}", "",
                  f"{len(mine)} rides, board seeds {seeds[0]}–{seeds[-1]}." if len(seeds) > 1
                  else f"{len(mine)} rides, board seed {seeds[0]}.", ""]
        if names:
            best = ", ".join(f"`{n}` = {v:g}" for n, v in zip(names, setting))
            lines.append(f"Best: {best} — {index} {mean:.4g} ± {spread:.2g}.")
        else:
            lines.append(f"{index} {mean:.4g} ± {spread:.2g}.")
        if runner is not None:
            margin = runner - mean
            scatter = f", {margin / spread:.1f} of its spread" if spread > 0 else ""
            lines.append(f"Margin over the runner-up: {margin:.3g}{scatter}.")
        lines.append("")
        for k, name in enumerate(names):
            png = f"{scenarios.short(scenario)}-{strategy}-{name}.png"
            _plot(folder / png, mine, names, k, setting, index, f"{scenario}, {strategy}")
            lines += [f"![{index} against {name}]({png})", ""]
    path = folder / "report.md"
    path.write_text("\n".join(lines))
    return path
