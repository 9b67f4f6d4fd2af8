"""A ride file (``ride-NNNN.bin``: a ride's pages, exactly as LOG_READ returns them)
decoded into arrays: the one decoder behind ``mrs logs`` download, export, plot and
report (the page format is ``protocol.ridelog``; docs/logs.md).

Every page decodes on its own, so a corrupt page costs that page: it is skipped with a
warning naming it (its position in the file), and the rest of the ride is still read.
A file that is not whole pages, or holds no valid page, is refused in one line.

Physical units: time in s from the ride's start; accelerations in g of specific force
(what the sensor reads: +1 g on the vertical axes at rest), from the code, the page's
zero-g code and 4089 codes per g (312 mV/g into the ADS8345 at VREF 2.5 V; on a rev-2
board's axles 1494, the ADXL326's 114 mV/g); current in mA. The raw codes are kept beside
them. A rev-2 board's CH_STROKE is the shock's stroke (``stroke_mm``), not a g.

The ride's setup (its setup pages): the parameters at the start by name, the changes made
during it at the tick each took effect, the running image's hash and slot. A log written
by a firmware older than its setup pages has none: ``setup`` is None.
"""
import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import hal
from firmware import safety
from firmware.params import BY_ID, STRATEGIES
from protocol import ridelog
from tools.errors import UserError
from tools.logs import record_decoder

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
    revision: int = 1              # the board's: what the channels carry
    setup: dict = None             # parameter name → value at the start; None: the log has none
    changes: list = field(default_factory=list)    # (tick, name, value) made during the ride
    image_hash: bytes = None       # the running image's SHA-256; None: no bootloader, or not logged
    slot: int = None               # its slot (0 = A, 1 = B)

    @property
    def strategy_name(self):
        """The strategy the ride started with (by its setup, else its first record)."""
        if self.setup is not None:
            index = self.setup.get("strategy")
        else:
            index = int(self.strategy[0]) if len(self.strategy) else None
        return strategy_name(index) or "?"

    def setup_at(self, tick):
        """The parameters in effect at ``tick`` (since the ride's start); None without a setup."""
        if self.setup is None:
            return None
        values = dict(self.setup)
        values.update((name, v) for t, name, v in self.changes if t <= tick)
        return values

    @property
    def t(self):
        return self.ticks * (self.period_ns * 1e-9)

    @functools.cached_property
    def g(self):
        per_g = [hal.codes_per_g(self.revision, ch) for ch in range(8)]
        return (self.codes - self.zero) / np.array([np.nan if c is None else c for c in per_g])

    @property
    def stroke_mm(self):
        """The shock's stroke (mm from full extension) per record; None on a board without
        a stroke sensor (rev 1)."""
        ch = hal.BOARDS[self.revision].stroke_channel
        if ch is None:
            return None
        return hal.stroke_um(self.codes[:, ch].astype(np.int64)) / 1000.0

    @property
    def record_hz(self):
        """The records' actual rate: Timer B's period times the decimation."""
        return 1e9 / (self.period_ns * round(1e9 / self.period_ns / self.rate_hz))

    @property
    def duration_s(self):
        return float(self.t[-1] - self.t[0] + 1 / self.rate_hz) if len(self.ticks) else 0.0


def decode(data, name="ride", partial=False):
    """A RideFile from a ride's bytes; UserError for what is not one.
    ``partial``: a file cut inside a page (a copy that stopped) gives its whole pages,
    with a warning, instead of a refusal."""
    tail = len(data) % PAGE
    if len(data) < PAGE or (tail and not partial):
        raise UserError(f"{name}: {len(data)} bytes is not a whole number of {PAGE}-byte "
                        "pages (truncated, or not a ride file)")
    count = len(data) // PAGE
    heads, warnings, setups, newer, ride_pages = _pages(data, count)
    if tail:
        warnings.append(f"the file is truncated: its last {tail} bytes are not a whole page, read up to them")
    if not heads:
        if newer:
            raise UserError(f"{name}: {newer[0]}")
        raise UserError(f"{name}: no valid ride log page in {count} (not a ride file?)")
    rides = {h.ride for h, _ in heads}
    if len(rides) > 1:
        raise UserError(f"{name}: pages of several rides ({', '.join(map(str, sorted(rides)))})")
    revisions = {i.revision for _, i in heads}
    if len(revisions) > 1:
        raise UserError(f"{name}: pages of several board revisions ({', '.join(map(str, sorted(revisions)))})")
    ticks, rec, zero = _records(ride_pages, warnings)
    first = heads[0][1]
    start = [s for s in setups if s.form == ridelog.SETUP_START]
    if setups and not start:
        warnings.append("its first setup page (the parameters at the start) is lost: only the changes are known")
    image = start[0] if start else None
    return RideFile(ride=heads[0][0].ride, start_tick=first.start_tick, period_ns=first.period_ns,
                    rate_hz=first.rate_hz, version=first.version, ticks=ticks,
                    codes=rec[:, :8].astype(np.int16), zero=zero, ma=rec[:, 8], dac=rec[:, 9],
                    strategy=rec[:, 10], faults=rec[:, 11], pages=count,
                    last=bool(heads[-1][0].flags & ridelog.LAST), warnings=warnings,
                    revision=revisions.pop(),
                    setup=setup_values(start[0]) if start else None,
                    changes=[(t, param_name(i), v) for s in setups if s.form == ridelog.SETUP_CHANGE
                             for t, i, v in s.entries],
                    image_hash=None if image is None or image.slot == ridelog.NO_SLOT else image.image_hash,
                    slot=None if image is None or image.slot == ridelog.NO_SLOT else image.slot)


def param_name(pid):
    """A parameter's name by its id (a newer firmware's unknown one: "param N")."""
    p = BY_ID.get(pid)
    return p.name if p is not None else f"param {pid}"


def setup_values(setup):
    """A setup page's parameters by name: name → value."""
    return {param_name(i): v for _, i, v in setup.entries}


def strategy_name(index):
    """A strategy's name by its index in a record or the setup; None for one this firmware lacks."""
    return STRATEGIES[index] if index is not None and 0 <= index < len(STRATEGIES) else None


# what the fault word's kind bits mean (firmware.safety), the worst first
FAULT_KINDS = ((safety.FAULT_RAILED, "railed: its sensor disconnected or shorted"), (safety.FAULT_STUCK, "stuck"),
               (safety.FAULT_IMPLAUSIBLE, "implausible"), (safety.FAULT_OVERRUN, "tick overruns"))


def failsafe(rf, name, most):
    """The line that says ride ``rf`` (named ``name``) had its coil in fail-safe for more
    than ``most`` of its records — from when, how long, which channel and why — or None."""
    faulted = rf.faults != 0
    if faulted.mean() <= most:
        return None
    first = int(np.argmax(faulted))
    return (f"{name}: the coil was in fail-safe from {rf.t[first]:.1f} s ({faulted.mean():.0%} of the ride): "
            f"{fault_text(int(rf.faults[first]), rf.revision)}")


def fault_text(word, revision):
    """A record's fault word in words: the channels it names and what is wrong with them."""
    channels = [hal.channel_names(revision)[ch] for ch in range(8) if word >> ch & 1]
    kind = next((what for bit, what in FAULT_KINDS if word & bit), f"fault word {word:#06x}")
    return f"{', '.join(channels) or 'a channel'} {kind}"


def _pages(data, count):
    """Every page checked: ((head, info) of the ride's pages, warnings, setups, why pages
    were of a later format, (head, info, payload, page number) of its record pages)."""
    heads, warnings, setups, newer, ride_pages = [], [], [], [], []
    for i in range(count):
        try:
            head, info, payload = ridelog.check_page(data[i * PAGE:(i + 1) * PAGE])
            if head.kind == ridelog.KIND_SETUP:
                setups.append(ridelog.decode_setup(payload, head.records))
        except ridelog.NewerFormat as e:
            warnings.append(f"page {i}: {e}, skipped")
            newer.append(str(e))
            continue
        except ridelog.PageError as e:
            warnings.append(f"page {i}: corrupt ({e}), skipped")
            continue
        if head.kind == ridelog.KIND_ERASE:
            continue
        heads.append((head, info))
        if head.kind == ridelog.KIND_RIDE:
            ride_pages.append((head, info, payload, i))
    return heads, warnings, setups, newer, ride_pages


def _records(ride_pages, warnings):
    """(ticks, records (N, 12), zero-g codes (N, 8)) of the record pages, decoded into one
    array; a page whose payload does not decode is left out with a warning."""
    total = sum(h.records for h, *_ in ride_pages)
    rec = np.zeros((total, len(ridelog.FIELDS)), dtype=np.int64)
    kept = np.ones(len(ride_pages), dtype=bool)
    at = 0
    for j, (head, info, payload, i) in enumerate(ride_pages):
        try:
            record_decoder.decode_records(payload, info.bits, head.records, info.offsets, info.k, info.revision,
                                          out=rec[at:at + head.records])
        except ridelog.PageError as e:
            warnings.append(f"page {i}: corrupt ({e}), skipped")
            kept[j] = False
        at += head.records
    n = np.array([h.records for h, *_ in ride_pages], dtype=np.int64)
    first = np.array([h.first_tick for h, *_ in ride_pages], dtype=np.int64)
    dec = np.array([info.decimation for _, info, *_ in ride_pages], dtype=np.int64)
    offsets = np.array([info.offsets for _, info, *_ in ride_pages], dtype=np.int32).reshape(-1, 8)
    # within a page, record j is first_tick + j · decimation
    j = np.arange(total) - np.repeat(np.cumsum(n) - n, n)
    ticks = np.repeat(first, n) + j * np.repeat(dec, n)
    zero = np.repeat(offsets, n, axis=0)
    if not kept.all():
        keep = np.repeat(kept, n)
        return ticks[keep], rec[keep], zero[keep]
    return ticks, rec, zero


def record_hz(rides):
    """The record rate the rides share; one line when they were logged at different rates."""
    rates = {rf.rate_hz for rf in rides}
    if len(rates) != 1:
        raise UserError(f"the rides were logged at different rates ({', '.join(map(str, sorted(rates)))} Hz)")
    return rides[0].record_hz


def load(path, partial=False):
    """A RideFile from a file; one line for a missing or unreadable one (``partial``: as
    ``decode``)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise UserError(f"{path}: cannot read ({e.strerror})") from None
    return decode(data, str(path), partial)
