"""The HIL agent (docs/protocol.md §6): the emulated board serving its peripherals and its
plant over the link while the firmware runs on the host. Sans-IO: ``receive`` takes
request bytes and returns response bytes.

One AG_STEP is one frame boundary of ``EmulatedBoard.frame``, in the same order, so a
firmware on the host sees exactly what it would see in process:

    AG_STEP(tick k, outputs of tick k−1)   apply the DAC word and the watchdog kick,
                                           end frame k−1 (plant, sensors, watchdog),
                                           begin frame k, scan the ADC over SPI
    response (k + 1, adc of tick k, …)     the firmware's tick k runs on these codes

The first AG_STEP after AG_START (tick 0) only begins a frame and scans: nothing has run
yet. A watchdog timeout while ending a frame sets ``flags`` bit 1 and stops the timer:
the host reboots its firmware, which sends AG_START again. Time only moves on AG_STEP, so
the run is deterministic whatever the link does (this is the emulated board's choice;
real hardware keeps its own timer, docs/protocol.md §6).

The SIM_* commands of an emulated board are ``emulator.sim``'s (shared with the board's
C agent, ``emulator.c_agent``); without ``make_board`` and ``score`` they answer
UNKNOWN_COMMAND, as on real hardware.
"""
import hal
from emulator.sim import Sim
from protocol import commands as C
from protocol.commands import Cmd, Mode, Status
from protocol.device import Responder

MAX_DATA = 1024
LCD_INIT = 2            # AG_LCD op 2, this project's extension: initialise the controller


class Agent:
    def __init__(self, board, info, make_board=None, score=None):
        board.boot(None)
        self.board = board
        self.info = info
        self.responder = Responder({
            Cmd.INFO: self._info, Cmd.RESET: self._reset,
            Cmd.AG_START: self._start, Cmd.AG_STEP: self._step, Cmd.AG_LCD: self._lcd,
            Cmd.AG_FLASH: self._flash, Cmd.AG_NVM: self._nvm,
        })
        self.sim = None
        if make_board is not None:
            self.sim = Sim(self, make_board, score)
            self.responder.handlers.update(self.sim.handlers)
        self.tick = None

    def receive(self, data, now_ms=0):
        return self.responder.receive(data, now_ms)

    def poll(self, now_ms):
        """Between arrivals: the baud fallback's clock; nothing to send."""
        self.responder.poll(now_ms)
        return b""

    @property
    def baud(self):
        return self.responder.baud

    @property
    def internal_errors(self):
        return self.responder.internal_errors

    def ride_on(self, board):
        """SIM_RIDE: ``board`` in place of the one riding (its timer not started)."""
        self.board.close()
        board.boot(None)
        self.board, self.tick = board, None

    # --- common -----------------------------------------------------------------------
    def _info(self, payload):
        C.EMPTY.unpack(payload)
        return Status.OK, C.INFO.pack(**dict(self.info, mode=Mode.AGENT))

    def _reset(self, payload):
        target = C.RESET.unpack(payload)["target"]
        if target != C.RESET_AGENT:
            return Status.NOT_ALLOWED, b""
        self.board.tick_handler = None
        self.tick = None
        return Status.OK, b""

    # --- the HAL over the link ----------------------------------------------------------
    def _start(self, payload):
        rate = C.AG_START.unpack(payload)["tick_hz"]
        if not 1 <= rate <= 10_000:
            return Status.OUT_OF_RANGE, b""
        period_ns = self.board.timer.start(rate, _no_handler)
        self.tick = 0
        return Status.OK, C.AG_STARTED.pack(period_ns=period_ns)

    def _step(self, payload):
        req = C.AG_STEP.unpack(payload)
        if self.tick is None:
            return Status.NOT_ALLOWED, b""
        if req["tick"] != self.tick or req["dac"] > 0xFFF or req["dac_pd"] > 3:
            return Status.BAD_ARGUMENT, b""
        b = self.board
        flags = late = 0
        if self.tick > 0:
            b.dac.write(req["dac"], req["dac_pd"])
            kick = req["wdt_kick"]
            if kick >= C.WDT_START:
                b.watchdog.start(min(kick - C.WDT_START, len(hal.WATCHDOG_TIMEOUTS_S) - 1))
            elif kick == C.WDT_KICK:
                b.watchdog.kick()
            resets = b.watchdog_resets
            late = b.end_frame()
            if self.sim is not None:
                self.sim.after_frame()
            if late:
                flags |= C.STEP_LATE
            if b.watchdog_resets != resets:
                flags |= C.STEP_WATCHDOG_RESET
        if not flags & C.STEP_WATCHDOG_RESET:
            b.begin_frame()
        codes = b.adc.scan()
        self.tick = None if flags & C.STEP_WATCHDOG_RESET else self.tick + 1
        return Status.OK, C.AG_STEPPED.pack(tick=(req["tick"] + 1) & 0xFFFFFFFF, adc=codes,
                                            buttons=b.buttons.read(), flags=flags,
                                            missed=min(late, 0xFFFF))

    def _lcd(self, payload):
        req = C.AG_LCD.unpack(payload)
        if req["op"] == 0:
            self.board.lcd.clear()
        elif req["op"] == LCD_INIT:
            self.board.lcd.init()
        elif req["op"] == 1:
            if req["row"] >= hal.LCD_ROWS or req["col"] >= hal.LCD_COLS:
                return Status.OUT_OF_RANGE, b""
            self.board.lcd.write(req["row"], req["col"], req["text"].decode("ascii", "replace"))
        else:
            return Status.BAD_ARGUMENT, b""
        return Status.OK, b""

    def _flash(self, payload):
        req = C.AG_FLASH.unpack(payload)
        df, op = self.board.dataflash, req["op"]
        page, offset, buffer, data = req["page"], req["offset"], req["buffer"], req["data"]
        if page >= hal.DF_PAGES or buffer >= hal.DF_BUFFERS or offset >= hal.DF_PAGE_SIZE:
            return Status.OUT_OF_RANGE, b""
        out = b""
        if op == C.FLASH_READ:
            length = int.from_bytes(data[:2], "little") if len(data) >= 2 else 0
            out = df.read_page(page, offset, min(length, MAX_DATA - 1, hal.DF_PAGE_SIZE - offset))
        elif op == C.FLASH_WRITE_BUFFER:
            if offset + len(data) > hal.DF_PAGE_SIZE:
                return Status.OUT_OF_RANGE, b""
            df.write_buffer(buffer, offset, data)
        elif op in (C.FLASH_PROGRAM, C.FLASH_PROGRAM_NO_ERASE):
            df.program(buffer, page, erase=op == C.FLASH_PROGRAM)
        elif op == C.FLASH_ERASE:
            df.erase_page(page)
        elif op == C.FLASH_ID:
            out = df.ident()
        elif op != C.FLASH_STATUS:
            return Status.BAD_ARGUMENT, b""
        return Status.OK, C.AG_FLASHED.pack(status=df.status(), data=out)

    def _nvm(self, payload):
        req = C.AG_NVM.unpack(payload)
        offset, length = req["offset"], req["length"]
        if req["op"] == C.NVM_READ:
            if length > MAX_DATA or offset + length > hal.NVM_SIZE:
                return Status.OUT_OF_RANGE, b""
            return Status.OK, self.board.nvm.read(offset, length)
        if req["op"] == C.NVM_WRITE:
            data = req["data"]
            if length != len(data):
                return Status.BAD_LENGTH, b""
            if offset + length > hal.NVM_SIZE:
                return Status.OUT_OF_RANGE, b""
            self.board.nvm.write(offset, data)
            return Status.OK, b""
        return Status.BAD_ARGUMENT, b""


def _no_handler():
    """The agent's Timer B runs without a handler on the board: the firmware's tick
    handler runs on the host, between AG_STEPs."""
