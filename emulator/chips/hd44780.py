"""Hitachi HD44780 character LCD controller, 16×2, on an 8-bit bus.

Datasheet facts modelled (docs/board.md, Hitachi ADE-207-272): instructions (RS = 0)
0x01 clear, 0x02 home, 0x04|I/D<<1|S entry mode, 0x08|D<<2|C<<1|B display control,
0x10|S/C<<3|R/L<<2 cursor/display shift, 0x20|DL<<4|N<<3|F<<2 function set, 0x40|a CGRAM
address, 0x80|a DDRAM address; data (RS = 1) goes to DDRAM or CGRAM at the address
counter, which then moves by I/D. DDRAM in two-line mode: row 0 at 0x00-0x27, row 1 at
0x40-0x67 (40 characters a row, 16 visible, shifted by the display shift). Execution
time: clear and home 1.52 ms, everything else 37 µs (a data write 41 µs); reading RS = 0
returns the busy flag (bit 7) and the address counter.

As the chip would: an instruction or data byte written while busy is lost
(``lost_while_busy`` counts it); the chip powers up in 8-bit, one-line mode with the
display off (the firmware must initialise it). Rendered text shows DDRAM codes 0x20-0x7D
as ASCII, CGRAM characters 0-7 as their code number, anything else as '?'.
"""

T_CLEAR = 1.52e-3
T_INSTR = 37e-6
T_DATA = 41e-6
ROW_BASE = (0x00, 0x40)
ROW_LEN = 40


def _wrap(ac, two_lines):
    """The address counter after a step: rows of 40 joined end to end (0x27 → 0x40,
    0x67 → 0x00 and back); the undefined addresses 0x28-0x3F fold onto the row ends."""
    if not two_lines:
        return ac % 80
    if ac < 0:
        return 0x67
    if ac >= 0x68:
        return 0x00
    if 0x28 <= ac < 0x40:
        return 0x40 if ac == 0x28 else 0x27
    return ac


class HD44780:
    def __init__(self, rows=2, cols=16):
        self.rows, self.cols = rows, cols
        self.ddram = bytearray(b" " * 0x68)
        self.cgram = bytearray(64)
        self.ac = 0
        self.in_cgram = False
        self.increment, self.shift_on_write = True, False
        self.display_on = self.cursor_on = self.blink_on = False
        self.two_lines = False
        self.shift = 0
        self.busy_until = 0.0
        self.lost_while_busy = 0

    def busy(self, now):
        return now < self.busy_until

    def read(self, rs, now):
        """RS = 0: busy flag and address counter; RS = 1: data at the address counter."""
        if rs == 0:
            return (0x80 if self.busy(now) else 0) | (self.ac & 0x7F)
        value = (self.cgram if self.in_cgram else self.ddram)[self.ac % (64 if self.in_cgram else 0x68)]
        self._advance()
        return value

    def write(self, rs, value, now):
        """Write an instruction (RS = 0) or a data byte (RS = 1); False if lost while busy."""
        if self.busy(now):
            self.lost_while_busy += 1
            return False
        value &= 0xFF
        if rs:
            if self.in_cgram:
                self.cgram[self.ac % 64] = value
            else:
                self.ddram[self.ac] = value
            self._advance()
            if self.shift_on_write and not self.in_cgram:
                self.shift += 1 if self.increment else -1
            self.busy_until = now + T_DATA
            return True
        self.busy_until = now + (T_CLEAR if value in (0x01, 0x02, 0x03) else T_INSTR)
        if value & 0x80:
            self.in_cgram, self.ac = False, _wrap(value & 0x7F, self.two_lines)
        elif value & 0x40:
            self.in_cgram, self.ac = True, value & 0x3F
        elif value & 0x20:
            self.two_lines = bool(value & 0x08)
        elif value & 0x10:
            if value & 0x08:   # display shift: R/L = 0 moves the text left (window right)
                self.shift += -1 if value & 0x04 else 1
            else:
                self.ac = _wrap(self.ac + (1 if value & 0x04 else -1), self.two_lines)
        elif value & 0x08:
            self.display_on, self.cursor_on, self.blink_on = (bool(value & 4), bool(value & 2),
                                                              bool(value & 1))
        elif value & 0x04:
            self.increment, self.shift_on_write = bool(value & 2), bool(value & 1)
        elif value & 0x02:
            self.ac, self.shift, self.in_cgram = 0, 0, False
        elif value & 0x01:
            self.ddram[:] = b" " * len(self.ddram)
            self.ac, self.shift, self.in_cgram, self.increment = 0, 0, False, True
        return True

    def _advance(self):
        step = 1 if self.increment else -1
        if self.in_cgram:
            self.ac = (self.ac + step) % 64
        else:
            self.ac = _wrap(self.ac + step, self.two_lines)

    def text(self):
        """The visible characters, one string a row."""
        rows = []
        for r in range(self.rows):
            if not self.display_on or (r > 0 and not self.two_lines):
                rows.append(" " * self.cols)
                continue
            base = ROW_BASE[r] if self.two_lines else 0
            span = ROW_LEN if self.two_lines else 80
            chars = []
            for c in range(self.cols):
                code = self.ddram[base + (c + self.shift) % span]
                chars.append(chr(code) if 0x20 <= code <= 0x7D else str(code) if code < 8 else "?")
            rows.append("".join(chars))
        return rows

    def cursor(self):
        """(row, col) of the address counter in DDRAM."""
        if self.ac >= 0x40 and self.two_lines:
            return 1, self.ac - 0x40
        return 0, self.ac


class Bus:
    """The controller's pins on an 8-bit bus (datasheet, bus timing): RS and R/W set up,
    then E; a write latches DB7-DB0 on E's falling edge, a read drives them while E is
    high (RS 0: the busy flag and the address counter). ``wait(seconds)`` is the board's
    bus time: a busy flag read finds the controller busy and waits it out before the
    next read, the poll loop of a driver collapsed into one wait (the pin accesses
    themselves take no time next to the controller's 37 µs)."""

    RS, RW, E = 0x01, 0x02, 0x04

    def __init__(self, chip, now, wait):
        self.chip, self._now, self._wait = chip, now, wait
        self.control = 0
        self.data = 0
        self._driven = 0

    def set_control(self, value):
        rising, falling = value & ~self.control & self.E, self.control & ~value & self.E
        rs, rw = value & self.RS, value & self.RW
        if rising and rw:
            now = self._now()
            self._driven = self.chip.read(rs, now)
            if not rs and self.chip.busy(now):
                self._wait(self.chip.busy_until - now)
        if falling and not self.control & self.RW:
            self.chip.write(self.control & self.RS, self.data, self._now())
        self.control = value

    def read(self):
        """DB7-DB0 as the controller drives them (what it put out at E's rise)."""
        return self._driven
