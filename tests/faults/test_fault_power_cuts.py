"""Power cuts at random instants on one board folder, ride after ride, half of them in
the middle of a parameter save (the user block's write torn at a random byte of either
copy, the first or the second in turn). After each the board boots on the same files: its
calibration and every earlier ride read back bit for bit, and so do the cut ride's pages
that were on the chip (the ride flagged); its parameters are the new values when a copy holds them
whole, else the old ones — never the defaults, however the tears fall save after save;
it lost
only records that were not yet on the chip."""
import random

from firmware import ride_ring
from firmware.params import BY_NAME, COPY_OFFSETS
from tests.faults.boards import BLOCK, count_samples, logging_board, lost_records, on_chip, safe_bytes_lost
from tests.faults.ledger import PLAN
from tests.firmware.test_logger import ride_bytes
from protocol import commands as C

# records not yet on the chip at a cut, at most: a page in the making (~110 at 1 kHz),
# those sampled while the page before it was being written, those waiting for the encoder
UNSAVED_MAX = 200


class PowerCut(Exception):
    pass


def tear(nvm, rng, torn_at):
    """The next save's writes: write ``torn_at`` (0: the first copy, 1: the second) stops
    at a random byte, and the power is gone."""
    write, calls = nvm.write, [0]

    def torn(offset, data):
        if calls[0] == torn_at:
            write(offset, data[:rng.randrange(len(data))])
            raise PowerCut
        calls[0] += 1
        write(offset, data)
    nvm.write = torn


def test_power_cuts_at_random_instants_and_inside_saves(tmp_path, ledger, monkeypatch):
    count_samples(monkeypatch)
    rng = random.Random("power")
    folder = tmp_path / "board"
    kept, offsets, values = {}, None, None
    # the last boot's, for the next one to check
    cut_ride, cut_logger, before, torn, torn_at, new_whole = None, None, b"", False, None, True
    for k in range(PLAN["power cut"] + 1):            # the last boot only looks
        board, app = logging_board(folder, k, block=BLOCK if k == 0 else None)
        if k:
            for number, data in kept.items():
                assert ride_bytes(board, app.logger.ring.rides[number]) == data, (k, number)
            assert app.offsets == offsets and app.calibrated, k
            # a copy holds the new record whole (the other one torn, or this one torn past
            # its last changed byte): the new values; else the old ones, from the other
            assert app.params.values == values[1 if new_whole else 0], k
            lost = lost_records(board, cut_logger, cut_ride)
            assert lost <= UNSAVED_MAX, (k, lost)
            after = on_chip(board, cut_ride)
            assert safe_bytes_lost(before, after) == 0, k
            cut = app.logger.ring.rides.get(cut_ride)
            if after:
                assert ride_ring.flags(cut, app.logger.recording) & C.LOG_CUT
                kept[cut_ride] = after
            # the time: from power on to logging again (control runs from the first tick)
            ledger.write("power cut", True, board.now(), unsaved_records_lost=lost,
                         outcome=(f"save torn in its write {torn_at + 1}, the "
                                  f"{'new' if new_whole else 'old'} values") if torn else "rebooted, log kept")
        if k == PLAN["power cut"]:
            break
        offsets, cut_ride, cut_logger = app.offsets, app.logger.recording.number, app.logger
        board.run(rng.uniform(0.05, 1.0))
        before = ride_bytes(board, app.logger.recording)        # its pages already on the chip
        old = dict(app.params.values)
        torn, torn_at = k % 2 == 1, (k // 2) % 2 if k % 2 else None
        if torn:
            app.params.set("sky_gain", rng.randrange(BY_NAME["sky_gain"].max))
            tear(board.nvm, rng, torn_at)
            try:
                app.params.save(board.nvm)
            except PowerCut:
                pass
        record, block = app.params._record(), (folder / "userblock.bin").read_bytes()
        new_whole = any(block[off:off + len(record)] == record for off in COPY_OFFSETS)
        values = (old, dict(app.params.values))
        del board, app                                  # no close, no flush: the power is gone
    assert len(kept) >= PLAN["power cut"] // 2

