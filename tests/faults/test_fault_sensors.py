"""Sensor faults at random instants: stuck, disconnected, railed and noisy, on each of
the eight channels, twice, on rides drawn from the bench's scenarios. A stuck,
disconnected or railed sensor must reach ``failsafe_ma`` within the ticks docs/faults.md
promises (a sensor stuck at its saturated output is one the firmware cannot tell from a
hard hit: it must go on controlling, and the ledger says so); a noisy one must leave the
board running within the coil's limits. Either way the board keeps running: no watchdog
reset, no lost tick."""
import random

import pytest

from emulator.plant import layout as L
import hal
from firmware.safety import MAX_MA
from tests.faults.ledger import PLAN
from tools.bench import recording, scenarios

PROMISED_TICKS = {"stuck": 12, "disconnected": 3, "railed": 3}      # docs/faults.md's promise
RIDES = ("iso-c-5", "iso-d-5", "pedalling-90", "root-garden", "braking-descent")
BLOCK = recording.user_block(1, "skyhook-cont")


def injections(kind):
    """(channel, ride, board seed, instant s) for each injection of ``kind``, seeded."""
    rng = random.Random(f"sensor {kind}")
    n = PLAN[f"sensor {kind}"]
    return [(k % 8, rng.choice(RIDES), rng.randrange(1, 10_000), rng.uniform(0.3, 2.0)) for k in range(n)]


@pytest.mark.parametrize("kind", ["stuck", "disconnected", "railed", "noisy"])
def test_a_sensor_fault_at_a_random_instant(tmp_path, ledger, kind):
    for k, (channel, ride, seed, instant) in enumerate(injections(kind)):
        folder = tmp_path / str(k)
        folder.mkdir()
        board = recording.board_for(folder, scenarios.SCENARIOS[ride], seed, BLOCK)
        board.boot(recording.firmware)
        app = board.main_loop.__self__
        board.run(instant)
        assert app.faults == 0, (k, ride)
        board.inject_fault(channel, kind)
        t0, overruns = board.now(), app.overruns
        held_code = app.last_codes[channel]
        failsafe = app.params["failsafe_ma"]
        while not (app.faults and app.ma == failsafe) and board.now() - t0 < 0.3:
            board.frame()
        seconds = board.now() - t0                     # to the fail-safe current, not the flag
        if app.faults:
            assert app.faults & (1 << channel), k
            if kind in PROMISED_TICKS:
                assert seconds <= PROMISED_TICKS[kind] * board.period.seconds + 1e-9, (k, ride, seconds)
            outcome = "fail-safe"
        else:
            saturated = abs(held_code - app.offsets[channel]) >= hal.MEMSIC_2G.in_range
            assert kind == "noisy" or (kind == "stuck" and saturated), (k, ride, kind)
            outcome = "held at saturation, controlling" if kind == "stuck" else "controlling"
        board.run(0.2)
        faulted = bool(app.faults)
        assert board.watchdog_resets == 0 and board.main_loop.__self__ is app, k
        assert app.overruns == overruns, k
        assert 0 <= app.ma <= MAX_MA and (not faulted or app.ma == app.params["failsafe_ma"]), k
        assert board.plant.S[0, L.DRV] == pytest.approx(app.ma / 1000, rel=0.05, abs=0.01), k
        ledger.write(f"sensor {kind}", True, seconds if faulted else 0.0, outcome=outcome)
