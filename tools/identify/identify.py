"""``mrs identify``: models from ride logs.

``grey``: the bike and damper model's chosen parameters fitted to ride logs (seed
§4.4.1; the method is ``tools.identify.grey_box``).

    mrs identify grey RIDE.bin [RIDE.bin ...] --free NAME,NAME... [--bike FILE.toml]
                      [--bound NAME=LO:HI ...] [--holdout RIDE.bin] --out FILE.toml

The rides are ``ride-NNNN.bin`` files (``mrs logs download``), best logged at the tick
rate (``log_hz`` 1000) with the ``identify`` strategy exciting the coil, on a road smooth
enough that the ±2 g axle sensors rarely clip. ``--free`` names parameters of the bike
file (``mass.sprung_kg``) or of its damper's (``model.alpha_a``); ``--bound`` gives a
parameter's bounds, else its file's ``min`` and ``max``, else half to twice the start. The last ride is held out to score the
fit (VAF of the saddle's acceleration) when there are two or more and no ``--holdout``.

Writes FILE.toml (the bike file with the fitted values, each ``source = "identified
from …"``) and, when a damper parameter was free, FILE-damper.toml beside it (the bike
names it); FILE.md (each parameter with its 95 % interval, the fit's VAF, what was left
out) and FILE.png (measured against simulated saddle acceleration on the held-out ride).

``frf``: the black-box experiment of seed §4.3 (``tools.identify.frf``):

    mrs identify frf RIDE.bin [RIDE.bin ...] [--band F1-F2] [--order NB/NA]
                     [--resolution HZ] --out K.json

the frequency response from the coil command (the logged current, A) to the saddle's
acceleration (m/s²), H1 with its coherence, and a rational K(s) fitted over the band
(default 0.5-30 Hz, the identify strategy's), orders NB/NA (default 2/4). K.json holds
K(s) and the estimate line by line; K.png is the Bode plot with the coherence beneath.
"""
import json
import os
import sys
from pathlib import Path

import numpy as np

import hal
from emulator.plant.params import DAMPER_SCHEMA, bike_damper, load_bike
from tools import bikes, boards, figures
from tools.field import param_files
from tools.identify import frf, grey_box
from tools.logs import ridefile
from tools.helptext import about
from tools.errors import UserError


def register(sub):
    p = sub.add_parser("identify", help="identify the bike's model from ride logs",
                       description="Identify the bike and damper model from ride logs.")
    how = p.add_subparsers(dest="method", required=True, metavar="METHOD")
    g = how.add_parser("grey", help="fit chosen parameters of the model (seed §4.4.1)",
                       description=about(__doc__))
    g.add_argument("rides", nargs="+", metavar="RIDE.bin")
    g.add_argument("--free", required=True, metavar="NAME,NAME...",
                   help="the parameters to fit, as section.key of the bike or damper file")
    bikes.add_argument(g)
    g.add_argument("--bound", action="append", default=[], metavar="NAME=LO:HI",
                   help="bounds of a free parameter (default: the file's min/max, else half to twice its start)")
    g.add_argument("--holdout", metavar="RIDE.bin", help="the ride that scores the fit")
    g.add_argument("--out", required=True, metavar="FILE.toml", help="the identified bike file")
    add_board(g)
    g.set_defaults(run=grey)
    f = how.add_parser("frf", help="frequency response command → saddle and a fitted K(s) (seed §4.3)",
                       description="Frequency response from the coil command to the saddle's "
                                   "acceleration, and a rational K(s) fitted to it.")
    f.add_argument("rides", nargs="+", metavar="RIDE.bin")
    f.add_argument("--band", default="0.5-30", metavar="F1-F2", help="Hz (default 0.5-30)")
    f.add_argument("--order", default="2/4", metavar="NB/NA", help="K(s)'s orders (default 2/4)")
    f.add_argument("--resolution", type=float, default=0.25, metavar="HZ",
                   help="spacing of the estimate's lines (default 0.25 Hz)")
    f.add_argument("--out", required=True, metavar="K.json")
    add_board(f)
    f.set_defaults(run=frf_command)


def add_board(p):
    p.add_argument("--board", choices=boards.NAMES, metavar="|".join(boards.NAMES),
                   help="the board revision the rides must come from (each log says its own: "
                        "without it, any; the rides must agree)")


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


def parse_band(text, option="--band"):
    lo, sep, hi = text.partition("-")
    try:
        band = (float(lo), float(hi))
    except ValueError:
        raise UserError(f"{option} {text}: not F1-F2 in Hz") from None
    if not sep or not 0 < band[0] < band[1]:
        raise UserError(f"{option} {text}: not F1-F2 in Hz with 0 < F1 < F2")
    return band


def frf_command(args):
    out = Path(args.out)
    if out.suffix != ".json":
        raise UserError(f"--out {out}: K(s) is written as .json")
    band = parse_band(args.band)
    nb, sep, na = args.order.partition("/")
    if not (sep and nb.isdigit() and na.isdigit() and 1 <= int(na) <= 8 and int(nb) <= int(na)):
        raise UserError(f"--order {args.order}: not NB/NA with 0 <= NB <= NA <= 8, NA >= 1")
    nb, na = int(nb), int(na)
    if not args.resolution > 0:
        raise UserError(f"--resolution {args.resolution}: must be positive")
    rides = [ridefile.load(p) for p in args.rides]
    grey_box.check(rides, [Path(p).name for p in args.rides], boards.NAMES.get(args.board), (hal.CH_SADDLE_Z,),
                   stroke=False)
    fs = ridefile.record_hz(rides)
    if band[1] >= fs / 2:
        raise UserError(f"--band {args.band}: beyond half the log rate ({fs / 2:.0f} Hz)")
    u = np.concatenate([rf.ma / 1000.0 for rf in rides])
    y = np.concatenate([(rf.g[:, hal.CH_SADDLE_Z] - 1.0) * grey_box.G for rf in rides])
    if len(u) < 4 * fs / args.resolution or np.std(u) == 0:
        raise UserError(f"{len(u)} records with {'no' if np.std(u) == 0 else 'some'} change of the "
                        f"coil current: an FRF at {args.resolution:g} Hz needs {int(4 * fs / args.resolution)} "
                        "records with the identify strategy exciting the coil")
    resp = frf.estimate(u, y, fs, args.resolution)
    try:
        k = frf.fit(resp, band, nb, na)
    except ValueError as e:
        raise UserError(str(e)) from None
    use = (resp.f >= band[0]) & (resp.f <= band[1])
    err = 20 * np.log10(np.abs(k(resp.f[use]) / resp.h[use]))
    coherent = use & (resp.coherence >= frf.MIN_COHERENCE)
    doc = {"kind": "frf", "input": "coil current command, A", "output": "saddle acceleration, m/s^2",
           "rides": [Path(p).name for p in args.rides], "rate_hz": fs, "band_hz": list(band),
           "num": list(map(float, k.num)), "den": list(map(float, k.den)),
           "fit_rms_db": float(np.sqrt(np.mean(err[resp.coherence[use] >= frf.MIN_COHERENCE] ** 2))),
           "lines": {"f_hz": resp.f[use].tolist(), "re": resp.h[use].real.tolist(),
                     "im": resp.h[use].imag.tolist(), "coherence": resp.coherence[use].tolist()}}
    try:
        out.write_text(json.dumps(doc, indent=1))
    except OSError as e:
        raise UserError(f"{out}: cannot write ({e.strerror})") from None
    bode(out.with_suffix(".png"), resp, k, band)
    print(f"K(s) order {nb}/{na} over {band[0]:g}-{band[1]:g} Hz: {coherent.sum()} of {use.sum()} lines "
          f"with coherence ≥ {frf.MIN_COHERENCE}, fit {doc['fit_rms_db']:.2f} dB rms; poles "
          + ", ".join(f"{abs(p) / (2 * np.pi):.2f} Hz" for p in np.roots(k.den)))
    print(f"written {out}, {out.with_suffix('.png')}")
    return 0


def bode(path, resp, k, band):
    use = (resp.f > 0) & (resp.f <= band[1] * 2)
    f = resp.f[use]
    fig, (mag, ph, coh) = figures.subplots(3, 1, figsize=(8, 8), sharex=True,
                                           gridspec_kw={"height_ratios": (3, 2, 1.3)})
    mag.semilogx(f, 20 * np.log10(np.abs(resp.h[use])), ".", ms=3, label="H1 estimate")
    mag.semilogx(f, 20 * np.log10(np.abs(k(f))), lw=1.5, label="K(s) fitted")
    mag.set_ylabel("|K| (dB re 1 m/s² per A)")
    mag.legend()
    ph.semilogx(f, np.degrees(np.angle(resp.h[use])), ".", ms=3)
    ph.semilogx(f, np.degrees(np.angle(k(f))), lw=1.5)
    ph.set_ylabel("phase (°)")
    coh.semilogx(f, resp.coherence[use], lw=1)
    coh.axhline(frf.MIN_COHERENCE, color="grey", lw=0.8, ls="--")
    coh.set_ylim(0, 1.05)
    coh.set_ylabel("coherence")
    coh.set_xlabel("frequency (Hz)")
    for ax in (mag, ph, coh):
        ax.axvspan(*band, color="0.93", zorder=0)
        ax.grid(True, which="both", lw=0.3)
    mag.set_title("Coil command → saddle acceleration")
    fig.tight_layout()
    figures.save(fig, path)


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
    grey_box.check(fitted + ([held] if held else []), names + ([Path(args.holdout).name] if held else []),
                   boards.NAMES.get(args.board))
    if held is None and len(fitted) > 1:
        held, fitted = fitted[-1], fitted[:-1]
        held_name, names = names[-1], names[:-1]
    else:
        held_name = Path(args.holdout).name if args.holdout else None
    data = grey_box.data_of(fitted)
    fit = grey_box.fit(model, data, bounds)
    check = grey_box.data_of([held]) if held is not None else None
    row = np.array([model.row(fit.value)])
    vaf_held = float(grey_box.vaf(row, check, [fit.gains])[0]) if check is not None else None
    source = f"identified from {', '.join(names)} (mrs identify grey)"
    written = write_files(out, bike, model, fit, source, bounds)
    report(out, fit, data, names, held_name, vaf_held, check, row)
    for name, v, c, pinned in zip(fit.names, fit.value, fit.ci95, fit.pinned):
        print(f"{name:<28} {v:>12.6g} ± {c:.3g} (95 %)" if pinned else
              f"{name:<28} {v:>12.6g} kept: the rides cannot pin it (± {c / abs(v):.0%} when free)")
    for name in grey_box.at_bounds(fit):
        print(f"mrs identify: warning: {name} ended on a bound: the optimum lies beyond it, or "
              "the data cannot tell it from another free parameter", file=sys.stderr)
    held_text = f", held-out {held_name}: VAF {vaf_held:.1f} %" if vaf_held is not None else ""
    print(f"fit: VAF {fit.vaf_fit:.1f} % on {data.scored} samples ({data.left_out} of "
          f"{data.records} left out, {data.saturated} with a sensor beyond its full scale)"
          f"{held_text}")
    print(f"written {', '.join(str(p) for p in written)}, {out.with_suffix('.md')}, {out.with_suffix('.png')}")
    return 0


def write_files(out, bike, model, fit, source, bounds):
    """The identified bike (and damper) files; a parameter the user bounded with --bound
    keeps those bounds as its min and max (else the file's own)."""
    values = {n: (float(v), f"{source}, ±{c:.3g} (95 %)")
              for n, v, c, pinned in zip(fit.names, fit.value, fit.ci95, fit.pinned) if pinned}
    damper_values = {n: v for n, v in values.items() if n in DAMPER_SCHEMA}
    bike_values = {n: v for n, v in values.items() if n not in DAMPER_SCHEMA}
    written = []
    strings = {}
    damper_path = model.damper.path
    if damper_values:
        damper_path = out.with_name(out.stem + "-damper.toml")
        written.append(param_files.write(model.damper.path, damper_path, damper_values, limits=bounds))
    if damper_values or Path(bike.text["rear.damper"]).suffix == ".toml":
        strings["rear.damper"] = os.path.relpath(damper_path.resolve(), out.parent.resolve())
    written.insert(0, param_files.write(bike.path, out, bike_values, strings, limits=bounds))
    return written


def report(out, fit, data, names, held_name, vaf_held, check, row):
    lines = ["# Grey-box identification", "",
             f"Rides fitted: {', '.join(names)}; held out: {held_name or 'none'}.", "",
             f"Samples scored: {data.scored} of {data.records} ({data.saturated} records with a sensor "
             f"beyond its full scale, left out with {grey_box.SETTLE_S:g} s after each); "
             f"log rate {data.rate_hz:.1f} Hz; {fit.evaluations} model evaluations.", "",
             "| parameter | start | identified | 95 % interval | of it, the model's (stroke check) | bounds |",
             "|---|---:|---:|---:|---:|---:|"]
    systematic = fit.systematic if fit.systematic is not None else [None] * len(fit.names)
    for n, s, v, c, lo, hi, pinned, m in zip(fit.names, fit.start, fit.value, fit.ci95, fit.lower, fit.upper,
                                             fit.pinned, systematic):
        got = f"{v:.6g}" if pinned else "not pinned: kept"
        model_part = f"±{m:.3g}" if m is not None and pinned else "—"
        lines.append(f"| {n} | {s:.6g} | {got} | ±{c:.3g} ({c / abs(v):.1%}) | {model_part} | {lo:.6g} .. {hi:.6g} |")
    g, span = fit.gains, grey_box.gain_spans(data.revision)
    lines += ["", f"Board revision {data.revision}. Sensor sensitivities against the saddle's, fitted "
              f"beside them (within the parts' tolerances, ±{span[0]:.0%}, ±{span[1]:.0%}, ±{span[2]:.0%}): "
              f"front axle {g[0]:.3f}, rear axle {g[1]:.3f}, bars {g[2]:.3f}."]
    for name in grey_box.at_bounds(fit):
        lines.append(f"\n**{name} ended on a bound**: the optimum lies beyond it, or the data "
                     "cannot tell it from another free parameter.")
    lines += ["", f"VAF of the saddle's acceleration (low-passed at {grey_box.SCORE_HZ:g} Hz): "
              f"{fit.vaf_fit:.2f} % on the fitted rides"
              + (f", {vaf_held:.2f} % on the held-out ride." if vaf_held is not None else "."), "",
              f"The intervals are cluster-robust: the Jacobian's sandwich over blocks of "
              f"{grey_box.BLOCK_S:g} s of residuals, which are not white. A parameter whose interval "
              f"is wider than {grey_box.IDENTIFIABLE:.0%} of its value is not "
              "pinned by these rides: it keeps its start value (its interval, free, is given) and the "
              "rest is fitted again without it, their intervals taking in its spread within its bounds. "
              "With a stroke sensor the fit is repeated without the stroke: how far the parameters move "
              "is the model's own error, added to each interval.", "", f"![measured and simulated]({out.with_suffix('.png').name})", ""]
    try:
        out.with_suffix(".md").write_text("\n".join(lines))
    except OSError as e:
        raise UserError(f"{out.with_suffix('.md')}: cannot write ({e.strerror})") from None
    plot(out.with_suffix(".png"), check or data, row, fit.gains, "held-out ride" if check else "fitted rides")


def plot(path, data, row, gains, label):
    seg = max(data.segments, key=lambda s: s.scored.sum())
    sim = grey_box.simulate(row, grey_box.Data(data.rate_hz, [seg], len(seg.saddle), 0), [gains])[0][0, :, 0]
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
