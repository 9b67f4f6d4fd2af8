"""Resets at random instants: a main loop that hangs (the watchdog must reboot the board
into its application, calibrated, with its parameters, the cut ride's pages that were on
the chip kept byte for byte and the ride flagged) and bursts of overrunning ticks (a short one is ridden through
and counted, one longer than the watchdog's timeout reboots the board the same way)."""
import random

from firmware import ride_ring
from firmware.params import STRATEGIES
from tests.faults.boards import count_samples, logging_board, lost_records, on_chip, safe_bytes_lost
from tests.firmware.test_logger import ride_bytes
from tests.firmware.test_logger import until_ready
from tests.faults.ledger import PLAN
from protocol import commands as C

WATCHDOG_S = (0.25, 0.5, 1.0, 2.0)


class Hung:
    """A main loop stuck in a loop of its own: it no longer serves or kicks anything."""

    def __init__(self, app):
        self.__self__ = app

    def __call__(self):
        pass


class Hog:
    """The tick handler of an app whose every tick now takes 2.5 periods of bus time
    (say, a blocking LCD write in the interrupt) for ``ticks`` ticks."""

    def __init__(self, board, handler, ticks):
        self.board, self.handler, self.left = board, handler, ticks

    def __call__(self):
        self.handler()
        if self.left > 0:
            self.left -= 1
            self.board.bus_time(2.5 * self.board.period.seconds)


def rebooted(board, limit_s, resets=0):
    """Run until the watchdog has rebooted the board and its new app has ticked; the
    board time that took. Then on until its ride log's directory is built (a scan of
    the whole chip after an unclean stop: about a second). ``resets``: the count before."""
    t0 = board.now()
    while board.watchdog_resets == resets or board.main_loop.__self__.ticks == 0:
        assert board.now() - t0 < limit_s, "no reboot"
        board.frame()
    seconds = board.now() - t0
    until_ready(board)
    return seconds


def after_reboot(board, old, number, before):
    """Check the board the watchdog rebooted against the app ``old`` it was; what the
    ride ``number`` (its pages on the chip ``before`` the fault) lost, for the ledger."""
    new = board.main_loop.__self__
    assert new is not old and new.calibrated and new.offsets == old.offsets
    assert new.params.values == old.params.values and new.faults == 0
    assert ride_ring.flags(new.logger.ring.rides[number], new.logger.recording) & C.LOG_CUT
    assert new.strategy_name == STRATEGIES[old.params["strategy"]]
    lost = safe_bytes_lost(before, on_chip(board, number))
    assert lost == 0
    return {"safe_bytes_lost": lost, "unsaved_records_lost": lost_records(board, old.logger, number)}


def riding(tmp_path, monkeypatch, kind, longest_s):
    """(rng, board, app) for each injection of ``kind``: a logging board on its own seed,
    ridden a random while first."""
    count_samples(monkeypatch)
    rng = random.Random(kind)
    for k in range(PLAN[kind]):
        board, app = logging_board(tmp_path / str(k), rng.randrange(1, 10_000))
        board.run(rng.uniform(0.2, longest_s))
        yield rng, board, app


def test_a_hung_main_loop_is_rebooted_by_the_watchdog(tmp_path, ledger, monkeypatch):
    for _, board, app in riding(tmp_path, monkeypatch, "watchdog reset", 1.5):
        number = app.logger.recording.number
        before = ride_bytes(board, app.logger.recording)      # its pages already on the chip
        board.main_loop = Hung(app)
        timeout = WATCHDOG_S[app.params["watchdog"]]
        seconds = rebooted(board, timeout + 0.1)
        assert seconds >= timeout - 0.01
        ledger.write("watchdog reset", True, seconds, **after_reboot(board, app, number, before),
                     outcome="rebooted into the application")


def test_a_burst_of_overrunning_ticks(tmp_path, ledger, monkeypatch):
    for rng, board, app in riding(tmp_path, monkeypatch, "tick overrun burst", 1.0):
        number, overruns = app.logger.recording.number, app.overruns
        before = ride_bytes(board, app.logger.recording)
        burst = rng.choice((rng.randrange(1, 40), rng.randrange(300, 500)))   # 2.5 to 1250 ms
        hog = board.tick_handler = Hog(board, board.tick_handler, burst)
        timeout = WATCHDOG_S[app.params["watchdog"]]
        t0 = board.now()
        while hog.left and not board.watchdog_resets:
            board.frame()
        if board.watchdog_resets:
            seconds = board.now() - t0 + rebooted(board, 0.1)
            assert burst * 2.5 * board.period.seconds > timeout
            ledger.write("tick overrun burst", True, seconds, **after_reboot(board, app, number, before),
                         outcome="watchdog reboot")
        else:
            assert board.main_loop.__self__ is app and app.overruns > overruns
            assert burst * 2.5 * board.period.seconds < timeout
            board.run(0.05)
            assert app.faults == 0 and app.strategy_name == "skyhook-cont"
            ledger.write("tick overrun burst", True, outcome="ridden through, counted")
