"""The emulated board's own cost: a 60 s ride with a trivial firmware, profiled.

    .venv/bin/python benchmarks/board.py [--seconds S] [--profile N]

The trivial firmware is what every real one does at least: a Timer B tick at 1 kHz that
scans the 8 ADC channels over SPI and writes the DAC, and a main loop that kicks the
watchdog. Prints the real-time factor, the cost per frame, and (``--profile N``) the N
functions that take the most time. The plant alone (same ride, one call per tick) is
timed in the same run, so the board's overhead shows as a ratio.
"""
import argparse
import cProfile
import io
import pstats
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emulator.board import EmulatedBoard  # noqa: E402
from emulator.plant.ride import Ride  # noqa: E402
from emulator.plant.road import Iso8608  # noqa: E402
from emulator.plant.simulation import Plant, ride_inputs  # noqa: E402

RIDE = Ride(road=Iso8608("C", seed=1), speed_ms=5.0)


def trivial(board):
    def tick():
        board.adc.scan()
        board.dac.write(1600)

    board.timer.start(1000, tick)
    board.watchdog.start(1)
    return board.watchdog.kick


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--profile", type=int, default=0, metavar="N")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        board = EmulatedBoard(folder, ride=RIDE, seed=1)
        board.boot(trivial)
        board.run(0.05)                       # compile or load the kernels
        t0 = time.perf_counter()
        board.run(a.seconds)
        wall = time.perf_counter() - t0
        frames = board.frames

        plant = Plant(tick_s=board.period.seconds)
        ticks = int(a.seconds * 1000)
        u = ride_inputs(plant, RIDE, ticks)
        cmd = np.full(1, 2.0)
        plant.tick(u[:, :3], cmd)             # compile or load the kernel
        plant.rest()
        t1 = time.perf_counter()
        for k in range(ticks):
            plant.tick(u[:, 2 * k:2 * k + 3], cmd)
        plant_wall = time.perf_counter() - t1

        print(f"board + trivial firmware: {a.seconds:g} s ride in {wall:.2f} s = {a.seconds / wall:.0f}x "
              f"real time, {wall / frames * 1e6:.1f} us a frame")
        print(f"plant alone, tick by tick: {plant_wall / ticks * 1e6:.1f} us a tick; "
              f"board/plant cost ratio {wall / frames / (plant_wall / ticks):.1f}")
        if a.profile:
            prof = cProfile.Profile()
            prof.runcall(board.run, min(a.seconds, 5.0))
            s = io.StringIO()
            pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(a.profile)
            print(s.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())
