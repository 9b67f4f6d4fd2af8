"""The LCD as the firmware keeps it: what it shows (``shown``), what it should show
(``want``), and a pass's slice of writes that brings the one to the other.

The HD44780 needs 37-41 µs a character and 1.52 ms to clear (its datasheet): a whole
screen written at once would hold the main loop longer than a tick. So ``poll`` writes
at most one run of CHARS_PER_PASS changed characters of one row a pass, and only what
changed; a screen that keeps changing (live values) is asked for at most every
REDRAW_MS by the menu. ``start`` initialises the controller: at every boot, a watchdog
reset included (the LCD keeps its power and whatever it showed, the firmware does not);
the first write waits CLEAR_MS for the clear in it to finish, rather than the driver
waiting on the busy flag for 1.5 ms inside a pass.
"""
import hal

CHARS_PER_PASS = 2
CLEAR_MS = 3                    # the HD44780's clear takes 1.52 ms; the first tick counts as 1 ms
BLANK = " " * hal.LCD_COLS


class Display:
    def __init__(self, lcd):
        self.lcd = lcd
        self.shown = [BLANK] * hal.LCD_ROWS
        self.want = [BLANK] * hal.LCD_ROWS
        self.cursor = (0, 0)
        self.quiet_until = 0
        self.settled = True             # want == shown, kept here: the panel asks every pass

    def start(self, now_ms):
        self.lcd.init()
        self.shown = [BLANK] * hal.LCD_ROWS
        self.settled = self.want == self.shown
        self.cursor = (0, 0)
        self.quiet_until = now_ms + CLEAR_MS

    def show(self, lines):
        """Ask for two lines (padded or cut to the width)."""
        self.want = [(line + BLANK)[:hal.LCD_COLS] for line in lines]
        self.settled = self.want == self.shown

    def poll(self, now_ms):
        """Write one run of changed characters; False when there was nothing to write."""
        if now_ms < self.quiet_until:
            return False
        for row in range(hal.LCD_ROWS):
            want, shown = self.want[row], self.shown[row]
            if want == shown:
                continue
            col = next(i for i in range(hal.LCD_COLS) if want[i] != shown[i])
            end = col + 1
            while end < hal.LCD_COLS and end - col < CHARS_PER_PASS and want[end] != shown[end]:
                end += 1
            self.lcd.write(row, col, want[col:end])
            self.shown[row] = shown[:col] + want[col:end] + shown[end:]
            self.settled = self.want == self.shown
            self.cursor = (row, end)
            return True
        return False
