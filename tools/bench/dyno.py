"""``mrs dyno``: the virtual shock dyno (emulator.plant.dyno) on the command line.

    mrs dyno --damper rd1005 --freq 1.59 --amplitude 0.005 --volts 0 2.5 5 --plot loops.png
    mrs dyno --damper my-bike-damper.toml --beside rd1005 --freq 1.59 --amplitude 0.005 --volts 0 2.5 --plot id.png

Prints, for each command, the max and min force and the peak-to-peak over the last cycle
(a table, or ``--json``); ``--plot`` draws force-displacement and force-velocity loops of
every command into one PNG. ``--beside DAMPER`` strokes a second damper the same way
(an identified one beside the shipped one): its loops are drawn dashed in the same
colours, and each command's row gains the RMS difference of the two forces over the last
cycle, relative to the RMS of the second's.
"""
import json
import math
from pathlib import Path

import numpy as np

from emulator.plant import dyno
from emulator.plant.params import load_damper
from tools.errors import UserError


def register(sub):
    p = sub.add_parser("dyno", help="virtual shock dyno: force loops of a damper model",
                       description="Stroke a damper model as x = a·sin(2πft) from rest and report "
                                   "the last cycle's max, min and peak-to-peak force.")
    p.add_argument("--damper", required=True, help="damper name (see emulator/plant/data) or .toml file")
    p.add_argument("--freq", type=float, required=True, metavar="HZ", help="stroke frequency")
    p.add_argument("--amplitude", type=float, required=True, metavar="M", help="stroke amplitude (m)")
    p.add_argument("--volts", type=float, nargs="+", required=True, metavar="V",
                   help="driver commands (for rd1005 the W-Box 0-5 V input)")
    p.add_argument("--cycles", type=int, default=3, metavar="N", help="cycles to run (default 3)")
    p.add_argument("--plot", metavar="FILE.png", help="write force-displacement/velocity loops")
    p.add_argument("--beside", metavar="DAMPER", help="a second damper (name or .toml) stroked the same "
                                                      "way, drawn dashed and compared")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(run=run)


def check(args, damper):
    if not (math.isfinite(args.freq) and 0.01 <= args.freq <= 50.0):
        raise UserError(f"--freq {args.freq} Hz is out of range (0.01 to 50)")
    stroke = 0.5 * damper["body.stroke_m"]
    if not (math.isfinite(args.amplitude) and 0.0 < args.amplitude <= stroke):
        raise UserError(f"--amplitude {args.amplitude} m is out of range (0 < a <= {stroke} m, half the stroke)")
    vmax = damper["driver.command_max_v"]
    for v in args.volts:
        if not (math.isfinite(v) and 0.0 <= v <= vmax):
            raise UserError(f"--volts {v} is out of range for {damper.name} (0 to {vmax} V)")
    if not 1 <= args.cycles <= 100:
        raise UserError(f"--cycles {args.cycles} is out of range (1 to 100)")
    if args.plot and Path(args.plot).suffix.lower() != ".png":
        raise UserError(f"--plot {args.plot}: the plot is written as PNG; name it FILE.png")


def run(args):
    damper = load_damper(args.damper)
    check(args, damper)
    result = dyno.run(damper, args.freq, args.amplitude, args.volts, cycles=args.cycles)
    other = None
    if args.beside:
        beside = load_damper(args.beside)
        check(args, beside)
        other = dyno.run(beside, args.freq, args.amplitude, args.volts, cycles=args.cycles)
    runs = result.runs()
    if other is not None:
        for run_, diff in zip(runs, difference(result, other)):
            run_["rms_diff"] = diff
    if args.plot:
        plot(result, Path(args.plot), other)
    if args.json:
        doc = {"damper": result.damper, "freq_hz": result.freq_hz, "amplitude_m": result.amplitude_m, "runs": runs}
        if other is not None:
            doc["beside"] = {"damper": other.damper, "runs": other.runs()}
        print(json.dumps(doc))
        return 0
    vmax = 2 * math.pi * args.freq * args.amplitude
    print(f"{result.damper}: x = {args.amplitude * 1000:g} mm · sin(2π·{args.freq:g} Hz·t), "
          f"peak velocity {vmax * 100:.3g} cm/s, last of {args.cycles} cycles")
    head = f"{'volts':>7} {'f_max N':>10} {'f_min N':>10} {'f_pp N':>10}"
    print(head + (f"  {'vs ' + other.damper + ' (rms)':>20}" if other is not None else ""))
    for r in runs:
        line = f"{r['volts']:7.3g} {r['f_max_n']:10.1f} {r['f_min_n']:10.1f} {r['f_pp_n']:10.1f}"
        print(line + (f"  {r['rms_diff']:>+19.1%}" if other is not None else ""))
    if args.plot:
        print(f"loops written to {args.plot}")
    return 0


def difference(result, other):
    """Per command: RMS of (result − other) over the last cycle, relative to other's RMS."""
    a, b = result.force[result.last], other.force[other.last]
    return [float(np.sqrt(np.mean((a[:, i] - b[:, i]) ** 2)) / np.sqrt(np.mean(b[:, i] ** 2)))
            for i in range(a.shape[1])]


def plot(result, path, other=None):
    from tools import figures

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"--plot {path}: cannot create the folder ({e.strerror})") from None
    last = result.last
    fig, (ax1, ax2) = figures.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    for i, v in enumerate(result.volts):
        f = result.force[last, i]
        line, = ax1.plot(result.x[last] * 1000, f, label=f"{v:g} V")
        ax2.plot(result.xd[last], f, label=f"{v:g} V", color=line.get_color())
        if other is not None:
            g = other.force[other.last, i]
            ax1.plot(other.x[other.last] * 1000, g, ls="--", lw=1, color=line.get_color())
            ax2.plot(other.xd[other.last], g, ls="--", lw=1, color=line.get_color())
    ax1.set(xlabel="extension x (mm)", ylabel="force f (N)", title="force – displacement")
    ax2.set(xlabel="velocity ẋ (m/s)", ylabel="force f (N)", title="force – velocity")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.axhline(0, color="k", lw=0.5)
    ax2.legend(title="command")
    beside = f" (solid) and {other.damper} (dashed)" if other is not None else ""
    fig.suptitle(f"{result.damper}{beside}: {result.amplitude_m * 1000:g} mm at {result.freq_hz:g} Hz, last cycle")
    figures.save(fig, path, "--plot ")
