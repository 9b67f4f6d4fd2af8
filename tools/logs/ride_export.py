"""``mrs logs export``: a decoded ride (``tools.logs.ridefile``) as CSV, Parquet or NumPy's
npz, in physical units with the raw codes kept: one row per record, columns t_s, tick,
each channel in g (on a rev-2 board, CH_STROKE as stroke_mm, its code stroke_code) and
as its ADC code, ma, dac, strategy, faults; physical units as decimals, codes as
integers, the strategy by its name (in the npz by its index in ``strategies``, an array
of the names beside it). The npz holds each
column in the narrowest type that keeps it (an hour at 200 Hz is about 50 MB), written
uncompressed: a download writes one beside every ride.

The ride's setup (``ridefile``: the firmware version and image hash, the board revision,
the parameters at the start and each change during the ride) goes with it: in Parquet as
the schema's metadata (key ``mrs.setup``, JSON), in the npz as ``setup_json``, beside a CSV
as ``RIDE.setup.csv`` (a row per parameter at the start, then a row per change; the value
raw, as PARAM_GET gives it, and as the tools show it, in its unit).

Parquet goes through pyarrow, an optional extra (``pip install '.[parquet]'``).
"""
import csv
import json
from pathlib import Path

import numpy as np

import hal
from firmware.params import STRATEGIES
from tools.errors import UserError
from tools.field import parameters

FORMATS = ("csv", "parquet", "npz")


def columns(rf):
    """The export's columns, in order: name → array."""
    cols = {"t_s": rf.t, "tick": rf.ticks}
    g = rf.g
    for ch, name in enumerate(hal.CHANNEL_NAMES):
        if hal.codes_per_g(rf.revision, ch) is None:
            cols["stroke_mm"] = rf.stroke_mm
        else:
            cols[f"{name}_g"] = g[:, ch]
    for ch, name in enumerate(hal.channel_names(rf.revision)):
        cols[f"{name}_code"] = rf.codes[:, ch]
    cols.update(ma=rf.ma, dac=rf.dac, strategy=rf.strategy, faults=rf.faults)
    return cols


def setup(rf):
    """The ride's setup as plain data (what the exports keep)."""
    return {"ride": rf.ride, "firmware": ".".join(map(str, rf.version)), "board_revision": rf.revision,
            "image_sha256": rf.image_hash.hex() if rf.image_hash else None, "slot": rf.slot,
            "strategy": rf.strategy_name, "parameters": rf.setup,
            "changes": [{"tick": t, "t_s": round(t * rf.period_ns * 1e-9, 6), "parameter": n, "value": v}
                        for t, n, v in rf.changes]}


def sidecar(path):
    """Where a CSV export's setup goes."""
    return path.with_name(path.stem + ".setup.csv")


def write(rf, path, fmt):
    cols = columns(rf)
    path = Path(path)
    try:
        if fmt == "csv":
            _csv(cols, path)
            _setup_csv(setup(rf), sidecar(path))
        elif fmt == "npz":
            with open(path, "wb") as f:          # a file object: the name as given, no ".npz" added
                np.savez(f, ride=rf.ride, rate_hz=rf.rate_hz, period_ns=rf.period_ns,
                         start_tick=rf.start_tick, strategies=np.array(STRATEGIES),
                         setup_json=np.array(json.dumps(setup(rf))), **_compact(cols))
        elif fmt == "parquet":
            _parquet(cols, path, setup(rf))
        else:
            raise UserError(f"--format {fmt}: valid formats are {', '.join(FORMATS)}")
    except OSError as e:
        raise UserError(f"{path}: cannot write ({e.strerror})") from None


def _compact(cols):
    """The columns in the narrowest types that hold them (g as float32: a code is
    1/4089 g, far coarser than float32's resolution)."""
    kinds = {"tick": np.int32, "ma": np.int16, "dac": np.int16, "strategy": np.uint8,
             "faults": np.uint16}
    out = {}
    for name, v in cols.items():
        if name.endswith("_g"):
            out[name] = v.astype(np.float32)
        elif name.endswith("_code"):
            out[name] = v.astype(np.int16)
        else:
            out[name] = v.astype(kinds.get(name, v.dtype))
    return out


def _csv(cols, path):
    names = list(cols)
    # physical units (t_s, the g, the stroke in mm) as decimals, the codes as integers,
    # the strategy by its name
    text = [strategy_names(cols[n]) if n == "strategy" else
            np.char.mod("%.6f" if np.asarray(cols[n]).dtype.kind == "f" else "%d", np.asarray(cols[n]))
            for n in names]
    with open(path, "w", encoding="ascii") as f:
        f.write(",".join(names) + "\n")
        f.writelines(",".join(row) + "\n" for row in zip(*text))


def strategy_names(indices):
    """The strategies' names (firmware.params.STRATEGIES) for their indices in a ride."""
    known = np.array(list(STRATEGIES) + ["?"])
    indices = np.asarray(indices, dtype=np.int64)
    return known[np.where((indices >= 0) & (indices < len(STRATEGIES)), indices, len(STRATEGIES))]


def _setup_csv(s, path):
    with open(path, "w", encoding="ascii", newline="") as f:
        w = csv.writer(f)
        w.writerow(["when", "tick", "t_s", "parameter", "value", "shown"])
        w.writerow(["ride", "", "", "firmware", s["firmware"]])
        w.writerow(["ride", "", "", "board_revision", s["board_revision"]])
        w.writerow(["ride", "", "", "image_sha256", s["image_sha256"] or ""])
        w.writerow(["ride", "", "", "slot", "" if s["slot"] is None else s["slot"]])
        for name, value in (s["parameters"] or {}).items():
            w.writerow(["start", 0, 0, name, value, parameters.shown(name, value)])
        for c in s["changes"]:
            w.writerow(["change", c["tick"], c["t_s"], c["parameter"], c["value"],
                        parameters.shown(c["parameter"], c["value"])])


def _parquet(cols, path, setup_data):
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise UserError("--format parquet needs pyarrow: pip install '.[parquet]'") from None
    table = pa.table({n: strategy_names(v) if n == "strategy" else np.asarray(v) for n, v in cols.items()})
    pq.write_table(table.replace_schema_metadata({"mrs.setup": json.dumps(setup_data)}), path)
