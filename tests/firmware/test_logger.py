"""The ride logger on the emulated board: what it writes is what the firmware saw, tick
by tick; power cuts at random ticks and inside page programs lose at most the page in
the making; the ring overwrites the oldest ride and keeps the chip's rules; erase notes
survive reboots."""
import random

import pytest

import hal
from firmware import ride_ring
from emulator.board import EmulatedBoard
from emulator.chips import at45db642d as chip_model
from firmware import logger as logger_module
from firmware.app import main as firmware
from firmware.logger import Logger
from firmware.params import STRATEGIES
from protocol import commands as C
from protocol import ridelog
from tools.bench import recording, scenarios
from tools.logs import ridefile


def board_on(folder, scenario="iso-c-5", seed=1, strategy="skyhook", **params):
    block = recording.user_block(seed, strategy, **params)
    return recording.board_for(folder, scenarios.SCENARIOS[scenario], seed, block)


def ride_bytes(board, ride):
    return b"".join(board.dataflash_chip.page(p) for p in ride.pages)


def until_ready(board, limit_s=3.0):
    app = board.main_loop.__self__
    for _ in range(int(limit_s * 1000)):
        if app.logger.ring.ready:
            return app
        board.frame()
    raise AssertionError("the directory was never built")


@pytest.mark.parametrize("log_hz", [200, 1000])
def test_a_logged_ride_is_the_firmwares_own_codes_tick_by_tick(tmp_path, log_hz, monkeypatch):
    sampled = []
    sample = Logger.sample
    monkeypatch.setattr(Logger, "sample", lambda self, ticks, rec: sampled.append(ticks) or
                        sample(self, ticks, rec))
    board = board_on(tmp_path, "iso-d-5", strategy="skyhook-cont", log_hz=log_hz)
    sampled.clear()                                     # the calibration board's
    scans, writes = [], []
    scan, write = board.adc.scan, board.dac.write
    board.adc.scan = lambda: scans.append(scan()) or scans[-1]
    board.dac.write = lambda code, power_down=0: writes.append(code) or write(code, power_down)
    board.boot(firmware)
    app = board.main_loop.__self__
    board.run(2.5)
    ride = app.logger.stop()
    board.run(0.1)
    assert ride.complete and app.logger.dropped == 0 and app.overruns == 0
    rf = ridefile.decode(ride_bytes(board, ride))
    assert not rf.warnings and rf.last and rf.rate_hz == log_hz
    decimation = 1000 // log_hz
    assert rf.ticks[0] == 0 and (rf.ticks == decimation * ridefile.np.arange(len(rf.ticks))).all()
    assert len(rf.ticks) == len(sampled) >= 2.4 * log_hz  # every record the tick gave, to the stop
    for j, t in enumerate(rf.ticks):
        tick = ride.start_tick + int(t)                 # the firmware's tick (1 = first scan)
        assert list(rf.codes[j]) == list(scans[tick - 1]), j
        assert rf.dac[j] == writes[tick - 1] == hal.dac_code(rf.ma[j])
    assert len(set(rf.ma.tolist())) > 10                # skyhook-cont moves the current
    assert (rf.strategy == STRATEGIES.index("skyhook-cont")).all() and (rf.faults == 0).all()


def test_power_cuts_at_random_ticks_and_inside_programs(tmp_path, monkeypatch):
    """500 cuts: the board is dropped without close (its RAM and the page in the making
    lost), a new one boots on the same files. Every earlier ride reads back bit-exact;
    the cut ride is flagged, holds a prefix of what the firmware sampled, and lost only
    what was not yet on the chip: at most a page of records, those logged while the page
    before was being written, and those waiting for the encoder."""
    block = recording.user_block(1, "skyhook", log_hz=1000)
    monkeypatch.setattr(ride_ring, "RING", 2048)
    sampled = {}
    sample = Logger.sample

    def recording_sample(self, ticks, record):
        sampled.setdefault(self.recording.number, []).append((ticks - self._start, record))
        sample(self, ticks, record)
    monkeypatch.setattr(Logger, "sample", recording_sample)
    rng = random.Random(12)
    (tmp_path / "userblock.bin").write_bytes(block)
    kept = {}                                           # ride → its bytes when checked
    cut_ride, inside = None, 0
    per_page = 110                                      # records a page holds at 1 kHz, at least
    # ticks (= records at 1 kHz) a page's write takes: its copy into the chip's buffer,
    # its program, and the passes between looks at the ready bit
    write_window = (ridelog.PAGE_SIZE // logger_module.WRITE_CHUNK + 1 +
                    chip_model.T_PROGRAM_ERASE * 1000 + logger_module.POLL_EVERY)
    assert write_window <= 32 and logger_module.ENCODE_BATCH <= 16   # what the docs promise
    for cut in range(500):
        board = EmulatedBoard(tmp_path, ride=scenarios.SCENARIOS["iso-c-5"].ride(), seed=cut)
        board.boot(firmware)
        app = until_ready(board)
        rides = app.logger.ring.rides
        for number, data in kept.items():
            assert ride_bytes(board, rides[number]) == data, (cut, number)
            assert ride_ring.flags(rides[number], app.logger.recording) == C.LOG_CUT
        for ride in rides.values():                     # no torn page is listed in any ride
            assert all(ridelog.intact(board.dataflash_chip.page(p)) for p in ride.pages), cut
        if cut_ride is not None and cut_ride in sampled:
            got = sampled.pop(cut_ride)                 # a ride that left no page leaves its number
            ride = rides.get(cut_ride)                  # … to the ride this boot starts
            if ride is app.logger.recording:
                ride = None
            logged = [] if ride is None else records_of(board, ride)
            assert logged == got[:len(logged)], cut
            if ride is not None:
                assert ride_ring.flags(ride, app.logger.recording) == C.LOG_CUT
                kept[cut_ride] = ride_bytes(board, ride)
            if ride is not None:
                per_page = max(per_page, max(_page_records(board, ride)))
            assert len(got) - len(logged) <= per_page + write_window + logger_module.ENCODE_BATCH, cut
        cut_ride = app.logger.recording.number          # started with the directory
        if cut % 2:
            board.run(rng.uniform(0.001, 0.4))
        else:                                           # inside a page program
            board.run(rng.uniform(0.0, 0.3))
            while not board.dataflash_chip.busy(board.now()):
                board.frame()
            for _ in range(rng.randrange(0, 17)):
                board.frame()
            inside += board.dataflash_chip.busy(board.now())
        del board, app                                  # power lost: no close, no flush
    assert inside >= 200 and len(kept) >= 300        # the shortest rides left no page


def _page_records(board, ride):
    return [ridelog.decode_page(board.dataflash_chip.page(p)).head.records for p in ride.pages
            if ridelog.intact(board.dataflash_chip.page(p))]


def records_of(board, ride, skipped=0):
    """The ride's records as the chip holds them; ``skipped``: how many pages may fail
    their CRC (and be left out, with a warning each)."""
    rf = ridefile.decode(ride_bytes(board, ride))
    assert len(rf.warnings) <= skipped, rf.warnings
    return [(int(t), tuple(int(v) for v in (*c, m, d, s, f)))
            for t, c, m, d, s, f in zip(rf.ticks, rf.codes, rf.ma, rf.dac, rf.strategy, rf.faults)]


def test_the_ring_overwrites_the_oldest_ride_within_the_chips_rules(tmp_path, monkeypatch):
    monkeypatch.setattr(ride_ring, "RING", 16)
    board = board_on(tmp_path, log_hz=1000)
    board.boot(firmware)
    app = until_ready(board)
    log = app.logger
    numbers = []
    for _ in range(4):                                  # ~7 pages a ride (its setup one), 16 in the ring
        board.run(0.5)
        numbers.append(log.stop().number)
        board.run(0.05)
        log.start(app.ticks)
    log.stop()
    board.run(0.1)                                      # ride 5's setup page and its last
    assert numbers == [1, 2, 3, 4]
    assert 1 not in log.ring.rides                           # all its pages were taken
    assert ride_ring.flags(log.ring.rides[2], log.recording) & C.LOG_OVERWRITTEN
    assert ride_ring.flags(log.ring.rides[4], log.recording) == C.LOG_COMPLETE
    assert sum(len(r.pages) for r in log.ring.rides.values()) == 16
    listing = {n: (list(r.pages), ride_ring.flags(r, log.recording)) for n, r in log.ring.rides.items()}
    bytes_of = {n: ride_bytes(board, r) for n, r in log.ring.rides.items()}
    board.close()
    again = EmulatedBoard(tmp_path)                     # rebuilt from the pages alone
    again.boot(firmware)
    log2 = until_ready(again).logger
    log2.stop()                                         # log_auto started ride 6
    assert {n: (list(r.pages), ride_ring.flags(r, log2.recording)) for n, r in log2.ring.rides.items() if n < 6} == listing
    assert all(ride_bytes(again, log2.ring.rides[n]) == b for n, b in bytes_of.items())
    chip = again.dataflash_chip
    # the sibling-rewrite rule: between two rewrites of a page its sector saw at most one
    # pass of the ring (16 pages here, against the datasheet's 10 000)
    assert chip.since_rewrite()[:16].max() <= 16 and chip.rewrite_due() == []
    counts = chip.erase_counts[:16]
    assert counts.max() - counts.min() <= 1 and chip.erase_counts[16:].max() == 0


def test_a_reboot_with_the_newest_page_the_rings_last_logs_on_from_its_first(tmp_path, monkeypatch):
    """The boot scan puts the ring's head after the newest page: after the ring's last
    page that is its first (a head one past the end would fail the logger's next write)."""
    monkeypatch.setattr(ride_ring, "RING", 16)
    board = board_on(tmp_path, log_hz=1000)
    board.boot(firmware)
    log = until_ready(board).logger
    for _ in range(20_000):
        board.frame()
        ride = log.ring.rides[max(log.ring.rides)]
        if ride.pages and ride.pages[-1] == 15 and log._programming is None:
            break
    else:
        raise AssertionError("the ring never reached its last page")
    board.close()                                       # power off with page 15 the newest
    again = EmulatedBoard(tmp_path)
    again.boot(firmware)
    log2 = until_ready(again).logger
    again.run(0.5)                                      # log_auto's ride, on from page 0
    newest = log2.ring.rides[max(log2.ring.rides)]
    assert newest.pages[0] == 0 and len(newest.pages) >= 2
    first = ridelog.parse_scan(bytes(again.dataflash_chip.page(0)))      # the ride's setup, first
    assert (first.kind, first.ride) == (ridelog.KIND_SETUP, newest.number)
    again.close()


def test_erase_notes_survive_reboots_and_numbering_goes_on(tmp_path):
    def reboot(board):
        """Power off cleanly and on again; the new board once its directory is built and
        log_auto has started its ride."""
        board.run(0.1)
        board.close()
        board = EmulatedBoard(tmp_path)
        board.boot(firmware)
        log = until_ready(board).logger
        board.frame()
        return board, log

    board = board_on(tmp_path, log_hz=500)
    board.boot(firmware)
    log = until_ready(board).logger
    board.run(0.5)
    log.stop()
    log.start(board.main_loop.__self__.ticks)
    board.run(0.5)
    log.stop()
    assert list(log.ring.rides) == [1, 2] and log.erase(1) and list(log.ring.rides) == [2]
    assert not log.erase(7)
    board, log = reboot(board)
    assert list(log.ring.rides) == [2, 3]                    # 3: log_auto at this boot
    assert not log.erase(3)                             # being recorded
    board.run(0.3)
    assert log.erase(ridelog.ALL) and list(log.ring.rides) == [3]
    board.run(0.2)
    board, log = reboot(board)                          # 3 is cut here
    assert list(log.ring.rides) == [3, 4] and ride_ring.flags(log.ring.rides[3], log.recording) == C.LOG_CUT
    log.stop()
    assert log.erase(ridelog.ALL) and log.ring.rides == {}
    board, log = reboot(board)
    assert list(log.ring.rides) == [5]


def test_a_reset_while_the_chip_programs_loses_no_page(tmp_path):
    """A CPU reset (watchdog, button) leaves the chip powered and busy finishing its
    program: the new boot waits for ready before it scans, so it finds that page."""
    board = board_on(tmp_path, log_hz=1000)
    board.boot(firmware)
    app = until_ready(board)
    board.run(0.5)
    while not board.dataflash_chip.busy(board.now()):
        board.frame()
    programming = app.logger._programming[0]
    board.reset()
    log = until_ready(board).logger
    assert log.ring.failed is None and programming in log.ring.rides[1].pages
    assert ride_ring.flags(log.ring.rides[1], log.recording) == C.LOG_CUT


def test_a_board_without_its_dataflash_answers_io_error(tmp_path, monkeypatch):
    board = board_on(tmp_path)
    monkeypatch.setattr(board.dataflash, "ident", lambda: b"\xff\xff\xff")
    board.boot(firmware)
    app = until_ready(board)
    assert app.logger.ring.failed == "no AT45DB642D answers" and app.logger.recording is None
    status, _ = drain(app.log_service.handlers()[C.Cmd.LOG_LIST](C.LOG_LIST.pack(first=0)))
    assert status == C.Status.IO_ERROR


def drain(gen):
    """A generator's return value, run to its end (a handler's answer)."""
    try:
        while True:
            next(gen)
    except StopIteration as done:
        return done.value
