"""A deploy's figures, measured in one run against a live ``mrs emulator --mode app`` on
a pseudo-terminal:

    .venv/bin/python benchmarks/deploy.py [--rounds N] [--json]

1. the image: its size, the zlib stream's size and the compression ratio;
2. seconds for a deploy at 921600 baud (``tools.deploy.deploy`` from connecting to the
   confirmed image: reset into the bootloader, erase, transfer, verify, activate, boot,
   INFO, CONFIRM), the median of N images of other versions (the slot never holds the one
   sent, so none is skipped or resumed), against the wire
   time of the compressed image (its bytes at 10 bits each) and against the program
   flash's own busy time for it (SST39SF040: the sectors' erase and the bytes' program,
   which the board cannot go below), with each phase's median;
3. SMP beside it: seconds for ``smpclient``'s upload of the same images (what smpmgr
   runs) to the running application at 921600 baud — the board's UART started at that
   rate (``mrs emulator --baud``), the image base64-encoded in 128-byte lines, one request
   in flight — the median of N, against its own wire time (the lines' bytes at 10 bits
   each), the flash's busy time and ``mrs deploy``'s transfer phase;
4. the board's time from a reset to the application's first tick, in simulated time
   (the bootloader's checks and the firmware's set-up as the board accounts them) and
   in host time for the first boot of an image (its modules compiled) and a later one.
"""
import argparse
import contextlib
import io
import json
import statistics
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from imgtool import keys as imgtool_keys  # noqa: E402

from emulator import bootloader, image_modules, slots  # noqa: E402
from emulator.board import EmulatedBoard  # noqa: E402
from emulator.chips import sst39sf040 as flash  # noqa: E402
from protocol import mcuboot  # noqa: E402
from protocol.transport import Client  # noqa: E402
from tools.board import emulator as serve  # noqa: E402
from tools.deploy import deploy, image  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BAUD = 921600


PHASES = ("into_bootloader", "transfer", "boot_application")


@contextlib.contextmanager
def timed_phases():
    """The deploy's steps wrapped so that each one's seconds are kept (then unwrapped)."""
    spent = dict.fromkeys(PHASES, 0.0)
    originals = {name: getattr(deploy, name) for name in PHASES}

    def timed(name, original):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                spent[name] += time.perf_counter() - t0
        return wrapper
    for name, original in originals.items():
        setattr(deploy, name, timed(name, original))
    try:
        yield spent
    finally:
        for name, original in originals.items():
            setattr(deploy, name, original)


def deploys(rounds, images):
    with tempfile.TemporaryDirectory() as folder:
        proc, url = emulator(folder)
        totals, phases = [], []
        try:
            for i in range(rounds):
                data = images[i]
                with Client(url, timeout_s=0.25, retries=50) as client, timed_phases() as spent:
                    t0 = time.perf_counter()
                    with contextlib.redirect_stdout(io.StringIO()):
                        deploy.deploy(client, data, mcuboot.parse(data), f"image-{i}", baud=BAUD)
                    totals.append(time.perf_counter() - t0)
                phases.append(spent)
        finally:
            proc.terminate()
            proc.wait(timeout=20)
    return totals, phases


def emulator(folder, *args):
    proc = subprocess.Popen([sys.executable, "-m", "tools.cli", "emulator", "--mode", "app",
                             "--board-dir", folder, *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    return proc, proc.stdout.readline().split(" on ")[1].strip()


def smp_uploads(rounds, images):
    """(seconds of each smpclient upload, an image of another version each into the free slot;
    the bytes its lines took on the wire, counted as they were written)."""
    import asyncio

    from smpclient import SMPClient
    from smpclient.transport.serial import SMPSerialTransport
    written = []

    async def upload(url, data):
        client = SMPClient(SMPSerialTransport(baudrate=BAUD), url, timeout_s=10)
        await client.connect()
        conn, count = client._transport._conn, [0]
        write = conn.write

        def counted(b):
            count[0] += len(b)
            return write(b)
        conn.write = counted
        try:
            t0 = time.perf_counter()
            async for _ in client.upload(data):
                pass
            written.append(count[0])
            return time.perf_counter() - t0
        finally:
            await client.disconnect()
    with tempfile.TemporaryDirectory() as folder:
        proc, url = emulator(folder, "--baud", str(BAUD))
        try:
            return [asyncio.run(upload(url, images[i])) for i in range(rounds)], written
        finally:
            proc.terminate()
            proc.wait(timeout=20)


def first_tick(data, keys):
    """(simulated s, host s) from a reset to the first tick."""
    with tempfile.TemporaryDirectory() as folder:
        board = EmulatedBoard(folder)
        bootloader.factory_program(board, data)
        t0, s0 = time.perf_counter(), board.now()
        board.boot(bootloader.rom(keys))
        while board.timer_ticks == 0:
            board.frame()
        return board.now() - s0, time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=6, help="deploys and SMP uploads, an image each")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    key = imgtool_keys.load(str(image.DEV_KEY))
    images = [image.build(key, f"0.9.{i}") for i in range(args.rounds)]
    size, stream = len(images[0]), len(zlib.compress(images[0], 9))
    wire_s = stream * 10 / BAUD
    sectors = len(slots.Slot(None, 0, None).sectors(size))
    floor_s = sectors * flash.SECTOR_ERASE_S + size * flash.BYTE_PROGRAM_S
    totals, phases = deploys(args.rounds, images)
    smp_s, smp_written = smp_uploads(args.rounds, images)
    smp_wire_s = statistics.median(smp_written) * 10 / BAUD
    keys = serve.trusted_keys([])
    image_modules._loaded.clear()
    cold = first_tick(images[0], keys)
    warm = first_tick(images[0], keys)
    total = statistics.median(totals)
    phase = {n: statistics.median(p[n] for p in phases) for n in phases[0]}
    print(f"image {size} bytes, zlib {stream} bytes: compression {size / stream:.2f}:1")
    print(f"deploy at {BAUD} baud over a pty, median of {args.rounds}: {total:.2f} s; "
          f"the wire time of the compressed image {wire_s:.2f} s: {total / wire_s:.2f}x; "
          f"the program flash's busy time (erase {sectors} sectors, "
          f"program {size} bytes) {floor_s:.2f} s: {total / floor_s:.2f}x")
    print("  phases (medians): " + ", ".join(f"{n} {v:.2f} s" for n, v in phase.items())
          + f", the rest (BL_STATUS, SET_BAUD, BL_BEGIN..BL_ACTIVATE minus the data, CONFIRM) "
          f"{total - sum(phase.values()):.2f} s")
    smp = statistics.median(smp_s)
    print(f"SMP upload (smpclient) to the running application at {BAUD} baud, median of {args.rounds}: "
          f"{smp:.2f} s; its lines' wire time {smp_wire_s:.2f} s: {smp / smp_wire_s:.2f}x; the flash's "
          f"busy time: {smp / floor_s:.2f}x; mrs deploy's transfer phase {phase['transfer']:.2f} s: "
          f"{smp / phase['transfer']:.2f}x")
    print(f"reset to the first tick: {cold[0] * 1e3:.2f} ms of board time; host time "
          f"{cold[1] * 1e3:.1f} ms the first boot of an image (its modules compiled), "
          f"{warm[1] * 1e3:.1f} ms after")
    if args.json:
        print(json.dumps({"image_bytes": size, "stream_bytes": stream, "compression": size / stream,
                          "deploy_s": total, "deploy_runs_s": totals, "wire_s": wire_s,
                          "deploy_to_wire": total / wire_s, "flash_busy_s": floor_s,
                          "deploy_to_flash_busy": total / floor_s, "phases_s": phase,
                          "smp_upload_s": smp, "smp_upload_runs_s": smp_s, "smp_wire_s": smp_wire_s,
                          "first_tick_board_s": cold[0], "first_tick_host_cold_s": cold[1],
                          "first_tick_host_warm_s": warm[1]}))


if __name__ == "__main__":
    main()
