"""The panel's cost, measured side by side in one run:

    .venv/bin/python benchmarks/ui.py [--rides N] [--json]

1. the real-time factor of a 10 s iso-c-5 ride at 1 kHz as ``mrs bench --profile`` rides
   it (logging at 200 Hz, the menu on its home screen, TELEMETRY at 100 Hz), beside the
   same ride with the menu on its Sensors page (redrawn every 200 ms) and beside one
   with telemetry off (medians, alternated);
2. the worst main-loop pass while the menu redraws (a key every 40 ms walking the
   menu's pages, its live pages included): its bus time on the emulated board (the
   LCD's, the DataFlash's) and its host time, against the tick period.
"""
import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import hal  # noqa: E402
from firmware.app import main as firmware  # noqa: E402
from firmware.ui.menu import ITEMS  # noqa: E402
from tools.bench import profiler, recording, scenarios  # noqa: E402

SCENARIO, STRATEGY, SECONDS = "iso-c-5", "skyhook-cont", 10.0


def on_sensors(app):
    profiler.field(app)
    menu = app.panel.menu
    menu.key(hal.BTN_OK, 0, 0)
    for _ in range(ITEMS.index("Sensors")):
        menu.key(hal.BTN_DOWN, 0, 0)
    menu.key(hal.BTN_OK, 0, 0)
    assert menu.screen == "sensors"


def factors(rides):
    sc = scenarios.SCENARIOS[SCENARIO]
    block = recording.user_block(1, STRATEGY)
    variants = {"field (home screen)": profiler.field, "menu on Sensors": on_sensors,
                "telemetry off": lambda app: None}
    out = {k: [] for k in variants}
    for _ in range(rides):
        for name, booted in variants.items():
            t = time.perf_counter()
            recording.ride(sc, STRATEGY, 1, SECONDS, block, booted=booted)
            out[name].append(SECONDS / (time.perf_counter() - t))
    return {k: statistics.median(v) for k, v in out.items()}


def worst_pass(seconds=5.0):
    sc = scenarios.SCENARIOS[SCENARIO]
    with tempfile.TemporaryDirectory() as folder:
        board = recording.board_for(folder, sc, 1, recording.user_block(1, STRATEGY))
        board.boot(firmware)
        app = board.main_loop.__self__
        profiler.field(app)
        loop = board.main_loop
        host, bus = [], []

        def timed():
            b0, t0 = board._bus_s, time.perf_counter()
            loop()
            host.append(time.perf_counter() - t0)
            bus.append(board._bus_s - b0)
        board.main_loop = timed
        keys = [hal.BTN_OK] + [hal.BTN_DOWN, hal.BTN_OK, hal.BTN_DOWN, hal.BTN_UP, hal.BTN_BACK] * 40
        menu = app.panel.menu
        for k in range(int(seconds * 1000)):
            if k % 40 == 0:
                menu.key(keys[(k // 40) % len(keys)], 0, app.now_ms())
                app.panel._redraw_at = 0                # redraw now, as a key does
            board.frame()
        period = board.period.seconds
        board.close()
    host.sort()
    bus.sort()
    return {"period_us": period * 1e6, "bus_max_us": bus[-1] * 1e6, "bus_p99_us": bus[len(bus) * 99 // 100] * 1e6,
            "host_max_us": host[-1] * 1e6, "host_p99_us": host[len(host) * 99 // 100] * 1e6,
            "host_median_us": host[len(host) // 2] * 1e6}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rides", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    f = factors(args.rides)
    w = worst_pass()
    if args.json:
        print(json.dumps({"realtime_factor": f, "main_loop_pass": w}))
        return
    print(f"{SCENARIO}, {STRATEGY}, {SECONDS:g} s at 1 kHz, logging at 200 Hz (medians of {args.rides}):")
    for k, v in f.items():
        print(f"  {k:<22}{v:6.1f}x real time")
    print(f"main-loop pass while the menu redraws (tick period {w['period_us']:.0f} us):")
    print(f"  bus time   max {w['bus_max_us']:6.0f} us   99th percentile {w['bus_p99_us']:6.0f} us")
    print(f"  host time  max {w['host_max_us']:6.0f} us   99th percentile {w['host_p99_us']:6.0f} us   "
          f"median {w['host_median_us']:.1f} us")


if __name__ == "__main__":
    main()
