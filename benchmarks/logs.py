"""The ride logger's figures, measured side by side in one run:

    .venv/bin/python benchmarks/logs.py [--minutes M] [--baseline DIR] [--skip-download] [--json]

1. bytes per record on ISO C and D roads at 200 Hz with the default strategy (pages of
   1056 bytes over records, headers and CRCs included) and the minutes of 200 Hz
   logging that fit on the 8192-page chip;
2. the logger's cost per tick: the same 10 s bench ride with logging at 200 Hz and
   without, alternated (medians of 5);
3. a full chip: the ring filled by logging at 1 kHz on iso-c-5 until it wrapped; then
   the boot-time rebuild of its directory in the chip's own SPI time (the emulated
   board's bus accounting at 7.37 MHz) and in host time; and the boot of a bench board
   with an empty chip, against the same boot of the tree in ``--baseline DIR`` (a
   checkout from before the logger) in subprocesses, alternated;
4. the download of that full chip at 921600 baud over a pty from ``mrs emulator``
   (``mrs logs download --all``) against the wire's own limit (92160 B/s): the transfer
   (as the tool reports it: first request to verified file) and the whole command.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import hal  # noqa: E402
from emulator.board import EmulatedBoard  # noqa: E402
from firmware import ride_ring  # noqa: E402
from firmware.app import main as firmware  # noqa: E402
from firmware.params import Params  # noqa: E402
from protocol import ridelog  # noqa: E402
from tools.bench import recording, scenarios  # noqa: E402

PAGE = hal.DF_PAGE_SIZE
BOOT_SNIPPET = """
import sys, tempfile, time
from emulator.board import EmulatedBoard
from firmware.app import main as firmware
times = []
for _ in range(int(sys.argv[1])):
    with tempfile.TemporaryDirectory() as folder:
        EmulatedBoard(folder).close()           # the chip's files exist, as on a bench board
        t = time.perf_counter()
        board = EmulatedBoard(folder)
        board.boot(firmware)
        board.frame()
        times.append(time.perf_counter() - t)
        board.close()
print(sorted(times)[len(times) // 2])
"""


def records_and_pages(name, seconds, log_hz=200, strategy="skyhook"):
    with tempfile.TemporaryDirectory() as folder:
        sc = scenarios.SCENARIOS[name]
        board = recording.board_for(folder, sc, 1, recording.user_block(1, strategy, log_hz=log_hz))
        board.boot(firmware)
        board.run(seconds)
        log = board.main_loop.__self__.logger
        ride = log.stop()
        board.run(0.1)
        records = sum(ridelog.decode_page(board.dataflash_chip.page(p)).head.records
                      for p in ride.pages)
        pages = len(ride.pages)
        board.close()
    return records, pages


def logger_cost(seconds=10.0, rounds=5):
    sc = scenarios.SCENARIOS["iso-c-5"]
    on, off = recording.user_block(1, "skyhook-cont"), recording.user_block(1, "skyhook-cont", log_hz=0)
    t_on, t_off = [], []
    for _ in range(rounds):
        for block, out in ((on, t_on), (off, t_off)):
            t = time.perf_counter()
            recording.ride(sc, "skyhook-cont", 1, seconds, block)
            out.append(time.perf_counter() - t)
    ticks = seconds * 1000
    return statistics.median(t_on), statistics.median(t_off), ticks


def fill_chip(folder):
    """Log at 1 kHz until the ring has wrapped; leaves log_auto off in the user block so
    that a board served on it does not overwrite what is being read."""
    sc = scenarios.SCENARIOS["iso-c-5"]
    board = recording.board_for(folder, sc, 1, recording.user_block(1, "skyhook", log_hz=1000))
    board.boot(firmware)
    log = board.main_loop.__self__.logger
    t = time.perf_counter()
    while sum(len(r.pages) for r in log.ring.rides.values()) < ride_ring.RING or \
            not any(r.overwritten for r in log.ring.rides.values()):
        board.run(10.0)
    log.stop()
    board.run(0.1)
    fill_s = time.perf_counter() - t
    params = Params()
    params.load(board.nvm)
    params.set("log_auto", 0)
    params.save(board.nvm)
    board.close()
    return fill_s


def rebuild(folder):
    """(SPI seconds, host seconds) of the boot scan on the chip in ``folder``."""
    board = EmulatedBoard(folder)
    board.boot(firmware)
    app = board.main_loop.__self__
    spi0 = board.dataflash_spi_s
    t = time.perf_counter()
    while not app.logger.ring.ready:
        board.frame()
    host = time.perf_counter() - t
    spi = board.dataflash_spi_s - spi0
    board.close()
    return spi, host, len(app.logger.ring.rides)


def empty_boot(trees, rounds=9, boots=20):
    """Median boot time of each tree (subprocesses, alternated)."""
    out = {name: [] for name in trees}
    for _ in range(rounds):
        for name, tree in trees.items():
            env = dict(os.environ, PYTHONPATH=str(tree))
            p = subprocess.run([sys.executable, "-c", BOOT_SNIPPET, str(boots)], cwd=tree, env=env,
                               capture_output=True, text=True, check=True)
            out[name].append(float(p.stdout))
    return {name: statistics.median(v) for name, v in out.items()}


def download(folder):
    proc = subprocess.Popen([sys.executable, "-m", "tools.cli", "emulator", "--mode", "app",
                             "--board-dir", str(folder)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        url = proc.stdout.readline().split(" on ")[1].strip()
        with tempfile.TemporaryDirectory() as out:
            t = time.perf_counter()
            p = subprocess.run([sys.executable, "-m", "tools.cli", "logs", "download", "--port", url,
                                "--all", "--out", out, "--baud", "921600"], cwd=ROOT,
                               capture_output=True, text=True)
            seconds = time.perf_counter() - t
            if p.returncode:
                raise SystemExit(p.stderr)
            size = sum(f.stat().st_size for f in Path(out).glob("ride-*.bin"))
            verified = p.stdout.count("CRC-32 verified")
            transfer = sum(float(m) for m in re.findall(r" fetched in ([0-9.]+) s", p.stdout))
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    return seconds, transfer, size, verified


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=1.0, help="ride length for bytes per record")
    ap.add_argument("--baseline", metavar="DIR", help="a tree to compare the empty-chip boot with")
    ap.add_argument("--skip-download", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out = {}
    for name in ("iso-c-5", "iso-d-5"):
        records, pages = records_and_pages(name, 60 * args.minutes)
        per = pages * PAGE / records
        out[name] = {"records": records, "pages": pages, "bytes_per_record": per,
                     "minutes_at_200_hz": hal.DF_PAGES * records / pages / 200 / 60}
        print(f"{name}: {records} records in {pages} pages: {per:.2f} bytes/record, "
              f"{out[name]['minutes_at_200_hz']:.1f} min of 200 Hz on the chip", flush=True)
    t_on, t_off, ticks = logger_cost()
    out["logger_us_per_tick"] = 1e6 * (t_on - t_off) / ticks
    out["ride_10s_s"] = {"logging_200_hz": t_on, "no_logging": t_off}
    print(f"logger: {out['logger_us_per_tick']:.2f} us per 1 kHz tick at 200 Hz "
          f"(10 s ride {t_on:.3f} s logging, {t_off:.3f} s not; medians of 5)", flush=True)
    with tempfile.TemporaryDirectory() as folder:
        fill_s = fill_chip(folder)
        spi, host, count = rebuild(folder)
        out["full_chip"] = {"fill_host_s": fill_s, "rebuild_spi_s": spi, "rebuild_host_s": host,
                            "rides": count}
        print(f"full chip ({count} rides, filled in {fill_s:.0f} s): directory rebuilt in "
              f"{spi:.3f} s of SPI time, {host:.3f} s of host time", flush=True)
        trees = {"this tree": ROOT}
        if args.baseline:
            trees["baseline"] = Path(args.baseline).resolve()
        boots = empty_boot(trees)
        out["empty_chip_boot_s"] = boots
        print("empty-chip bench board boot (board + firmware + first frame, medians): " +
              ", ".join(f"{k} {1e3 * v:.2f} ms" for k, v in boots.items()) +
              (f"; ratio {boots['this tree'] / boots['baseline']:.2f}" if "baseline" in boots else ""),
              flush=True)
        if not args.skip_download:
            seconds, transfer, size, verified = download(folder)
            wire = size / 92160
            out["download"] = {"command_s": seconds, "transfer_s": transfer, "bytes": size,
                               "wire_s": wire, "transfer_to_wire": transfer / wire,
                               "command_to_wire": seconds / wire, "verified_rides": verified}
            print(f"download of {size} bytes at 921600 baud: the wire's limit {wire:.1f} s; the "
                  f"transfer (first request to verified file) {transfer:.1f} s = {transfer / wire:.3f}x "
                  f"({size / transfer / 92160:.1%} of 92160 B/s); the whole command (start-up, list, "
                  f"decoding into the .npz) {seconds:.1f} s = {seconds / wire:.3f}x; {verified} rides "
                  "CRC-32 verified", flush=True)
    if args.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
