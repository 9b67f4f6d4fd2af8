"""The serial link's figures, measured in one run against live ``mrs emulator`` processes
on pseudo-terminals:

    .venv/bin/python benchmarks/link.py [--pings N] [--ticks N] [--json]

1. payload efficiency of 1 KB PINGs: payload bytes / bytes on the wire (both ways, all
   framing: header, CRC, COBS, delimiter), counted on the host's port;
2. 1 KB PING throughput at 921600 baud with 4 ms one-way latency (the emulator's line
   model), 8 requests in flight against stop-and-wait, each as a share of the wire
   limit (baud / 10 bytes per second each way);
3. agent-mode ticks per second over a pty without impairments: the firmware on the host,
   one AG_STEP per tick.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from firmware.app import main as firmware  # noqa: E402
from protocol import commands as C  # noqa: E402
from protocol.commands import Cmd  # noqa: E402
from protocol.transport import Client  # noqa: E402
from tools.bench import recording, scenarios  # noqa: E402
from emulator.backends.serial_link import SerialBoard  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BAUD, LATENCY_MS = 921600, 4.0


class Counted:
    """A pyserial port that counts the bytes it moves."""

    def __init__(self, port):
        self.port, self.written, self.read_bytes = port, 0, 0

    def write(self, data):
        self.written += len(data)
        return self.port.write(data)

    def read(self, n=1):
        data = self.port.read(n)
        self.read_bytes += len(data)
        return data

    def __getattr__(self, name):
        return getattr(self.port, name)


def emulator(folder, *args):
    proc = subprocess.Popen([sys.executable, "-m", "tools.cli", "emulator", "--mode", "agent",
                             "--board-dir", folder, *args], cwd=ROOT, stdout=subprocess.PIPE,
                            text=True)
    return proc, proc.stdout.readline().split(" on ")[1].strip()


def pings(client, n, window):
    client.link.window = window
    payloads = [os.urandom(1024) for _ in range(n)]
    t0 = time.perf_counter()
    echoed = list(client.pipeline((Cmd.PING, p) for p in payloads))
    wall = time.perf_counter() - t0
    assert echoed == payloads
    return n * 1024 / wall


def ticks_per_second(client, ticks):
    sc = scenarios.SCENARIOS["iso-c-5"]
    board = SerialBoard(client)
    client.call(Cmd.SIM_RIDE, C.SIM_RIDE.pack(seed=1, duration_ms=ticks + 1000,
                                             scenario=sc.name.encode()))
    board.nvm.write(0, recording.user_block(1, "skyhook-cont"))
    board.boot(firmware)
    t0 = time.perf_counter()
    for _ in range(ticks):
        board.frame()
    return ticks / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pings", type=int, default=200)
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    out = {}
    with tempfile.TemporaryDirectory() as d:
        plain, url = emulator(d + "/plain")
        slow, slow_url = emulator(d + "/slow", "--baud", str(BAUD), "--latency-ms", str(LATENCY_MS))
        try:
            with Client(url) as client:
                client.port = counted = Counted(client.port)
                pings(client, a.pings, 8)
                out["ping_1k_efficiency"] = 2 * a.pings * 1024 / (counted.written + counted.read_bytes)
                out["agent_ticks_per_s"] = ticks_per_second(client, a.ticks)
            with Client(slow_url, timeout_s=1.0) as client:
                limit = BAUD / 10
                windowed = pings(client, a.pings, 8)
                stop_and_wait = pings(client, max(20, a.pings // 4), 1)
            out.update(wire_limit_bytes_per_s=limit, windowed_bytes_per_s=windowed,
                       stop_and_wait_bytes_per_s=stop_and_wait, windowed_share=windowed / limit,
                       stop_and_wait_share=stop_and_wait / limit,
                       windowed_over_stop_and_wait=windowed / stop_and_wait)
        finally:
            for proc in (plain, slow):
                proc.terminate()
                proc.wait()
    if a.json:
        print(json.dumps(out))
        return 0
    print(f"1 KB PING payload efficiency:      {out['ping_1k_efficiency']:.4f}  (goal >= 0.98)")
    print(f"{BAUD} baud, {LATENCY_MS:g} ms one way, 1 KB PINGs (wire limit {limit:.0f} B/s):")
    print(f"  8 in flight:    {windowed:8.0f} B/s  {out['windowed_share']:.1%} of the wire (goal >= 90 %)")
    print(f"  stop-and-wait:  {stop_and_wait:8.0f} B/s  {out['stop_and_wait_share']:.1%}"
          f"   windowed / stop-and-wait = {out['windowed_over_stop_and_wait']:.2f}x")
    print(f"agent mode over a pty: {out['agent_ticks_per_s']:.0f} ticks/s (goal >= 1000)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
