"""``mrs param`` as a user runs it: against ``mrs emulator --mode app`` on a pty, and
offline on a board folder; physical units, bounds, export and import, one-line errors."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from emulator.backends.emulated import UserBlock
from firmware.params import Params, STRATEGIES
from tests.emulators import Emulator

ROOT = Path(__file__).resolve().parents[2]


def mrs(*args):
    p = subprocess.run([sys.executable, "-m", "tools.cli", "param", *map(str, args)], cwd=ROOT,
                       capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert "Traceback" not in p.stderr, p.stderr
    return p


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    folder = tmp_path_factory.mktemp("board")
    e = Emulator(folder, "--mode", "app")
    yield e, folder
    e.stop()


def saved(folder):
    p = Params()
    return p.values if p.load(UserBlock(Path(folder) / "userblock.bin")) else None


def test_set_in_physical_units_save_and_read_back(board):
    e, folder = board
    p = mrs("set", "--port", e.url, "hybrid_alpha", "0.75", "co_a_saddle", "-12.5", "strategy", "hybrid")
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines() == ["hybrid_alpha = 0.750", "co_a_saddle = -12.5 mA/m/s2", "strategy = hybrid"]
    got = json.loads(mrs("list", "--port", e.url, "--json").stdout)["params"]
    raw = {r["name"]: r["raw"] for r in got}
    assert raw["hybrid_alpha"] == 750 and raw["co_a_saddle"] == -125 and raw["strategy"] == STRATEGIES.index("hybrid")
    assert (saved(folder) or {}).get("hybrid_alpha") != 750   # in RAM only
    assert mrs("save", "--port", e.url).returncode == 0
    assert saved(folder)["hybrid_alpha"] == 750
    again = Emulator(folder.parent / "cycled", "--mode", "app")     # power cycled: a new board
    again.stop()
    shutil.copy(folder / "userblock.bin", folder.parent / "cycled" / "userblock.bin")
    again = Emulator(folder.parent / "cycled", "--mode", "app")
    try:
        assert mrs("get", "--port", again.url, "hybrid_alpha").stdout == "hybrid_alpha = 0.750\n"
    finally:
        again.stop()
    assert mrs("get", "--port", e.url, "hybrid_alpha").stdout == "hybrid_alpha = 0.750\n"
    mrs("defaults", "--port", e.url)
    assert mrs("get", "--port", e.url, "hybrid_alpha").stdout == "hybrid_alpha = 0.700\n"
    assert saved(folder)["hybrid_alpha"] == 750        # defaults are not saved


def test_export_then_import_shows_the_diff_and_refuses_a_bad_file_whole(board, tmp_path):
    e, folder = board
    out = tmp_path / "p.toml"
    assert mrs("export", "--port", e.url, out).returncode == 0
    text = out.read_text()
    assert 'strategy = "' in text and "sky_gain = " in text and "# uA/mm/s, 0 .. 20000" in text
    out.write_text(text.replace("sky_gain = 500", "sky_gain = 650"))
    p = mrs("import", "--port", e.url, out)
    assert p.returncode == 2 and "give --yes" in p.stderr and "sky_gain: 500 -> 650 uA/mm/s" in p.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text("sky_gain = 650\nfirm_ma = 5000\n")
    p = mrs("import", "--port", e.url, bad, "--yes")
    assert p.returncode == 2 and "firm_ma 5000: out of range 0 .. 2000 mA" in p.stderr
    assert mrs("get", "--port", e.url, "sky_gain").stdout == "sky_gain = 500 uA/mm/s\n"   # untouched
    p = mrs("import", "--port", e.url, out, "--yes")
    assert p.returncode == 0 and "1 changes applied and saved" in p.stdout
    assert saved(folder)["sky_gain"] == 650


def test_offline_on_a_board_folder(tmp_path):
    block = UserBlock(tmp_path / "userblock.bin")
    Params().save(block)
    p = mrs("set", "--board-dir", tmp_path, "soft_ma", "120")
    assert p.returncode == 0 and "saved in" in p.stdout and saved(tmp_path)["soft_ma"] == 120
    listed = mrs("list", "--board-dir", tmp_path).stdout.splitlines()
    assert any(line.split()[1:3] == ["soft_ma", "120"] and "(changed)" in line for line in listed)
    # what each is, from the host's table (the wire's PARAM_DESC has no text)
    assert [line for line in listed if line.split()[1:2] == ["est_blend"]][0].endswith(
        "estimator: crossover shift, fs/(2pi 2^b)")


def test_bad_input_is_one_line(board, tmp_path):
    e, folder = board
    (tmp_path / "broken.toml").write_text("sky_gain = = 3\n")
    (tmp_path / "unknown.toml").write_text("warp_drive = 3\n")
    agent = Emulator(tmp_path / "agent", "--mode", "agent")
    try:
        cases = [
            (["set", "--port", e.url, "nosuch", "1"], "unknown parameter 'nosuch'"),
            (["set", "--port", e.url, "sky_gain", "20001"], "sky_gain 20001: out of range 0 .. 20000"),
            (["set", "--port", e.url, "hybrid_alpha", "0.7005"], "finer than its step of 0.001"),
            (["set", "--port", e.url, "wb_k_x", "-41355"], "wb_k_x -41355: finer than its step of 10"),
            (["set", "--port", e.url, "strategy", "1.5"], "strategy 1.5: finer than its step of 1"),
            (["set", "--port", e.url, "strategy", "rocket"], "not a number (or one of: passive-soft"),
            (["set", "--port", e.url, "sky_gain"], "give NAME VALUE pairs"),
            (["set", "--port", e.url, "ground_gain", "650", "firm_ma", "5000"], "firm_ma 5000: out of range"),
            (["import", "--port", e.url, tmp_path / "broken.toml"], "not TOML"),
            (["import", "--port", e.url, tmp_path / "unknown.toml", "--yes"], "unknown parameter 'warp_drive'"),
            (["import", "--port", e.url, tmp_path / "none.toml"], "cannot read"),
            (["list", "--board-dir", tmp_path / "nowhere"], "no userblock.bin"),
            (["list", "--port", agent.url], "in agent mode, not app"),
            (["list", "--port", "/dev/nonexistent"], "no such port"),
        ]
        for args, message in cases:
            p = mrs(*args)
            assert p.returncode == 2 and message in p.stderr and p.stderr.count("\n") == 1, (args, p.stderr)
        assert mrs("get", "--port", e.url, "ground_gain").stdout == "ground_gain = 1500 uA/mm/s\n"  # none set
    finally:
        agent.stop()


def test_a_script_sets_and_saves_without_argparse(board, tmp_path):
    """``opened`` is what the command runs on, over the link and on a board folder."""
    from tools.field import param, parameters
    e, folder = board
    with param.opened(e.url) as p:
        p.set(parameters.find(p.rows(), "medium_ma"), 777)
        p.save()
    assert saved(folder)["medium_ma"] == 777
    Params().save(UserBlock(tmp_path / "userblock.bin"))
    with param.opened(board_dir=tmp_path) as p:
        p.set(parameters.find(p.rows(), "medium_ma"), 333)
        assert saved(tmp_path)["medium_ma"] == 400       # set, not saved yet: as on a board
        p.save()
    assert saved(tmp_path)["medium_ma"] == 333
