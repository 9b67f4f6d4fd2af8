"""The board's C agent (``board/``, built as ``emulator._board_agent``) on the emulated
board: the code a real MTB MRS board runs in agent mode, here on a port whose SPI, pins,
Timer B, watchdog and user block are the emulator's chip models (``board/host/
bsp_host.c`` calls the functions below). Sans-IO like ``emulator.agent.Agent``, and
serving the same: ``receive`` takes the host's bytes and returns the board's.

Each chip-select period goes to its chip's ``transaction`` as it is clocked (the bytes
the chip sees and sends), charged to the board's bus time as the Python drivers charge
theirs; the LCD's pins drive an ``hd44780.Bus``; the keys read the keypad's contacts,
active low. Time moves only when the agent waits for Timer B's tick in an AG_STEP: the
board then ends the frame (plant, sensors) and begins the next, and the tick is raised,
once and once more for each period the frame ran late — so a ride through this agent
is the in-process ride, bit for bit, as through the Python agent.

The extension's module holds one agent (its C state is static, as on the board): the
newest ``CAgent`` is the one the callbacks serve, and an older one refuses to run. A
callback that fails (a chip model raising) is kept in ``internal_errors`` and the port
reports it (``bsp_fault``): the request's answer is INTERNAL, as the Python agent's.
"""
import functools

import hal
from emulator.backends.emulated import DF_SPI_BYTE_S
from emulator.chips.hd44780 import Bus
from emulator.chips.rabbit import TickPeriod
from emulator.sim import Sim
from protocol.commands import DEFAULT_BAUD, LayoutError, Status

try:
    from emulator._board_agent import ffi, lib
except ImportError:             # built without a C compiler (the install's extension is optional)
    ffi = lib = None

MISSING = ("the C agent is not built (no C compiler when the package was installed): "
           "install gcc (apt-get install gcc), then reinstall (rm -rf .venv; make test)")
CS_ADC, CS_DAC, CS_FLASH = 0, 1, 2
PINS_LCD_DATA, PINS_LCD_CTRL, PINS_KEYS = 0, 1, 2
WATCHDOG_HIT = 0xFF
TAKE = 65536

_serving = None                 # the CAgent the C side's callbacks reach


class NotBuilt(RuntimeError):
    pass


class CAgent:
    def __init__(self, board, hw_rev=1, serial=0, home_baud=DEFAULT_BAUD,
                 make_board=None, score=None):
        global _serving
        if lib is None:
            raise NotBuilt(MISSING)
        board.boot(None)
        self.board = board
        self.sim = Sim(self, make_board, score) if make_board is not None else None
        self.internal_errors = []
        self._bus = None
        self._out = ffi.new("uint8_t[]", TAKE)
        _serving = self
        self.ride_on(board, boot=False)
        lib.host_boot(hw_rev, serial & 0xFFFFFFFF, home_baud)

    def ride_on(self, board, boot=True):
        """``board`` in place of the one riding (SIM_RIDE): the agent's timer and the
        firmware's watchdog stop, as on a board just powered."""
        if boot:
            self.board.close()
            board.boot(None)
            lib.agent_stop(1)
        self.board = board
        self._bus = Bus(board.lcd_chip, board.now, board.bus_time)

    @property
    def baud(self):
        return lib.host_baud()

    def receive(self, data, now_ms=0):
        """The bytes the board sends while it serves ``data``."""
        self._check_serving()
        out = bytearray()
        view = memoryview(bytes(data))
        while True:
            if view:
                view = view[lib.host_put(bytes(view), min(len(view), 0xFFFF)):]
            lib.host_pass(now_ms & 0xFFFFFFFF)
            if lib.agent_waiting():
                self._tick()
            out += self._take()
            if not view and not lib.host_pending() and lib.link_idle():
                return bytes(out)

    def poll(self, now_ms):
        """A main-loop pass with nothing arrived (the baud fallback's clock)."""
        self._check_serving()
        lib.host_pass(now_ms & 0xFFFFFFFF)
        return self._take()

    def _check_serving(self):
        if _serving is not self:
            raise RuntimeError("another CAgent took the C agent over (its state is the module's)")

    def _take(self):
        n = lib.host_take(self._out, TAKE - 1)
        return ffi.buffer(self._out, n)[:]

    def _tick(self):
        """Timer B's tick the waiting AG_STEP asks for: the frame it closes ends (none
        before tick 0), the next begins."""
        b = self.board
        periods = 1
        if lib.agent_step_tick() > 0:
            periods += b.end_frame()
            if self.sim is not None:
                self.sim.after_frame()
        b.begin_frame()
        for _ in range(periods):
            lib.agent_tick()

    # --- the port's devices, called from bsp_host.c ------------------------------------
    def spi(self, chip, buf, n):
        b = self.board
        tx = ffi.buffer(buf, n)[:]
        if chip == CS_ADC:
            b.bus_time(b.ads.frame_time_s(n))
            rx = b.ads.transaction(tx)
        elif chip == CS_DAC:
            rx = b.dac_chip.transaction(tx)
        elif chip == CS_FLASH:
            rx = b.dataflash_chip.transaction(tx, b.now())
            b.bus_time(n * DF_SPI_BYTE_S)
            b.dataflash_spi_s += n * DF_SPI_BYTE_S
        else:
            rx = b"\xff" * n            # no chip on that select: MISO floats high
        ffi.memmove(buf, rx, n)

    def pins_write(self, group, value):
        if group == PINS_LCD_DATA:
            self._bus.data = value
        elif group == PINS_LCD_CTRL:
            self._bus.set_control(value)

    def pins_read(self, group):
        if group == PINS_LCD_DATA:
            return self._bus.read()
        if group == PINS_KEYS:
            return ~self.board.keypad.level(self.board.now()) & 0xFF
        return 0xFF

    def timer(self, divider, step, matches):
        b = self.board
        if not divider:
            b.tick_handler = None
            return
        b.set_period(TickPeriod(divider, step, matches, divider * step * matches))
        b.tick_handler = _no_handler
        b.timer_ticks = 0

    def watchdog(self, index):
        if index == WATCHDOG_HIT:
            self.board.watchdog.kick()
        else:
            self.board.watchdog.start(min(index, len(hal.WATCHDOG_TIMEOUTS_S) - 1))

    def command(self, cmd, payload, n, out, out_len):
        handler = self.sim.handlers.get(cmd) if self.sim is not None else None
        if handler is None:
            return Status.UNKNOWN_COMMAND
        try:
            status, data = handler(ffi.buffer(payload, n)[:])
        except LayoutError:
            return Status.BAD_LENGTH
        except Exception as e:  # noqa: BLE001 — a board answers, whatever went wrong in a handler
            self.internal_errors.append(f"{type(e).__name__}: {e}")
            return Status.INTERNAL
        ffi.memmove(out, data, len(data))
        out_len[0] = len(data)
        return status


def _no_handler():
    """Timer B runs without a handler on the emulated board: the agent counts its ticks."""


def _guarded(default):
    """A callback that cannot raise into C (cffi would print the error and return 0): a
    failure is kept, the port faults (the answer is INTERNAL) and C gets ``default``."""
    def wrap(fn):
        @functools.wraps(fn)
        def call(*args):
            try:
                return fn(*args)
            except Exception as e:  # noqa: BLE001 — kept, and the board's answer is INTERNAL's
                _serving.internal_errors.append(f"{type(e).__name__}: {e}")
                lib.host_fail()
                return default
        return call
    return wrap


if lib is not None:
    @ffi.def_extern()
    @_guarded(None)
    def py_spi(chip, buf, n):
        _serving.spi(chip, buf, n)

    @ffi.def_extern()
    @_guarded(None)
    def py_pins_write(group, value):
        _serving.pins_write(group, value)

    @ffi.def_extern()
    @_guarded(0x00)             # not the LCD's busy flag: a driver polling it would spin
    def py_pins_read(group):
        return _serving.pins_read(group)

    @ffi.def_extern()
    @_guarded(None)
    def py_timerb(divider, step, matches):
        _serving.timer(divider, step, matches)

    @ffi.def_extern()
    @_guarded(None)
    def py_watchdog(index):
        _serving.watchdog(index)

    @ffi.def_extern()
    @_guarded(0)
    def py_clock():
        return _serving.board.perclk() & 0xFFFFFFFF

    @ffi.def_extern()
    @_guarded(None)
    def py_nvm_read(offset, out, n):
        ffi.memmove(out, _serving.board.nvm.read(offset, n), n)

    @ffi.def_extern()
    @_guarded(None)
    def py_nvm_write(offset, data, n):
        _serving.board.nvm.write(offset, ffi.buffer(data, n)[:])

    @ffi.def_extern()
    @_guarded(Status.INTERNAL)
    def py_command(cmd, payload, n, out, out_len):
        return _serving.command(cmd, payload, n, out, out_len)
