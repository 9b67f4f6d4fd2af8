"""The board's C agent end to end: ``mrs emulator --mode agent --agent c`` on a real
pseudo-terminal, the firmware on the host through ``mrs run --hal serial``'s ride. Every
strategy rides bit for bit as in process, on two scenarios and both board revisions; a
noisy line executes every AG_STEP of a minute's ride exactly once; a ride log written
through AG_FLASH comes back through it intact."""
import json

import pytest

from emulator import c_agent
from firmware.params import STRATEGIES
from protocol import commands as C
from protocol.commands import Cmd, Status
from protocol.ridelog import SETUP_START, decode_page, intact
from protocol.transport import Client, StatusError
from tests.emulators import in_process, logged_ride
from tools.bench import scenarios
from tools.board import emulator as serve
from tools.cli import main as mrs
from tools.errors import UserError
from tools.bench.run import serial_ride
from emulator.backends.serial_link import SerialBoard

RIDES = [("iso-d-5", 2, 0.5), ("bump-50", 5, 0.5)]      # the indices need half a second


@pytest.mark.parametrize("revision", [1, 2])
def test_every_strategy_rides_as_in_process(emulator, revision):
    e = emulator("--mode", "agent", "--agent", "c", "--seed", "3", "--board", f"rev{revision}")
    with Client(e.url) as client:
        assert C.INFO.unpack(client.call(Cmd.INFO))["hw_rev"] == revision
        for name, seed, duration in RIDES:
            for strategy in STRATEGIES:
                metrics, writes = serial_ride(client, scenarios.SCENARIOS[name], strategy, seed, duration)
                ref_metrics, ref_writes = in_process(name, strategy, seed, duration, revision)
                assert len(writes) == 500 and writes == ref_writes, (name, strategy)
                assert metrics == ref_metrics, (name, strategy)


def test_a_noisy_line_executes_every_step_of_a_minute_exactly_once(emulator):
    """1 % of the bytes lost and 1 % bit-flipped, each way: the host re-sends what went
    unanswered, the C link answers repeats from its memory. A step executed twice would
    move the bike twice, one skipped would not move it: the ride would differ."""
    e = emulator("--mode", "agent", "--agent", "c", "--drop", "0.01", "--corrupt", "0.01", "--seed", "7")
    with Client(e.url, timeout_s=0.0002, retries=10_000) as client:      # 2 s of patience
        metrics, writes = serial_ride(client, scenarios.SCENARIOS["iso-c-5"], "skyhook-cont", 4, 60.0)
        stats = C.LINK_STATS.unpack(client.call(Cmd.LINK_STATS))
        resent = client.link.resent_frames
    ref_metrics, ref_writes = in_process("iso-c-5", "skyhook-cont", 4, 60.0)
    assert len(writes) == 59_974 and writes == ref_writes and metrics == ref_metrics   # 60 s of 1000.434 µs
    assert stats["rx_dropped"] > 1000 and stats["duplicates"] > 100 and resent > 1000


def test_a_ride_log_comes_back_through_ag_flash(tmp_path, emulator):
    """The firmware's logger writes its pages through the C agent's AT45DB642D driver;
    read back through AG_FLASH, they are the in-process ride's pages and decode whole."""
    name, strategy, seed, duration = "iso-c-5", "skyhook-cont", 2, 2.0
    e = emulator("--mode", "agent", "--agent", "c", "--seed", "3")
    board, pages = logged_ride(tmp_path / "local", name, strategy, seed, duration)
    with Client(e.url) as client:
        serial_ride(client, scenarios.SCENARIOS[name], strategy, seed, duration)
        flash = SerialBoard(client).dataflash
        assert flash.ident() == b"\x1f\x28\x00"
        for page in pages:
            data = flash.read_page(page, 0, 1056)
            assert data == board.dataflash_chip.page(page) and intact(data), page
            decoded = decode_page(data)
            assert decoded.records or decoded.setup.entries, page     # records, or the ride's setup
        assert decode_page(flash.read_page(pages[0], 0, 1056)).setup.form == SETUP_START
    assert len(pages) >= 3


def test_a_board_without_the_emulators_commands_answers_them_unknown(emulator):
    e = emulator("--mode", "agent", "--agent", "c", "--no-sim")
    with Client(e.url) as client:
        for cmd in (Cmd.SIM_RIDE, Cmd.SIM_LCD, Cmd.PARAM_COUNT):
            with pytest.raises(StatusError) as refused:
                client.call(cmd)
            assert refused.value.status == Status.UNKNOWN_COMMAND
        assert client.call(Cmd.PING, b"still") == b"still"


def test_bringup_runs_the_porting_guides_stages_in_order(emulator, capsys):
    e = emulator("--mode", "agent", "--agent", "c", "--no-sim")
    assert mrs(["bringup", "--port", e.url, "--seconds", "0.3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line[:16].strip() for line in lines] == ["PING", "INFO", "LINK_STATS", "AG_STEP 100 Hz",
                                                      "AG_STEP 1000 Hz"]
    assert all(line[17:21] == "ok  " for line in lines), lines         # a clean line, nothing late
    assert mrs(["bringup", "--port", e.url, "--seconds", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["INFO"]["name"] == "MTB MRS agent" and out["INFO"]["df_page_size"] == 1056
    fast = out["AG_STEP 1000 Hz"]
    assert (fast["period_ns"], fast["steps"], fast["late"], fast["missed"]) == (1_000_434, 300, 0, 0)
    assert out["AG_STEP 100 Hz"]["steps"] == 30


def test_bringup_on_a_line_that_drops_says_warn_and_exits_1(emulator, capsys):
    e = emulator("--mode", "agent", "--agent", "c", "--no-sim", "--drop", "0.02", "--seed", "5")
    assert mrs(["bringup", "--port", e.url, "--seconds", "0.05", "--timeout", "0.01", "--retries", "200"]) == 1
    stats = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("LINK_STATS"))
    assert stats[17:21] == "warn" and "rx_dropped 0" not in stats


def test_bringup_of_a_board_in_app_mode_is_one_line(emulator, capsys):
    e = emulator("--mode", "app")
    assert mrs(["bringup", "--port", e.url, "--seconds", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "app mode, not agent" in err and "\n" not in err


def test_the_c_agent_is_for_agent_mode_and_says_when_it_is_not_built(tmp_path, capsys, monkeypatch):
    assert mrs(["emulator", "--mode", "app", "--agent", "c", "--board-dir", str(tmp_path / "a")]) == 2
    assert "--agent is for agent mode" in capsys.readouterr().err
    monkeypatch.setattr(c_agent, "lib", None)
    with pytest.raises(UserError, match="--agent c: the C agent is not built .* install gcc"):
        serve.agent(tmp_path / "b", 1, language="c")
