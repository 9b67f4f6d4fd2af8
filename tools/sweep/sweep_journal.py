"""A sweep's folder: what it is (``sweep.json``), what it has ridden (``rides.jsonl``, one
line per ride as it finishes, flushed to the disk: a sweep stopped at any instant keeps
every finished ride), and the table of them (``rides.parquet``, or ``rides.csv`` where
pyarrow is not installed), rewritten from the journal in the plan's order.

A torn last line (the machine lost power while writing it) is a ride not ridden; a
sweep started again with other arguments on the same folder is refused rather than mixed
into it.
"""
import csv
import json
import os
from pathlib import Path

from tools import errors
from tools.errors import UserError

JOURNAL, SPEC = "rides.jsonl", "sweep.json"


class Journal:
    def __init__(self, folder, spec):
        """Open ``folder`` for the sweep described by ``spec`` (a JSON-able dict)."""
        self.folder = errors.folder(folder, "--out")
        spec_path = self.folder / SPEC
        if spec_path.exists():
            try:
                old = json.loads(spec_path.read_text())
            except (OSError, ValueError):
                raise UserError(f"{spec_path}: unreadable; not a sweep's folder?") from None
            if old != spec:
                raise UserError(f"{self.folder} holds another sweep (its {SPEC} differs): give "
                                "another --out, or the same arguments to resume it")
        else:
            spec_path.write_text(json.dumps(spec, indent=1) + "\n")
        self.path = self.folder / JOURNAL
        self.done = {}
        if self.path.exists():
            data = self.path.read_bytes()
            whole = data[:data.rfind(b"\n") + 1]
            if len(whole) != len(data):                 # a torn last line: ridden again,
                with open(self.path, "r+b") as f:       # and cut so the next is not glued on
                    f.truncate(len(whole))
            for line in whole.decode("utf-8").splitlines():
                entry = json.loads(line)
                self.done[entry["key"]] = entry
        self._file = open(self.path, "a", encoding="utf-8")

    def add(self, key, row, tries):
        entry = {"key": key, "row": row, "tries": tries}
        self._file.write(json.dumps(entry) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self.done[key] = entry

    def close(self):
        self._file.close()


def write_table(folder, rows):
    """``rows`` (dicts with the same keys, in order) as rides.parquet, else rides.csv;
    returns the path written."""
    folder = Path(folder)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        path = folder / "rides.csv"
        with open(path, "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        return path
    path = folder / "rides.parquet"
    pq.write_table(pa.Table.from_pylist(rows), path)
    return path


def read_table(path):
    """The rows of a table this module wrote (CSV values come back as text)."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq
        return pq.read_table(path).to_pylist()
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
