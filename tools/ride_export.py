"""``mrs logs export``: a decoded ride (``tools.ridefile``) as CSV, Parquet or NumPy's
npz, in physical units with the raw codes kept: one row per record, columns t_s, tick,
each channel in g and as its ADC code, ma, dac, strategy, faults.

Parquet goes through pyarrow, an optional extra (``pip install '.[parquet]'``).
"""
import numpy as np

import hal
from tools.errors import UserError

FORMATS = ("csv", "parquet", "npz")


def columns(rf):
    """The export's columns, in order: name → array."""
    cols = {"t_s": rf.t, "tick": rf.ticks}
    g = rf.g
    for ch, name in enumerate(hal.CHANNEL_NAMES):
        cols[f"{name}_g"] = g[:, ch]
    for ch, name in enumerate(hal.CHANNEL_NAMES):
        cols[f"{name}_code"] = rf.codes[:, ch]
    cols.update(ma=rf.ma, dac=rf.dac, strategy=rf.strategy, faults=rf.faults)
    return cols


def write(rf, path, fmt):
    cols = columns(rf)
    try:
        if fmt == "csv":
            _csv(cols, path)
        elif fmt == "npz":
            np.savez_compressed(path, ride=rf.ride, rate_hz=rf.rate_hz, period_ns=rf.period_ns,
                                start_tick=rf.start_tick, **cols)
        elif fmt == "parquet":
            _parquet(cols, path)
        else:
            raise UserError(f"--format {fmt}: valid formats are {', '.join(FORMATS)}")
    except OSError as e:
        raise UserError(f"{path}: cannot write ({e.strerror})") from None


def _csv(cols, path):
    names = list(cols)
    floats = {n for n in names if n == "t_s" or n.endswith("_g")}
    fmt = ",".join("%.6f" if n in floats else "%d" for n in names)
    table = np.column_stack([np.asarray(cols[n], dtype=float) for n in names])
    np.savetxt(path, table, fmt=fmt, delimiter=",", header=",".join(names), comments="")


def _parquet(cols, path):
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise UserError("--format parquet needs pyarrow: pip install '.[parquet]'") from None
    pq.write_table(pa.table({n: np.asarray(v) for n, v in cols.items()}), path)
