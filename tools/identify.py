"""``mrs identify grey``: the bike and damper model's chosen parameters fitted to ride logs
(seed §4.4.1; the method is ``tools.grey_box``).

    mrs identify grey RIDE.bin [RIDE.bin ...] --free NAME,NAME... [--bike FILE.toml]
                      [--bound NAME=LO:HI ...] [--holdout RIDE.bin] --out FILE.toml

The rides are ``ride-NNNN.bin`` files (``mrs logs download``), best logged at the tick
rate (``log_hz`` 1000) with the ``identify`` strategy exciting the coil, on a road smooth
enough that the ±2 g axle sensors rarely clip. ``--free`` names parameters of the bike
file (``mass.sprung_kg``) or of its damper's (``model.alpha_a``); ``--bound`` overrides
the default bounds (half to twice the start). The last ride is held out to score the
fit (VAF of the saddle's acceleration) when there are two or more and no ``--holdout``.

Writes FILE.toml (the bike file with the fitted values, each ``source = "identified
from …"``) and, when a damper parameter was free, FILE-damper.toml beside it (the bike
names it); FILE.md (each parameter with its 95 % interval, the fit's VAF, what was left
out) and FILE.png (measured against simulated saddle acceleration on the held-out ride).
"""
import sys
from pathlib import Path

import numpy as np

from emulator.plant.params import DAMPER_SCHEMA, bike_damper, load_bike
from tools import bikes, figures, grey_box, param_files, ridefile
from tools.errors import UserError


def register(sub):
    p = sub.add_parser("identify", help="identify the bike's model from ride logs",
                       description="Identify the bike and damper model from ride logs.")
    how = p.add_subparsers(dest="method", required=True, metavar="METHOD")
    g = how.add_parser("grey", help="fit chosen parameters of the model (seed §4.4.1)",
                       description=__doc__.splitlines()[0])
    g.add_argument("rides", nargs="+", metavar="RIDE.bin")
    g.add_argument("--free", required=True, metavar="NAME,NAME...",
                   help="the parameters to fit, as section.key of the bike or damper file")
    bikes.add_argument(g)
    g.add_argument("--bound", action="append", default=[], metavar="NAME=LO:HI",
                   help="bounds of a free parameter (default: half to twice its start)")
    g.add_argument("--holdout", metavar="RIDE.bin", help="the ride that scores the fit")
    g.add_argument("--out", required=True, metavar="FILE.toml", help="the identified bike file")
    g.set_defaults(run=grey)


def parse_bounds(texts):
    out = {}
    for text in texts:
        name, sep, span = text.partition("=")
        lo, colon, hi = span.partition(":")
        try:
            if not sep or not colon:
                raise ValueError
            out[name.strip()] = (float(lo), float(hi))
        except ValueError:
            raise UserError(f"--bound {text}: not NAME=LO:HI") from None
    return out


def grey(args):
    out = Path(args.out)
    if out.suffix != ".toml":
        raise UserError(f"--out {out}: a parameter file is a .toml")
    free = [n.strip() for n in args.free.split(",") if n.strip()]
    bike = load_bike(args.bike)
    model = grey_box.Model(bike, bike_damper(bike), free)
    bounds = parse_bounds(args.bound)
    for name in bounds:
        if name not in free:
            raise UserError(f"--bound {name}: not one of the --free parameters")
    fitted = [ridefile.load(p) for p in args.rides]
    held = ridefile.load(args.holdout) if args.holdout else None
    names = [Path(p).name for p in args.rides]
    if held is None and len(fitted) > 1:
        held, fitted = fitted[-1], fitted[:-1]
        held_name, names = names[-1], names[:-1]
    else:
        held_name = Path(args.holdout).name if args.holdout else None
    data = grey_box.data_of(fitted)
    fit = grey_box.fit(model, data, bounds)
    check = grey_box.data_of([held]) if held is not None else None
    row = np.array([model.row(fit.value)])
    vaf_held = float(grey_box.vaf(row, check)[0]) if check is not None else None
    source = f"identified from {', '.join(names)} (mrs identify grey)"
    written = write_files(out, bike, model, fit, source)
    report(out, fit, data, names, held_name, vaf_held, check, row)
    for name, v, c in zip(fit.names, fit.value, fit.ci95):
        print(f"{name:<28} {v:>12.6g} ± {c:.3g} (95 %)")
    for name in grey_box.at_bounds(fit):
        print(f"mrs identify: warning: {name} ended on a bound: the optimum lies beyond it, or "
              "the data cannot tell it from another free parameter", file=sys.stderr)
    held_text = f", held-out {held_name}: VAF {vaf_held:.1f} %" if vaf_held is not None else ""
    print(f"fit: VAF {fit.vaf_fit:.1f} % on {data.scored} samples ({data.left_out} of "
          f"{data.records} left out, {data.saturated} with a sensor beyond ±{grey_box.SAT_G:g} g)"
          f"{held_text}")
    print(f"written {', '.join(str(p) for p in written)}, {out.with_suffix('.md')}, {out.with_suffix('.png')}")
    return 0


def write_files(out, bike, model, fit, source):
    values = {n: (float(v), f"{source}, ±{c:.3g} (95 %)") for n, v, c in zip(fit.names, fit.value, fit.ci95)}
    damper_values = {n: v for n, v in values.items() if n in DAMPER_SCHEMA}
    bike_values = {n: v for n, v in values.items() if n not in DAMPER_SCHEMA}
    written = []
    strings = {}
    damper_path = model.damper.path
    if damper_values:
        damper_path = out.with_name(out.stem + "-damper.toml")
        written.append(param_files.write(model.damper.path, damper_path, damper_values))
    if damper_values or Path(bike.text["rear.damper"]).suffix == ".toml":
        strings["rear.damper"] = str(damper_path.resolve().relative_to(out.parent.resolve())
                                     if damper_path.resolve().is_relative_to(out.parent.resolve())
                                     else damper_path.resolve())
    written.insert(0, param_files.write(bike.path, out, bike_values, strings))
    return written


def report(out, fit, data, names, held_name, vaf_held, check, row):
    lines = ["# Grey-box identification", "",
             f"Rides fitted: {', '.join(names)}; held out: {held_name or 'none'}.", "",
             f"Samples scored: {data.scored} of {data.records} ({data.saturated} records with a sensor "
             f"beyond ±{grey_box.SAT_G:g} g, left out with {grey_box.SETTLE_S:g} s after each); "
             f"log rate {data.rate_hz:.1f} Hz; {fit.evaluations} model evaluations.", "",
             "| parameter | start | identified | 95 % interval | bounds |", "|---|---:|---:|---:|---:|"]
    for n, s, v, c, lo, hi in zip(fit.names, fit.start, fit.value, fit.ci95, fit.lower, fit.upper):
        lines.append(f"| {n} | {s:.6g} | {v:.6g} | ±{c:.3g} ({c / abs(v):.1%}) | {lo:.6g} .. {hi:.6g} |")
    for name in grey_box.at_bounds(fit):
        lines.append(f"\n**{name} ended on a bound**: the optimum lies beyond it, or the data "
                     "cannot tell it from another free parameter.")
    lines += ["", f"VAF of the saddle's acceleration (low-passed at {grey_box.SCORE_HZ:g} Hz): "
              f"{fit.vaf_fit:.2f} % on the fitted rides"
              + (f", {vaf_held:.2f} % on the held-out ride." if vaf_held is not None else "."), "",
              "The intervals come from the Jacobian at the solution; the residuals are not white, "
              "so they are lower bounds.", "", f"![measured and simulated]({out.with_suffix('.png').name})", ""]
    try:
        out.with_suffix(".md").write_text("\n".join(lines))
    except OSError as e:
        raise UserError(f"{out.with_suffix('.md')}: cannot write ({e.strerror})") from None
    plot(out.with_suffix(".png"), check or data, row, "held-out ride" if check else "fitted rides")


def plot(path, data, row, label):
    seg = max(data.segments, key=lambda s: s.scored.sum())
    sim = grey_box.simulate(row, grey_box.Data(data.rate_hz, [seg], len(seg.saddle), 0))[0][0, :, 0]
    t = seg.t0 + np.arange(1, len(seg.saddle)) / data.rate_hz
    n = min(len(t), int(4 * data.rate_hz))
    start = int(np.argmax(seg.scored))
    window = slice(start, start + n)
    fig, ax = figures.subplots(figsize=(9, 3.5))
    ax.plot(t[window], seg.saddle[1:][window], lw=1.2, label="measured")
    ax.plot(t[window], sim[window], lw=1.0, label="model")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"saddle acceleration (m/s², ≤ {grey_box.SCORE_HZ:g} Hz)")
    ax.set_title(f"Grey-box fit: {label}")
    ax.legend()
    fig.tight_layout()
    figures.save(fig, path)
