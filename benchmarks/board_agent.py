"""The board's C agent (``board/``), measured in one run:

    .venv/bin/python benchmarks/board_agent.py [--steps N] [--ticks N] [--rounds N] [--fuzz N] [--json]

1. code and static RAM: binutils' ``size`` of the agent's objects (gcc -Os for x86-64:
   the Rabbit's code is other bytes; its RAM is the same buffers), against 8 KB of RAM;
2. x86 instructions per AG_STEP: valgrind's callgrind on the replay harness
   (``board/fuzz``, a BSP with no chips) over N and 3N lockstep steps, the difference
   over 2N — a count, repeatable on a noisy machine;
3. wire bytes per tick — an AG_STEP's request and response, and a firmware ride's mean
   with its LCD, DataFlash and user-block traffic (a recorded 5 s ride) — and the
   highest lockstep rate each allows at 921600 and 115200 baud (10 bits a byte; the
   request, then its response);
4. ticks/s of the C agent beside the Python agent, each ``mrs emulator --mode agent``
   on a pty, in alternating rounds: bare AG_STEP lockstep, and the firmware riding on
   the host; medians and their ratio;
5. Rabbit cycles per tick: the agent compiled for the Rabbit 2000/3000 by SDCC
   (``-mr2k``) and run in ucsim's Rabbit model over N and 3N lockstep steps (the clocks
   and instructions it counts, the difference over 2N), plus what a tick waits on that
   the chipless BSP does not (the serial driver's interrupt for each byte, the SPI bytes
   of the ADC scan and the DAC word at the port's clock), against the 1 ms tick (29 491
   cycles). The ratio of Rabbit to x86 instructions is the instructions-to-cycles
   reasoning, measured (needs Debian's sdcc and sdcc-ucsim; skipped without them);
6. a long fuzz run: N inputs of the fuzz target's three shapes through the
   AddressSanitizer/UndefinedBehaviorSanitizer build (libFuzzer instead, for as many
   seconds, when clang is installed).
"""
import argparse
import json
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "board" / "fuzz"))

import build  # noqa: E402
from benchmarks.link import emulator, ticks_per_second  # noqa: E402
from protocol import commands as C  # noqa: E402
from protocol.commands import Cmd, Kind  # noqa: E402
from protocol.frame import Frame, encode  # noqa: E402
from protocol.transport import Client  # noqa: E402
from tools.bench import scenarios  # noqa: E402
from tools.bench.run import serial_ride  # noqa: E402

PERCLK_HZ = 29_491_200
TICK_CYCLES = PERCLK_HZ // 1000
BAUDS = (921600, 115200)
UART_ISR_CLOCKS = 100           # a byte through Dynamic C's interrupt-driven serial driver (estimate)
SPI_HZ = PERCLK_HZ / 16         # the clocked serial port for the ADS8345 (DCLK <= 2.4 MHz)
SCAN_BYTES, DAC_BYTES = 25, 2


def step_line(n):
    """What a host sends for AG_START and n lockstep AG_STEPs."""
    frames = [Frame(0, Cmd.AG_START, Kind.REQUEST, 0, C.AG_START.pack(tick_hz=1000))]
    frames += [Frame((k + 1) & 0xFF, Cmd.AG_STEP, Kind.REQUEST, 0,
                     C.AG_STEP.pack(tick=k, dac=(k * 37) % 4096, dac_pd=0, wdt_kick=k & 1))
               for k in range(n)]
    return b"".join(map(encode, frames))


def instructions(replay, line, folder):
    path = Path(folder) / "line.bin"
    path.write_bytes(line)
    out = Path(folder) / "callgrind.out"
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(replay), "--line",
                    str(path)], check=True, capture_output=True)
    for row in out.read_text().splitlines():
        if row.startswith(("summary:", "totals:")):
            return int(row.split()[1])
    raise RuntimeError("callgrind wrote no total")


def recorded_ride(url, seconds):
    """(bytes host to board, bytes board to host, ticks) of a firmware ride."""
    with Client(url) as client:
        port = client.port
        counts = [0, 0]
        write, read = port.write, port.read

        def counted_write(data):
            counts[0] += len(data)
            return write(data)

        def counted_read(n=1):
            data = read(n)
            counts[1] += len(data)
            return data
        port.write, port.read = counted_write, counted_read
        _, writes = serial_ride(client, scenarios.SCENARIOS["iso-c-5"], "skyhook-cont", 2, seconds)
    return counts[0], counts[1], len(writes)


def lockstep(url, ticks):
    """AG_STEPs back to back, kicking the firmware's watchdog a ride may have left running."""
    with Client(url) as client:
        client.call(Cmd.AG_START, C.AG_START.pack(tick_hz=1000))
        t0 = time.perf_counter()
        for k in range(ticks):
            client.call(Cmd.AG_STEP, C.AG_STEP.pack(tick=k, dac=0, dac_pd=0, wdt_kick=C.WDT_KICK))
        return ticks / (time.perf_counter() - t0)


def fuzz_inputs(n, rng):
    for _ in range(n):
        shape = rng.randrange(3)
        if shape == 0:
            yield b"\x00" + rng.randbytes(rng.randrange(3000))
        elif shape == 1:
            records = b""
            for _ in range(rng.randrange(20)):
                payload = rng.randbytes(rng.randrange(60))
                records += bytes([len(payload) | rng.choice((0, 0x80)), rng.randrange(256)]) + payload
            yield b"\x01" + records
        else:
            steps = bytes([2, Cmd.AG_START]) + C.AG_START.pack(tick_hz=1000)
            for _ in range(rng.randrange(40)):
                k = rng.randrange(6)
                steps += bytes([8, Cmd.AG_STEP]) + C.AG_STEP.pack(tick=k, dac=rng.randrange(5000) & 0xFFFF,
                                                                 dac_pd=rng.randrange(5), wdt_kick=rng.randrange(7))
            yield b"\x01" + steps


def long_fuzz(n, folder):
    """(inputs or seconds, how, wall s) of the long run."""
    t0 = time.perf_counter()
    if shutil.which("clang"):
        target = Path(folder) / "fuzz"
        sources = [str(build.BOARD / s) for s in build.AGENT + ("fuzz/bsp_bench.c", "fuzz/run.c", "fuzz/fuzz_agent.c")]
        subprocess.run(["clang", "-g", "-O1", "-fsanitize=fuzzer,address,undefined", "-o", str(target), *sources],
                       check=True)
        subprocess.run([str(target), f"-max_total_time={max(10, n // 1000)}"], check=True, capture_output=True)
        return max(10, n // 1000), "libFuzzer seconds", time.perf_counter() - t0
    replay = build.replay(Path(folder) / "replay-asan", sanitize=True)
    rng = random.Random(2026)
    inputs = list(fuzz_inputs(n, rng))
    for start in range(0, n, 1000):
        paths = []
        for i, data in enumerate(inputs[start:start + 1000]):
            path = Path(folder) / f"in-{i:04}"
            path.write_bytes(data)
            paths.append(str(path))
        run = subprocess.run([str(replay), *paths], capture_output=True, text=True)
        if run.returncode or run.stderr:
            raise RuntimeError(f"the sanitizers stopped the fuzz run:\n{run.stderr}")
    return n, "inputs under ASan+UBSan", time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="lockstep steps for the instruction count")
    ap.add_argument("--ticks", type=int, default=3000, help="ticks of each ticks/s round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--rabbit-steps", type=int, default=100, help="lockstep steps of the Rabbit simulation")
    ap.add_argument("--fuzz", type=int, default=20000, help="inputs of the long fuzz run")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    out = {}
    with tempfile.TemporaryDirectory() as d:
        rows = build.sizes(build.objects(d))
        out["objects"] = {name: {"text": t, "data": da, "bss": b} for name, (t, da, b) in rows.items()}
        out["code_bytes"] = sum(t for t, _, _ in rows.values())
        out["static_ram_bytes"] = sum(da + b for _, da, b in rows.values())

        replay = build.replay(Path(d) / "replay", optimize="-O2")
        small, large = (instructions(replay, step_line(n), d) for n in (a.steps, 3 * a.steps))
        out["x86_instructions_per_step"] = (large - small) / (2 * a.steps)

        request = len(encode(Frame(1, Cmd.AG_STEP, Kind.REQUEST, 0, C.AG_STEP.pack(tick=1, dac=1, dac_pd=0, wdt_kick=1))))
        response = len(encode(Frame(1, Cmd.AG_STEP, Kind.RESPONSE, 0, C.AG_STEPPED.pack(
            tick=2, adc=(1000, -1000, 12000, 200, -300, 4000, 500, 16000), buttons=0, flags=0, missed=0))))
        out["step_bytes"] = {"request": request, "response": response}
        c_proc, c_url = emulator(d + "/c", "--agent", "c")
        py_proc, py_url = emulator(d + "/py", "--agent", "python")
        try:
            sent, received, ride_ticks = recorded_ride(c_url, 5.0)
            out["ride_bytes_per_tick"] = {"to_board": sent / ride_ticks, "to_host": received / ride_ticks}
            out["lockstep_hz_limit"] = {
                str(b): {"steps_only": b / 10 / (request + response),
                         "firmware_ride": b / 10 / ((sent + received) / ride_ticks)} for b in BAUDS}
            rates = {"c": {"lockstep": [], "ride": []}, "python": {"lockstep": [], "ride": []}}
            for _ in range(a.rounds):
                for name, url in (("c", c_url), ("python", py_url)):
                    rates[name]["lockstep"].append(lockstep(url, a.ticks))
                    with Client(url) as client:
                        rates[name]["ride"].append(ticks_per_second(client, a.ticks))
        finally:
            for proc in (c_proc, py_proc):
                proc.terminate()
                proc.wait()
        out["ticks_per_s"] = {name: {k: statistics.median(v) for k, v in r.items()} for name, r in rates.items()}
        out["c_over_python"] = {k: out["ticks_per_s"]["c"][k] / out["ticks_per_s"]["python"][k]
                                for k in ("lockstep", "ride")}

        if shutil.which("sdcc") and shutil.which("sz80"):
            (c1, i1), (c3, i3) = (build.rabbit_clocks(step_line(n), tempfile.mkdtemp(dir=d),
                                                      build.served(replay, step_line(n), d))
                                  for n in (a.rabbit_steps, 3 * a.rabbit_steps))
            compute, rabbit_instructions = (c3 - c1) / (2 * a.rabbit_steps), (i3 - i1) / (2 * a.rabbit_steps)
            serial = (request + response) * UART_ISR_CLOCKS
            spi = (SCAN_BYTES + DAC_BYTES) * 8 / SPI_HZ * PERCLK_HZ
            cycles = compute + serial + spi
            out["rabbit_cycles_per_tick"] = {
                "compute": compute, "rabbit_instructions": rabbit_instructions,
                "rabbit_per_x86_instruction": rabbit_instructions / out["x86_instructions_per_step"],
                "clocks_per_rabbit_instruction": compute / rabbit_instructions,
                "uart": serial, "spi_wait": spi, "total": cycles,
                "margin_at_1khz": TICK_CYCLES / cycles, "lockstep_hz_limit": PERCLK_HZ / cycles}
        count, how, wall = long_fuzz(a.fuzz, d)
        out["fuzz"] = {"count": count, "how": how, "wall_s": wall}
    if a.json:
        print(json.dumps(out, indent=1))
        return 0
    print("code and static RAM (gcc -Os, x86-64):")
    for name, r in out["objects"].items():
        print(f"  {name:14} text {r['text']:5}  data {r['data']:3}  bss {r['bss']:5}")
    print(f"  total code {out['code_bytes']} B, static RAM {out['static_ram_bytes']} B (goal <= 8192)")
    print(f"x86 instructions per AG_STEP (callgrind, {a.steps}..{3 * a.steps} steps): "
          f"{out['x86_instructions_per_step']:.0f}")
    rb = out["ride_bytes_per_tick"]
    print(f"wire bytes per tick: AG_STEP {request} + {response}; a firmware ride "
          f"{rb['to_board']:.1f} to the board + {rb['to_host']:.1f} back")
    for b, lim in out["lockstep_hz_limit"].items():
        print(f"  {b:>6} baud: lockstep up to {lim['steps_only']:.0f} Hz (steps only), "
              f"{lim['firmware_ride']:.0f} Hz (the ride's traffic)")
    t = out["ticks_per_s"]
    print(f"ticks/s over a pty, median of {a.rounds}: lockstep C {t['c']['lockstep']:.0f}, Python "
          f"{t['python']['lockstep']:.0f} ({out['c_over_python']['lockstep']:.2f}x); firmware ride C "
          f"{t['c']['ride']:.0f}, Python {t['python']['ride']:.0f} ({out['c_over_python']['ride']:.2f}x)")
    r = out.get("rabbit_cycles_per_tick")
    if r is None:
        print("Rabbit cycles: skipped (apt-get install sdcc sdcc-ucsim for SDCC and ucsim)")
    else:
        print(f"Rabbit per AG_STEP (SDCC -mr2k in ucsim): {r['rabbit_instructions']:.0f} instructions "
              f"({r['rabbit_per_x86_instruction']:.2f} a x86 one), {r['compute']:.0f} clocks "
              f"({r['clocks_per_rabbit_instruction']:.1f} an instruction)")
        print(f"  + {r['uart']:.0f} serial interrupts + {r['spi_wait']:.0f} SPI = {r['total']:.0f} cycles of "
              f"{TICK_CYCLES}: {r['margin_at_1khz']:.2f}x margin at 1 kHz (goal >= 2x); lockstep up to "
              f"{r['lockstep_hz_limit']:.0f} Hz")
    f = out["fuzz"]
    print(f"long fuzz run: {f['count']} {f['how']}, clean, {f['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
