"""The firmware's parameter table (docs/protocol.md §5): one row per tunable, with its type,
bounds, default, unit and scaling (physical = raw · 10^scale_exp unit), and the record
that keeps them in the user block power-fail safe: two copies, each with a CRC-32 and a
save count, so that the newer of two whole copies wins.
"""
import binascii
import struct

I16, U16, I32, ENUM = range(4)

STRATEGIES = ("passive-soft", "passive-medium", "passive-firm", "onoff", "skyhook",
              "skyhook-cont", "groundhook", "hybrid", "preview", "antibob", "clipped-optimal",
              "identify", "shaped", "observer", "whole-bike")


class Param:
    """A row. ``least`` > 0 makes 0 a value of its own ("off", "estimate") and refuses
    0 < value < least; PARAM_DESC has no field for it, so the board refuses such a value
    with OUT_OF_RANGE and the menu steps over the gap."""
    __slots__ = ("id", "name", "type", "scale_exp", "min", "max", "default", "unit", "doc", "least")

    def __init__(self, id, name, type, min, max, default, unit="", scale_exp=0, doc="", least=0):
        self.id, self.name, self.type, self.scale_exp = id, name, type, scale_exp
        self.min, self.max, self.default, self.unit, self.doc = min, max, default, unit, doc
        self.least = least

    def allows(self, value):
        return self.min <= value <= self.max and not 0 < value < self.least

    def span(self):
        return f"{self.min}..{self.max}" + (f" but not 1..{self.least - 1}" if self.least else "")


TABLE = (
    Param(1, "strategy", ENUM, 0, len(STRATEGIES) - 1, STRATEGIES.index("skyhook"),
          doc="control strategy, an index into STRATEGIES"),
    Param(2, "tick_hz", U16, 100, 2000, 1000, "Hz", doc="control tick rate (Timer B, quantized)"),
    Param(3, "soft_ma", U16, 0, 2000, 0, "mA", doc="coil current of the soft setting"),
    Param(4, "medium_ma", U16, 0, 2000, 400, "mA", doc="coil current of the medium setting"),
    Param(5, "firm_ma", U16, 0, 2000, 1000, "mA", doc="coil current of the firm setting"),
    Param(6, "failsafe_ma", U16, 0, 1000, 400, "mA", doc="coil current on a sensor fault"),
    Param(7, "onoff_on_mg", U16, 0, 2000, 150, "mg", doc="on-off: saddle acceleration to go firm"),
    Param(8, "onoff_off_mg", U16, 0, 2000, 80, "mg", doc="on-off: acceleration to go soft again"),
    Param(9, "sky_gain", U16, 0, 20000, 500, "uA/mm/s", doc="skyhook-cont: mA per m/s of frame velocity"),
    Param(10, "ground_gain", U16, 0, 20000, 1500, "uA/mm/s", doc="groundhook: mA per m/s of wheel velocity"),
    Param(11, "hybrid_alpha", U16, 0, 1000, 700, "", -3, doc="hybrid: share of skyhook (0..1)"),
    Param(12, "speed", U16, 0, 20000, 0, "mm/s", least=1500,
          doc="preview: riding speed, 1500 or more; 0 = estimate it"),
    Param(13, "wheelbase", U16, 500, 1500, 1070, "mm", doc="preview: front to rear axle"),
    Param(14, "preview_mg", U16, 100, 5000, 1200, "mg", doc="preview: axle acceleration that means a hit"),
    Param(15, "bob_mg", U16, 0, 2000, 6, "mg", doc="anti-bob: pedalling amplitude that firms up"),
    Param(16, "watchdog", U16, 0, 3, 1, "", doc="watchdog timeout index: 0.25/0.5/1/2 s"),
    Param(17, "co_v_saddle", I16, -5000, 5000, 919, "uA/mm/s", doc="clipped-optimal: gain on frame velocity"),
    Param(18, "co_v_rel", I16, -5000, 5000, -417, "uA/mm/s", doc="clipped-optimal: gain on strut rate"),
    Param(19, "co_a_saddle", I16, -3000, 3000, 265, "mA/m/s2", -1, doc="clipped-optimal: gain on saddle acceleration"),
    Param(20, "co_a_rear", I16, -3000, 3000, -38, "mA/m/s2", -1, doc="clipped-optimal: gain on rear axle acceleration"),
    Param(21, "log_hz", U16, 0, 1000, 200, "Hz",
          doc="ride log rate, 0 = off: a record every round(tick_hz / log_hz) ticks"),
    Param(22, "log_auto", U16, 0, 1, 1, "", doc="1 = start a ride log at every boot"),
    Param(23, "id_signal", U16, 0, 1, 0, "", doc="identify: 0 = PRBS, 1 = multisine"),
    Param(24, "id_mean_ma", U16, 0, 2000, 500, "mA", doc="identify: mean coil current"),
    Param(25, "id_amp_ma", U16, 0, 1000, 400, "mA", doc="identify: excitation amplitude"),
    Param(26, "id_lo_hz", U16, 1, 2000, 5, "Hz", -1, doc="identify: band's low edge"),
    Param(27, "id_hi_hz", U16, 10, 5000, 300, "Hz", -1, doc="identify: band's high edge"),
    Param(28, "id_length_s", U16, 0, 3600, 0, "s", doc="identify: excitation time, 0 = until changed"),
    Param(29, "sh_bias_ma", U16, 0, 2000, 500, "mA", doc="shaped: coil current with no input"),
    Param(30, "sh_gain", I16, -3000, 3000, 0, "mA/m/s2", -1, doc="shaped: gain of C(z), 0 = off"),
    Param(31, "sh1_b0", I16, -32768, 32767, 16384, "Q14", doc="shaped: section 1 coefficient b0"),
    Param(32, "sh1_b1", I16, -32768, 32767, 0, "Q14", doc="shaped: section 1 coefficient b1"),
    Param(33, "sh1_b2", I16, -32768, 32767, 0, "Q14", doc="shaped: section 1 coefficient b2"),
    Param(34, "sh1_a1", I16, -32768, 32767, 0, "Q14", doc="shaped: section 1 coefficient a1"),
    Param(35, "sh1_a2", I16, -32768, 32767, 0, "Q14", doc="shaped: section 1 coefficient a2"),
    Param(36, "sh2_b0", I16, -32768, 32767, 16384, "Q14", doc="shaped: section 2 coefficient b0"),
    Param(37, "sh2_b1", I16, -32768, 32767, 0, "Q14", doc="shaped: section 2 coefficient b1"),
    Param(38, "sh2_b2", I16, -32768, 32767, 0, "Q14", doc="shaped: section 2 coefficient b2"),
    Param(39, "sh2_a1", I16, -32768, 32767, 0, "Q14", doc="shaped: section 2 coefficient a1"),
    Param(40, "sh2_a2", I16, -32768, 32767, 0, "Q14", doc="shaped: section 2 coefficient a2"),
    Param(41, "sh3_b0", I16, -32768, 32767, 16384, "Q14", doc="shaped: section 3 coefficient b0"),
    Param(42, "sh3_b1", I16, -32768, 32767, 0, "Q14", doc="shaped: section 3 coefficient b1"),
    Param(43, "sh3_b2", I16, -32768, 32767, 0, "Q14", doc="shaped: section 3 coefficient b2"),
    Param(44, "sh3_a1", I16, -32768, 32767, 0, "Q14", doc="shaped: section 3 coefficient a1"),
    Param(45, "sh3_a2", I16, -32768, 32767, 0, "Q14", doc="shaped: section 3 coefficient a2"),
    Param(46, "obs_k_x", I16, -32000, 32000, -26024, "uA/mm", doc="observer: gain on the strut's extension"),
    Param(47, "obs_k_v", I16, -5000, 5000, -2063, "uA/mm/s", doc="observer: gain on the strut's rate"),
    Param(48, "obs_k_s", I16, -5000, 5000, 2281, "uA/mm/s", doc="observer: gain on frame velocity"),
    Param(49, "obs_k_w", I16, -5000, 5000, -1497, "uA/mm/s", doc="observer: gain on rear wheel velocity"),
    Param(50, "leverage", U16, 1000, 4000, 2075, "", -3,
          doc="estimator: rear wheel travel over shock stroke"),
    Param(51, "est_blend", U16, 0, 8, 4, "", doc="estimator: crossover shift, fs/(2pi 2^b)"),
    Param(52, "bob_gain", U16, 0, 2000, 520, "mA/mm/s",
          doc="anti-bob on rev 2: current per mm/s of strut rate while pedalling (0: firm held)"),
    Param(53, "wb_k_x", I16, -32000, 32000, -4135, "uA/mm", 1, doc="whole-bike: gain on the rear strut's extension"),
    Param(54, "wb_k_v", I16, -5000, 5000, -2302, "uA/mm/s", doc="whole-bike: gain on the rear strut's rate"),
    Param(55, "wb_k_s", I16, -5000, 5000, 2198, "uA/mm/s", doc="whole-bike: gain on frame velocity"),
    Param(56, "wb_k_w", I16, -5000, 5000, -1335, "uA/mm/s", doc="whole-bike: gain on rear wheel velocity"),
    Param(57, "wb_k_p", I16, -5000, 5000, -376, "uA/mm/s", doc="whole-bike: gain on the bars' velocity over the saddle's"),
    Param(58, "wb_k_f", I16, -5000, 5000, -558, "uA/mm/s", doc="whole-bike: gain on the fork's rate"),
    Param(59, "wb_dead_ma", U16, 0, 1000, 122, "mA", doc="whole-bike: dead zone of the law's current"),
)
BY_NAME = {p.name: p for p in TABLE}
BY_ID = {p.id: p for p in TABLE}

MAGIC_V1 = 0x4D525031       # "MRP1": magic, crc, values (older firmware)
MAGIC = 0x4D525032          # "MRP2": magic, crc, save count, values; crc over count and values
RECORD = struct.Struct("<III" + "i" * len(TABLE))
COPY_OFFSETS = (0, 512)     # two copies in the user block


class OutOfRange(ValueError):
    pass


class Params:
    """The values in RAM; ``set`` checks bounds, ``save``/``load`` use the user block.
    ``version`` counts the changes, so that what caches a value (a strategy's gains)
    knows to take it again."""

    def __init__(self):
        self.values = {p.name: p.default for p in TABLE}
        self.version = 0
        self.saves = 0              # the save count of the record loaded or last written

    def __getitem__(self, name):
        return self.values[name]

    def set(self, name, value):
        p = BY_NAME[name]
        if not p.allows(value):
            raise OutOfRange(f"{name} = {value} outside {p.span()}")
        if self.values[name] != value:
            self.values[name] = value
            self.version += 1

    def defaults(self):
        self.values = {p.name: p.default for p in TABLE}
        self.version += 1

    def restore(self, values):
        """Back to values taken before (a copy of ``values``)."""
        self.values = dict(values)
        self.version += 1

    def _record(self):
        body = struct.pack("<I" + "i" * len(TABLE), self.saves, *(self.values[p.name] for p in TABLE))
        return struct.pack("<II", MAGIC, binascii.crc32(body)) + body

    def save(self, nvm):
        """Write both copies, a damaged one first: a power cut during either write then
        leaves a whole one. (Written in a fixed order, a cut that tore the second copy,
        and one later that tore the first, lost the parameters: the fault campaign.) The
        record's save count is one more than either copy's: a cut that left the copy
        written first whole, the other one old, loads the new values."""
        copies = [_copy(nvm, off) for off in COPY_OFFSETS]
        self.saves = max([self.saves] + [c[0] for c in copies if c is not None]) + 1
        rec = self._record()
        damaged = [off for off, c in zip(COPY_OFFSETS, copies) if c is None]
        for off in damaged + [off for off in COPY_OFFSETS if off not in damaged]:
            nvm.write(off, rec)

    def load(self, nvm):
        """Take the whole copy (its CRC holds) with the higher save count; False (defaults
        kept) when neither is whole. Rows are only ever appended to the table, so the
        record of an older firmware (its first n rows, or the MRP1 record without a save
        count) loads too, the newer rows at their defaults: an update keeps the rider's
        settings."""
        copies = [c for c in (_copy(nvm, off) for off in COPY_OFFSETS) if c is not None]
        if not copies:
            return False
        saves, vals = max(copies, key=lambda c: c[0])     # the first of equals
        self.defaults()
        self.values.update((p.name, v) for p, v in zip(TABLE, vals))
        self.saves = saves
        self.version += 1
        return True


def _copy(nvm, off):
    """(save count, the values: the table's first n rows) of the copy at ``off``, or None
    when its magic, CRC or a value's bounds do not hold. An MRP1 record counts 0."""
    raw = nvm.read(off, RECORD.size)
    magic, crc = struct.unpack_from("<II", raw)
    if magic not in (MAGIC, MAGIC_V1):
        return None
    head = 4 if magic == MAGIC else 0               # the save count, under the CRC
    for n in range(len(TABLE), 0, -1):
        body = raw[8:8 + head + 4 * n]
        if crc != binascii.crc32(body):
            continue
        saves = struct.unpack_from("<I", body)[0] if head else 0
        vals = struct.unpack_from("<" + "i" * n, body, head)
        if all(p.allows(v) for p, v in zip(TABLE, vals)):
            return saves, vals
    return None
