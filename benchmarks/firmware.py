"""The firmware's cost per control tick on the emulated board, per strategy.

    .venv/bin/python benchmarks/firmware.py [--seconds S] [--profile STRATEGY]

Each strategy rides an ISO 8608 class D road at 5 m/s on the emulated board; the board
with a trivial firmware (ADC scan + DAC write + watchdog) rides the same road in the same
run, and the difference is the firmware's own cost. ``--profile`` prints where one
strategy's ticks go.
"""
import argparse
import cProfile
import io
import pstats
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.board import trivial  # noqa: E402
from emulator.board import EmulatedBoard  # noqa: E402
from emulator.plant.ride import Ride  # noqa: E402
from emulator.plant.road import Iso8608  # noqa: E402
from firmware.app import main as firmware  # noqa: E402
from firmware.params import STRATEGIES  # noqa: E402

RIDE = Ride(road=Iso8608("D", seed=8), speed_ms=5.0)


def per_frame(folder, entry, seconds, strategy=None):
    board = EmulatedBoard(folder, ride=RIDE, seed=1)
    board.boot(entry)
    if strategy is not None:
        board.main_loop.__self__.params.set("strategy", STRATEGIES.index(strategy))
    board.run(0.05)
    t0 = time.perf_counter()
    board.run(seconds)
    return (time.perf_counter() - t0) / (board.frames - 50), board


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--profile", choices=STRATEGIES)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as root:
        root = Path(root)
        cal = EmulatedBoard(root / "cal", seed=1)
        cal.boot(firmware)
        cal.main_loop.__self__.request_calibration()
        cal.run(0.6)
        base, _ = per_frame(root / "trivial", trivial, a.seconds)
        print(f"board + trivial firmware: {base * 1e6:.1f} us a tick")
        print(f"{'strategy':<16}{'us a tick':>10}{'firmware us':>13}{'real time':>11}")
        for name in STRATEGIES:
            folder = root / name
            folder.mkdir()
            shutil.copy(root / "cal" / "userblock.bin", folder)
            cost, board = per_frame(folder, firmware, a.seconds, name)
            print(f"{name:<16}{cost * 1e6:>10.1f}{(cost - base) * 1e6:>13.1f}"
                  f"{board.period.seconds / cost:>10.0f}x")
        if a.profile:
            folder = root / "profile"
            folder.mkdir()
            shutil.copy(root / "cal" / "userblock.bin", folder)
            board = EmulatedBoard(folder, ride=RIDE, seed=1)
            board.boot(firmware)
            board.main_loop.__self__.params.set("strategy", STRATEGIES.index(a.profile))
            prof = cProfile.Profile()
            prof.runcall(board.run, a.seconds)
            s = io.StringIO()
            pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(15)
            print(s.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())
