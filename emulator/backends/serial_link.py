"""The serial HAL backend: ``hal.Board`` over the agent link (docs/protocol.md §6).

The firmware runs here, on the host, unchanged; the board (emulated or real, in agent
mode) runs the peripherals and the bike. ``frame`` mirrors ``EmulatedBoard.frame``: one
AG_STEP carries the outputs the last tick latched (DAC word, watchdog kick) and brings
back this tick's ADC scan and buttons; then the tick handler and one pass of the main
loop run on them. LCD, DataFlash and the user block are transactions of their own
(AG_LCD, AG_FLASH, AG_NVM). The link is the agent's, so the firmware's own UART sees a
quiet line.
"""
import hal
from protocol import commands as C
from protocol.commands import Cmd, Mode

CHUNK = 128              # AG_NVM, AG_FLASH data and SIM_RESULT: small frames get through a noisy line


def require_mode(client, mode, hint):
    """INFO's fields when the board is in ``mode``; else a HalError ending with ``hint``."""
    info = C.INFO.unpack(client.call(Cmd.INFO))
    if info["mode"] != mode:
        try:
            name = Mode(info["mode"]).name.lower()
        except ValueError:
            name = f"an unknown ({info['mode']})"
        if info["mode"] == Mode.BOOT and mode == Mode.APP:
            hint = f"it sits in its bootloader: mrs reset --port {client.url} boots its application"
        raise hal.HalError(f"{client.url}: the board is in {name} mode, not {Mode(mode).name.lower()} "
                           f"({hint})")
    return info


def require_agent(client):
    """INFO of a board in agent mode (one line for one that is not)."""
    return require_mode(client, Mode.AGENT, "start it with: mrs emulator --mode agent")


class SerialBoard:
    def __init__(self, client):
        self.client = client
        self.revision = require_agent(client)["hw_rev"]
        if self.revision not in hal.REVISIONS:
            raise hal.HalError(f"{client.url}: the board says it is revision {self.revision}; "
                            f"this firmware knows {', '.join(map(str, hal.REVISIONS))}")
        self.timer, self.watchdog = _Timer(self), _Watchdog(self)
        self.adc, self.dac = _Adc(self), _Dac(self)
        self.lcd, self.buttons, self.uart = _Lcd(self), _Buttons(self), _QuietUart()
        self.dataflash, self.nvm = _DataFlash(self), _Nvm(self)
        self.image = hal.Direct()
        self.tick_handler = None
        self.main_loop = None
        self.period_ns = None
        self.dac_log = []
        self._entry = None
        self._step = 0
        self._ticks = 0
        self._codes = (0,) * hal.ADC_CHANNELS
        self._buttons = 0
        self._dac = (0, hal.DAC_PD_NORMAL)
        self._kick = C.WDT_NONE
        self.watchdog_resets = 0
        self.late_steps = 0

    def boot(self, entry):
        self._entry = entry
        self.tick_handler = None
        self.main_loop = entry(self)

    def frame(self):
        if self.tick_handler is None:
            raise hal.HalError("the firmware did not start its timer")
        reply = self._exchange(self._step, self._kick)
        if self._step > 0:                      # tick 0 only fetches the first scan
            self._kick = C.WDT_NONE
        self._ticks += reply["missed"]
        self.late_steps += bool(reply["flags"] & C.STEP_LATE)
        if reply["flags"] & C.STEP_WATCHDOG_RESET:
            self.watchdog_resets += 1
            self.boot(self._entry)              # RAM lost; it sends AG_START again
            reply = self._exchange(0, C.WDT_NONE)
        self._step = reply["tick"]
        self._codes, self._buttons = reply["adc"], reply["buttons"]
        self._ticks += 1
        self.tick_handler()
        if self.main_loop is not None:
            self.main_loop()

    def finish(self):
        """Send the last tick's outputs: the board ends that frame (its plant moves on
        through the tick the firmware just computed)."""
        self._exchange(self._step, self._kick)
        self.tick_handler = None

    def _exchange(self, tick, kick):
        """One AG_STEP with the latched DAC word; the decoded response."""
        code, pd = self._dac
        return C.AG_STEPPED.unpack(self.client.call(Cmd.AG_STEP, C.AG_STEP.pack(
            tick=tick, dac=code, dac_pd=pd, wdt_kick=kick)))

    def close(self):
        self.client.close()


class _Timer:
    def __init__(self, b):
        self._b = b

    def start(self, rate_hz, callback):
        b = self._b
        reply = C.AG_STARTED.unpack(b.client.call(Cmd.AG_START, C.AG_START.pack(tick_hz=rate_hz)))
        b.period_ns = reply["period_ns"]
        b.tick_handler, b._step, b._ticks = callback, 0, 0
        return b.period_ns

    def stop(self):
        self._b.tick_handler = None

    def ticks(self):
        return self._b._ticks


class _Watchdog:
    def __init__(self, b):
        self._b = b

    def start(self, timeout_s_index):
        self._b._kick = C.WDT_START + timeout_s_index

    def kick(self):
        if self._b._kick == C.WDT_NONE:
            self._b._kick = C.WDT_KICK

    def reset_cause(self):
        return self._b.watchdog_resets > 0


class _Adc:
    def __init__(self, b):
        self._b = b

    def scan(self):
        return self._b._codes

    def read(self, channel):
        return self._b._codes[channel]


class _Dac:
    def __init__(self, b):
        self._b = b

    def write(self, code, power_down=hal.DAC_PD_NORMAL):
        self._b._dac = (code, power_down)
        self._b.dac_log.append((code, power_down))


class _Buttons:
    def __init__(self, b):
        self._b = b

    def read(self):
        return self._b._buttons


class _Lcd:
    def __init__(self, b):
        self._b = b

    def init(self):
        self._b.client.call(Cmd.AG_LCD, C.AG_LCD.pack(op=2, row=0, col=0))

    def clear(self):
        self._b.client.call(Cmd.AG_LCD, C.AG_LCD.pack(op=0, row=0, col=0))

    def write(self, row, col, text):
        if 0 <= row < hal.LCD_ROWS and 0 <= col < hal.LCD_COLS:
            self._b.client.call(Cmd.AG_LCD, C.AG_LCD.pack(op=1, row=row, col=col,
                                                          text=text.encode("ascii", "replace")))


class _DataFlash:
    def __init__(self, b):
        self._b = b

    def _op(self, op, page=0, offset=0, buffer=0, data=b""):
        return C.AG_FLASHED.unpack(self._b.client.call(Cmd.AG_FLASH, C.AG_FLASH.pack(
            op=op, buffer=buffer, page=page, offset=offset, data=data)))

    def status(self):
        return self._op(C.FLASH_STATUS)["status"]

    def ident(self):
        return self._op(C.FLASH_ID)["data"]

    def read_page(self, page, offset, length):
        out = b""
        while len(out) < length:
            n = min(CHUNK, length - len(out))
            out += self._op(C.FLASH_READ, page, offset + len(out), data=n.to_bytes(2, "little"))["data"]
        return out

    def write_buffer(self, buffer, offset, data):
        for i in range(0, len(data), CHUNK):
            self._op(C.FLASH_WRITE_BUFFER, 0, offset + i, buffer, bytes(data[i:i + CHUNK]))

    def program(self, buffer, page, erase=True):
        self._op(C.FLASH_PROGRAM if erase else C.FLASH_PROGRAM_NO_ERASE, page, 0, buffer)

    def erase_page(self, page):
        self._op(C.FLASH_ERASE, page)


class _Nvm:
    def __init__(self, b):
        self._b = b

    def read(self, offset, length):
        client = self._b.client
        chunks = client.pipeline(
            (Cmd.AG_NVM, C.AG_NVM.pack(op=C.NVM_READ, offset=o, length=min(CHUNK, offset + length - o)))
            for o in range(offset, offset + length, CHUNK))
        return b"".join(chunks)

    def write(self, offset, data):
        data = bytes(data)
        client = self._b.client
        for _ in client.pipeline(
                (Cmd.AG_NVM, C.AG_NVM.pack(op=C.NVM_WRITE, offset=offset + i,
                                           length=len(data[i:i + CHUNK]),
                                           data=data[i:i + CHUNK]))
                for i in range(0, len(data), CHUNK)):
            pass


class _QuietUart:
    """The firmware's UART when the line carries the agent protocol: nothing arrives,
    what is written goes nowhere."""
    baud = C.DEFAULT_BAUD

    def read(self, max_bytes=-1):
        return b""

    def write(self, data):
        return len(data)

    def set_baud(self, baud):
        pass
