"""How long does a full chip take to read and review? A rev-2 ride on iso-c-5 at 200 Hz,
logged on the emulated board, its record pages repeated (``tests.ride_files``) until the
ride fills the AT45DB642D's 8192 pages (8.65 MB, the whole log area); then, in one run:

- the codec's own decoder (``protocol.ridelog``, what the firmware mirrors) against the
  tools' compiled one (``tools.logs.record_decoder``) on the same bytes: seconds and ratio;
- ``mrs logs review`` of it as a user runs it (a process: start-up, read, compare, page),
  its wall time against the issue's 5 s, and the page's size against 10 MB;
- where Chromium is installed, the page opened in it (Playwright) until drawn.

    .venv/bin/python benchmarks/review.py [--rounds 3]

Medians over the rounds are printed.
"""
import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import hal  # noqa: E402
from firmware.app import main as firmware  # noqa: E402
from protocol import ridelog  # noqa: E402
from tests.ride_files import repeated  # noqa: E402
from tools.bench import recording, scenarios  # noqa: E402
from tools.logs import ridefile, rides  # noqa: E402


def full_chip(folder):
    """A ride file filling the chip, from 30 s of iso-c-5 on a rev-2 board."""
    board_dir = folder / "board"
    board_dir.mkdir()
    block = recording.user_block(1, "skyhook", revision=2)
    board = recording.board_for(board_dir, scenarios.SCENARIOS["iso-c-5"], 1, block, revision=2)
    board.boot(firmware)
    app = board.main_loop.__self__
    board.run(30.0)
    app.logger.stop()
    board.run(0.1)
    board.close()
    data = rides.DumpRides(board_dir).data(1)
    pages = len(data) // ridelog.PAGE_SIZE
    big = repeated(data, (hal.DF_PAGES - 1) // (pages - 1))
    path = folder / "full.bin"
    path.write_bytes(big[:hal.DF_PAGES * ridelog.PAGE_SIZE])
    return path


def reference_decode(data):
    n = 0
    for i in range(0, len(data), ridelog.PAGE_SIZE):
        n += len(ridelog.decode_page(data[i:i + ridelog.PAGE_SIZE]).records)
    return n


def browser_open(page):
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None
    chromium = shutil.which("chromium")
    if chromium is None:
        return None
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=["--headless", "--no-sandbox", "--disable-gpu",
                                                              "--disable-background-networking"])
        tab = b.new_page(viewport={"width": 1400, "height": 1000})
        t = time.perf_counter()
        tab.goto(page.as_uri())
        tab.wait_for_function("window.review && window.review.ready", timeout=60_000)
        seconds = time.perf_counter() - t
        b.close()
    return seconds


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = full_chip(folder)
        data = path.read_bytes()
        rf = ridefile.decode(data)                       # compiles (or loads) the decoder once
        print(f"{path.stat().st_size / 1e6:.2f} MB, {rf.pages} pages, {len(rf.ticks)} records, "
              f"{rf.duration_s / 60:.1f} min at {rf.rate_hz} Hz")
        ref, fast, review, opened = [], [], [], []
        page = folder / "review.html"
        for _ in range(a.rounds):
            t = time.perf_counter()
            reference_decode(data)
            ref.append(time.perf_counter() - t)
            t = time.perf_counter()
            ridefile.decode(data)
            fast.append(time.perf_counter() - t)
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "tools.cli", "logs", "review", str(path), "--out", str(page)],
                           cwd=ROOT, check=True, capture_output=True)
            review.append(time.perf_counter() - t)
            seconds = browser_open(page)
            if seconds is not None:
                opened.append(seconds)
        med = statistics.median
        print(f"decode: reference {med(ref):.2f} s, compiled {med(fast):.2f} s ({med(ref) / med(fast):.1f}x)")
        print(f"mrs logs review (process, start-up included): {med(review):.2f} s median, {max(review):.2f} s "
              f"worst (issue: <= 5 s); page {page.stat().st_size / 1e6:.2f} MB (<= 10 MB)")
        if opened:
            print(f"the page in Chromium, until drawn: {med(opened):.2f} s median, {max(opened):.2f} s worst")
        else:
            print("no Chromium (or no playwright): the page's opening was not timed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
