"""``mrs logs review``: ride logs as one review page (``tools.review.page``) — the ride
list with each ride's setup, its signals over time (on a rev-2 board the shock's travel
and shaft velocity; on both the coil's current and the four vertical accelerations), the
travel and shaft-velocity histograms overlaid across rides, the saddle's acceleration
PSD, the events (bottom-outs: entries into the bump stop, as ``ride_travel`` counts them;
the coil going to fail-safe: a fault flagged; each parameter change) and the parameter
diff (``ride_compare``).
"""
import numpy as np
from scipy import signal

import hal
from tools.field import parameters
from tools.logs import ride_travel, ridefile
from tools.review import ride_compare
from tools.review.page import Plot, Review

G = 9.80665
VELOCITY_EDGES = np.arange(-2000, 2001, 100)        # mm/s, rebound negative
PSD_SEGMENT = 1024                                  # Welch segments: 0.2 Hz lines at 200 Hz
ACCELERATIONS = (("saddle", hal.CH_SADDLE_Z), ("bars", hal.CH_BARS_Z), ("front axle", hal.CH_FRONT_Z),
                 ("rear axle", hal.CH_REAR_Z))


def review(rides, labels, bike, summaries):
    """The Review of decoded rides (``summaries``: ride_compare.summary of each)."""
    series = {name: [] for name in ("travel", "shaft velocity", "coil current")}
    series.update({f"{name} acceleration": [] for name, _ in ACCELERATIONS})
    travel_hist, velocity_hist, psd, events = [], [], [], []
    full, stop = ride_travel.limits(bike)
    for i, rf in enumerate(rides):
        t = rf.t
        s = rf.stroke_mm
        if s is not None:
            v = np.gradient(s) * rf.record_hz
            series["travel"].append((i, t, s))
            series["shaft velocity"].append((i, t, v))
            counts, edges = np.histogram(np.clip(s / full * 100, 0, 100), bins=np.linspace(0, 100, 21))
            travel_hist.append((i, (edges[:-1] + edges[1:]) / 2, counts / len(s) * 100))
            counts, _ = np.histogram(np.clip(v, VELOCITY_EDGES[0], VELOCITY_EDGES[-1]), bins=VELOCITY_EDGES)
            velocity_hist.append((i, (VELOCITY_EDGES[:-1] + VELOCITY_EDGES[1:]) / 2, counts / len(v) * 100))
            events += [(i, float(t[k]), "bottom-out", f"{s[k]:.1f} mm, past the stop at {stop:.1f} mm")
                       for k in ride_travel.stop_entries(s, stop)]
        series["coil current"].append((i, t, rf.ma))
        g = rf.g
        for name, ch in ACCELERATIONS:
            series[f"{name} acceleration"].append((i, t, (g[:, ch] - 1.0) * G))
        a = (g[:, hal.CH_SADDLE_Z] - 1.0) * G
        f, p = signal.welch(a, fs=rf.record_hz, nperseg=min(len(a), PSD_SEGMENT))
        psd.append((i, f[1:], p[1:]))
        faulted = rf.faults != 0
        for k in np.flatnonzero(np.r_[faulted[:1], faulted[1:] & ~faulted[:-1]]):
            events.append((i, float(t[k]), "fail-safe", ridefile.fault_text(int(rf.faults[k]), rf.revision)))
        events += [(i, t_ * rf.period_ns * 1e-9, "parameter", f"{name} → {parameters.shown(name, value)}")
                   for t_, name, value in rf.changes]
    units = {"travel": "stroke (mm)", "shaft velocity": "mm/s (+ compression)", "coil current": "mA"}
    plots = [Plot(name, "t (s)", units.get(name, "m/s² (gravity removed)"), traces)
             for name, traces in series.items() if traces]
    cells = ride_compare.diff_cells(ride_compare.parameter_diff(rides))
    info = []
    for rf, m in zip(rides, summaries):
        row = {"board": m["board"], "firmware": m["firmware"], "image": m["image"] or "-",
               "slot": "AB"[rf.slot] if rf.slot in (0, 1) else "-", "strategy": m["strategy"],
               "duration s": f"{m['duration_s']:.1f}", "Wk RMS m/s²": f"{m['wk_rms_saddle_ms2']:.3f}",
               "bottom-outs": m["travel"]["bottom_outs"] if m["travel"] else "-",
               "coil J": f"{m['coil_energy_j']:.1f}", "changes": len(rf.changes)}
        info.append(row)
    return Review(title="Ride review: " + ", ".join(labels),
                  rides=[{"label": label, "info": row} for label, row in zip(labels, info)],
                  series=plots,
                  histograms=[p for p in (Plot("travel", "stroke, % of the shock's", "time (%)", travel_hist),
                                          Plot("shaft velocity", "mm/s (+ compression)", "time (%)", velocity_hist))
                              if p.traces],
                  spectra=[Plot("saddle acceleration PSD", "f (Hz)", "(m/s²)²/Hz", psd)],
                  events=sorted(events, key=lambda e: (e[1], e[0])), diff=cells,
                  selected=(0,))
