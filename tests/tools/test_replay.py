"""mrs logs replay: the road rebuilt from an emulated ride against the scenario's own road,
the speed read off the wheels' lag, the road file the bench rides, the ride ridden
again, and the rides it refuses."""
import dataclasses
import json
import types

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
    # replay the road's own error moves it (docs/replay.md: 7.6 % on this road, skyhook, 30 s)
    assert check["stroke_rms_mm"] > 0.3
    assert check["difference_share"] < 0.15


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
    slow = _ride(tmp_path / "slow", revision=1, log_hz=200, seconds=8.0)
    code, _, err = _mrs(capsys, "logs", "replay", slow)
    assert code == 2 and "log_hz 1000" in err and "--speed" in err
    code, text, _ = _mrs(capsys, "logs", "replay", slow, "--speed", 5, "--json")
    assert code == 0 and json.loads(text)["wheels"] == "front"


def test_at_200_hz_the_rear_wheel_is_read_by_the_stroke(tmp_path, capsys):
    slow = _ride(tmp_path / "slow", log_hz=200, seconds=10.0)
    code, text, _ = _mrs(capsys, "logs", "replay", slow, "--json")
    result = json.loads(text)
    assert code == 0 and result["wheels"] == "both" and abs(result["speed_ms"] / 5.0 - 1) < 0.05
    assert any("shock's stroke" in n for n in result["notes"])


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
    empty = tmp_path / "ride.bin"
    empty.write_bytes(b"")
    code, _, err = _mrs(capsys, "logs", "replay", empty)
    assert code == 2 and len(err.strip().splitlines()) == 1


def test_the_replay_never_writes_over_its_ride(ride_file, capsys, tmp_path):
    before = ride_file.read_bytes()
    code, _, err = _mrs(capsys, "logs", "replay", ride_file, "--out", ride_file)
    assert code == 2 and "that is the ride being replayed" in err and ride_file.read_bytes() == before
    code, _, err = _mrs(capsys, "logs", "advise", ride_file, "--review", ride_file)
    assert code == 2 and "--review" in err and ride_file.read_bytes() == before
    code, _, err = _mrs(capsys, "logs", "advise", ride_file, "--review", tmp_path / "no" / "page.html")
    assert code == 2 and "no folder" in err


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
    assert mine["strategy"] == "skyhook"
    assert any(s["label"] == "tuned" and s["strategy"] == "skyhook" for s in settings)
    strategies = [s["strategy"] for s in settings if s["label"] != "tuned"]
    assert sorted(strategies) == sorted(suite.pick_strategies(None))        # each once, yours as skyhook's
    allowed = [s["wk_rms_saddle_ms2"] for s in settings if s["bottom_outs"] <= mine["bottom_outs"]]
    assert allowed == sorted(allowed) and allowed == [s["wk_rms_saddle_ms2"] for s in settings][:len(allowed)]
    best = settings[0]
    assert (f"{best['strategy']} with" in result["advice"] and f"({best['label']})" in result["advice"]) if \
        best["label"] != "yours" else "your setting is the best" in result["advice"]
    # the advice's ride is the bench's: passive-soft on the road file, ridden by mrs bench
    road_file = tmp_path / "road.csv"
    assert _mrs(capsys, "logs", "replay", ride_file, "--out", road_file)[0] == 0
    code, text, _ = _mrs(capsys, "bench", "--road", road_file, "--strategy", "passive-soft", "--board", "rev2",
                         "--json")
    bench = json.loads(text)["results"][0]["metrics"]["wk_rms_saddle_ms2"]
    soft = next(s for s in settings if s["strategy"] == "passive-soft")["wk_rms_saddle_ms2"]
    assert soft == pytest.approx(bench, rel=1e-6)


@settings(max_examples=40, deadline=None)
@given(peak=st.floats(17.0, 24.0), width=st.integers(12, 30), at=st.integers(40, 150))
def test_a_clipped_hit_gets_most_of_its_area_back(peak, width, at):
    """A hit of ``peak`` g (a half sine over ``width`` records, 12 ms or more at 1 kHz)
    read by a part that saturates at 16 g: the plateau is restored, never below the rail,
    and the velocity the integrals would lose (the area beyond the rail) mostly comes
    back. (A hit clipped over most of its length cannot be: its sides are not seen.)"""
    n = 200
    k = np.arange(n)
    hit = np.where((k >= at) & (k < at + width), peak * np.sin(np.pi * (k - at) / width), 0.0) + 1.0
    read = np.minimum(hit, 16.0)
    lost = hit.sum() - read.sum()
    restored = road.declipped(read, 16.0)
    assert np.all(restored >= read)
    if (read >= 16.0).sum() >= 2:
        assert abs(hit.sum() - restored.sum()) < 0.5 * lost
    else:
        assert np.array_equal(restored, read)
    quiet = 1.0 + 0.01 * np.sin(k)
    assert np.array_equal(road.declipped(quiet, 16.0), quiet)          # no plateau near a rail


def test_the_optimisation_searches_around_the_riders_values():
    from tools.replay.advise import _axes
    axes, bounds = _axes("clipped-optimal", (("co_v_saddle", 1000), ("co_v_rel", -400), ("co_a_saddle", 0)))
    got = {a.name: b for a, b in zip(axes, bounds)}
    assert got["co_v_saddle"] == (500, 2000) and got["co_v_rel"] == (-800, -200)
    assert got["co_a_saddle"] == (-600, 600)                  # at 0: a tenth of its -3000..3000 either side
    assert got["co_a_rear"] == (-76, -19)                     # not in the log: from its default, -38
    axes, bounds = _axes("passive-soft", ())                  # soft_ma's default is 0: 0..200 mA
    assert [(a.name, b) for a, b in zip(axes, bounds)] == [("soft_ma", (0, 200))]
    axes, bounds = _axes("whole-bike", ())                    # its seven knobs from their defaults
    got = {a.name: b for a, b in zip(axes, bounds)}
    assert len(got) == 7 and got["wb_k_x"] == (-8270, -2068) and got["wb_dead_ma"] == (61, 244)


def test_a_long_ride_is_advised_on_windows_spread_over_it():
    from tools.replay import advise
    long = types.SimpleNamespace(duration_s=3600.0, speed_ms=5.0, x=np.array([-1.07, 18000.0]))
    spans = advise.windows(long)
    assert len(spans) == advise.WINDOWS and all(s == advise.WINDOW_S for _, s in spans)
    assert spans[0][0] == 0.0 and spans[-1][0] == pytest.approx(5.0 * (3600 - advise.WINDOW_S))
    short = types.SimpleNamespace(duration_s=60.0, speed_ms=5.0, x=np.array([-1.07, 299.9]))
    assert advise.windows(short) == [(0.0, pytest.approx(299.9 / 5.0))]


def test_a_setup_this_mrs_cannot_ride_is_one_line(ride_file):
    from tools.errors import UserError
    from tools.logs import ridefile
    from tools.replay import advise
    rf = ridefile.load(ride_file)
    for setup, words in ((None, "no setup page"), ({**rf.setup, "param 99": 1}, "param 99"),
                         ({**rf.setup, "sky_gain": 30000}, "outside")):
        with pytest.raises(UserError, match=words):
            advise.yours(dataclasses.replace(rf, setup=setup))
    mine = advise.yours(rf)                     # skyhook, log_hz 1000 (the bench's own: skipped)
    assert (mine.strategy, mine.values) == ("skyhook", ())
