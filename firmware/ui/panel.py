"""The board's panel in the main loop — keys sampled, the menu fed, the display brought
up to date, a slice a pass — and its services: LCD_READ (what the LCD shows, from the
firmware's own copy) and BUTTON (a press held for ``hold_ms`` that goes through the same
debouncer as a finger's; answered once it has been taken and released).

Costs a pass: nothing but a few comparisons when no key is down and the screen is
settled. The keys are sampled every SAMPLE_MS; a screen of live values is rendered
every REDRAW_MS, any other after a key.
"""
import hal
from firmware.ui.display import Display
from firmware.ui.keys import DEBOUNCE_MS, Keys
from firmware.ui.menu import Menu
from protocol import commands as C
from protocol.commands import Cmd, Status

SAMPLE_MS = 5
REDRAW_MS = 200
MAX_HOLD_MS = 10_000


class Panel:
    def __init__(self, app):
        self.board = app.board
        self.keys = Keys()
        self.menu = Menu(app)
        self.display = Display(app.board.lcd)
        self._now_ms = app.now_ms           # the firmware's time, for BUTTON's hold
        self.display.start(app.now_ms())
        self._sample_at = self._redraw_at = 0

    def poll(self, now_ms):
        """One pass of the panel (``now_ms``: the firmware's time)."""
        redraw = now_ms >= self._redraw_at
        if now_ms >= self._sample_at:
            self._sample_at = now_ms + SAMPLE_MS
            for key, repeats in self.keys.sample(self.board.buttons.read(), now_ms):
                self.menu.key(key, repeats, now_ms)
                redraw = True
        if redraw:
            self._redraw_at = now_ms + (REDRAW_MS if self.menu.live else 10 * REDRAW_MS)
            self.display.show(self.menu.render(now_ms))
        if not self.display.settled:
            self.display.poll(now_ms)

    def handlers(self):
        """LCD_READ and BUTTON for ``Link.serve``."""
        now_ms = self._now_ms
        def lcd_read(payload):
            C.EMPTY.unpack(payload)
            row, col = self.display.cursor
            return Status.OK, C.LCD_STATE.pack(rows=hal.LCD_ROWS, cols=hal.LCD_COLS, cur_row=row,
                                                cur_col=col, text="".join(self.display.shown).encode())

        def button(payload):
            req = C.BUTTON.unpack(payload)
            mask, hold = req["mask"], req["hold_ms"]
            if not mask or mask & ~0xF or hold > MAX_HOLD_MS:
                return Status.BAD_ARGUMENT, b""
            while self.keys.busy(0xF):                    # a press before this one
                yield
            self.keys.press(mask, now_ms(), hold)
            until = now_ms() + hold + DEBOUNCE_MS + 2 * SAMPLE_MS
            while now_ms() < until or self.keys.busy(mask):
                yield
            return Status.OK, b""

        return {Cmd.LCD_READ: lcd_read, Cmd.BUTTON: button}
