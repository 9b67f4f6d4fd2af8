"""ADS8345 against its datasheet: control bytes, channel order, coding, 24-clock framing."""
from hypothesis import given, strategies as st

from emulator.chips.ads8345 import ADS8345, CONTROL, decode

# docs/board.md / datasheet table: single-ended CH0..CH7, S = 1, SGL = 1, PD = 11
DATASHEET_CONTROL = (0x87, 0xC7, 0x97, 0xD7, 0xA7, 0xE7, 0xB7, 0xF7)


def chip_with_distinct_inputs():
    adc = ADS8345()
    adc.vin = [0.3 + 0.5 * ch for ch in range(8)]   # 0.3 … 3.8 V, all different
    return adc


def expected(v, com=2.5, vref=2.5):
    c = round((v - com) / vref * 32768)
    return max(-32768, min(32767, c))


def test_control_bytes_are_the_datasheet_ones():
    assert CONTROL == DATASHEET_CONTROL


def test_each_control_byte_selects_its_channel():
    adc = chip_with_distinct_inputs()
    for ch, control in enumerate(DATASHEET_CONTROL):
        rx = adc.transaction(bytes((control, 0, 0, 0)))
        assert decode(rx, (0,)) == [expected(adc.vin[ch])]


def dout_bits(code):
    """DOUT of one 24+1-clock frame, bit by bit: 8 clocks during the control byte, one BUSY
    clock low, then D15 … D0 (datasheet timing diagram)."""
    bits = [0] * 8 + [0] + [(code >> (15 - k)) & 1 for k in range(16)]
    bits += [0] * (32 - len(bits))
    return bytes(int("".join(map(str, bits[i:i + 8])), 2) for i in range(0, 32, 8))


@given(st.integers(-32768, 32767))
def test_framing_matches_the_bit_level_timing(code):
    adc = ADS8345()
    adc.vin[0] = 2.5 + code / 32768 * 2.5
    rx = adc.transaction(bytes((0x87, 0, 0, 0)))
    assert rx == dout_bits(code & 0xFFFF)


@given(st.floats(-1.0, 6.0, allow_nan=False))
def test_twos_complement_coding_and_clipping(v):
    adc = ADS8345()
    adc.vin[3] = v
    got = decode(adc.transaction(bytes((0xD7, 0, 0, 0))), (0,))[0]
    assert abs(got - expected(v)) <= 1
    if v <= 0.0:
        assert got == -32768
    if v >= 5.0:
        assert got == 32767


def test_back_to_back_frames_carry_the_lsb_in_the_next_control_byte():
    adc = chip_with_distinct_inputs()
    adc.vin[0] = 2.5 + 1 / 32768 * 2.5     # code 1: only the LSB set
    tx = bytes((0x87, 0, 0, 0xC7, 0, 0, 0))
    rx = adc.transaction(tx)
    assert rx[3] & 0x80 and decode(rx, (0, 3)) == [1, expected(adc.vin[1])]


def test_differential_pairs():
    adc = chip_with_distinct_inputs()
    # SGL = 0, A2A1A0 = 001: +IN CH2, −IN CH3; 101 swaps them
    for control, (pos, neg) in ((0x93, (2, 3)), (0xD3, (3, 2))):
        got = decode(adc.transaction(bytes((control, 0, 0, 0))), (0,))[0]
        assert got == expected(adc.vin[pos] - adc.vin[neg], com=0.0)


def test_leading_zeros_and_short_transactions():
    adc = chip_with_distinct_inputs()
    rx = adc.transaction(bytes((0, 0, 0x97, 0, 0, 0)))
    assert decode(rx, (2,)) == [expected(adc.vin[2])]
    assert adc.transaction(b"\x87") == b"\x00"            # CS rose after the control byte
    partial = adc.transaction(b"\x87\x00")                 # … or inside the result
    assert partial[1] == (expected(adc.vin[0]) & 0xFFFF) >> 9
    assert adc.transaction(b"") == b""


def test_unsupported_power_down_modes_read_zero():
    adc = chip_with_distinct_inputs()
    assert adc.transaction(bytes((0x85, 0, 0, 0))) == bytes(4)   # PD = 01, internal clock
    assert adc.unsupported == 1


@given(st.binary(max_size=64))
def test_any_bytes_never_raise(tx):
    adc = chip_with_distinct_inputs()
    assert len(adc.transaction(tx)) == len(tx)


def test_frame_time_is_within_100_ksps():
    assert ADS8345().frame_time_s(3) <= 1 / 100e3 + 1e-12


@given(st.lists(st.floats(-1.0, 6.0, allow_nan=False), min_size=8, max_size=8))
def test_front_end_conversion_matches_the_chip(volts):
    import numpy as np
    from emulator.chips.ads8345 import convert
    adc = ADS8345()
    adc.vin = list(volts)
    codes = np.zeros(8, dtype=np.int64)
    convert(np.array(volts), adc.vref, adc.com, codes)
    assert codes.tolist() == [adc.code(c) for c in CONTROL]
    fast = ADS8345()
    fast.set_inputs(list(volts), codes.tolist())
    assert fast.transaction(bytes((0x87, 0, 0, 0xC7, 0, 0, 0))) == adc.transaction(bytes((0x87, 0, 0, 0xC7, 0, 0, 0)))


@given(st.lists(st.tuples(st.sampled_from(CONTROL), st.integers(0, 2)), min_size=1, max_size=8),
       st.lists(st.floats(0.0, 5.0, allow_nan=False), min_size=8, max_size=8))
def test_packed_fast_path_and_decode_match_the_bit_level_frames(frames, volts):
    """Any run of single-ended frames, with leading-zero gaps: DOUT from converted codes
    (the board's path) equals the chip's own conversion frame by frame, and decode takes
    every frame's result back out."""
    import numpy as np
    from emulator.chips.ads8345 import convert
    tx, starts = bytearray(), []
    for control, gap in frames:
        tx += bytes(gap)
        starts.append(len(tx))
        tx += bytes((control, 0, 0))
    tx = bytes(tx + b"\x00")
    slow = ADS8345()
    slow.vin = list(volts)
    codes = np.zeros(8, dtype=np.int64)
    convert(np.array(volts), slow.vref, slow.com, codes)
    fast = ADS8345()
    fast.set_inputs(list(volts), codes.tolist())
    rx = fast.transaction(tx)
    assert rx == slow.transaction(tx)
    assert decode(rx, tuple(starts)) == [slow.code(control) for control, _ in frames]
