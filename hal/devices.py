"""The board's device interfaces, as typing.Protocols: what the firmware may call.

Units are those of the chips: ADC codes, DAC codes, bytes, nanoseconds. No backend detail
(SPI framing, serial frames) shows through: the emulated board drives its chip models over
SPI, the serial backend maps the same calls onto agent commands.
"""
from typing import Callable, NamedTuple, Protocol, Sequence


class HalError(Exception):
    """A backend cannot give the firmware the board it asks for: the board is in another
    mode, of a revision the firmware does not know, or the firmware never started its
    timer. One line for the user, never a traceback."""


class Timer(Protocol):
    """Rabbit Timer B as a periodic interrupt."""

    def start(self, rate_hz: int, callback: Callable[[], None]) -> int:
        """Call ``callback`` at ``rate_hz``; returns the actual period in ns (quantized)."""

    def stop(self) -> None: ...

    def ticks(self) -> int:
        """Interrupts raised since start (a tick missed by a late handler still counts)."""


class Watchdog(Protocol):
    """The Rabbit's hardware watchdog: not kicked within the timeout → CPU reset."""

    def start(self, timeout_s_index: int) -> None:
        """Enable with hal.board.WATCHDOG_TIMEOUTS_S[timeout_s_index]."""

    def kick(self) -> None: ...

    def reset_cause(self) -> bool:
        """True when the last boot came from a watchdog reset."""


class Adc(Protocol):
    """ADS8345: 8 single-ended channels as signed 16-bit codes."""

    def scan(self) -> Sequence[int]:
        """All 8 channels in channel order, sampled at the start of the current tick."""

    def read(self, channel: int) -> int: ...


class Dac(Protocol):
    """DAC7513 into the W-Box: 12-bit code and power-down mode, latched at the tick's end."""

    def write(self, code: int, power_down: int = 0) -> None: ...


class DataFlash(Protocol):
    """AT45DB642D: two SRAM buffers in front of 8192 pages (opcodes of docs/board.md)."""

    def status(self) -> int:
        """The status register: bit7 ready, bit6 compare, bits5-2 density, bit0 page size."""

    def ident(self) -> bytes: ...

    def read_page(self, page: int, offset: int, length: int) -> bytes: ...

    def write_buffer(self, buffer: int, offset: int, data: bytes) -> None: ...

    def program(self, buffer: int, page: int, erase: bool = True) -> None:
        """Buffer → page (erase first, or AND into it); returns at once, the chip goes busy."""

    def erase_page(self, page: int) -> None: ...


class Nvm(Protocol):
    """The RCM3000 flash user block (parameters, calibration)."""

    def read(self, offset: int, length: int) -> bytes: ...

    def write(self, offset: int, data: bytes) -> None: ...


class Lcd(Protocol):
    """16×2 character display (HD44780): the firmware initialises it at every boot."""

    def init(self) -> None:
        """8-bit bus, two lines, display on, cursor off, increment, cleared."""

    def clear(self) -> None: ...

    def write(self, row: int, col: int, text: str) -> None: ...


class Buttons(Protocol):
    """Raw levels of UP, DOWN, OK, BACK (hal.board.BTN_*), bouncing: debounce in firmware."""

    def read(self) -> int: ...


class Uart(Protocol):
    """A serial port, non-blocking."""

    def read(self, max_bytes: int = -1) -> bytes:
        """What has arrived, possibly nothing."""

    def write(self, data: bytes) -> int:
        """Queue bytes; returns how many were accepted (the FIFO may be full)."""

    baud: int
    """The rate the port runs at (at boot: the rate the board was set up with)."""

    def set_baud(self, baud: int) -> None:
        """Change the rate after the bytes already queued have been sent."""


class SlotImage(NamedTuple):
    """An image in a slot as the bootloader judges it (mcumgr's image state)."""
    slot: int                   # 0 = A, 1 = B
    version: tuple              # (major, minor, patch, build)
    hash: bytes                 # the image's SHA-256 (its hash TLV)
    size: int
    bootable: bool              # whole, signed by a trusted key, not reverted
    pending: bool               # the next reset starts it (on test, or for good: permanent)
    confirmed: bool             # activated for good
    active: bool                # running now
    permanent: bool             # pending for good: no test boot


class Refused(Exception):
    """An update the bootloader's rules refuse. ``kind`` names the rule (one of
    REFUSALS), the message says why in a line."""

    def __init__(self, kind, why):
        super().__init__(why)
        self.kind = kind


REFUSALS = ("no-bootloader", "not-image", "too-large", "overrun", "no-upload", "hash",
            "corrupt", "key", "signature", "downgrade", "pending", "in-use", "no-image", "active",
            "slot")


class Image(Protocol):
    """The bootloader's services to the image it started (MCUboot's
    ``boot_set_confirmed`` and bootutil's slot writes; MicroPython's
    ``machine.reset``/``machine.bootloader``).

    An update goes to the slot not running: ``upload`` opens it (or resumes the upload of
    the same image the slot holds part of), ``write`` takes it in order and ``pump``
    programs it, ``finish`` checks it by the bootloader's rules, ``select`` activates an
    image. The ones that
    take flash time are generators (a slice of work each pass of the main loop) that
    return their result; a broken rule raises ``Refused``."""

    def testing(self) -> bool:
        """The running image boots on test: the next reset reverts it unless confirmed."""

    def confirm(self) -> None:
        """Mark the running image good (its slot stays active after resets)."""

    def next_boot(self, target: int) -> bool:
        """What the coming reset starts: 0 the active image, 1 the bootloader. False when
        the board cannot (it has no bootloader)."""

    def running(self):
        """(the slot running, each slot as (state, major, minor, patch, size, sha256)) as
        the bootloader sees them (MCUboot's shared boot data); None without a bootloader."""

    def images(self) -> Sequence[SlotImage]:
        """The slots that hold an image."""

    def upload(self, size: int, sha: bytes):
        """Open the free slot for an image of ``size`` bytes whose file has SHA-256
        ``sha`` (a generator: erasing); returns the offset the upload goes on from (0, or
        what the slot kept of an earlier upload of the same image)."""

    def write(self, offset: int, data: bytes):
        """Take ``data`` at ``offset`` of the open upload (a generator: it waits while the
        flash is behind); returns the offset the next chunk goes at."""

    def pump(self) -> None:
        """Program a slice of what the upload took (once a main-loop pass)."""

    def finish(self):
        """Check the uploaded image (a generator); returns its SlotImage."""

    def select(self, sha256: bytes, permanent: bool) -> SlotImage:
        """Boot the image of hash ``sha256`` at the next reset: on test, or for good."""

    def erase(self, slot: int):
        """Erase ``slot`` (a generator): never the one running or the only bootable one."""


class Direct:
    """``Image`` of a board whose firmware was put there without a bootloader (the
    bench's boards, the host's firmware over the agent link): nothing to confirm, a
    reset starts the same firmware, and there are no slots to update."""

    def testing(self):
        return False

    def confirm(self):
        pass

    def next_boot(self, target):
        return target == 0

    def running(self):
        return None

    def images(self):
        return []

    def _none(self, *_):
        raise Refused("no-bootloader", "this board has no bootloader: no slots to update")

    upload = write = finish = select = erase = _none

    def pump(self):
        pass


class Board(Protocol):
    revision: int
    """The board's revision (hal.board.REVISIONS), strapped on the board: what its ADC
    channels carry."""
    timer: Timer
    watchdog: Watchdog
    adc: Adc
    dac: Dac
    dataflash: DataFlash
    nvm: Nvm
    lcd: Lcd
    buttons: Buttons
    uart: Uart
    image: Image


# A firmware is its entry point: called at every boot with the board, it sets up (starts
# the timer with its tick handler) and returns the body of its main loop, which the board
# calls between ticks for as long as it runs.
Entry = Callable[[Board], Callable[[], None]]
