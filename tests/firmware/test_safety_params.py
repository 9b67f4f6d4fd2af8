"""Sensor-fault monitor, coil limiter, parameters and calibration records."""
import struct
import zlib

import pytest

import hal
from firmware import calibration
from firmware.params import BY_NAME, COPY_OFFSETS, MAGIC, MAGIC_V1, TABLE, OutOfRange, Params
from firmware.safety import (CONFIRM_TICKS, FAULT_IMPLAUSIBLE, FAULT_RAILED, FAULT_STUCK,
                             STUCK_TICKS, CoilLimiter, SensorMonitor)


class RamNvm:
    def __init__(self):
        self.data = bytearray(b"\xff" * hal.NVM_SIZE)

    def read(self, offset, length):
        return bytes(self.data[offset:offset + length])

    def write(self, offset, data):
        self.data[offset:offset + len(data)] = data


def live(k):
    """Codes of healthy sensors: 1 g on Z, 0 on X, a little noise."""
    return [(4089 if ch % 2 == 0 else 0) + (k * 7 + ch * 3) % 11 for ch in range(8)]


def test_healthy_sensors_raise_no_fault():
    m = SensorMonitor([0] * 8)
    assert all(m.check(live(k)) for k in range(200)) and m.faults == 0


@pytest.mark.parametrize("value,kind", [(-32768, FAULT_RAILED), (32767, FAULT_RAILED),
                                        (15000, FAULT_IMPLAUSIBLE)])
def test_railed_and_implausible_after_confirmation(value, kind):
    m = SensorMonitor([0] * 8)
    for k in range(CONFIRM_TICKS):
        codes = live(k)
        codes[4] = value
        healthy = m.check(codes)
    assert not healthy and m.faults == kind | (1 << 4)


def test_stuck_within_range_but_not_a_saturated_sensor():
    m = SensorMonitor([0] * 8)
    for k in range(STUCK_TICKS):
        codes = live(k)
        codes[2] = 4100                 # frozen at a plausible value
        codes[6] = 10222                # a rear-axle sensor held at its +2.5 g saturation
        m.check(codes)
    assert m.faults == FAULT_STUCK | (1 << 2)


def test_faults_latch():
    m = SensorMonitor([0] * 8)
    bad = live(0)
    bad[0] = -32768
    m.check(bad), m.check(bad)
    assert not m.check(live(5))


def test_coil_limits():
    lim = CoilLimiter()
    assert lim.limit(2500) == 2000 and lim.limit(-5) == 0
    lim = CoilLimiter()
    out = [lim.limit(2000) for _ in range(20000)]
    # 2 A is allowed until the running mean of I² passes (1 A)², then 1 A
    first_limited = out.index(1000)
    assert 1500 < first_limited < 5000 and out[-1] == 1000
    recovered = [lim.limit(0) for _ in range(30000)]
    assert lim.limit(2000) == 2000 and recovered[-1] == 0


def test_params_bounds_and_two_copy_record():
    nvm = RamNvm()
    p = Params()
    with pytest.raises(OutOfRange):
        p.set("tick_hz", 5000)
    assert p["tick_hz"] == BY_NAME["tick_hz"].default
    p.set("strategy", 2)
    p.save(nvm)
    nvm.data[COPY_OFFSETS[0] + 9] ^= 0xFF          # a power cut mangled the first copy
    q = Params()
    assert q.load(nvm) and q["strategy"] == 2
    nvm.data[COPY_OFFSETS[1] + 9] ^= 0xFF
    r = Params()
    assert not r.load(nvm) and r["strategy"] == BY_NAME["strategy"].default


def test_the_newer_of_two_whole_copies_wins():
    """A cut after the copy written first (here the second: the first was damaged) left
    it whole with the new values, the other whole with the old: the save count decides."""
    nvm = RamNvm()
    p = Params()
    p.set("sky_gain", 800)
    p.save(nvm)
    old = nvm.read(COPY_OFFSETS[0], 512)
    p.set("sky_gain", 900)
    p.save(nvm)
    nvm.write(COPY_OFFSETS[0], old)                # as if the cut came before its write
    q = Params()
    assert q.load(nvm) and q["sky_gain"] == 900
    nvm.write(COPY_OFFSETS[1], old)
    r = Params()
    assert r.load(nvm) and r["sky_gain"] == 800


def test_a_save_counts_on_from_the_copies_in_the_block():
    """A board whose RAM knows no count (a fresh Params, as after a boot without a load)
    still writes a count above both copies'; an MRP1 copy beside an MRP2 one loses."""
    nvm = RamNvm()
    p = Params()
    for _ in range(3):
        p.save(nvm)                                 # counts 1, 2, 3
    q = Params()
    q.set("sky_gain", 700)
    q.save(nvm)
    assert struct.unpack_from("<I", nvm.read(COPY_OFFSETS[0], 12), 8)[0] == 4
    vals = [p[row.name] for row in TABLE]
    body = struct.pack("<" + "i" * len(vals), *vals)
    nvm.write(COPY_OFFSETS[1], struct.pack("<II", MAGIC_V1, zlib.crc32(body)) + body)
    r = Params()
    assert r.load(nvm) and r["sky_gain"] == 700


def test_a_record_of_an_older_table_keeps_its_values():
    """An older firmware's record: the magic, a CRC-32 over its 16 values, the values."""
    old = [p.default for p in TABLE[:16]]
    old[2] = 150                                   # soft_ma, tuned by the rider
    body = struct.pack("<16i", *old)
    nvm = RamNvm()
    nvm.write(COPY_OFFSETS[0], struct.pack("<II", MAGIC_V1, zlib.crc32(body)) + body)
    q = Params()
    assert q.load(nvm) and q["soft_ma"] == 150
    assert q["co_v_saddle"] == BY_NAME["co_v_saddle"].default
    nvm.data[COPY_OFFSETS[0] + 8 + 4 * 5] ^= 0x01   # one bit of firm_ma flipped: no prefix holds
    assert not Params().load(nvm)


def test_calibration_record_round_trip_and_corruption():
    nvm = RamNvm()
    assert calibration.load(nvm) is None
    calibration.save(nvm, [1, -2, 3, -4, 5, -6, 7, -8])
    assert calibration.load(nvm) == [1, -2, 3, -4, 5, -6, 7, -8]
    nvm.data[calibration.NVM_OFFSETS[0] + 6] ^= 1      # one copy spoilt: the other loads
    assert calibration.load(nvm) == [1, -2, 3, -4, 5, -6, 7, -8]
    nvm.data[calibration.NVM_OFFSETS[1] + 9] ^= 0x80
    assert calibration.load(nvm) is None


def test_a_calibration_of_an_older_firmware_in_the_first_copy_only_loads():
    nvm = RamNvm()
    calibration.save(nvm, [3] * 8)
    second = calibration.NVM_OFFSETS[1]
    nvm.data[second:second + calibration.RECORD.size] = b"\xff" * calibration.RECORD.size
    assert calibration.load(nvm) == [3] * 8


def test_calibration_offsets_from_rest_samples():
    cal = calibration.Calibration()
    for k in range(calibration.SAMPLES):
        cal.add([4089 + 30 + (k % 3) - 1 if ch % 2 == 0 else -12 for ch in range(8)])
    assert cal.done and cal.offsets() == [30, -12] * 4


@pytest.mark.parametrize("code, faulted", [(11999, False), (12000, True), (13000, True),
                                           (-11999, False), (-12000, True), (-13999, True)])
def test_the_implausible_threshold_is_where_the_sensor_cannot_reach(code, faulted):
    """|code| ≥ 12000 (2.93 g, past the ±2 g MEMSIC's saturation near 2.3 g) held for
    CONFIRM_TICKS is implausible; 11999 is not."""
    m = SensorMonitor([4089, 0] * 4)
    codes = live(0)
    codes[hal.CH_SADDLE_X] = code
    for _ in range(CONFIRM_TICKS + 1):
        m.check(list(codes))
    assert bool(m.faults & FAULT_IMPLAUSIBLE) == faulted
    assert bool(m.faults & (1 << hal.CH_SADDLE_X)) == faulted


def test_the_limiter_holds_its_limit_down_to_0_9_a_and_releases_as_the_float_model_says():
    """Sustained 2 A: limited once the running mean of I² passes 1 A², then 1 A steadily
    (no chatter at the 1 A² edge: the hysteresis); at 0 A it lets go when the mean falls
    to 0.81 A², on the tick a float model of the exponential mean predicts (within 1 %:
    the integer shift rounds each step's decrement up)."""
    lim = CoilLimiter()
    out = [lim.limit(2000) for _ in range(20000)]
    on = out.index(1000)
    assert lim.duty > 0 and all(o == 2000 for o in out[:on]) and all(o == 1000 for o in out[on:])
    duty0 = lim.duty
    released = next(k for k in range(1, 20000) if lim.limit(0) == 0 and not lim.limited)
    alpha = 2.0 ** -13
    model = next(k for k in range(1, 20000) if duty0 * (1 - alpha) ** (k - 1) <= 810_000)
    assert abs(released - model) <= 0.01 * model
    assert lim.limit(2000) == 2000                      # free again


def test_a_record_whose_crc_holds_but_a_value_is_out_of_range_is_not_loaded():
    nvm = RamNvm()
    p = Params()
    p.set("sky_gain", 800)
    p.save(nvm)
    vals = [p[row.name] for row in TABLE]
    i = TABLE.index(BY_NAME["sky_gain"])
    vals[i] = BY_NAME["sky_gain"].max + 1
    body = struct.pack("<I" + "i" * len(vals), 7, *vals)        # a save count, the values
    for off in COPY_OFFSETS:
        nvm.write(off, struct.pack("<II", MAGIC, zlib.crc32(body)) + body)
    fresh = Params()
    assert fresh.load(nvm) is False
    assert fresh["sky_gain"] == BY_NAME["sky_gain"].default


@pytest.mark.parametrize("value, allowed", [(0, True), (1, False), (1069, False), (1499, False),
                                            (1500, True), (20000, True), (20001, False)])
def test_a_set_speed_is_0_for_estimate_or_at_least_1500_mm_s(value, allowed):
    p = Params()
    if allowed:
        p.set("speed", value)
        assert p["speed"] == value
    else:
        with pytest.raises(OutOfRange):
            p.set("speed", value)
        assert p["speed"] == BY_NAME["speed"].default


class Torn(RamNvm):
    """A user block whose next write stops half way: the power is gone."""
    cut = False

    def write(self, offset, data):
        if self.cut:
            super().write(offset, data[:len(data) // 2])
            raise RuntimeError("power cut")
        super().write(offset, data)


@pytest.mark.parametrize("record", ["params", "calibration"])
def test_a_save_writes_a_damaged_copy_first_so_two_cuts_in_turn_leave_a_whole_one(record):
    """The second copy torn by one cut; the next save's first write torn too: what it
    wrote first must have been the damaged copy, so the good one is still whole."""
    nvm = Torn()
    p = Params()
    p.set("sky_gain", 800)
    offsets = [5] * 8

    def save():
        if record == "params":
            p.save(nvm)
        else:
            calibration.save(nvm, offsets)
    save()
    second = (COPY_OFFSETS if record == "params" else calibration.NVM_OFFSETS)[1]
    nvm.data[second + 9] ^= 0x40                       # the second copy damaged
    first = (COPY_OFFSETS if record == "params" else calibration.NVM_OFFSETS)[0]
    good = bytes(nvm.data[first:first + 512])
    p.set("sky_gain", 900)
    offsets = [6] * 8
    nvm.cut = True
    with pytest.raises(RuntimeError):
        save()
    assert bytes(nvm.data[first:first + 512]) == good  # the good copy was not the one written
    if record == "params":
        # the torn half reached past sky_gain, the only value that changed: that copy holds
        # the new record whole, and its save count is the higher
        q = Params()
        assert q.load(nvm) and q["sky_gain"] == 900
        # a change in the record's second half too: the torn copy is not whole, the old loads
        p.set("sh3_a2", 123)
        nvm.cut = False
        nvm.data[second + 9] ^= 0x40
        before = Params()
        before.load(nvm)
        nvm.cut = True
        with pytest.raises(RuntimeError):
            save()
        after = Params()
        assert after.load(nvm) and after.values == before.values and after["sh3_a2"] == 0
    else:
        assert calibration.load(nvm) == [5] * 8
