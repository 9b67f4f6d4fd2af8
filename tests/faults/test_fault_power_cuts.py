"""Power cuts at random instants on one board folder, ride after ride, half of them in
the middle of a parameter save (the user block's write torn at a random byte of either
copy). After each the board boots on the same files: its calibration and every earlier
ride read back bit for bit, its parameters are the old values or the new ones (never
the defaults), the cut ride is flagged, and it lost only records that were not yet on
the chip."""
import random

from firmware.params import BY_NAME
from tests.faults.boards import BLOCK, count_samples, logging_board, lost_records
from tests.faults.ledger import PLAN
from tests.firmware.test_logger import ride_bytes
from protocol import commands as C

# records not yet on the chip at a cut, at most: a page in the making (~110 at 1 kHz),
# those sampled while the page before it was being written, those waiting for the encoder
UNSAVED_MAX = 200


class PowerCut(Exception):
    pass


def tear(nvm, rng):
    """The next save's writes: one of them stops at a random byte, and the power is gone."""
    write, calls, torn_at = nvm.write, [0], rng.randrange(2)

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
    for k in range(PLAN["power cut"] + 1):            # the last boot only looks
        board, app = logging_board(folder, k, block=BLOCK if k == 0 else None)
        if k:
            for number, data in kept.items():
                assert ride_bytes(board, app.logger.rides[number]) == data, (k, number)
            assert app.offsets == offsets and app.calibrated, k
            assert app.params.values in values, k
            lost = lost_records(board, cut_logger, cut_ride)
            assert lost <= UNSAVED_MAX, (k, lost)
            cut = app.logger.rides.get(cut_ride)
            if cut is not None and cut is not app.logger.recording:
                assert app.logger.flags(cut) & C.LOG_CUT
                kept[cut_ride] = ride_bytes(board, cut)
            # the time: from power on to logging again (control runs from the first tick)
            ledger.write("power cut", True, board.now(), unsaved_records_lost=lost,
                         outcome="torn save, old or new values" if torn else "rebooted, log kept")
        if k == PLAN["power cut"]:
            break
        offsets, cut_ride, cut_logger = app.offsets, app.logger.recording.number, app.logger
        board.run(rng.uniform(0.05, 1.0))
        old = dict(app.params.values)
        torn = k % 2 == 1
        if torn:
            app.params.set("sky_gain", rng.randrange(BY_NAME["sky_gain"].max))
            tear(board.nvm, rng)
            try:
                app.params.save(board.nvm)
            except PowerCut:
                pass
        values = (old, dict(app.params.values))
        del board, app                                  # no close, no flush: the power is gone
    assert len(kept) >= PLAN["power cut"] // 2

