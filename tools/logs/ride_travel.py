"""``mrs logs report`` on a rev-2 ride: what MTB tuners read from a telemetry system, from
the shock's potentiometer (``RideFile.stroke_mm``).

- sag: the median stroke while riding (dynamic sag), in mm and % of the shock's stroke;
  and the deepest stroke;
- the travel histogram: the share of time in each tenth of the stroke;
- the shaft-velocity histogram, compression (stroke rising) and rebound apart, over
  bins of 0-25-50-100-200-400-800-1600 mm/s and beyond, with the share of time each side
  spends above 200 mm/s (what the high-speed circuits of a shock see) and its 95th
  percentile;
- bottom-outs: entries into the bump stop (the bike's stops.engage_m of wheel travel,
  through the leverage), as the bench counts them.

The shaft velocity is the stroke's central difference at the log's rate (at 200 Hz the
potentiometer's 4.5 µm of noise makes 0.64 mm/s).
"""
import numpy as np

from emulator.plant.params import load_bike
from tools.errors import UserError

VELOCITY_EDGES = (0, 25, 50, 100, 200, 400, 800, 1600, np.inf)
HIGH_SPEED_MM_S = 200


def travel(rf, bike):
    """The telemetry of a ride file on ``bike`` (a name or parameter file)."""
    s = rf.stroke_mm
    if s is None:
        raise UserError(f"ride {rf.ride}: logged on a rev-1 board, which has no stroke sensor")
    if len(s) < 3:
        raise UserError(f"ride {rf.ride}: {len(s)} records, too few for a travel report")
    full, stop = limits(bike)
    v = np.gradient(s) * rf.record_hz
    pct = np.clip(s / full * 100, 0, 100)
    hist, _ = np.histogram(pct, bins=np.linspace(0, 100, 11))
    in_stop = s > stop
    sides = {}
    for side, moving in (("compression", v > 0), ("rebound", v < 0)):
        speed = np.abs(v[moving])
        counts, _ = np.histogram(speed, bins=VELOCITY_EDGES)
        sides[side] = {"share": float(moving.mean()),
                       "bins": (counts / max(len(v), 1)).tolist(),
                       "high_speed_share": float(np.mean(speed > HIGH_SPEED_MM_S)) if len(speed) else 0.0,
                       "p95_mm_s": float(np.percentile(speed, 95)) if len(speed) else 0.0}
    return {"shock_stroke_mm": full, "sag_mm": float(np.median(s)),
            "sag_pct": float(np.median(s) / full * 100), "max_mm": float(s.max()),
            "max_pct": float(s.max() / full * 100),
            "travel_hist": (hist / len(s)).tolist(),
            "velocity_edges_mm_s": [e for e in VELOCITY_EDGES[:-1]],
            "velocity": sides,
            "bottom_outs": len(stop_entries(s, stop)),
            "bottom_out_s": float(np.count_nonzero(in_stop) / rf.record_hz)}


def limits(bike):
    """(the shock's stroke, the stroke where the bump stop engages), mm, of ``bike``."""
    b = load_bike(bike)
    full = b["rear.shock_stroke_m"] * 1000
    lever = b["rear.wheel_travel_m"] / b["rear.shock_stroke_m"]
    return full, full - b["stops.engage_m"] * 1000 / lever


def stop_entries(stroke_mm, stop_mm):
    """The records where the stroke enters the bump stop (a ride starting in it: record 0)."""
    in_stop = np.asarray(stroke_mm) > stop_mm
    return np.flatnonzero(np.r_[in_stop[:1], in_stop[1:] & ~in_stop[:-1]])


def lines(t):
    """The telemetry as the report's text."""
    out = [f"  sag      {t['sag_mm']:.1f} mm ({t['sag_pct']:.0f} % of {t['shock_stroke_mm']:.0f} mm, "
           f"median while riding); deepest {t['max_mm']:.1f} mm ({t['max_pct']:.0f} %)",
           "  travel   " + " ".join(f"{10 * k}-{10 * k + 10}%: {share:.0%}"
                                    for k, share in enumerate(t["travel_hist"]) if share >= 0.005)]
    for side, d in t["velocity"].items():
        out.append(f"  {side:<12} {d['share']:.0%} of the time, 95 % below {d['p95_mm_s']:.0f} mm/s, "
                   f"{d['high_speed_share']:.0%} of it above {HIGH_SPEED_MM_S} mm/s")
    out.append(f"  bottom-outs {t['bottom_outs']} ({t['bottom_out_s']:.2f} s in the bump stop)")
    return out


def plot(t, path):
    """The travel and shaft-velocity histograms as a PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    a.bar(np.arange(10) * 10 + 5, np.array(t["travel_hist"]) * 100, width=9)
    a.axvline(t["sag_pct"], color="k", ls="--", label=f"sag {t['sag_pct']:.0f} %")
    a.set(xlabel="stroke, % of the shock's", ylabel="time, %", title="travel")
    a.legend()
    edges = t["velocity_edges_mm_s"]
    labels = [f"{int(lo)}-" + (f"{int(hi)}" if hi < np.inf else "") for lo, hi in
              zip(edges, list(edges[1:]) + [np.inf])]
    x = np.arange(len(labels))
    comp = np.array(t["velocity"]["compression"]["bins"]) * 100
    reb = np.array(t["velocity"]["rebound"]["bins"]) * 100
    b.bar(x - 0.2, comp, width=0.4, label="compression")
    b.bar(x + 0.2, reb, width=0.4, label="rebound")
    b.set_xticks(x, labels, rotation=30)
    b.set(xlabel="shaft speed, mm/s", ylabel="time, %", title="shaft velocity")
    b.legend()
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=100)
    except OSError as e:
        raise UserError(f"--plot {path}: cannot write ({e.strerror})") from None
    except ValueError as e:                  # a suffix matplotlib does not write
        raise UserError(f"--plot {path}: {e}") from None
    finally:
        plt.close(fig)
