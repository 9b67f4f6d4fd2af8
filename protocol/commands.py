"""Command, kind and status codes of protocol v1, and every payload layout, declared once.

A ``Layout`` is a little-endian struct of named fields, optionally followed by a ``tail``
of free bytes (PING's data, LCD text, flash data). ``pack`` builds a payload from field
values, ``unpack`` checks the length and returns a dict; a wrong length raises
``LayoutError``, which a board answers with BAD_LENGTH.

Commands 0x58-0x5F are this project's extension for emulated boards (docs/protocol.md leaves
the choice to the project, docs/protocol.md records it): ``SIM_RIDE`` chooses what the
emulated bike rides and ``SIM_RESULT`` reads the ride's indices back, so a host-side
firmware run over the agent link can be scored like an in-process one; ``SIM_PRESS``
puts the rider's finger on the emulated keypad and ``SIM_LCD`` reads the LCD's glass,
so that the panel can be tried over the agent link too. Real hardware answers
UNKNOWN_COMMAND.
"""
import struct
from enum import IntEnum


class Kind(IntEnum):
    REQUEST = 0
    RESPONSE = 1
    EVENT = 2


class Status(IntEnum):
    OK = 0
    UNKNOWN_COMMAND = 1
    BAD_LENGTH = 2
    BAD_ARGUMENT = 3
    OUT_OF_RANGE = 4
    NOT_ALLOWED = 5
    BUSY = 6
    NOT_FOUND = 7
    VERIFY_FAILED = 8
    AUTH_FAILED = 9
    IO_ERROR = 10
    INTERNAL = 11


class Cmd(IntEnum):
    PING = 0x00
    INFO = 0x01
    RESET = 0x02
    SET_BAUD = 0x03
    LINK_STATS = 0x04
    PARAM_COUNT = 0x10
    PARAM_DESC = 0x11
    PARAM_GET = 0x12
    PARAM_SET = 0x13
    PARAM_SAVE = 0x14
    PARAM_DEFAULTS = 0x15
    LCD_READ = 0x20
    BUTTON = 0x21
    TELEMETRY = 0x22
    LOG_LIST = 0x30
    LOG_READ = 0x31
    LOG_CHECK = 0x32
    LOG_ERASE = 0x33
    LOG_CONTROL = 0x34
    BL_STATUS = 0x40
    BL_BEGIN = 0x41
    BL_DATA = 0x42
    BL_END = 0x43
    BL_ACTIVATE = 0x44
    BL_ERASE = 0x45
    CONFIRM = 0x48
    AG_START = 0x50
    AG_STEP = 0x51
    AG_LCD = 0x52
    AG_FLASH = 0x53
    AG_NVM = 0x54
    SIM_RIDE = 0x58
    SIM_RESULT = 0x59
    SIM_PRESS = 0x5A
    SIM_LCD = 0x5B


def command_name(cmd):
    """A command's name for messages (its hex code when it has none)."""
    try:
        return Cmd(cmd).name
    except ValueError:
        return f"command 0x{cmd:02X}"


class Mode(IntEnum):
    BOOT = 0
    APP = 1
    AGENT = 2


# RESET targets, AG_STEP flags and AG_FLASH operations
RESET_BOOT, RESET_BOOTLOADER, RESET_AGENT = 0, 1, 2
STEP_LATE, STEP_WATCHDOG_RESET = 0x01, 0x02
FLASH_STATUS, FLASH_READ, FLASH_WRITE_BUFFER, FLASH_PROGRAM, FLASH_ERASE, FLASH_ID = range(6)
FLASH_PROGRAM_NO_ERASE = 6      # the project's extension (docs/protocol.md): 0x88/0x89
NVM_READ, NVM_WRITE = 0, 1
# wdt_kick of AG_STEP: 0 no kick, 1 kick; 2 + i starts the watchdog with timeout index i
# (hal.WATCHDOG_TIMEOUTS_S) and kicks it — a board that only knows 0/1 sees a kick
WDT_NONE, WDT_KICK, WDT_START = 0, 1, 2

BOARD_ID = 0x4D52
PROTO_VERSION = 1
DEFAULT_BAUD = 115200
BAUD_FALLBACK_MS = 2000
HOST_GONE_MS = 10_000       # silence, after valid frames at a SET_BAUD rate, that also reverts it
WINDOW = 8
# LOG_LIST flags, LOG_ERASE's "every ride", LOG_CONTROL actions
LOG_COMPLETE, LOG_CUT, LOG_OVERWRITTEN = 0x01, 0x02, 0x04
LOG_ALL = 0xFFFF
LOG_STOP, LOG_START = 0, 1
# BL_STATUS slot states, BL_BEGIN compression and flags (docs/protocol.md), BL_ACTIVATE modes
SLOT_EMPTY, SLOT_VALID, SLOT_TEST, SLOT_CONFIRMED, SLOT_BAD = range(5)
COMPRESSION_NONE, COMPRESSION_ZLIB = 0, 1
BEGIN_ALLOW_DOWNGRADE = 0x01    # the project's extension: an optional flags byte
ACTIVATE_TEST, ACTIVATE_PERMANENT = 0, 1
BL_DATA_MAX = 1020              # stream bytes of a BL_DATA request: max_payload less its offset
LOG_LIST_MAX = 64               # entries per LOG_LIST response
LOG_READ_MAX = 1020             # data of a LOG_READ response: max_payload less its offset


class LayoutError(ValueError):
    pass


class Layout:
    """Fields are (name, struct code); a count before a numeric code ("8h") makes the field
    a tuple of that many values (a count before "s" is a fixed-size byte string)."""

    def __init__(self, *fields, tail=None):
        self.names = tuple(name for name, _ in fields)
        self.struct = struct.Struct("<" + "".join(fmt for _, fmt in fields))
        self.counts = tuple(int(fmt[:-1]) if fmt[:-1] and fmt[-1] != "s" else 0
                            for _, fmt in fields)
        self.tail = tail

    @property
    def size(self):
        return self.struct.size

    def pack(self, **values):
        flat = []
        for name, count in zip(self.names, self.counts):
            if count:
                flat.extend(values[name])
            else:
                flat.append(values[name])
        data = self.struct.pack(*flat)
        if self.tail is not None:
            data += bytes(values.get(self.tail, b""))
        return data

    def unpack(self, payload):
        n = self.struct.size
        if len(payload) < n or (self.tail is None and len(payload) != n):
            raise LayoutError(f"payload of {len(payload)} bytes, expected "
                              f"{n}{' or more' if self.tail else ''}")
        flat = self.struct.unpack_from(payload)
        out, i = {}, 0
        for name, count in zip(self.names, self.counts):
            out[name] = flat[i:i + count] if count else flat[i]
            i += count or 1
        if self.tail is not None:
            out[self.tail] = bytes(payload[n:])
        return out


EMPTY = Layout()
PING = Layout(tail="data")
INFO = Layout(("proto", "B"), ("mode", "B"), ("board_id", "H"), ("hw_rev", "B"),
              ("fw_major", "B"), ("fw_minor", "B"), ("fw_patch", "H"), ("serial", "I"),
              ("df_pages", "H"), ("df_page_size", "H"), ("max_payload", "H"), ("name", "16s"))
RESET = Layout(("target", "B"))
SET_BAUD = Layout(("baud", "I"))
LINK_STATS = Layout(("rx_frames", "I"), ("rx_dropped", "I"), ("tx_frames", "I"),
                    ("duplicates", "I"))
AG_START = Layout(("tick_hz", "H"))
AG_STARTED = Layout(("period_ns", "I"))
AG_STEP = Layout(("tick", "I"), ("dac", "H"), ("dac_pd", "B"), ("wdt_kick", "B"))
AG_STEPPED = Layout(("tick", "I"), ("adc", "8h"), ("buttons", "B"), ("flags", "B"),
                    ("missed", "H"))
AG_LCD = Layout(("op", "B"), ("row", "B"), ("col", "B"), tail="text")
AG_FLASH = Layout(("op", "B"), ("buffer", "B"), ("page", "H"), ("offset", "H"), tail="data")
AG_FLASHED = Layout(("status", "B"), tail="data")
AG_NVM = Layout(("op", "B"), ("offset", "H"), ("length", "H"), tail="data")
PARAM_COUNT = Layout(("count", "H"))
PARAM_DESC = Layout(("index", "H"))
PARAM_DESCRIBED = Layout(("id", "H"), ("type", "B"), ("scale_exp", "b"), ("min", "i"), ("max", "i"),
                         ("default", "i"), ("unit", "8s"), ("name", "16s"))
PARAM_ID = Layout(("id", "H"))
PARAM_VALUE = Layout(("id", "H"), ("value", "i"))
LCD_STATE = Layout(("rows", "B"), ("cols", "B"), ("cur_row", "B"), ("cur_col", "B"), tail="text")
BUTTON = Layout(("mask", "B"), ("hold_ms", "H"))
TELEMETRY = Layout(("rate_hz", "H"))
TELEMETRY_EVENT = Layout(("tick", "I"), ("strategy", "B"), ("faults", "H"), ("dac", "H"),
                         ("coil_ma", "H"), ("accel", "8h"))
LOG_LIST = Layout(("first", "H"))
LOG_LISTED = Layout(("total", "H"), ("n", "B"), tail="entries")
LOG_ENTRY = Layout(("ride", "H"), ("length", "I"), ("rate_hz", "H"), ("flags", "B"),
                   ("start_tick", "I"))
LOG_READ = Layout(("ride", "H"), ("offset", "I"), ("length", "H"))
LOG_DATA = Layout(("offset", "I"), tail="data")
LOG_RIDE = Layout(("ride", "H"))            # LOG_CHECK's and LOG_ERASE's request, LOG_CONTROL's response
LOG_CHECKED = Layout(("length", "I"), ("crc32", "I"))
LOG_CONTROL = Layout(("action", "B"))
BL_SLOT = Layout(("state", "B"), ("major", "B"), ("minor", "B"), ("patch", "H"), ("size", "I"),
                 ("sha256", "32s"))
BL_STATUS = Layout(("active", "B"), tail="slots")          # then 2 × BL_SLOT
BL_BEGIN = Layout(("slot", "B"), ("size", "I"), ("compression", "B"), tail="flags")
# BL_BEGIN's tail: nothing, a flags byte, or a flags byte and the file's SHA-256 — then the
# board keeps what a cut transfer of that image left and answers where the stream starts,
# and which slot holds that very file whole already (0xFF: none)
BL_BEGUN = Layout(("start", "I"), ("held", "B"))
HELD_NONE = 0xFF
BL_ERASE = Layout(("slot", "B"))
BL_DATA = Layout(("offset", "I"), tail="data")
BL_ENDED = Layout(("sha256", "32s"))
BL_ACTIVATE = Layout(("slot", "B"), ("mode", "B"))
# AUTH_FAILED from BL_END or BL_ACTIVATE says which rule refused the image (docs/protocol.md §7):
# no trusted key's signature, a trusted key named but its signature not verifying, or a
# security counter below the confirmed image's (``floor``)
BL_REFUSED = Layout(("reason", "B"), ("counter", "I"), ("floor", "I"))
REFUSED_KEY, REFUSED_DOWNGRADE, REFUSED_SIGNATURE = 1, 2, 3     # 3: a trusted key's, not verifying
SIM_RIDE = Layout(("seed", "I"), ("duration_ms", "I"), tail="scenario")
SIM_RESULT = Layout(("offset", "I"), ("length", "H"))
SIM_RESULTED = Layout(("total", "I"), tail="data")
SIM_PRESS = Layout(("mask", "B"), ("hold_ms", "H"))
SIM_LCD = Layout(tail="text")


# what an OK response to each command carries, to tell a frame that passed its CRC-16 by
# chance on a noisy line (a dropped byte, 1 in 65536) from a real answer: a response
# whose length its layout cannot have is no answer
RESPONSES = {
    Cmd.INFO: INFO, Cmd.RESET: EMPTY, Cmd.SET_BAUD: EMPTY, Cmd.LINK_STATS: LINK_STATS,
    Cmd.PARAM_COUNT: PARAM_COUNT, Cmd.PARAM_DESC: PARAM_DESCRIBED, Cmd.PARAM_GET: PARAM_VALUE,
    Cmd.PARAM_SET: PARAM_VALUE, Cmd.PARAM_SAVE: EMPTY, Cmd.PARAM_DEFAULTS: EMPTY,
    Cmd.LCD_READ: LCD_STATE, Cmd.BUTTON: EMPTY, Cmd.TELEMETRY: EMPTY,
    Cmd.LOG_LIST: LOG_LISTED, Cmd.LOG_READ: LOG_DATA, Cmd.LOG_CHECK: LOG_CHECKED,
    Cmd.LOG_ERASE: EMPTY, Cmd.LOG_CONTROL: LOG_RIDE, Cmd.AG_START: AG_STARTED,
    Cmd.AG_STEP: AG_STEPPED, Cmd.AG_LCD: EMPTY, Cmd.AG_FLASH: AG_FLASHED, Cmd.SIM_RIDE: EMPTY,
    Cmd.SIM_RESULT: SIM_RESULTED, Cmd.SIM_PRESS: EMPTY, Cmd.SIM_LCD: SIM_LCD,
    Cmd.BL_STATUS: BL_STATUS, Cmd.BL_BEGIN: EMPTY, Cmd.BL_DATA: EMPTY, Cmd.BL_END: BL_ENDED,
    Cmd.BL_ACTIVATE: EMPTY, Cmd.BL_ERASE: EMPTY, Cmd.CONFIRM: EMPTY,
}


def pack_bl_status(active, entries):
    """BL_STATUS's payload: ``active`` and each slot's (state, major, minor, patch, size,
    sha256)."""
    return BL_STATUS.pack(active=active, slots=b"".join(
        BL_SLOT.pack(**dict(zip(BL_SLOT.names, entry))) for entry in entries))


def unpack_bl_status(payload):
    """(active, [each slot's BL_SLOT fields])."""
    reply = BL_STATUS.unpack(payload)
    raw, size = reply["slots"], BL_SLOT.size
    if len(raw) % size:
        raise LayoutError(f"BL_STATUS slots of {len(raw)} bytes")
    return reply["active"], [BL_SLOT.unpack(raw[i:i + size]) for i in range(0, len(raw), size)]


def plausible(cmd, request, status, payload):
    """Whether a response's payload can be the answer to ``request`` (an error carries
    none, but for the errors that state one: a bootloader's AUTH_FAILED says its rule in
    BL_REFUSED; a PING echoes as many bytes — not necessarily the same: a board answering
    from its memory of an earlier session echoes that session's, and sending the same
    seq again could never mend that; the others have their layout's length)."""
    if status == Status.AUTH_FAILED and cmd in (Cmd.BL_END, Cmd.BL_ACTIVATE):
        return len(payload) in (0, BL_REFUSED.size)
    if status != Status.OK:
        return not payload
    if cmd == Cmd.BL_BEGIN:                 # BL_BEGUN when the request named its image
        return len(payload) in (0, BL_BEGUN.size)
    if cmd == Cmd.PING:
        return len(payload) == len(request)
    layout = RESPONSES.get(cmd)
    if layout is None:
        return True
    return len(payload) >= layout.size if layout.tail else len(payload) == layout.size
