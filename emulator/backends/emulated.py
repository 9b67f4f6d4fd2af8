"""The emulated board's HAL backend: each ``hal`` device interface (``hal.devices``) as
the firmware's driver would drive the chip behind it on the MTB MRS board, onto the chip
models of ``emulator/chips`` (docs/board.md): the ADS8345 scanned in one chip-select
period, DAC7513 words, Timer B, the watchdog, AT45DB642D opcodes on the DataFlash's SPI
port (with its bus time), the HD44780 waited on through its busy flag, the keypad, and
the RCM3000's user block in a file. ``emulator.board.EmulatedBoard`` holds one of each;
the serial backend (``emulator.backends.serial_link``) is the same interfaces over the
agent link.
"""
import hal
from emulator import board_files
from emulator.chips.ads8345 import CONTROL, decode, layout, results
from emulator.chips.dac7513 import word
from emulator.chips.hd44780 import ROW_BASE
from emulator.chips.rabbit import PERCLK_HZ, TimerB

# one CS-low transaction scans all 8 channels: 3-byte frames back to back, the LSB of each
# arriving in the next frame's first byte, and one trailing byte for the last LSB
SCAN_TX = b"".join(bytes((c, 0, 0)) for c in CONTROL) + b"\x00"
SCAN_FRAMES = tuple(range(0, 24, 3))
# the DataFlash hangs on a Rabbit serial port in clocked mode, internal clock: the bit
# clock is half of Timer A's output, which runs at perclk/2 with divisor 1 (Rabbit 3000
# User's Manual, serial ports and Timer A): perclk/4 = 7.37 MHz, 1.085 µs a byte
DF_SPI_BYTE_S = 8 * 4 / PERCLK_HZ

class Adc:
    def __init__(self, board):
        self._b = board
        self._scan_s = board.ads.frame_time_s(len(SCAN_TX))
        self._scan_words = layout(len(SCAN_TX), SCAN_FRAMES)

    def scan(self):
        b = self._b
        b._bus_s += self._scan_s                # bus_time, once a tick
        return results(b.ads.transaction(SCAN_TX), self._scan_words)

    def read(self, channel):
        b = self._b
        tx = bytes((CONTROL[channel], 0, 0, 0))
        b.bus_time(b.ads.frame_time_s(len(tx)))
        return decode(b.ads.transaction(tx), (0,))[0]


class Dac:
    def __init__(self, board):
        self._b = board

    def write(self, code, power_down=hal.DAC_PD_NORMAL):
        self._b.dac_chip.transaction(word(code, power_down))


class Timer:
    def __init__(self, board):
        self._b = board

    def start(self, rate_hz, callback):
        b = self._b
        b.set_period(TimerB.configure(rate_hz))
        b.tick_handler = callback
        b.timer_ticks = 0
        return b.period.ns

    def stop(self):
        self._b.tick_handler = None

    def ticks(self):
        return self._b.timer_ticks


class Watchdog:
    def __init__(self, board):
        self._b = board

    def start(self, timeout_s_index):
        self._b.wdt_chip.start(timeout_s_index, self._b.now())

    def kick(self):
        self._b.wdt_chip.kick(self._b.now())

    def reset_cause(self):
        return self._b.watchdog_resets > 0 and self._b.last_reset == "watchdog"


class DataFlash:
    def __init__(self, board):
        self._b = board

    def _x(self, tx):
        b = self._b
        out = b.dataflash_chip.transaction(tx, b.now())
        b.bus_time(len(tx) * DF_SPI_BYTE_S)
        b.dataflash_spi_s += len(tx) * DF_SPI_BYTE_S
        return out

    def _addr(self, page, offset=0):
        a = (page << (10 if self._b.dataflash_chip.page_size == 1024 else 11)) | offset
        return bytes(((a >> 16) & 0xFF, (a >> 8) & 0xFF, a & 0xFF))

    def status(self):
        return self._x(b"\xd7\x00")[1]

    def ident(self):
        return self._x(b"\x9f" + bytes(4))[1:4]

    def read_page(self, page, offset, length):
        return self._x(b"\xd2" + self._addr(page, offset) + bytes(4 + length))[8:]

    def write_buffer(self, buffer, offset, data):
        self._x((b"\x84", b"\x87")[buffer] + self._addr(0, offset) + bytes(data))

    def program(self, buffer, page, erase=True):
        op = (0x83, 0x86)[buffer] if erase else (0x88, 0x89)[buffer]
        self._x(bytes((op,)) + self._addr(page))

    def erase_page(self, page):
        self._x(b"\x81" + self._addr(page))


class UserBlock:
    """The RCM3000 flash user block, kept in ``userblock.bin`` (``hal.Nvm``; the tools
    open a board folder's with it too)."""

    def __init__(self, path):
        self._path = path
        board_files.ensure(path, hal.NVM_SIZE)
        self._data = bytearray(path.read_bytes())

    def read(self, offset, length):
        if offset < 0 or length < 0 or offset + length > hal.NVM_SIZE:
            raise ValueError(f"user block read {offset}+{length} outside 0..{hal.NVM_SIZE}")
        return bytes(self._data[offset:offset + length])

    def write(self, offset, data):
        if offset < 0 or offset + len(data) > hal.NVM_SIZE:
            raise ValueError(f"user block write {offset}+{len(data)} outside 0..{hal.NVM_SIZE}")
        self._data[offset:offset + len(data)] = data
        self._path.write_bytes(self._data)


class Lcd:
    """HD44780 driver: waits on the busy flag before each byte (bus time). The chip keeps
    its power and contents across a CPU reset; the firmware initialises it (``init``)."""

    def __init__(self, board):
        self._b = board

    def init(self):
        for instr in (0x38, 0x0C, 0x06, 0x01):   # 8-bit, 2 lines; display on; increment; clear
            self._put(0, instr)

    def _put(self, rs, value):
        b = self._b
        chip = b.lcd_chip
        # polled until clear, as the flag is: one wait of busy_until − now can land a rounding
        # short of it in float seconds, and the byte written then would be lost
        while chip.busy(b.now()):
            b.bus_time(max(chip.busy_until - b.now(), 1e-9))
        chip.write(rs, value, b.now())

    def clear(self):
        self._put(0, 0x01)

    def write(self, row, col, text):
        if not (0 <= row < hal.LCD_ROWS and 0 <= col < hal.LCD_COLS):
            return
        self._put(0, 0x80 | (ROW_BASE[row] + col))
        for ch in text[:hal.LCD_COLS - col]:
            code = ord(ch)
            self._put(1, code if 0x20 <= code <= 0x7D else ord("?"))


class Buttons:
    def __init__(self, board):
        self._b = board

    def read(self):
        return self._b.keypad.level(self._b.now())
