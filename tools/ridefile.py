"""A ride file (``ride-NNNN.bin``: a ride's pages, exactly as LOG_READ returns them)
decoded into arrays: the one decoder behind ``mrs logs`` download, export, plot and
report (the page format is ``protocol.ridelog``; docs/logs.md).

Every page decodes on its own, so a corrupt page costs that page: it is skipped with a
warning naming it (its position in the file), and the rest of the ride is still read.
A file that is not whole pages, or holds no valid page, is refused in one line.

Physical units: time in s from the ride's start; accelerations in g of specific force
(what the sensor reads: +1 g on the vertical axes at rest), from the code, the page's
zero-g code and 4089 codes per g (312 mV/g into the ADS8345 at VREF 2.5 V); current in
mA. The raw codes are kept beside them.
"""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import hal
from protocol import ridelog
from tools.errors import UserError

PAGE = ridelog.PAGE_SIZE


@dataclass
class RideFile:
    ride: int
    start_tick: int
    period_ns: int
    rate_hz: int
    version: tuple
    ticks: np.ndarray              # ticks since the ride's start, per record
    codes: np.ndarray              # (N, 8) int16 ADC codes
    zero: np.ndarray               # (N, 8) the zero-g code of each record's page
    ma: np.ndarray
    dac: np.ndarray
    strategy: np.ndarray
    faults: np.ndarray
    pages: int
    last: bool                     # its last page says the ride was stopped
    warnings: list = field(default_factory=list)

    @property
    def t(self):
        return self.ticks * (self.period_ns * 1e-9)

    @property
    def g(self):
        return (self.codes - self.zero) / hal.ACCEL_CODES_PER_G

    @property
    def duration_s(self):
        return float(self.t[-1] - self.t[0] + 1 / self.rate_hz) if len(self.ticks) else 0.0


def decode(data, name="ride"):
    """A RideFile from a ride's bytes; UserError for what is not one."""
    if len(data) == 0 or len(data) % PAGE:
        raise UserError(f"{name}: {len(data)} bytes is not a whole number of {PAGE}-byte "
                        "pages (truncated, or not a ride file)")
    pages, warnings = [], []
    for i in range(len(data) // PAGE):
        try:
            page = ridelog.decode_page(data[i * PAGE:(i + 1) * PAGE])
        except ridelog.PageError as e:
            warnings.append(f"page {i}: corrupt ({e}), skipped")
            continue
        if page.head.kind == ridelog.KIND_RIDE:
            pages.append(page)
    if not pages:
        raise UserError(f"{name}: no valid ride log page in {len(data) // PAGE} (not a ride file?)")
    rides = {p.head.ride for p in pages}
    if len(rides) > 1:
        raise UserError(f"{name}: pages of several rides ({', '.join(map(str, sorted(rides)))})")
    ticks, recs, zero = [], [], []
    for p in pages:
        n = len(p.records)
        ticks.append(p.head.first_tick + p.info.decimation * np.arange(n, dtype=np.int64))
        recs.extend(p.records)
        zero.append(np.tile(np.array(p.info.offsets, dtype=np.int32), (n, 1)))
    rec = np.array(recs, dtype=np.int64).reshape(-1, len(ridelog.FIELDS))
    first = pages[0].info
    return RideFile(ride=pages[0].head.ride, start_tick=first.start_tick, period_ns=first.period_ns,
                    rate_hz=first.rate_hz, version=first.version, ticks=np.concatenate(ticks),
                    codes=rec[:, :8].astype(np.int16), zero=np.concatenate(zero), ma=rec[:, 8],
                    dac=rec[:, 9], strategy=rec[:, 10], faults=rec[:, 11], pages=len(data) // PAGE,
                    last=bool(pages[-1].head.flags & ridelog.LAST), warnings=warnings)


def load(path):
    """A RideFile from a file; one line for a missing or unreadable one."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise UserError(f"{path}: cannot read ({e.strerror})") from None
    return decode(data, str(path))
