"""What the campaign's tests share: a calibrated board on a bench scenario, logging at
1 kHz, whose logger counts the records it is handed — so a fault's loss is what was
sampled less what the chip holds after it."""
import os

from firmware.logger import Logger
from tests.firmware.test_logger import records_of, ride_bytes, until_ready
from tools.bench import recording, scenarios

BLOCK = recording.user_block(1, "skyhook-cont", log_hz=1000)


def count_samples(monkeypatch):
    """From now on every Logger counts the records handed to it (``handed``)."""
    sample = Logger.sample

    def counted(self, ticks, record):
        self.handed = getattr(self, "handed", 0) + 1
        sample(self, ticks, record)
    monkeypatch.setattr(Logger, "sample", counted)


def logging_board(folder, seed, scenario="iso-c-5", block=BLOCK):
    """A board in ``folder`` riding ``scenario``, booted, its ride log's directory built;
    its user block ``block`` (None: the folder's own)."""
    folder.mkdir(parents=True, exist_ok=True)
    board = recording.board_for(folder, scenarios.SCENARIOS[scenario], seed, block)
    board.boot(recording.firmware)
    return board, until_ready(board)


def lost_records(board, logger, number):
    """Records ``logger`` was handed for ride ``number`` that the chip, read by the app
    now running on ``board``, does not hold."""
    ride = listed(board, number)
    kept = 0 if ride is None else len(records_of(board, ride))
    handed = getattr(logger, "handed", 0)
    assert kept <= handed
    return handed - kept


def listed(board, number):
    """Ride ``number`` as the app now running lists it, or None — also when the number is
    the ride this boot records (a ride that left no page leaves its number to it)."""
    now = board.main_loop.__self__.logger
    ride = now.ring.rides.get(number)
    return None if ride is now.recording else ride


def on_chip(board, number):
    """The bytes of ride ``number`` on the chip as the app now running lists them."""
    ride = listed(board, number)
    return b"" if ride is None else ride_bytes(board, ride)


def safe_bytes_lost(before, after):
    """Of ``before`` (a ride's pages on the chip before a fault), the bytes ``after`` (the
    same ride's after it) no longer holds as they were."""
    return len(before) - len(os.path.commonprefix([before, after]))
