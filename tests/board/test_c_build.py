"""The C agent as a C program: clean under gcc -std=c99 -Wall -Wextra -Werror -pedantic,
within Dynamic C's reach (no heap, no floating point, only the three standard headers,
behind port.h), its static RAM within 8 KB; under AddressSanitizer and
UndefinedBehaviorSanitizer, and under valgrind's memcheck, clean on a fuzzed corpus and
on the line of a 10 s ride recorded as a host sends it."""
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import commands as C
from protocol.commands import Cmd, Kind
from protocol.frame import Frame, encode
from protocol.transport import Client
from tools.bench import scenarios
from tools.bench.run import serial_ride

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "board" / "fuzz"))
import build  # noqa: E402 — board/fuzz is no package

BOARD = build.BOARD
PORTABLE = sorted(BOARD.glob("*.[ch]"))


@pytest.mark.parametrize("source", sorted(BOARD.glob("**/*.c")), ids=lambda p: str(p.relative_to(BOARD)))
def test_every_source_compiles_clean_as_c99(source):
    subprocess.run(["gcc", *build.STRICT, "-fsyntax-only", str(source)], check=True, capture_output=True, text=True)


def code(path):
    """A source without its comments and strings."""
    text = re.sub(r"/\*.*?\*/", " ", path.read_text(), flags=re.S)
    return re.sub(r'"(\\.|[^"\\])*"', '""', text)


@pytest.mark.parametrize("source", PORTABLE, ids=lambda p: p.name)
def test_the_portable_code_needs_no_heap_floats_or_other_headers(source):
    text = code(source)
    for word in ("malloc", "calloc", "realloc", "free", "float", "double", "long long", "int64_t",
                 "uint64_t", "printf", "stdio"):
        assert not re.search(rf"\b{word}\b", text), f"{source.name}: {word}"
    system = re.findall(r"#include\s*<([^>]+)>", text)
    if source.name == "port.h":
        assert set(system) == {"stdint.h", "stddef.h", "string.h"}
    else:
        assert system == [], f"{source.name} includes {system}: only port.h may"


def test_static_ram_within_8_kb(tmp_path):
    rows = build.sizes(build.objects(tmp_path))
    ram = sum(data + bss for _, data, bss in rows.values())
    assert set(rows) == {Path(s).stem + ".o" for s in build.AGENT}
    assert 4000 < ram <= 8192, rows


@pytest.fixture(scope="module")
def sanitized(tmp_path_factory):
    return build.replay(tmp_path_factory.mktemp("asan") / "replay", sanitize=True)


@pytest.fixture(scope="module")
def ride_line(tmp_path_factory):
    """What the host sent the C agent through a 10 s ride over a pty (a file)."""
    folder = tmp_path_factory.mktemp("ride")
    from tests.emulators import Emulator
    e = Emulator(folder / "board", "--mode", "agent", "--agent", "c", "--seed", "3")
    sent = bytearray()
    try:
        with Client(e.url) as client:
            write = client.port.write

            def tee(data):
                sent.extend(data)
                return write(data)
            client.port.write = tee
            serial_ride(client, scenarios.SCENARIOS["iso-c-5"], "skyhook-cont", 2, 10.0)
            client.call(Cmd.LINK_STATS)
    finally:
        e.stop()
    path = folder / "line.bin"
    path.write_bytes(bytes(sent))
    return path


def steps_served(output):
    return int(re.search(r"(\d+) steps", output).group(1))


def test_the_longest_answers_run_clean_under_the_sanitizers(sanitized, tmp_path):
    """A kilobyte of 0xFF (COBS's longest encoding, its delimiter the 1036th byte) from a
    PING, from the erased user block and from a DataFlash page, in and out of the link's
    buffers and its memory."""
    requests = [(Cmd.PING, b"\xff" * 1024), (Cmd.AG_NVM, C.AG_NVM.pack(op=C.NVM_READ, offset=0, length=1024)),
                (Cmd.AG_FLASH, C.AG_FLASH.pack(op=C.FLASH_READ, buffer=0, page=8191, offset=0,
                                               data=(1023).to_bytes(2, "little")))] * 6
    line = tmp_path / "line.bin"
    line.write_bytes(b"".join(encode(Frame(i, cmd, Kind.REQUEST, 0, p)) for i, (cmd, p) in enumerate(requests)))
    run = subprocess.run([str(sanitized), "--line", str(line)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    sent = int(run.stdout.split()[4])
    assert sent > 18 * 1030


def test_a_rides_line_runs_clean_under_the_sanitizers(sanitized, ride_line):
    run = subprocess.run([str(sanitized), "--line", str(ride_line)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert steps_served(run.stdout) >= 9990        # the ride's 9996 steps, the first after AG_START


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_a_rides_line_runs_clean_under_valgrind_memcheck(tmp_path, ride_line):
    plain = build.replay(tmp_path / "replay")
    run = subprocess.run(["valgrind", "--tool=memcheck", "--error-exitcode=9", "--leak-check=full", "-q",
                          str(plain), "--line", str(ride_line)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert steps_served(run.stdout) >= 9990


# the fuzz target's inputs: raw line bytes, or records of (length, command, payload)
commands = st.sampled_from(list(Cmd) + [0x7F, 0xFF])
records = st.lists(st.tuples(st.integers(0, 255), commands, st.binary(max_size=60)), max_size=20).map(
    lambda rs: b"\x01" + b"".join(bytes([len(p) | (r & 0x80), c]) + p for r, c, p in rs))
steps = st.lists(st.integers(0, 5), max_size=30).map(
    lambda ks: b"\x01" + bytes([2, Cmd.AG_START]) + C.AG_START.pack(tick_hz=1000) + b"".join(
        bytes([8, Cmd.AG_STEP]) + C.AG_STEP.pack(tick=k, dac=k * 800, dac_pd=k % 4, wdt_kick=k) for k in ks))
raw = st.binary(max_size=3000).map(lambda b: b"\x00" + b)


def test_the_fuzz_target_runs_clean_under_the_sanitizers_on_a_short_run(sanitized, tmp_path):
    corpus = []

    @settings(max_examples=300, database=None)
    @given(st.one_of(records, steps, raw))
    def collect(data):
        corpus.append(data)
    collect()
    paths = []
    for i, data in enumerate(corpus):
        path = tmp_path / f"input-{i:04}"
        path.write_bytes(data)
        paths.append(str(path))
    run = subprocess.run([str(sanitized), *paths], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert run.stdout.startswith(f"{len(paths)} files")
