"""A flipped bit in each file of a board folder, at a random position: the user block
(the parameter and calibration records, each kept twice), the DataFlash dump (the ride
log's pages), the DataFlash's wear file (erase counts and its page-size word) and the
program flash (two signed images in slots A and B, their trailers). The board must boot
as before and lose at most what the bit fell in — a log page's records; an image
that no longer checks is passed over for the other slot — or refuse the file with one
line naming it, leaving it as it was."""
import random
import shutil

import pytest

from emulator import bootloader, slots
from emulator.board import EmulatedBoard
from emulator.board_files import BoardFileError
from emulator.chips.sst39sf040 import SST39SF040
from firmware import calibration
from firmware.params import COPY_OFFSETS, RECORD
from protocol import mcuboot, ridelog
from tests.faults.boards import logging_board
from tests.faults.ledger import PLAN
from tests.firmware.test_logger import records_of
from tests.test_bootloader import DEV_PUBLIC, running
from tests.tools.test_image import dev_key
from tools.deploy import image

RECORDS = [(at, RECORD.size) for at in COPY_OFFSETS] + \
          [(at, calibration.RECORD.size) for at in calibration.NVM_OFFSETS]


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """A board folder: its parameters changed and saved, calibrated, ride 1 (3 s at
    1 kHz) stopped and on the chip. Returns (folder, parameter values, offsets, ride 1's
    pages and records)."""
    folder = tmp_path_factory.mktemp("logged") / "board"
    board, app = logging_board(folder, 1)
    app.params.set("sky_gain", 1234)
    app.params.save(board.nvm)
    board.run(3.0)
    app.logger.stop()
    board.run(0.2)
    ride = app.logger.ring.rides[1]
    pages, records = list(ride.pages), records_of(board, ride)
    board.close()
    return folder, dict(app.params.values), list(app.offsets), pages, records


def flip(path, rng, where):
    """Flip one bit of ``path`` at a random byte of ``where`` [(start, length)]."""
    start, length = rng.choice(where)
    data = bytearray(path.read_bytes())
    at = start + rng.randrange(length)
    data[at] ^= 1 << rng.randrange(8)
    path.write_bytes(bytes(data))
    return at


def copies(folder, tmp_path, kind):
    """(k, a fresh copy of ``folder``) for each injection of ``kind``."""
    for k in range(PLAN[kind]):
        here = tmp_path / str(k)
        shutil.copytree(folder, here)
        yield k, here


def test_a_flipped_bit_in_the_user_block(logged, tmp_path, ledger):
    folder, values, offsets, _, _ = logged
    rng = random.Random("userblock")
    for k, here in copies(folder, tmp_path, "bit flip userblock.bin"):
        # each of the four records in turn (parameters ×2, calibration ×2), then anywhere
        where = [RECORDS[k % 4]] if k < 8 else [(0, 4096)]
        at = flip(here / "userblock.bin", rng, where)
        board, app = logging_board(here, k, block=None)
        assert app.params.values == values and app.offsets == offsets and app.calibrated, k
        hit = any(start <= at < start + size for start, size in RECORDS)
        ledger.write("bit flip userblock.bin", True,
                     outcome="a record's other copy loaded" if hit else "nothing hit")
        board.close()


def test_a_flipped_bit_in_the_dataflash(logged, tmp_path, ledger):
    folder, _, _, pages, records = logged
    rng = random.Random("dataflash")
    size = ridelog.PAGE_SIZE
    for k, here in copies(folder, tmp_path, "bit flip dataflash.bin"):
        where = [(p * size, size) for p in pages] if k % 3 else [(0, 8192 * size)]
        at = flip(here / "dataflash.bin", rng, where)
        hit = at // size
        board, app = logging_board(here, k, block=None)
        ride = app.logger.ring.rides[1]
        got = records_of(board, ride, skipped=1)      # a bad page is skipped, with a warning
        assert set(got) <= set(records) and set(ride.pages) <= set(pages), k
        lost = len(records) - len(got)
        if hit in pages:                               # that page's records, no more
            assert lost <= 110, (k, lost)
        else:
            assert lost == 0, k
        board.run(0.3)                                 # and it logs on
        assert app.logger.recording is not None and app.logger.ring.failed is None, k
        ledger.write("bit flip dataflash.bin", True, safe_bytes_lost=size if lost else 0,
                     unsaved_records_lost=0,
                     outcome="that page's records lost" if lost else "nothing hit")
        board.close()


def test_a_flipped_bit_in_the_dataflash_wear_file(logged, tmp_path, ledger):
    folder, _, _, pages, records = logged
    rng = random.Random("wear")
    for k, here in copies(folder, tmp_path, "bit flip dataflash.wear"):
        wear = here / "dataflash.wear"
        config = wear.stat().st_size - 4
        at = flip(wear, rng, [(config, 4)] if k % 4 == 0 else [(0, config)])
        before = wear.read_bytes()
        if at >= config:                               # the page-size word: refused, kept
            with pytest.raises(BoardFileError, match="dataflash.wear"):
                EmulatedBoard(here)
            assert wear.read_bytes() == before
            ledger.write("bit flip dataflash.wear", True, outcome="refused, one line, file kept")
            continue
        board, app = logging_board(here, k, block=None)
        assert records_of(board, app.logger.ring.rides[1]) == records, k
        ledger.write("bit flip dataflash.wear", True, outcome="a wear counter off, the log as it was")
        board.close()


@pytest.fixture(scope="module")
def flashed(tmp_path_factory):
    """A board folder with the factory image in slot A (order 1) and a newer one in slot
    B (order 2), both confirmed: B boots."""
    folder = tmp_path_factory.mktemp("flashed")
    board = EmulatedBoard(folder)
    images = (image.build(dev_key()), image.build(dev_key(), "0.9.5", security_counter=2))
    for index, img in enumerate(images):
        slot = slots.Slot(bootloader.flash_of(board), index, busy=lambda seconds: None)
        for address in slot.sectors(len(img)):
            slot.erase(address)
        slot.program(0, img)
        slot.activate(order=index + 1, permanent=True)
    board.close()
    return folder, images


def expected(folder, at, sizes):
    """The slot that must boot, from the trailers as the flip left them: the activated,
    not-bad slot of the highest order whose image the bit did not strike (both images
    are confirmed, so no test boot or revert comes into it)."""
    flash = SST39SF040(folder / "flash.bin")
    alive = []
    for i in range(2):
        t = slots.Slot(flash, i, busy=lambda seconds: None).trailer()
        if t.activated and not t.bad and not slots.BASES[i] <= at < slots.BASES[i] + sizes[i]:
            alive.append((t.order, i))
    return max(alive)[1]


def test_a_flipped_bit_in_the_program_flash(flashed, tmp_path, ledger):
    folder, images = flashed
    sizes = [len(img) for img in images]
    versions = [mcuboot.parse(img).version[:3] for img in images]
    rng = random.Random("flash")
    regions = [(slots.BASES[i], sizes[i]) for i in range(2)] + \
              [(slots.BASES[i] + slots.SLOT_SIZE - 4096, slots.BAD + 1) for i in range(2)]
    for k, here in copies(folder, tmp_path, "bit flip flash.bin"):
        at = flip(here / "flash.bin", rng, regions)
        board = EmulatedBoard(here)
        board.boot(bootloader.rom([DEV_PUBLIC]))
        version, _, app = running(board)               # a signed image that checks, and runs
        board.run(0.2)
        assert board.main_loop.__self__ is app and app.ticks > 0, k
        assert version == versions[expected(here, at, sizes)], (k, at)
        spoilt = [i for i in range(2) if slots.BASES[i] <= at < slots.BASES[i] + sizes[i]]
        ledger.write("bit flip flash.bin", True,
                     outcome=f"slot {slots.NAMES[spoilt[0]]}'s image fails its check, the other boots"
                     if spoilt else "a trailer bit: the slot MCUboot's rules choose boots")
        board.close()
