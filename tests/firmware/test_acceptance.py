"""The firmware on the emulated board: boots, calibrates, runs every strategy on a bump, a
random road and seated pedalling, repeats bit for bit, and fails safe on a sensor fault."""
import shutil

import numpy as np
import pytest

import hal
from emulator.board import EmulatedBoard
from emulator.plant import layout as L
from emulator.plant.ride import Ride
from emulator.plant.rider import Pedalling
from emulator.plant.road import HalfSineBump, Iso8608
from emulator.sensors.memsic import GAIN, OFFSET
from firmware import calibration
from firmware.app import main
from firmware.params import STRATEGIES
from firmware.safety import CONFIRM_TICKS, STUCK_TICKS
from tools.bench import recording, scenarios

RIDES = {
    "bump": Ride(road=HalfSineBump(0.05, 0.3, 2.0), speed_ms=5.0),
    "iso-d": Ride(road=Iso8608("D", seed=8), speed_ms=5.0),
    "pedalling": Ride(speed_ms=4.0, rider=Pedalling(cadence_rpm=90)),
}


def app_of(board):
    return board.main_loop.__self__


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    """A board folder whose user block holds a calibration made at rest."""
    folder = tmp_path_factory.mktemp("calibrated")
    board = EmulatedBoard(folder, seed=21)
    board.boot(main)
    app = app_of(board)
    assert not app.calibrated
    app.request_calibration()
    board.run(0.6)
    board.close()
    return folder, board, app


def test_calibration_measures_the_sensor_offsets_and_keeps_them(calibrated):
    folder, board, app = calibrated
    assert app.calibrated and calibration.load(board.nvm) == app.offsets
    sens = board.sensors.sens
    phi = board.plant.S[0, L.PHI]
    at_rest_g = np.array([np.cos(phi) if ch % 2 == 0 else np.sin(phi) for ch in range(8)])
    reading = (at_rest_g * sens[GAIN] + sens[OFFSET]) * hal.ACCEL_CODES_PER_G
    expected = reading - np.array(calibration.expected(1))
    assert np.abs(np.array(app.offsets) - expected).max() <= 6


def ride_board(folder, tmp_path, ride, seed=21):
    here = tmp_path / "board"
    here.mkdir(exist_ok=True)
    shutil.copy(folder / "userblock.bin", here / "userblock.bin")
    board = EmulatedBoard(here, ride=ride, seed=seed)
    board.boot(main)
    return board


@pytest.mark.parametrize("ride", RIDES)
@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_strategy_rides(calibrated, tmp_path, strategy, ride):
    board = ride_board(calibrated[0], tmp_path, RIDES[ride])
    app = app_of(board)
    app.params.set("strategy", STRATEGIES.index(strategy))
    board.frame()                                    # the main loop switches strategy
    codes = set()
    for _ in range(1500):
        board.frame()
        codes.add(app.code)
    assert app.strategy_name == strategy and app.calibrated
    assert app.faults == 0 and board.watchdog_resets == 0
    assert all(0 <= c <= 4095 for c in codes)
    assert board.dac_chip.code == app.code
    if strategy.startswith("passive"):
        assert len(codes) == 1


def dac_sequence(calibrated, tmp_path, seed):
    board = ride_board(calibrated[0], tmp_path, RIDES["iso-d"], seed=seed)
    app = app_of(board)
    seq = []
    for _ in range(1500):
        board.frame()
        seq.append(app.code)
    return seq, board.plant.S.copy()


def test_runs_repeat_bit_for_bit(calibrated, tmp_path_factory):
    a, sa = dac_sequence(calibrated, tmp_path_factory.mktemp("a"), 21)
    b, sb = dac_sequence(calibrated, tmp_path_factory.mktemp("b"), 21)
    c, _ = dac_sequence(calibrated, tmp_path_factory.mktemp("c"), 22)
    assert a == b and np.array_equal(sa, sb)
    assert len(set(a)) >= 2 and a != c           # skyhook switches; another seed differs


# what the README promises, in control ticks: a stuck sensor after STUCK_TICKS equal
# readings; a railed or disconnected one on its CONFIRM_TICKS-th out-of-range scan, the
# first of them a tick after the fault (the ADC samples at the tick's start)
PROMISED_TICKS = {"stuck": STUCK_TICKS, "disconnected": 1 + CONFIRM_TICKS, "railed": 1 + CONFIRM_TICKS}


@pytest.mark.parametrize("kind", sorted(PROMISED_TICKS))
@pytest.mark.parametrize("channel", [hal.CH_SADDLE_Z, hal.CH_REAR_Z])
def test_a_sensor_fault_reaches_fail_safe_as_promised(calibrated, tmp_path, kind, channel):
    board = ride_board(calibrated[0], tmp_path, RIDES["iso-d"])
    app = app_of(board)
    board.run(0.5)
    assert app.faults == 0
    board.inject_fault(channel, kind)
    t0 = board.now()
    while app.faults == 0 and board.now() - t0 < 0.1:
        board.frame()
    assert board.now() - t0 <= PROMISED_TICKS[kind] * board.period.seconds + 1e-9
    assert app.faults & (1 << channel) and app.ma == app.params["failsafe_ma"]
    board.run(0.2)                                   # and it keeps running, fail-safe
    assert app.ma == app.params["failsafe_ma"] and board.watchdog_resets == 0
    assert board.plant.S[0, L.DRV] == pytest.approx(app.ma / 1000, rel=0.02)


def test_strategy_is_a_run_time_parameter(calibrated, tmp_path):
    board = ride_board(calibrated[0], tmp_path, RIDES["bump"])
    app = app_of(board)
    board.run(0.1)
    app.params.set("strategy", STRATEGIES.index("passive-firm"))
    board.run(0.01)
    assert app.strategy_name == "passive-firm" and app.ma == app.params["firm_ma"]


class Slow:
    """A strategy that keeps the CPU busy for 2.5 periods on some ticks (say, a blocking
    LCD update), to make the timer interrupts late."""

    def __init__(self, board, slow_ticks):
        self.board, self.slow_ticks, self.n = board, slow_ticks, 0

    def command(self, s):
        self.n += 1
        if self.n in self.slow_ticks:
            self.board.bus_time(2.5e-3)
        return 0


def test_overruns_are_counted_and_a_burst_stops_the_watchdog(calibrated, tmp_path):
    board = ride_board(calibrated[0], tmp_path, RIDES["bump"])
    app = app_of(board)
    app.strategy = Slow(board, {10})
    board.run(0.1)
    assert app.overruns == 2 and app.faults == 0 and board.watchdog_resets == 0
    app.strategy = Slow(board, set(range(1, 400)))     # late on every tick from now on
    board.run(0.8)                                       # watchdog 0.5 s: not kicked any more
    assert board.watchdog_resets == 1
    assert app_of(board) is not app                      # rebooted


def test_tick_rate_parameter(calibrated, tmp_path):
    here = tmp_path / "rate"
    here.mkdir()
    shutil.copy(calibrated[0] / "userblock.bin", here)
    board = EmulatedBoard(here, seed=21)
    board.boot(main)
    app = app_of(board)
    app.params.set("tick_hz", 500)
    app.params.save(board.nvm)
    board.boot(main)                                     # the rate takes effect at boot
    assert app_of(board).period_ns == 2_000_868
    board.run(0.2)
    assert board.timer.ticks() == 100


@pytest.mark.parametrize("speed", [3.0, 4.0, 6.0])
def test_preview_estimates_the_speed_from_the_wheel_delay(calibrated, tmp_path, speed):
    ride = Ride(road=HalfSineBump(0.05, 0.3, 1.0), speed_ms=speed)
    board = ride_board(calibrated[0], tmp_path, ride)
    app = app_of(board)
    app.params.set("strategy", STRATEGIES.index("preview"))
    board.run(1.0 + 1.07 / speed + 0.8)
    assert app.strategy.estimating and app.strategy.estimated
    assert app.strategy.speed_mm_s == pytest.approx(speed * 1000, rel=0.05)


@pytest.mark.parametrize("road, speed", [(Iso8608("D", seed=11), 4.0), (Iso8608("C", seed=12), 7.0),
                                         (Iso8608("D", seed=13), 12.0)])
def test_preview_estimates_the_speed_on_a_random_road(calibrated, tmp_path, road, speed):
    """On a rough road a rear onset follows many front ones: the estimate must still find
    the delay that the road's own profile repeats at."""
    board = ride_board(calibrated[0], tmp_path, Ride(road=road, speed_ms=speed))
    app = app_of(board)
    app.params.set("strategy", STRATEGIES.index("preview"))
    board.run(3.0)
    assert app.strategy.estimated
    assert app.strategy.speed_mm_s == pytest.approx(speed * 1000, rel=0.03)


PEDALLING = ("pedalling-60", "pedalling-75", "pedalling-90", "pedalling-110", "standing-70")


@pytest.mark.parametrize("seed", [1, 7])
def test_antibob_works_at_every_cadence_and_standing(seed):
    """The bob threshold was set on the 90 rpm ride: at 60-110 rpm seated and standing, on
    the bench's board seed and another, anti-bob must burn less pedalling energy in the
    strut than the soft setting, without a rougher saddle (Wk RMS) or a higher peak (a
    law that let go at each ripple of slow strokes gave both). That it is detection and
    not a damper always firm: test_antibob_detects_pedalling_but_not_a_rough_road."""
    blocks = {s: recording.user_block(seed, s) for s in ("antibob", "passive-soft")}
    for name in PEDALLING:
        sc = scenarios.SCENARIOS[name]
        got = {s: recording.ride(sc, s, seed, sc.duration_s, blocks[s]).indices() for s in blocks}
        bob, soft = got["antibob"], got["passive-soft"]
        assert bob["bob_energy_j"] <= 0.8 * soft["bob_energy_j"], name
        assert bob["wk_rms_saddle_ms2"] <= soft["wk_rms_saddle_ms2"], name
        assert bob["peak_saddle_ms2"] <= 1.1 * soft["peak_saddle_ms2"], name


def test_antibob_detects_pedalling_but_not_a_rough_road(calibrated, tmp_path_factory):
    shares = {}
    for name in ("pedalling", "iso-d"):
        board = ride_board(calibrated[0], tmp_path_factory.mktemp(name), RIDES[name])
        app = app_of(board)
        app.params.set("strategy", STRATEGIES.index("antibob"))
        board.run(1.0)
        hits = 0
        for _ in range(2000):
            board.frame()
            hits += app.strategy.pedalling
        shares[name] = hits / 2000
    assert shares["pedalling"] > 0.8 and shares["iso-d"] < 0.2
