"""``mrs bench``: scenarios, JSON shape, identical results whatever --jobs, the report,
--profile, and one-line errors for bad input."""
import json

import numpy as np
import pytest

from tools.bench import report, scenarios
from tools.bench.recording import Result
from tools.cli import main

SHORT = ["--scenario", "bump-50", "--strategy", "passive-soft", "skyhook", "--duration", "1.2"]


def bench_json(capsys, *extra):
    assert main(["bench", *SHORT, "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_shape(capsys):
    doc = bench_json(capsys)
    assert list(doc) == ["results"] and len(doc["results"]) == 2
    for r in doc["results"]:
        assert list(r) == ["scenario", "strategy", "metrics"]
        assert list(r["metrics"]) == ["wk_rms_saddle_ms2", "vdv_saddle", "peak_saddle_ms2",
                                      "rear_travel_max_m", "bottom_outs", "contact_loss_s",
                                      "tyre_load_rms_n", "bob_energy_j", "coil_energy_j"]
    assert [r["strategy"] for r in doc["results"]] == ["passive-soft", "skyhook"]
    assert doc["results"][0]["metrics"]["wk_rms_saddle_ms2"] > 0


def test_a_parameter_file_rides_as_its_values_given_one_by_one(tmp_path, capsys):
    """``--params`` (a file as mrs param export and mrs design write it: its strategy
    aside) gives the rides what the same ``--param`` values give; ``--param`` is over it."""
    designed = tmp_path / "designed.toml"
    designed.write_text('strategy = "groundhook"  # the bench rides --strategy\nsoft_ma = 150\nsky_gain = 900\n')
    by_file = bench_json(capsys, "--params", str(designed))
    assert by_file == bench_json(capsys, "--param", "soft_ma=150", "--param", "sky_gain=900")
    assert by_file != bench_json(capsys)
    assert [r["strategy"] for r in by_file["results"]] == ["passive-soft", "skyhook"]
    assert bench_json(capsys, "--params", str(designed), "--param", "soft_ma=300") == \
        bench_json(capsys, "--param", "soft_ma=300", "--param", "sky_gain=900")
    (tmp_path / "bad.toml").write_text("soft_ma = [\n")
    assert main(["bench", *SHORT, "--params", str(tmp_path / "bad.toml")]) == 2
    assert "bad.toml: not TOML" in capsys.readouterr().err


def test_results_are_identical_whatever_the_jobs(capsys):
    assert bench_json(capsys, "--jobs", "1") == bench_json(capsys, "--jobs", "2")


def test_report_with_plots(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["bench", *SHORT, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "bump-50" in text and "best semi-active skyhook vs best passive passive-soft" in text
    md = (out / "report.md").read_text()
    assert "| passive-soft |" in md and "![bump-50](bump-50.png)" in md
    assert (out / "bump-50.png").read_bytes()[:4] == b"\x89PNG"
    first_image = md[md.index("!["):].split(")")[0]
    assert first_image.endswith("(overview.png") and md.index("overview.png") < md.index("## bump-50")
    assert (out / "overview.png").read_bytes()[:4] == b"\x89PNG"
    # the scenario's rides on the review page, a strategy a ride, both drawn when it opens
    assert "[review-bump-50.html](review-bump-50.html)" in md
    page = (out / "review-bump-50.html").read_text()
    data = json.loads(page.split('<script id="review-data" type="application/json">')[1].split("</script>")[0])
    assert [r["label"] for r in data["rides"]] == ["passive-soft", "skyhook"] and data["selected"] == [0, 1]
    assert [p["name"] for p in data["series"]] == ["saddle acceleration", "rear wheel travel",
                                                   "shock compression rate", "damper force"]
    assert all([t["ride"] for t in p["traces"]] == [0, 1] for p in data["series"] + data["histograms"])


def made_up(scenario, strategy, wk, bottoms=0):
    return Result(scenario, strategy, {"wk_rms_saddle_ms2": wk, "bottom_outs": bottoms},
                  None, None, None, None, None)


def test_the_overview_is_each_pair_against_its_scenarios_best_passive_setting():
    results = [made_up("a", "skyhook", 1.5, bottoms=3), made_up("a", "passive-firm", 4.0),
               made_up("a", "passive-soft", 2.0), made_up("a", "onoff", 1.8),
               made_up("b", "passive-firm", 1.0), made_up("b", "skyhook", 1.1), made_up("b", "onoff", 0.9)]
    names, strategies, change, bottoms = report.changes(results)
    assert names == ["a", "b"] and strategies == ["skyhook", "passive-firm", "passive-soft", "onoff"]
    assert change[0].tolist() == pytest.approx([-0.25, 1.0, 0.0, -0.1])
    assert np.isnan(change[1, 2]) and change[1, [0, 1, 3]].tolist() == pytest.approx([0.1, 0.0, -0.1])
    assert bottoms.tolist() == [[3, 0, 0, 0], [0, 0, 0, 0]]
    assert report.changes([made_up("a", "skyhook", 1.0)]) is None     # nothing to compare with
    strong = report.emphasis([r for r in results if r.scenario == "a"])
    assert strong == {"skyhook": True, "passive-firm": False, "passive-soft": True, "onoff": False}
    strong = report.emphasis([r for r in results if r.scenario == "b"])
    assert strong == {"passive-firm": True, "skyhook": False, "onoff": True}


def test_every_scenario_builds_a_ride():
    assert len(scenarios.SCENARIOS) >= 14
    for s in scenarios.SCENARIOS.values():
        ride = s.ride()
        assert ride.inputs([0.0, 1.0], 1.07).shape == (2, 7)


def test_the_drop_throws_the_wheels_in_the_air(capsys):
    assert main(["bench", "--scenario", "drop-150", "--strategy", "passive-medium", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["results"][0]["metrics"]
    assert m["contact_loss_s"] > 0.05


def test_road_file(tmp_path, capsys):
    road = tmp_path / "trail.csv"
    road.write_text("x_m,z_m\n0,0\n3,0\n3.2,0.04\n3.4,0\n10,0\n")
    assert main(["bench", "--road", str(road), "--speed", "4", "--strategy", "passive-soft",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)["results"][0]
    assert r["scenario"] == "trail" and r["metrics"]["peak_saddle_ms2"] > 1.0


@pytest.mark.parametrize("content,message", [
    ("x,z\n0,0\n1,0\n", ":1: the header must be x_m,z_m"),
    ("x_m,z_m\n0,0\n1,zero\n", ":3: not a number: 1,zero"),
    ("x_m,z_m\n0,0\n2,0\n1,0\n", ":4: x_m must increase"),
    ("x_m,z_m\n0,0\n1,0,3\n", ":3: expected 2 values"),
])
def test_malformed_road_files_name_the_line(tmp_path, capsys, content, message):
    road = tmp_path / "bad.csv"
    road.write_text(content)
    assert main(["bench", "--road", str(road), "--speed", "4"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("args,message", [
    (["--scenario", "moon"], "unknown scenario 'moon'; valid: iso-b-3"),
    (["--strategy", "magic"], "unknown strategy 'magic'; valid: passive-soft"),
    (["--jobs", "0"], "--jobs 0 is out of range"),
    (["--duration", "0.1"], "--duration 0.1 s is out of range"),
    (["--speed", "3"], "--speed goes with --road"),
    (["--road", "/no/such.csv", "--speed", "3"], "cannot read"),
    (["--param", "soft_ma=100", "--param", "soft_ma=200"], "--param soft_ma=200: soft_ma is given twice"),
    (["--param", "soft_ma"], "--param 'soft_ma': give NAME=VALUE (physical units, as mrs param)"),
    (["--param", "soft_ma=100:200:50"], "the bench takes one value (mrs sweep rides ranges and lists)"),
    (["--param", "soft_ma=5000"], "soft_ma 5000: out of range 0 .. 2000 mA"),
    (["--params", "/no/such.toml"], "/no/such.toml: cannot read"),
])
def test_bad_input(capsys, args, message):
    assert main(["bench", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_rides_wall_time_is_its_frames_alone(monkeypatch):
    """The real-time factor's denominator: the frame loop, not building the board or
    booting it (a clock that steps a second a reading: the loop is one step)."""
    from types import SimpleNamespace

    from tools.bench import recording, scenarios
    clock = iter(range(1000))
    monkeypatch.setattr(recording, "time", SimpleNamespace(perf_counter=lambda: float(next(clock))))
    block = recording.user_block(1, "passive-soft")
    readings = next(clock)
    rec = recording.ride(scenarios.SCENARIOS["iso-c-5"], "passive-soft", 1, 0.01, block)
    assert rec.riding_s == 1.0 and next(clock) == readings + 3 and rec.frames == rec.ticks


def test_profile_json(capsys):
    assert main(["bench", "--profile", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert all(0 < f < float("inf") for f in doc["realtime_factor_rides"]) and doc["setup_ms"] >= 0
    assert len(doc["realtime_factor_rides"]) == 5
    assert doc["realtime_factor"] == sorted(doc["realtime_factor_rides"])[2]   # the median
    assert doc["log_hz"] == 200 and len(doc["realtime_factor_no_log_rides"]) == 5
    assert doc["realtime_factor_no_log"] == sorted(doc["realtime_factor_no_log_rides"])[2]
    assert set(doc["breakdown_share"]) == {"plant", "board", "firmware"}
    assert all(v > 0 for v in doc["breakdown_ms_per_simulated_s"].values())
    # the shares sum to 1 by construction; what could be wrong is the ride behind them:
    # every tick scanned through the wrapped driver, logging at log_hz, TELEMETRY at its
    # rate, nothing dropped
    did, seconds = doc["instrumented_ride"], doc["simulated_s"]
    assert did["ticks"] == round(seconds / 1.000434e-3) and did["adc_scans"] == did["ticks"]
    assert did["plant_periods"] >= did["ticks"]
    assert abs(did["log_records"] - doc["log_hz"] * seconds) <= 2 and did["log_dropped"] == 0
    assert did["telemetry_events"] == doc["telemetry_hz"] * seconds and did["telemetry_dropped"] == 0
    # and the timed rides were the two they are said to be: streaming, logging or not
    for kind, logs in (("logging", True), ("no_log", False)):
        for r in doc["timed_rides"][kind]:
            assert r["telemetry_events"] == doc["telemetry_hz"] * seconds
            assert (r["log_pages"] > 10) == logs and (r["log_pages"] == 0) != logs


def test_a_parameter_file_given_as_a_bike_is_said_so(tmp_path, capsys):
    params = tmp_path / "params.toml"
    params.write_text("sky_gain = 800\nhybrid_alpha = 0.6\n")
    assert main(["bench", *SHORT, "--bike", str(params)]) == 2
    assert "a file of the firmware's parameters (mrs param export, mrs design), not a bike: give it " \
           "to --params" in capsys.readouterr().err
