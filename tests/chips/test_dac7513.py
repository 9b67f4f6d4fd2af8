"""DAC7513 against its datasheet: 16-bit word, PD bits, VOUT = VREF·D/4096, power-on 0 V."""
import pytest
from hypothesis import given, strategies as st

from emulator.chips.dac7513 import DAC7513, PD_100K, PD_1K, PD_HIZ, PD_NORMAL, word


@pytest.mark.parametrize("pd,bits", [(PD_NORMAL, 0b00), (PD_1K, 0b01), (PD_100K, 0b10), (PD_HIZ, 0b11)])
def test_word_layout_for_every_power_down_mode(pd, bits):
    # DB15-14 don't care, DB13-12 PD1-PD0, DB11-0 data, MSB first
    assert word(0xABC, pd) == bytes(((bits << 4) | 0x0A, 0xBC))


def test_power_on_is_zero_volts():
    assert DAC7513().vout == 0.0


@given(st.integers(0, 4095))
def test_vout_is_vref_times_code_over_4096(code):
    dac = DAC7513(vref=5.0)
    dac.transaction(word(code))
    assert dac.vout == pytest.approx(5.0 * code / 4096)


def test_dont_care_bits_are_ignored_and_power_down_outputs_nothing():
    dac = DAC7513()
    dac.transaction(bytes((0xC8, 0x00)))    # DB15-14 set, code 0x800
    assert dac.code == 0x800 and dac.power_down == PD_NORMAL and dac.vout == pytest.approx(2.5)
    for pd in (PD_1K, PD_100K, PD_HIZ):
        dac.transaction(word(0xFFF, pd))
        assert dac.power_down == pd and dac.vout == 0.0


def test_short_write_is_aborted_and_extra_clocks_ignored():
    dac = DAC7513()
    dac.transaction(word(1000))
    dac.transaction(b"\x0f")                 # SYNC high before the 16th clock
    assert dac.code == 1000 and dac.aborted == 1
    dac.transaction(word(2000) + b"\xff\xff")
    assert dac.code == 2000
