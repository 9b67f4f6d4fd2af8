"""``mrs bench --profile``: the real-time factor of one pair as a board in the field runs
it, and where its time goes."""
import json
import time

import numpy as np

from firmware.params import BY_NAME
from firmware.telemetry import MAX_HZ as TELEMETRY_MAX_HZ
from protocol import commands as C
from tools import boards
from tools.bench import scenarios, suite
from tools.bench.recording import ride, user_block

PROFILE_RIDES = 5


def field(app):
    """What a board does in the field besides its strategy: TELEMETRY streaming at its
    highest rate to a laptop (the panel runs its menu anyway, logging is on by default)."""
    app.telemetry.handlers()[C.Cmd.TELEMETRY](C.TELEMETRY.pack(rate_hz=TELEMETRY_MAX_HZ))


def profile(args):
    """Real-time factor of one pair at 1 kHz as a board in the field runs — logging at
    the default rate, the panel's menu, TELEMETRY at 100 Hz — and without logging, side
    by side (the median of PROFILE_RIDES rides each, alternated: the machines are
    shared; each timed over its frames, the firmware booted: setting the emulated board
    up (its files, its plant at rest), booting it and closing it is the bench's work, not
    the board's, and is reported apart), then where its time goes (one more, instrumented ride, logging): the plant
    and sensors kernel, the board (its frame loop, SPI drivers and chip models) and the
    firmware's own code. The pair: iso-c-5 with skyhook-cont, or the first ``--strategy``
    given, on the ``--board`` revision."""
    scenario, seconds = scenarios.SCENARIOS["iso-c-5"], 10.0
    strategy = suite.pick_strategies(args.strategy)[0] if args.strategy else "skyhook-cont"
    revision = boards.of(args)
    block = user_block(args.seed, strategy, revision=revision)
    quiet = user_block(args.seed, strategy, log_hz=0, revision=revision)
    log_hz = BY_NAME["log_hz"].default
    factors, quiet_factors, setups = [], [], []
    timed_rides = {"logging": [], "no_log": []}       # what each timed ride did, looked at after it
    for _ in range(PROFILE_RIDES):
        for b, out, kind in ((block, factors, "logging"), (quiet, quiet_factors, "no_log")):
            t0 = time.perf_counter()
            rec = ride(scenario, strategy, args.seed, seconds, b, booted=field, revision=revision)
            out.append(seconds / rec.riding_s)
            setups.append(time.perf_counter() - t0 - rec.riding_s)
            logger = rec.board.main_loop.__self__.logger
            timed_rides[kind].append({"telemetry_events": rec.board.uart.wire_out.count(0),
                                      "log_pages": len(logger.recording.pages) if logger.recording else 0})
    factor = float(np.median(factors))
    quiet_factor = float(np.median(quiet_factors))
    setup_ms = 1e3 * float(np.median(setups))
    spent = {"plant": 0.0, "hal": 0.0, "firmware": 0.0}
    calls = {k: 0 for k in spent}
    scans, records = [0], [0]

    def instrument(board):
        timed(board, "_analog_period", spent, "plant", calls)
        timed(board.adc, "scan", spent, "hal", calls)
        timed(board.dac, "write", spent, "hal", calls)
        counted(board.adc, "scan", scans)
        boot = board.boot

        def timed_boot(entry):
            def timed_entry(b):
                loop = entry(b)
                b.tick_handler = timing(b.tick_handler, spent, "firmware", calls)
                return timing(loop, spent, "firmware", calls)
            boot(timed_entry)
        board.boot = timed_boot

    def booted(app):
        field(app)
        counted(app.logger, "sample", records)

    rec = ride(scenario, strategy, args.seed, seconds, block, instrument, booted=booted, revision=revision)
    total = rec.riding_s
    parts = {"plant": spent["plant"], "firmware": spent["firmware"] - spent["hal"]}
    parts["board"] = total - parts["plant"] - parts["firmware"]
    app = rec.board.main_loop.__self__
    # what the instrumented ride did, so that a profile of a ride that was not the one
    # described (logging off, telemetry not streaming, a driver not wrapped) shows it
    did = {"ticks": rec.board.timer.ticks(), "adc_scans": scans[0], "log_records": records[0],
           "log_dropped": app.logger.dropped,
           "telemetry_events": rec.board.uart.wire_out.count(0),
           "telemetry_dropped": app.telemetry.dropped,
           "plant_periods": calls["plant"]}
    result = {"scenario": scenario.name, "strategy": strategy, "board": f"rev{revision}", "tick_hz": 1000,
              "simulated_s": seconds, "log_hz": log_hz, "telemetry_hz": TELEMETRY_MAX_HZ,
              "realtime_factor": factor,
              "realtime_factor_rides": factors, "realtime_factor_no_log": quiet_factor,
              "realtime_factor_no_log_rides": quiet_factors, "setup_ms": setup_ms,
              "breakdown_ms_per_simulated_s": {k: 1e3 * v / seconds for k, v in parts.items()},
              "breakdown_share": {k: v / total for k, v in parts.items()},
              "instrumented_ride": did, "timed_rides": timed_rides}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{scenario.name}, {strategy}, board rev {revision}, {seconds:g} s at 1 kHz, logging at {log_hz} Hz, "
              f"telemetry at {TELEMETRY_MAX_HZ} Hz: "
              f"real-time factor {factor:.1f}x (median of {len(factors)} rides, "
              f"{min(factors):.1f}-{max(factors):.1f}x); without logging {quiet_factor:.1f}x "
              f"({min(quiet_factors):.1f}-{max(quiet_factors):.1f}x); the board's set-up, boot "
              f"and close {setup_ms:.0f} ms a ride, apart")
        for k, v in parts.items():
            print(f"  {k:<9}{1e3 * v / seconds:8.1f} ms per simulated s  {v / total:6.1%}")
        print(f"  the instrumented ride: {did['ticks']} ticks, {did['adc_scans']} ADC scans, "
              f"{did['log_records']} log records ({did['log_dropped']} dropped), "
              f"{did['telemetry_events']} telemetry events ({did['telemetry_dropped']} dropped)")
    return 0


def timing(fn, spent, key, calls):
    def timed_call(*a, **k):
        t = time.perf_counter()
        calls[key] += 1
        try:
            return fn(*a, **k)
        finally:
            spent[key] += time.perf_counter() - t
    timed_call.__self__ = getattr(fn, "__self__", None)   # a timed main loop is still the App's
    return timed_call


def timed(obj, name, spent, key, calls):
    setattr(obj, name, timing(getattr(obj, name), spent, key, calls))


def counted(obj, name, count):
    """Count the calls of ``obj.name`` in ``count[0]``."""
    fn = getattr(obj, name)

    def counted_call(*a, **k):
        count[0] += 1
        return fn(*a, **k)
    setattr(obj, name, counted_call)
