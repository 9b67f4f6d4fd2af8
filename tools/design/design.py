"""``mrs design``: controllers designed on an identified model, as parameter files for
``mrs param import`` (or a board folder, or ``mrs deploy`` with them saved).

    mrs design shape K.json --band F1-F2[:W] [--band ...] [--peak DB] [--target DB]
                     [--sections N] [--bias MA] --out PARAMS.toml

(seed §4.3, eq 18; ``tools.design.shaping``): C(s) minimising the weighted worst |T| = |1/(1+K·C)|
over the bands, |T| ≤ --peak dB everywhere (default 6; Q14's rounding may add up to 0.5
dB, more is refused), and with --target every band's |T| at most that in Q14; realised as the ``shaped``
strategy's Q14 biquads at the tick rate and checked (stability of C(z) and of the loop,
|T| in float and Q14, int32 headroom in the firmware's checking mode). Also writes
PARAMS.md and PARAMS.png (|T| designed, discretised, quantised, with the bands).

    mrs design lqr FILE.toml [--effort MA] --out PARAMS.toml

(seed §4.2; ``tools.design.lqr``): the bike file's model linearised at rest, the LQR on the
Wk-weighted saddle acceleration, projected onto the four signals of the
``clipped-optimal`` strategy, its RMS demand on an ISO C road at 5 m/s ``--effort`` mA
(default 100: for g-zero, on the bench's six ISO C and D roads, 50 mA gave −3.9 %, 100 mA
−4.6 % and 200 mA +2.8 % mean Wk RMS against passive-soft).

    mrs design estimator FILE.toml [--seconds S] --out PARAMS.toml

(``tools.design.estimator_design``): the observer's estimator on board rev 2, its leverage from
the bike's linkage and its crossover ``est_blend`` where the firmware's own estimator,
replayed on emulated design rides, tracks the plant's strut rate best.
"""
import json
import sys
from pathlib import Path

import numpy as np

from firmware import fixed
from firmware.control import shaped
from firmware.params import BY_NAME
from tools import figures
from tools.design import shaping
from tools.helptext import about
from tools.errors import UserError
from tools.identify.identify import parse_band

TICK_HZ = 1e9 / 1_000_434          # Timer B's period at 1 kHz (the bench's board)


def register(sub):
    p = sub.add_parser("design", help="design a controller on an identified model",
                       description="Design a controller on an identified model.")
    how = p.add_subparsers(dest="method", required=True, metavar="METHOD")
    s = how.add_parser("shape", help="frequency-response shaping of T = 1/(1+KC) (seed §4.3)",
                       description=about(__doc__))
    s.add_argument("model", metavar="K.json", help="K(s) from mrs identify frf")
    s.add_argument("--band", action="append", required=True, metavar="F1-F2[:W]",
                   help="a band (Hz) where |T| is to be small, with a weight (default 1)")
    s.add_argument("--peak", type=float, default=6.0, metavar="DB", help="|T| bound everywhere (default 6 dB)")
    s.add_argument("--target", type=float, metavar="DB",
                   help="|T| wanted in every band: refuse a design that does not reach it in Q14")
    s.add_argument("--sections", type=int, default=2, metavar="N",
                   help=f"second-order sections of C (1 to {shaped.SECTIONS}, default 2)")
    s.add_argument("--bias", type=int, default=500, metavar="MA", help="sh_bias_ma (default 500)")
    s.add_argument("--out", required=True, metavar="PARAMS.toml")
    s.set_defaults(run=shape)
    q = on_a_bike(how, "lqr", "LQR on the model, as clipped-optimal gains (seed §4.2)",
                  "An LQR on the bike file's linearised model, realised as the clipped-optimal "
                  "strategy's gains.", lqr_command)
    q.add_argument("--effort", type=float, default=100.0, metavar="MA",
                   help="RMS current demand on the reference road (default 100 mA)")
    e = on_a_bike(how, "estimator", "the observer's estimator for a bike on a rev-2 board",
                  "The observer's estimator for a bike on board revision 2: its leverage from the "
                  "linkage, its crossover from emulated rides.", estimator_command)
    e.add_argument("--seconds", type=float, default=6.0, metavar="S",
                   help="each design ride's length (default 6 s; 2 to 60)")


def on_a_bike(how, name, help, description, run):
    """A design method on a bike file, writing a parameter file."""
    p = how.add_parser(name, help=help, description=description)
    p.add_argument("bike", metavar="FILE.toml", help="a bike file (mrs identify grey writes one) or a name")
    p.add_argument("--out", required=True, metavar="PARAMS.toml")
    p.set_defaults(run=run)
    return p


def params_out(args):
    """``--out`` as a parameter file's path, or a one-line error."""
    out = Path(args.out)
    if out.suffix != ".toml":
        raise UserError(f"--out {out}: a parameter file is a .toml")
    if not out.parent.is_dir():
        raise UserError(f"--out {out}: no folder {out.parent}")
    return out


def lqr_command(args):
    from emulator.plant.params import load_bike
    from tools.design import lqr
    out = params_out(args)
    if not 10 <= args.effort <= 1000:
        raise UserError(f"--effort {args.effort}: 10 to 1000 mA")
    bike = load_bike(args.bike)
    d = lqr.design(bike, args.effort)
    values = {"strategy": "clipped-optimal"}
    for name, raw in d.gains.items():
        exp = BY_NAME[name].scale_exp
        values[name] = round(raw * 10 ** exp, -exp) if exp else raw
    write_params(out, values, [f"mrs design lqr {args.bike}: the LQR on the Wk-weighted saddle acceleration "
                               f"as clipped-optimal gains", f"rho {d.rho:.3g}; demand {d.demand_rms_ma:.0f} mA "
                               f"RMS on ISO C at 5 m/s; the four signals carry {d.fit_r2:.0%} of it"])
    for name in d.clipped:
        print(f"mrs design: warning: {name} met its bound in the parameter table", file=sys.stderr)
    print(", ".join(f"{n} {v}" for n, v in values.items() if n != "strategy"))
    print(f"rho {d.rho:.3g}: demand {d.demand_rms_ma:.0f} mA RMS on ISO C at 5 m/s, {d.fit_r2:.0%} of it "
          f"carried by the four signals the board estimates")
    print(f"written {out}")
    return 0


def estimator_command(args):
    from tools.design import estimator_design
    out = params_out(args)
    if not 2 <= args.seconds <= 60:
        raise UserError(f"--seconds {args.seconds:g}: 2 to 60")
    d = estimator_design.design(args.bike, args.seconds)
    print("est_blend  crossover  " + "  ".join(f"{r} rate RMS (sd)" for r in estimator_design.ROADS))
    for b, rows in d.table.items():
        mark = "  <- least" if b == d.blend else ""
        print(f"{b:9d}  {d.crossover_hz[b]:6.1f} Hz  " +
              "  ".join(f"{rms:8.2f} mm/s ({sd:.1f})" for rms, sd, _ in rows) + mark)
    x_rms = ", ".join(f"{x:.2f}" for _, _, x in d.table[d.blend])
    values = {"leverage": d.leverage_milli / 1000, "est_blend": d.blend}
    write_params(out, values, [f"mrs design estimator {args.bike}: the observer's estimator on board rev 2",
                               f"crossover {d.crossover_hz[d.blend]:.1f} Hz; extension RMS {x_rms} mm on "
                               + ", ".join(estimator_design.ROADS)])
    print(f"leverage {d.leverage_milli / 1000:.3f}, est_blend {d.blend} ({d.crossover_hz[d.blend]:.1f} Hz); "
          f"extension RMS {x_rms} mm")
    print(f"written {out}")
    return 0


def load_k(path):
    try:
        doc = json.loads(Path(path).read_text())
        num, den = np.array(doc["num"], float), np.array(doc["den"], float)
    except OSError as e:
        raise UserError(f"{path}: cannot read ({e.strerror})") from None
    except (ValueError, KeyError, TypeError):
        raise UserError(f"{path}: not a K(s) from mrs identify frf (num, den)") from None
    if len(den) < 2 or not np.all(np.isfinite(num)) or not np.all(np.isfinite(den)) or len(num) > len(den):
        raise UserError(f"{path}: K(s) must be proper with finite coefficients")
    if np.any(np.roots(den).real >= 0):
        raise UserError(f"{path}: K(s) has poles in the right half plane")
    return num, den


def parse_bands(texts):
    bands = []
    for text in texts:
        span, colon, weight = text.partition(":")
        lo, hi = parse_band(span)
        try:
            w = float(weight) if colon else 1.0
        except ValueError:
            raise UserError(f"--band {text}: the weight after ':' is not a number") from None
        if not w > 0:
            raise UserError(f"--band {text}: the weight must be positive")
        bands.append((lo, hi, w))
    return bands


def write_params(path, values, header):
    lines = [f"# {h}" for h in header] + [""]
    for name, value in values.items():
        lines.append(f'{name} = "{value}"' if isinstance(value, str) else f"{name} = {value}")
    try:
        Path(path).write_text("\n".join(lines) + "\n")
    except OSError as e:
        raise UserError(f"{path}: cannot write ({e.strerror})") from None


def shape(args):
    out = params_out(args)
    if not 1 <= args.sections <= shaped.SECTIONS:
        raise UserError(f"--sections {args.sections}: 1 to {shaped.SECTIONS}")
    if not BY_NAME["sh_bias_ma"].allows(args.bias):
        raise UserError(f"--bias {args.bias}: out of range 0 .. 2000 mA")
    kn, kd = load_k(args.model)
    bands = parse_bands(args.band)
    if max(b[1] for b in bands) >= TICK_HZ / 2:
        raise UserError(f"--band: beyond half the tick rate ({TICK_HZ / 2:.0f} Hz)")
    found = shaping.search(kn, kd, bands, args.peak, args.sections, TICK_HZ)
    if found is None:
        raise UserError(f"no C(s) of {args.sections} sections keeps |T| ≤ {args.peak:g} dB with a "
                        "stable loop: allow a higher --peak, or more sections")
    x = found[0]
    design = shaping.realise(x, args.sections, TICK_HZ)
    if design is None:
        raise UserError("the C(s) found needs more gain than sh_gain holds")
    if not shaping.stable(kn, kd, design, TICK_HZ):
        raise UserError("quantised to Q14 the loop is unstable: fewer sections or wider bands")
    try:
        saturations = shaping.headroom(design)
    except fixed.WidthError as e:
        raise UserError(f"the Q14 cascade overflows int32 on a worst-case input ({e})") from None
    rows = []
    for lo, hi, _ in bands:
        f = np.logspace(np.log10(lo), np.log10(hi), 60)
        rows.append((lo, hi, 20 * np.log10(shaping.rejection(kn, kd, *shaping.controller(x, args.sections), f,
                                                             0.5 / TICK_HZ).max()),
                     20 * np.log10(shaping.discrete_rejection(kn, kd, design, f, TICK_HZ, quantised=False).max()),
                     20 * np.log10(shaping.discrete_rejection(kn, kd, design, f, TICK_HZ).max())))
    wide = np.logspace(np.log10(shaping.GRID[0]), np.log10(TICK_HZ / 2.01), 600)
    peak = 20 * np.log10(shaping.discrete_rejection(kn, kd, design, wide, TICK_HZ).max())
    if peak > args.peak + shaping.QUANT_DB:
        raise UserError(f"quantised to Q14 at the tick rate |T| peaks at {peak:.1f} dB, above --peak "
                        f"{args.peak:g}: fewer sections or a lower gain")
    worst = max(q for *_, q in rows)
    if args.target is not None and worst > args.target:
        raise UserError(f"--target {args.target:g} dB not reached: |T| reaches {worst:.1f} dB in a band "
                        "(in Q14); more sections, narrower bands or a higher --peak")
    values = {"strategy": "shaped", "sh_bias_ma": args.bias, "sh_gain": design.sh_gain / 10}
    for names, coeffs in zip(shaped.NAMES, design.coefficients):
        values.update(zip(names, coeffs))
    write_params(out, values, [f"mrs design shape {args.model}: C(z) for the shaped strategy",
                               "bands: " + ", ".join(f"{lo:g}-{hi:g} Hz (weight {w:g})" for lo, hi, w in bands)])
    linear = shaping.linear_range(design)
    report(out, args, rows, peak, design, saturations, linear, kn, kd, bands)
    for lo, hi, cont, disc, q in rows:
        print(f"|T| in {lo:g}-{hi:g} Hz: at most {cont:.1f} dB designed, {disc:.1f} dB at the tick "
              f"rate, {q:.1f} dB in Q14")
    print(f"|T| peak {peak:.1f} dB (Q14, tick rate); sh_gain {design.sh_gain / 10:.1f} mA per m/s²; C(z) stable, the loop "
          f"stable in Q14; no int32 overflow on the worst-case inputs; the sections stay linear up to {linear:.1f} m/s²")
    print(f"written {out}, {out.with_suffix('.md')}, {out.with_suffix('.png')}")
    return 0


def report(out, args, rows, peak, design, saturations, linear, kn, kd, bands):
    lines = [f"# Shaped controller for {args.model}", "",
             f"{args.sections} section(s), |T| ≤ {args.peak:g} dB everywhere (Q14 at the tick rate: "
             f"{peak:.2f} dB).", "",
             "| band | designed | at the tick rate | Q14 |", "|---|---:|---:|---:|"]
    lines += [f"| {lo:g}-{hi:g} Hz | {c:.2f} dB | {d:.2f} dB | {q:.2f} dB |" for lo, hi, c, d, q in rows]
    lines += ["", f"sh_gain {design.sh_gain / 10:.1f} mA per m/s²; coefficients (Q14): "
              + "; ".join(str(c) for c in design.coefficients) + ".", "",
              f"Checking mode on the worst-case input at 170 m/s²: no int32 overflow; {saturations} "
              f"section outputs saturated int16 (by design); linear up to {linear:.1f} m/s².", "",
              f"![|T|]({out.with_suffix('.png').name})", ""]
    try:
        out.with_suffix(".md").write_text("\n".join(lines))
    except OSError as e:
        raise UserError(f"{out.with_suffix('.md')}: cannot write ({e.strerror})") from None
    f = np.logspace(-1, np.log10(TICK_HZ / 2.2), 300)
    fig, ax = figures.subplots(figsize=(8, 4))
    ax.semilogx(f, 20 * np.log10(shaping.discrete_rejection(kn, kd, design, f, TICK_HZ, quantised=False)),
                lw=1.5, label="C(z) at the tick rate")
    ax.semilogx(f, 20 * np.log10(shaping.discrete_rejection(kn, kd, design, f, TICK_HZ)), "--", lw=1.2,
                label="C(z) in Q14")
    for lo, hi, _ in bands:
        ax.axvspan(lo, hi, color="0.9", zorder=0)
    ax.axhline(args.peak, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|T| = |1/(1+KC)| (dB)")
    ax.legend()
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    figures.save(fig, out.with_suffix(".png"))
