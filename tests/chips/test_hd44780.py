"""HD44780 against its datasheet: instruction set, DDRAM addressing, busy flag, text."""
from emulator.chips.hd44780 import HD44780, T_CLEAR, T_DATA, T_INSTR


def initialised():
    lcd, t = HD44780(), 0.0
    for instr in (0x38, 0x0C, 0x06, 0x01):
        assert lcd.write(0, instr, t)
        t += T_CLEAR
    return lcd, t


def put(lcd, t, text, addr):
    lcd.write(0, 0x80 | addr, t)
    t += T_INSTR
    for ch in text:
        lcd.write(1, ord(ch), t)
        t += 50e-6
    return t


def test_powers_up_dark_and_initialises():
    assert HD44780().text() == [" " * 16, " " * 16]
    lcd, _ = initialised()
    assert lcd.two_lines and lcd.display_on and lcd.increment


def test_ddram_rows_start_at_0x00_and_0x40():
    lcd, t = initialised()
    t = put(lcd, t, "SKYHOOK", 0x00)
    t = put(lcd, t, "1.2 A", 0x40 + 11)
    assert lcd.text() == ["SKYHOOK         ", "           1.2 A"]
    assert lcd.cursor() == (1, 16)


def test_address_counter_runs_from_row_0_end_into_row_1():
    lcd, t = initialised()
    put(lcd, t, "AB", 0x27)
    assert lcd.ddram[0x27] == ord("A") and lcd.ddram[0x40] == ord("B")


def test_busy_flag_and_writes_lost_while_busy():
    lcd, t = initialised()
    lcd.write(0, 0x01, t)                                   # clear: 1.52 ms
    assert lcd.read(0, t + 1e-3) & 0x80
    assert not lcd.write(1, ord("X"), t + 1e-3)
    assert lcd.lost_while_busy == 1
    assert lcd.read(0, t + T_CLEAR) == 0x00                 # ready, address 0
    lcd.write(1, ord("Y"), t + T_CLEAR)
    assert lcd.read(0, t + T_CLEAR + 10e-6) & 0x80          # a data write takes ~41 µs
    assert lcd.text()[0].startswith("Y")


def test_display_shift_and_home():
    lcd, t = initialised()
    t = put(lcd, t, "0123456789ABCDEFGH", 0x00)
    lcd.write(0, 0x18, t)                                   # shift the display left
    assert lcd.text()[0] == "123456789ABCDEFG"
    lcd.write(0, 0x02, t + T_INSTR)                         # home undoes the shift
    assert lcd.text()[0] == "0123456789ABCDEF"


def test_bytes_outside_ascii_render_visibly():
    lcd, t = initialised()
    lcd.write(0, 0x80, t)
    lcd.write(1, 0xFF, t + T_INSTR)
    lcd.write(1, 0x03, t + T_INSTR + T_DATA)
    assert lcd.text()[0][:2] == "?3"
