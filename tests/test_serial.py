"""The link end to end over real pseudo-terminals: an ``mrs emulator`` process serving
the board, host tools on pyserial. The firmware run through the agent equals the
in-process run bit for bit, for every strategy; a noisy line changes nothing."""
import json
import os
import random

import pytest
import serial

import hal
from tests.emulators import Emulator, in_process, logged_ride
from firmware.app import main as firmware
from firmware.params import STRATEGIES
from protocol import commands as C
from protocol.commands import Cmd, Kind, Mode, Status
from protocol.device import MEMORY
from protocol.frame import Decoder, Frame, encode
from protocol.transport import Client, LinkError, StatusError
from tools.bench import scenarios
from tools.cli import main as mrs
from tools.bench.run import serial_ride
from emulator.backends.serial_link import SerialBoard


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_agent_run_is_bit_identical_to_in_process(emulator, strategy):
    e = emulator("--mode", "agent", "--seed", "3")
    name, seed, duration = "iso-d-5", 2, 1.0
    with Client(e.url) as client:
        metrics, writes = serial_ride(client, scenarios.SCENARIOS[name], strategy, seed, duration)
    ref_metrics, ref_writes = in_process(name, strategy, seed, duration)
    assert len(writes) == 1000 and writes == ref_writes
    assert metrics == ref_metrics
    constant = strategy.startswith("passive") or strategy == "shaped"   # sh_gain 0 at its default
    assert (len(set(writes)) == 1) == constant


def test_a_rev2_agent_says_so_and_its_observer_ride_is_bit_identical(emulator):
    """The host's firmware learns the board revision from INFO (its HAL's ``revision``),
    calibrates and rides as on the in-process rev-2 board."""
    e = emulator("--mode", "agent", "--seed", "3", "--board", "rev2")
    with Client(e.url) as client:
        assert C.INFO.unpack(client.call(Cmd.INFO))["hw_rev"] == 2
        assert SerialBoard(client).revision == 2
        metrics, writes = serial_ride(client, scenarios.SCENARIOS["iso-d-5"], "observer", 2, 1.0)
    ref_metrics, ref_writes = in_process("iso-d-5", "observer", 2, 1.0, revision=2)
    assert len(writes) == 1000 and writes == ref_writes and metrics == ref_metrics
    assert writes != in_process("iso-d-5", "observer", 2, 1.0)[1]      # rev 1 rides otherwise


def test_noisy_line_changes_nothing_and_executes_nothing_twice(emulator):
    e = emulator("--mode", "agent", "--drop", "0.01", "--corrupt", "0.01", "--seed", "7")
    rng = random.Random(1)
    payloads = [rng.randbytes(rng.randint(0, 24)) for _ in range(1000)]
    with Client(e.url, timeout_s=0.008, retries=200) as client:
        assert list(client.pipeline((Cmd.PING, p) for p in payloads)) == payloads
        metrics, writes = serial_ride(client, scenarios.SCENARIOS["bump-50"], "skyhook-cont", 4, None)
        stats = C.LINK_STATS.unpack(client.call(Cmd.LINK_STATS))
        resent = client.link.resent_frames
    ref_metrics, ref_writes = in_process("bump-50", "skyhook-cont", 4, 2.0)
    # a step executed twice would have moved the bike twice: the ride would differ
    assert writes == ref_writes and metrics == ref_metrics
    assert stats["rx_dropped"] > 50 and stats["duplicates"] > 0 and resent > 100


def test_app_mode_answers_the_common_commands(emulator):
    e = emulator("--mode", "app")
    with Client(e.url) as client:
        info = C.INFO.unpack(client.call(Cmd.INFO))
        assert info["mode"] == Mode.APP and info["board_id"] == 0x4D52 and info["proto"] == 1
        assert info["hw_rev"] == 1
        assert info["name"].rstrip(b"\0") == b"MTB MRS"
        data = bytes(range(256)) * 4
        assert client.call(Cmd.PING, data) == data
        with pytest.raises(StatusError) as err:
            client.call(0x7F)                       # no such command
        assert err.value.status == Status.UNKNOWN_COMMAND
        stats = C.LINK_STATS.unpack(client.call(Cmd.LINK_STATS))
        synced = 1 + MEMORY             # the Client's PINGs: one alone, then a memory's worth
        assert stats["rx_frames"] == synced + 4 and stats["tx_frames"] == synced + 3


def test_app_mode_on_a_rev2_board_reports_it(emulator):
    e = emulator("--mode", "app", "--board", "rev2")
    with Client(e.url) as client:
        info = C.INFO.unpack(client.call(Cmd.INFO))
    assert info["mode"] == Mode.APP and info["hw_rev"] == 2


def run_cli(capsys, *argv):
    code = mrs(list(argv))
    err = capsys.readouterr().err.strip()
    return code, err


def test_a_board_revision_with_the_serial_hal_is_refused(capsys):
    """Over the link the board says its own revision (INFO): --board is mrs emulator's."""
    code, err = run_cli(capsys, "run", "--hal", "serial", "--port", "loop://", "--board", "rev2")
    assert code == 2 and "--board with --hal serial" in err and "\n" not in err


def test_wrong_mode_is_one_line(emulator, capsys):
    e = emulator("--mode", "app")
    code, err = run_cli(capsys, "run", "--hal", "serial", "--port", e.url)
    assert code == 2 and "app mode, not agent" in err and "\n" not in err


def test_missing_port_is_one_line(capsys):
    code, err = run_cli(capsys, "run", "--hal", "serial", "--port", "/dev/nonexistent-mrs")
    assert code == 2 and "cannot open /dev/nonexistent-mrs: no such port" in err


def test_busy_port_is_one_line(emulator, capsys):
    e = emulator("--mode", "agent")
    holder = serial.Serial(e.url, exclusive=True)
    try:
        code, err = run_cli(capsys, "run", "--hal", "serial", "--port", e.url)
    finally:
        holder.close()
    assert code == 2 and "busy" in err and "\n" not in err


def test_silent_board_is_one_line(capsys):
    master, slave = os.openpty()
    try:
        code, err = run_cli(capsys, "run", "--hal", "serial", "--port", os.ttyname(slave),
                            "--timeout", "0.02", "--retries", "3")
    finally:
        os.close(master)
        os.close(slave)
    assert code == 2 and "no response to PING after 4 tries" in err and "\n" not in err


def test_unknown_port_url_scheme(capsys):
    code, err = run_cli(capsys, "run", "--hal", "serial", "--port", "nosuch://x")
    assert code == 2 and err.startswith("mrs run: error: cannot open nosuch://x")


def test_connection_refused(capsys):
    code, err = run_cli(capsys, "run", "--hal", "serial", "--port", "socket://127.0.0.1:9")
    assert code == 2 and "cannot open socket://127.0.0.1:9" in err


@pytest.mark.parametrize("agent", ["python", "c"])
def test_tcp_agent(emulator, agent):
    e = emulator("--mode", "agent", "--tcp", "0", "--agent", agent)
    assert e.url.startswith("socket://127.0.0.1:")
    with Client(e.url) as client:
        assert C.INFO.unpack(client.call(Cmd.INFO))["mode"] == Mode.AGENT
        assert client.call(Cmd.PING, b"tcp") == b"tcp"


def test_link_error_for_a_vanished_board(emulator):
    e = emulator("--mode", "agent")
    client = Client(e.url, timeout_s=0.02, retries=2)
    e.stop()
    with pytest.raises(LinkError):
        client.call(Cmd.PING, b"anyone?")
    client.close()


@pytest.mark.parametrize("args, message", [
    (["--baud", "1234"], "--baud 1234: valid rates are"),
    (["--drop", "1.5"], "--drop 1.5: a probability"),
    (["--corrupt", "-0.1"], "--corrupt -0.1: a probability"),
    (["--latency-ms", "-1"], "--latency-ms -1.0: must not be negative"),
])
def test_emulator_rejects_bad_impairments(tmp_path, capsys, args, message):
    code, err = run_cli(capsys, "emulator", "--board-dir", str(tmp_path), *args)
    assert code == 2 and message in err and "\n" not in err


def test_emulator_on_a_taken_tcp_port(tmp_path, capsys):
    import socket
    taken = socket.create_server(("127.0.0.1", 0))
    try:
        port = taken.getsockname()[1]
        code, err = run_cli(capsys, "emulator", "--board-dir", str(tmp_path), "--tcp", str(port))
    finally:
        taken.close()
    assert code == 2 and f"--tcp {port}: cannot listen" in err


@pytest.mark.parametrize("agent", ["python", "c"])
def test_against_hardware_like_board(emulator, capsys, tmp_path, agent):
    """A board without the SIM commands is real hardware: the firmware runs on the
    board's own user block for --duration and reports the link's figures."""
    e = emulator("--mode", "agent", "--no-sim", "--agent", agent)
    code, err = run_cli(capsys, "run", "--hal", "serial", "--port", e.url)
    assert code == 2 and "real hardware: give --duration" in err
    assert mrs(["run", "--hal", "serial", "--port", e.url, "--duration", "1.0",
                "--strategy", "onoff", "--json"]) == 0
    (r,) = json.loads(capsys.readouterr().out)["results"]
    assert r["strategy"] == "onoff" and r["ticks"] == 1000 and r["watchdog_resets"] == 0
    assert r["calibrated"] is False          # a fresh board: its user block is blank


@pytest.mark.parametrize("agent", ["python", "c"])
def test_the_logger_writes_the_same_flash_through_the_agent(tmp_path, agent):
    """The firmware's logger on the host, its DataFlash behind AG_FLASH, leaves the chip
    (pages and wear) byte for byte as the same ride in process does — through the
    emulator's Python agent and the board's C agent alike."""
    name, strategy, seed, duration = "iso-c-5", "skyhook-cont", 2, 3.0
    e = Emulator(tmp_path / "agent", "--mode", "agent", "--seed", "3", "--agent", agent)
    try:
        with Client(e.url) as client:
            serial_ride(client, scenarios.SCENARIOS[name], strategy, seed, duration)
    finally:
        e.stop()
    _, pages = logged_ride(tmp_path / "local", name, strategy, seed, duration)
    assert len(pages) >= 5
    for file in ("dataflash.bin", "dataflash.wear"):
        assert (tmp_path / "agent" / file).read_bytes() == (tmp_path / "local" / file).read_bytes(), file


@pytest.mark.parametrize("agent", ["python", "c"])
def test_the_panel_runs_on_the_host_through_the_agent(tmp_path, agent):
    """The firmware on the host draws the menu on the board's LCD through AG_LCD and
    reads the keys pressed on the board from AG_STEP's buttons (through either agent:
    the C one drives the HD44780's pins and reads the keys' port)."""
    e = Emulator(tmp_path, "--mode", "agent", "--agent", agent)
    try:
        with Client(e.url) as client:
            board = SerialBoard(client)
            board.boot(firmware)
            app = board.main_loop.__self__

            def run(seconds):
                for _ in range(int(seconds * 1000)):
                    board.frame()

            def glass():
                text = C.SIM_LCD.unpack(client.call(Cmd.SIM_LCD))["text"].decode()
                return [text[:16], text[16:]]
            run(0.3)
            assert glass() == [f"{app.strategy_name:<16}", "".join(app.panel.display.shown)[16:]]
            for key in (hal.BTN_OK, hal.BTN_DOWN, hal.BTN_OK):         # menu, Parameters, enter
                client.call(Cmd.SIM_PRESS, C.SIM_PRESS.pack(mask=key, hold_ms=60))
                run(0.15)
            assert glass() == ["strategy        ", f"{app.strategy_name:<16}"]
            assert app.panel.display.shown == glass()
            board.finish()
    finally:
        e.stop()


def test_mrs_run_in_process_gives_the_benchs_own_ride(capsys):
    """``mrs run --hal emulated`` (the default) is the bench's ride of that scenario,
    strategy, seed and duration, index for index."""
    assert mrs(["run", "--scenario", "iso-d-5", "--strategy", "skyhook", "groundhook",
                "--duration", "1", "--seed", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["hal"] == "emulated"
    got = {(r["scenario"], r["strategy"]): r["metrics"] for r in out["results"]}
    assert set(got) == {("iso-d-5", "skyhook"), ("iso-d-5", "groundhook")}
    for (_, strategy), metrics in got.items():
        ref = in_process("iso-d-5", strategy, 2, 1.0)[0]
        assert len(metrics) >= 8 and metrics == {k: ref[k] for k in metrics}, strategy
    assert got[("iso-d-5", "skyhook")] != got[("iso-d-5", "groundhook")]


def raw_ping(url, baud, seq):
    """A PING sent at ``baud`` on a port of our own: the frames that come back in 0.4 s."""
    port = serial.serial_for_url(url, baudrate=baud, timeout=0.4)
    try:
        port.reset_input_buffer()
        port.write(b"\x00" + encode(Frame(seq, Cmd.PING, Kind.REQUEST, 0, b"who")))   # after junk: resync
        return Decoder().feed(port.read(256))
    finally:
        port.close()


def test_a_board_left_at_another_rate_is_deaf_at_ours_and_the_next_host_finds_it(emulator):
    """The emulator's pty knows both ends' rates: a host that set 460800 and vanished
    leaves a board that 115200 cannot reach — until ``Client.sync`` tries the other rates
    (921600 first, then 460800) and sets it back."""
    e = emulator("--mode", "app")
    with Client(e.url) as first:
        first.call(Cmd.SET_BAUD, C.SET_BAUD.pack(baud=460800))
        first.port.baudrate = 460800
        assert first.call(Cmd.PING, b"fast") == b"fast"
    assert raw_ping(e.url, 115200, 201) == []           # junk both ways at the wrong rate
    assert [f.cmd for f in raw_ping(e.url, 460800, 202)] == [Cmd.PING]
    with Client(e.url) as second:
        assert second.call(Cmd.PING, b"found") == b"found" and second.port.baudrate == 115200
    assert [f.cmd for f in raw_ping(e.url, 115200, 203)] == [Cmd.PING]


class LosesTheFirstSetBaudAnswer:
    """A real port to the board that loses what comes back to the first SET_BAUD request
    written — its answer, all of it — until the host changes its rate."""

    def __init__(self, port):
        self._port, self._decoder, self.lost = port, Decoder(), 0
        self._dropping = self._done = False

    def write(self, data):
        if not self._done and any(f.cmd == Cmd.SET_BAUD for f in self._decoder.feed(data)):
            self._dropping = self._done = True
        return self._port.write(data)

    def read(self, n):
        data = self._port.read(n)
        if self._dropping:
            self.lost += len(data)
            return b""
        return data

    @property
    def baudrate(self):
        return self._port.baudrate

    @baudrate.setter
    def baudrate(self, baud):
        self._dropping = False
        self._port.baudrate = baud

    def __getattr__(self, name):
        return getattr(self._port, name)


def test_a_switch_whose_answer_was_lost_is_followed_to_the_new_rate(emulator):
    """The board sent SET_BAUD's answer and went to 921600; the line lost the answer. The
    host's retries at 115200 reach a board that no longer listens there, and with 0.6 s
    of patience it gives up long before the board's 2 s fallback: it looks for the board
    at the new rate, finds it, and the transfer runs there, then comes home."""
    e = emulator("--mode", "app")
    port = LosesTheFirstSetBaudAnswer(serial.serial_for_url(e.url, baudrate=115200, timeout=0.002))
    with Client(e.url, timeout_s=0.2, retries=2, port=port) as host:
        with host.faster(921600):
            assert host.call(Cmd.PING, b"fast") == b"fast" and host.port.baudrate == 921600
        assert port.lost > 0
        assert host.call(Cmd.PING, b"home") == b"home" and host.port.baudrate == 115200
    assert [f.cmd for f in raw_ping(e.url, 115200, 204)] == [Cmd.PING]
