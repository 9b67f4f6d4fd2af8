"""``mrs logs compare``: rides side by side, as a tuner compares today's setting with
yesterday's — each ride's comfort indices (``ride_report``: the bench's ISO 2631-1 Wk RMS
and VDV), its travel (``ride_travel``, on a rev-2 board: sag, travel used, time in each
travel band, the shaft-velocity histograms, bottom-outs), the coil's current and energy,
and the parameter diff: every parameter whose start value differs between the rides or
that was changed during one (at the tick it took effect).

The coil's energy is I²·R of the commanded current over the ride, R the bike's damper's
coil (``driver.coil_ohm``): what the W-Box dissipates in the coil, the coil's lag aside.
Rides of different board revisions are compared where both measured (the travel only on
rev 2), with a line saying so.
"""
import numpy as np

import hal
from emulator.plant.params import bike_damper, load_bike
from tools.errors import UserError
from tools.field import parameters
from tools.logs import ride_report, ride_travel

TRAVEL_BANDS = (0, 25, 50, 75, 90, 100)          # % of the shock's stroke
RAIL_NOTE = 0.005                                # a saddle at its rail this often: said so


def summary(rf, bike, label=None):
    """One ride's figures (plain data); ``label`` names it (default "ride N")."""
    m = ride_report.indices(rf)
    ohm = bike_damper(load_bike(bike))["driver.coil_ohm"]
    amps = rf.ma / 1000.0
    out = {"ride": rf.ride, "label": label or f"ride {rf.ride}", "board": f"rev{rf.revision}",
           "firmware": ".".join(map(str, rf.version)),
           "image": rf.image_hash.hex()[:16] if rf.image_hash else None, "strategy": rf.strategy_name,
           "duration_s": rf.duration_s, "rate_hz": m["rate_hz"],
           "wk_rms_saddle_ms2": m["wk_rms_saddle_ms2"], "vdv_saddle": m["vdv_saddle"],
           "peak_saddle_ms2": m["peak_saddle_ms2"], "fault_records": m["fault_records"],
           "saddle_at_rail": m["at_rail"][hal.CHANNEL_NAMES[hal.CH_SADDLE_Z]],
           "coil_mean_ma": float(rf.ma.mean()), "coil_rms_ma": float(np.sqrt(np.mean(amps ** 2)) * 1000),
           "coil_energy_j": float(np.sum(amps ** 2) * ohm / rf.record_hz), "travel": None}
    if rf.stroke_mm is not None:
        t = ride_travel.travel(rf, bike)
        pct = np.clip(rf.stroke_mm / t["shock_stroke_mm"] * 100, 0, 100)
        counts, _ = np.histogram(pct, bins=TRAVEL_BANDS)
        t["bands"] = {f"{lo}-{hi}%": float(c / len(pct)) for lo, hi, c in
                      zip(TRAVEL_BANDS[:-1], TRAVEL_BANDS[1:], counts)}
        out["travel"] = t
    return out


def parameter_diff(rides):
    """name → {"start": [value per ride], "changes": [[(t_s, value), …] per ride]} for every
    parameter whose start differs between the rides or that changed during one; rides
    without a setup give None."""
    names = []
    for rf in rides:
        names += list(rf.setup or {}) + [n for _, n, _ in rf.changes]
    out = {}
    for name in dict.fromkeys(names):
        start = [None if rf.setup is None else rf.setup.get(name) for rf in rides]
        changes = [[(round(t * rf.period_ns * 1e-9, 3), v) for t, n, v in rf.changes if n == name]
                   for rf in rides]
        known = [v for v in start if v is not None]
        if len(set(known)) > 1 or any(changes):
            out[name] = {"start": start, "changes": changes}
    return out


def diff_cells(diff):
    """The parameter diff as text: name → a cell per ride, its start value in physical units
    ("?" for a ride without a setup) and each change with its time."""
    return {name: [("?" if v is None else parameters.shown(name, v))
                   + "".join(f" → {parameters.shown(name, c)} at {t:g} s" for t, c in changes)
                   for v, changes in zip(d["start"], d["changes"])] for name, d in diff.items()}


def scored(rides, labels, bike):
    """(rides, labels, summaries, lines): the rides that can be scored, and a line for each
    left out (too short to score: a stub, a file cut after its first pages)."""
    ride_travel.limits(bike)                  # a bike that does not load is one line, once
    kept, names, summaries, lines = [], [], [], []
    for rf, label in zip(rides, labels):
        try:
            summaries.append(summary(rf, bike, label))
        except UserError as e:
            lines.append(f"{label}: {e} (left out)")
            continue
        kept.append(rf)
        names.append(label)
    return kept, names, summaries, lines


def compare(rides, summaries):
    """{"rides": summaries, "parameters": parameter_diff, "notes": [lines]}."""
    notes = []
    revisions = sorted({rf.revision for rf in rides})
    if len(revisions) > 1:
        notes.append("rides of different board revisions (" + ", ".join(
            f"ride {rf.ride} rev {rf.revision}" for rf in rides) + "): the travel is compared on rev 2 only")
    for s in summaries:
        if s["saddle_at_rail"] >= RAIL_NOTE:
            notes.append(f"{s['label']}: the saddle's sensor sat at its rail {s['saddle_at_rail']:.1%} of the "
                         "time: its Wk RMS, VDV and peak are understated (the bench scores the plant's own)")
    if any(rf.setup is None for rf in rides):
        notes.append("ride " + ", ".join(str(rf.ride) for rf in rides if rf.setup is None)
                     + " holds no setup (a firmware older than setup pages): its parameters are unknown")
    return {"rides": summaries, "parameters": parameter_diff(rides), "notes": notes}


ROWS = (("board", "board", "{}"), ("firmware", "firmware", "{}"), ("strategy", "strategy", "{}"),
        ("duration_s", "duration s", "{:.1f}"), ("wk_rms_saddle_ms2", "Wk RMS m/s²", "{:.3f}"),
        ("vdv_saddle", "VDV m/s^1.75", "{:.2f}"), ("peak_saddle_ms2", "peak m/s²", "{:.1f}"),
        ("coil_mean_ma", "coil mean mA", "{:.0f}"), ("coil_rms_ma", "coil RMS mA", "{:.0f}"),
        ("coil_energy_j", "coil energy J", "{:.1f}"), ("fault_records", "fault records", "{}"),
        ("saddle_at_rail", "saddle at its rail", "{:.1%}"))
TRAVEL_ROWS = (("sag_pct", "sag %", "{:.1f}"), ("max_pct", "travel used %", "{:.1f}"),
               ("bottom_outs", "bottom-outs", "{}"), ("bottom_out_s", "in the stop s", "{:.2f}"))


def table(result):
    """The comparison as the terminal's lines: a row per figure, a column per ride."""
    rides = result["rides"]
    rows = [("", [r["label"] for r in rides])]
    rows += [(label, [fmt.format(r[key]) for r in rides]) for key, label, fmt in ROWS]

    def travel(fn):
        return [fn(r["travel"]) if r["travel"] else "-" for r in rides]
    if any(r["travel"] for r in rides):
        rows += [(label, travel(lambda t, k=key, f=fmt: f.format(t[k]))) for key, label, fmt in TRAVEL_ROWS]
        for band in rides[[bool(r["travel"]) for r in rides].index(True)]["travel"]["bands"]:
            rows.append((f"time at {band}", travel(lambda t, b=band: f"{t['bands'][b]:.1%}")))
        for side in ("compression", "rebound"):
            rows.append((f"{side} p95 mm/s", travel(lambda t, s=side: f"{t['velocity'][s]['p95_mm_s']:.0f}")))
            rows.append((f"{side} >{ride_travel.HIGH_SPEED_MM_S} mm/s",
                         travel(lambda t, s=side: f"{t['velocity'][s]['high_speed_share']:.1%}")))
    if result["parameters"]:
        rows.append(("parameters", [""] * len(rides)))
    rows += [(f"  {name}", cells) for name, cells in diff_cells(result["parameters"]).items()]
    wide = max(len(label) for label, _ in rows)
    cols = [max(len(row[1][i]) for row in rows) for i in range(len(rides))]
    lines = [f"{label:<{wide}}  " + "  ".join(f"{c:>{w}}" for c, w in zip(cells, cols)) for label, cells in rows]
    if not result["parameters"] and not any("holds no setup" in n for n in result["notes"]):
        lines.append("parameters: no difference between the rides' setups")
    return lines + [f"note: {n}" for n in result["notes"]]
