"""Travel in the logs: a rev-2 board's ride log carries the shock's stroke, and ``mrs logs
report`` reads from it what a telemetry system shows (sag, histograms, bottom-outs),
against the plant's own stroke over the same ride."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from emulator.plant import layout as L
from emulator.plant.params import load_bike
from firmware.app import main as firmware
import hal
from tools.bench import recording, scenarios
from tools.logs import ride_travel
from tools.logs.ridefile import RideFile

ROOT = Path(__file__).resolve().parents[2]


def mrs(*args):
    p = subprocess.run([sys.executable, "-m", "tools.cli", *map(str, args)], cwd=ROOT,
                       capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert "Traceback" not in p.stderr, p.stderr
    return p


def logged_ride(folder, revision, seconds=6.0):
    """A board folder whose ride 1 is iso-d-5 logged at 200 Hz, and the plant's stroke
    (mm) at each tick."""
    sc = scenarios.SCENARIOS["iso-d-5"]
    board = recording.board_for(folder, sc, 1, recording.user_block(1, "skyhook-cont", revision=revision),
                                revision=revision)
    board.boot(firmware)
    stroke = []
    while len(stroke) < seconds * 1000:
        board.frame()
        stroke.append(board.plant.obs[0, L.O_STROKE] * 1000)
    board.main_loop.__self__.logger.stop()
    board.run(0.1)
    board.close()
    return np.array(stroke)


@pytest.fixture(scope="module")
def rev2(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rev2")
    stroke = logged_ride(folder, 2)
    out = tmp_path_factory.mktemp("rides")
    p = mrs("logs", "download", "--board-dir", folder, "1", "--out", out)
    assert p.returncode == 0, p.stderr
    return out / "ride-0001.bin", stroke, out


def test_the_report_reads_the_plants_travel(rev2):
    ride, stroke, out = rev2
    png = out / "travel.png"
    p = mrs("logs", "report", ride, "--json", "--plot", png)
    assert p.returncode == 0, p.stderr
    t = json.loads(p.stdout)["travel"]
    b = load_bike("g-zero")
    full = b["rear.shock_stroke_m"] * 1000
    # the log's records are every 5th tick from the ride's start, read through the
    # potentiometer (±0.15 mm linearity): the sag and the deepest point agree to that
    riding = stroke[::5]
    assert abs(t["sag_mm"] - np.median(riding)) < 0.3
    assert abs(t["max_mm"] - riding.max()) < 0.5
    assert t["shock_stroke_mm"] == pytest.approx(full)
    assert sum(t["travel_hist"]) == pytest.approx(1.0)
    want_hist, _ = np.histogram(np.clip(riding / full * 100, 0, 100), bins=np.linspace(0, 100, 11))
    assert np.abs(np.array(t["travel_hist"]) - want_hist / len(riding)).max() < 0.03
    # the shaft's speed: the plant's stroke over the records' 5 ms, compression rising
    rate = np.gradient(riding) * 200
    for side, moving in (("compression", rate > 0), ("rebound", rate < 0)):
        d = t["velocity"][side]
        assert d["share"] == pytest.approx(moving.mean(), abs=0.03)
        assert d["p95_mm_s"] == pytest.approx(np.percentile(np.abs(rate[moving]), 95), rel=0.05)
    assert t["bottom_outs"] == 0 and json.loads(p.stdout)["board"] == "rev2"
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = mrs("logs", "report", ride).stdout
    assert "sag" in text and "compression" in text and "bottom-outs 0" in text
    p = mrs("logs", "report", ride, "--plot", out / "no-such-folder" / "t.png")
    assert p.returncode == 2 and "cannot write" in p.stderr and p.stderr.count("\n") == 1


def test_bottom_outs_are_entries_into_the_bump_stop_through_the_leverage():
    """A made-up ride at 200 Hz that starts in the stop and enters it once more."""
    b = load_bike("g-zero")
    full = b["rear.shock_stroke_m"] * 1000
    stop = full - b["stops.engage_m"] * 1000 / (b["rear.wheel_travel_m"] / b["rear.shock_stroke_m"])
    stroke_mm = np.concatenate([np.full(3, stop + 0.5), np.full(50, 20.0), np.full(7, stop + 1.0),
                                np.full(40, 20.0)])
    code = np.round((stroke_mm * 1000 + hal.POT_TOPOUT_UM) * 65536 / hal.POT_TRAVEL_UM - 32768)
    codes = np.zeros((len(code), 8), dtype=np.int16)
    codes[:, hal.CH_STROKE] = code
    rf = RideFile(ride=1, start_tick=0, period_ns=1_000_000, rate_hz=200, version=(0, 0, 0),
                  ticks=np.arange(len(code)) * 5, codes=codes, zero=np.zeros_like(codes),
                  ma=np.zeros(len(code)), dac=np.zeros(len(code)), strategy=np.zeros(len(code)),
                  faults=np.zeros(len(code)), pages=1, last=True, revision=2)
    t = ride_travel.travel(rf, "g-zero")
    assert t["bottom_outs"] == 2 and t["bottom_out_s"] == pytest.approx(10 / 200)
    assert t["max_mm"] == pytest.approx(stop + 1.0, abs=0.002)


def test_a_rev1_log_has_no_travel_to_plot(tmp_path):
    (tmp_path / "b").mkdir()
    logged_ride(tmp_path / "b", 1, seconds=2.5)
    assert mrs("logs", "download", "--board-dir", tmp_path / "b", "1", "--out", tmp_path).returncode == 0
    p = mrs("logs", "report", tmp_path / "ride-0001.bin", "--json")
    assert p.returncode == 0 and "travel" not in json.loads(p.stdout)
    p = mrs("logs", "report", tmp_path / "ride-0001.bin", "--plot", tmp_path / "t.png")
    assert p.returncode == 2 and "rev-1 board" in p.stderr and p.stderr.count("\n") == 1
    assert not (tmp_path / "t.png").exists()


def test_the_plot_of_a_rev2_ride_draws_the_stroke_in_mm_not_as_a_g(rev2, monkeypatch, tmp_path):
    from tools import figures
    from tools.logs import ride_plot, ridefile
    drawn = []
    save = figures.save
    monkeypatch.setattr(figures, "save", lambda fig, path, *a, **k: (drawn.append(fig.axes), save(fig, path, *a, **k))[1])
    rf = ridefile.load(rev2[0])
    ride_plot.write(rf, tmp_path / "r.png")
    axes = drawn[0]
    longitudinal = [line.get_label() for line in axes[2].lines]
    assert "stroke" not in longitudinal and len(longitudinal) == 3
    assert all(np.isfinite(line.get_ydata()).all() for a in axes for line in a.lines)
    stroke = axes[3].lines[0].get_ydata()
    assert axes[3].get_ylabel() == "shock stroke (mm)" and np.array_equal(stroke, rf.stroke_mm)
    assert abs(np.median(stroke) - np.median(rev2[1][::5])) < 0.3       # the plant's, in mm
    assert (tmp_path / "r.png").stat().st_size > 20_000


def test_the_csv_export_keeps_the_stroke_to_the_micrometre(rev2, tmp_path):
    from tools.logs import ridefile
    ride, stroke, _ = rev2
    p = mrs("logs", "export", ride, "--format", "csv", "--out", tmp_path / "r.csv")
    assert p.returncode == 0, p.stderr
    table = np.genfromtxt(tmp_path / "r.csv", delimiter=",", names=True)
    rf = ridefile.load(ride)
    assert np.abs(table["stroke_mm"] - rf.stroke_mm).max() < 1e-6
    assert len(np.unique(table["stroke_mm"])) > 100                 # not whole mm
    assert np.array_equal(table["stroke_code"], rf.codes[:, hal.CH_STROKE])
    assert "front_x_g" not in table.dtype.names and "front_x_code" not in table.dtype.names
