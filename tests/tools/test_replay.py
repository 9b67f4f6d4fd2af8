"""mrs logs replay: the road rebuilt from an emulated ride against the scenario's own road,
the speed read off the wheels' lag, the road file the bench rides, the ride ridden
again, and the rides it refuses."""
import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import signal

import hal
from firmware.app import main as firmware
from tools import cli
from tools.bench import recording, scenarios, suite
from tools.logs import rides
from tools.replay import road
from tools.replay.road import Roads

SECONDS = 12.0


def _ride(folder, revision=2, log_hz=1000, seconds=SECONDS, fault_at=None):
    block = recording.user_block(1, "skyhook", revision=revision, log_hz=log_hz)
    (folder / "board").mkdir(parents=True)
    board = recording.board_for(folder / "board", scenarios.SCENARIOS["iso-c-5"], 1, block, revision=revision)
    board.boot(firmware)
    app = board.main_loop.__self__
    if fault_at is not None:
        board.run(fault_at)
        board.inject_fault(hal.CH_SADDLE_Z, "disconnected")
        board.run(seconds - fault_at)
    else:
        board.run(seconds)
    app.logger.stop()
    board.run(0.1)
    board.close()
    path = folder / "ride.bin"
    path.write_bytes(rides.DumpRides(folder / "board").data(1))
    return path


@pytest.fixture(scope="module")
def ride_file(tmp_path_factory):
    return _ride(tmp_path_factory.mktemp("replay"))


def _mrs(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _band(x, fs):
    return signal.sosfiltfilt(signal.butter(4, (0.5, 20), "bandpass", fs=fs, output="sos"), x)


def test_the_road_and_speed_match_the_scenario(ride_file, capsys, tmp_path):
    out = tmp_path / "road.csv"
    code, text, _ = _mrs(capsys, "logs", "replay", ride_file, "--out", out, "--json")
    assert code == 0
    result = json.loads(text)
    assert result["wheels"] == "both"
    assert abs(result["speed_ms"] / 5.0 - 1) < 0.01            # iso-c-5 is ridden at 5 m/s
    sc = scenarios.from_csv(out)
    assert sc.speed_ms == pytest.approx(result["speed_ms"], abs=1e-4) and sc.ride().start_m == 0.0
    # the file's road against iso-c-5's own, both seen through the replay's band
    x = np.array(sc.road["x"])
    fs = 1000.0
    grid = np.arange(0.0, x[-1], 5.0 / fs)
    mine = np.interp(grid, x, sc.road["z"])
    truth = scenarios.SCENARIOS["iso-c-5"].ride().road.height(grid)
    trim = int(2 * fs)
    a, b = _band(mine, fs)[trim:-trim], _band(truth, fs)[trim:-trim]
    assert np.std(a - b) / np.std(b) < 0.15
    f, pa = signal.welch(a, fs, nperseg=4096)
    _, pb = signal.welch(b, fs, nperseg=4096)
    for lo in (0.5, 1, 2, 4, 8, 16):
        m = (f >= lo) & (f < min(2 * lo, 20))
        assert abs(10 * np.log10(pa[m].sum() / pb[m].sum())) < 1.0, lo


def test_the_bench_rides_the_road_file_at_its_speed(ride_file, capsys, tmp_path):
    out = tmp_path / "road.csv"
    assert _mrs(capsys, "logs", "replay", ride_file, "--out", out)[0] == 0
    code, text, _ = _mrs(capsys, "bench", "--road", out, "--strategy", "passive-soft", "--board", "rev2",
                         "--duration", 3, "--json")
    assert code == 0
    assert json.loads(text)["results"][0]["scenario"] == "road"


def test_ridden_again_on_its_replay_the_stroke_follows_the_log(ride_file, capsys, tmp_path):
    code, text, _ = _mrs(capsys, "logs", "replay", ride_file, "--out", tmp_path / "r.csv", "--check", "--json")
    assert code == 0
    check = json.loads(text)["check"]
    # on the true road the same ride gives the logged stroke to the pot's noise (5 µm); on the
    # replay the road's own error moves it (docs/replay.md: 18-43 % on ISO C)
    assert check["stroke_rms_mm"] > 0.3
    assert check["difference_share"] < 0.5


@settings(max_examples=25, deadline=None)
@given(speed=st.floats(1.0, 15.0), seed=st.integers(0, 2 ** 16))
def test_speed_is_the_wheelbase_over_the_lag(speed, seed):
    fs, wheelbase = 1000.0, 1.07
    rng = np.random.default_rng(seed)
    t = np.arange(int(20 * fs)) / fs
    profile = np.cumsum(rng.normal(size=len(t) + 4000)) * 1e-4
    x = np.arange(len(profile)) * speed / fs - 2.0
    front = np.interp(speed * t, x, profile)
    rear = np.interp(speed * t - wheelbase, x, profile)
    got, peak = road.speed(Roads(t, front, rear, fs, 0.0, 0.0), wheelbase)
    assert abs(got / speed - 1) < 0.01 and peak > 0.9


def test_a_short_ride_a_fail_safe_ride_and_a_slow_log_are_refused(tmp_path, capsys):
    short = _ride(tmp_path / "short", seconds=3.0)
    code, _, err = _mrs(capsys, "logs", "replay", short)
    assert code == 2 and "a replay needs at least 5 s" in err and len(err.strip().splitlines()) == 1
    faulted = _ride(tmp_path / "fault", seconds=8.0, fault_at=1.0)
    code, _, err = _mrs(capsys, "logs", "replay", faulted)
    assert code == 2 and "fail-safe" in err and "saddle_z" in err
    slow = _ride(tmp_path / "slow", log_hz=200, seconds=8.0)
    code, _, err = _mrs(capsys, "logs", "replay", slow)
    assert code == 2 and "log_hz 1000" in err and "--speed" in err
    code, text, _ = _mrs(capsys, "logs", "replay", slow, "--speed", 5, "--json")
    assert code == 0 and json.loads(text)["wheels"] == "front"


def test_a_rev1_ride_replays_but_cannot_be_checked(tmp_path, capsys):
    rev1 = _ride(tmp_path / "rev1", revision=1, seconds=8.0)
    code, text, _ = _mrs(capsys, "logs", "replay", rev1, "--out", tmp_path / "r1.csv", "--json")
    assert code == 0 and any("revision 1" in n for n in json.loads(text)["notes"])
    code, _, err = _mrs(capsys, "logs", "replay", rev1, "--out", tmp_path / "r1.csv", "--check")
    assert code == 2 and "needs revision 2" in err


def test_road_file_mistakes_name_the_line(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("# speed_ms = fast\nx_m,z_m\n0,0\n1,0\n")
    code, _, err = _mrs(capsys, "bench", "--road", bad)
    assert code == 2 and "bad.csv:1: speed_ms is not a number" in err
    bad.write_text("x_m,z_m\n0,0\n1,0\n")
    code, _, err = _mrs(capsys, "bench", "--road", bad)
    assert code == 2 and "gives no speed_ms" in err
    ride = tmp_path / "ride.bin"
    ride.write_bytes(b"")
    code, _, err = _mrs(capsys, "logs", "replay", ride, "--out", ride)
    assert code == 2 and len(err.strip().splitlines()) == 1


def test_the_sweep_rides_a_road_file(ride_file, capsys, tmp_path):
    out = tmp_path / "road.csv"
    assert _mrs(capsys, "logs", "replay", ride_file, "--out", out)[0] == 0
    code, text, _ = _mrs(capsys, "sweep", "--road", out, "--param", "sky_gain=500,1500", "--strategy", "skyhook",
                         "--board", "rev2", "--duration", 3, "--out", tmp_path / "sw")
    assert code == 0 and "2 of 2 rides" in text
    assert any(p.name.startswith("road-skyhook") for p in (tmp_path / "sw").glob("*.png"))



def test_advise_ranks_every_strategy_and_yours_tuned(ride_file, capsys, tmp_path):
    code, text, _ = _mrs(capsys, "logs", "advise", ride_file, "--jobs", 1, "--generations", 1, "--json")
    assert code == 0
    result = json.loads(text)
    settings = result["settings"]
    mine = next(s for s in settings if s["label"] == "yours")
    assert mine["strategy"] == "skyhook" and mine["wk_change_pct"] == 0.0
    assert any(s["label"] == "tuned" and s["strategy"] == "skyhook" for s in settings)
    strategies = [s["strategy"] for s in settings if s["label"] != "tuned"]
    assert sorted(strategies) == sorted(suite.pick_strategies(None))        # each once, yours as skyhook's
    allowed = [s["wk_rms_saddle_ms2"] for s in settings if s["bottom_outs"] <= mine["bottom_outs"]]
    assert allowed == sorted(allowed) and allowed == [s["wk_rms_saddle_ms2"] for s in settings][:len(allowed)]
    assert settings[0]["strategy"] in result["advice"]
    # the advice's ride is the bench's: passive-soft on the road file, ridden by mrs bench
    road_file = tmp_path / "road.csv"
    assert _mrs(capsys, "logs", "replay", ride_file, "--out", road_file)[0] == 0
    code, text, _ = _mrs(capsys, "bench", "--road", road_file, "--strategy", "passive-soft", "--board", "rev2",
                         "--json")
    bench = json.loads(text)["results"][0]["metrics"]["wk_rms_saddle_ms2"]
    soft = next(s for s in settings if s["strategy"] == "passive-soft")["wk_rms_saddle_ms2"]
    assert soft == pytest.approx(bench, rel=1e-6)
