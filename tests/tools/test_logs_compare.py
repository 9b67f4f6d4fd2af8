"""``mrs logs compare`` and ``mrs logs review`` on the command line: the figures against
independent computations from the decoded records, the parameter diff exactly the
parameters that differ, and bad input — a truncated file, a file that is no ride, rides
of two board revisions, an --out that is a ride — one line each, the readable part
compared, nothing written over."""
import json

import numpy as np
import pytest
from scipy import signal

import hal
from emulator.plant.params import bike_damper, load_bike
from protocol import ridelog as R
from tools import bikes
from tools.bench import metrics
from tools.logs import ridefile

pytestmark = pytest.mark.timeout(300)


def compared(mrs_here, *files):
    code, out, err = mrs_here("logs", "compare", *files, "--json")
    assert code == 0, err
    return json.loads(out), err


def test_the_figures_are_the_records(two_rides, mrs_here):
    _, files, _ = two_rides
    result, err = compared(mrs_here, *files)
    assert err == ""
    ohm = bike_damper(load_bike(bikes.DEFAULT))["driver.coil_ohm"]
    bottomed = []
    for f, got in zip(files, result["rides"]):
        rf = ridefile.load(f)
        fs = rf.record_hz
        # the coil: I²R of the commanded current, summed by hand
        assert got["coil_energy_j"] == pytest.approx(sum((m / 1000) ** 2 for m in rf.ma.tolist()) * ohm / fs)
        assert got["coil_mean_ma"] == pytest.approx(float(np.mean(rf.ma)))
        # Wk RMS: the saddle resampled to 1 kHz, the bench's weighting (the report resamples
        # by the ratio of the actual tick to 1 kHz, 0.04 % off 5: the difference it makes)
        a = (rf.g[:, hal.CH_SADDLE_Z] - 1.0) * 9.80665
        fine = signal.resample_poly(a, 5, 1)
        assert got["wk_rms_saddle_ms2"] == pytest.approx(metrics.saddle(fine, fs * 5)["wk_rms_saddle_ms2"],
                                                         rel=1e-3)
        assert got["wk_rms_saddle_ms2"] == json.loads(mrs_here("logs", "report", f, "--json")[1])["wk_rms_saddle_ms2"]
        # travel bands: shares of the records, summing to one; sag the median stroke
        t = got["travel"]
        b = load_bike(bikes.DEFAULT)          # the bump stop from the bike file, through the leverage
        full = b["rear.shock_stroke_m"] * 1000
        stop = full - b["stops.engage_m"] * 1000 * b["rear.shock_stroke_m"] / b["rear.wheel_travel_m"]
        pct = rf.stroke_mm / full * 100
        assert t["bands"]["0-25%"] == pytest.approx(np.mean(pct < 25))          # at full extension too
        for lo, hi in ((25, 50), (50, 75), (75, 90)):
            assert t["bands"][f"{lo}-{hi}%"] == pytest.approx(np.mean((pct >= lo) & (pct < hi)))
        assert sum(t["bands"].values()) == pytest.approx(1.0)
        assert t["sag_mm"] == pytest.approx(np.median(rf.stroke_mm))
        assert t["max_pct"] == pytest.approx(rf.stroke_mm.max() / full * 100)
        entries = int(np.sum((rf.stroke_mm[1:] > stop) & (rf.stroke_mm[:-1] <= stop)) + (rf.stroke_mm[0] > stop))
        assert t["bottom_outs"] == entries
        bottomed.append(entries)
        assert t["bottom_out_s"] == pytest.approx(np.sum(rf.stroke_mm > stop) / fs)
        v = np.gradient(rf.stroke_mm) * fs
        assert t["velocity"]["compression"]["p95_mm_s"] == pytest.approx(np.percentile(v[v > 0], 95))
        assert got["strategy"] == "skyhook-cont" and got["board"] == "rev2"
    assert max(bottomed) >= 1                                        # root-garden bottoms out
    # the diff: sky_gain alone, 500 against 900, and ride 2's change at 5 s
    assert list(result["parameters"]) == ["sky_gain"]
    d = result["parameters"]["sky_gain"]
    assert d["start"] == [500, 900] and d["changes"][0] == []
    assert d["changes"][1][0][1] == 1200 and d["changes"][1][0][0] == pytest.approx(5.0, abs=0.01)


def test_the_table_reads_as_the_json(two_rides, mrs_here):
    _, files, _ = two_rides
    code, out, err = mrs_here("logs", "compare", *files)
    assert code == 0, err
    rows = {line.strip().split("  ")[0]: line.split() for line in out.splitlines()}
    result, _ = compared(mrs_here, *files)
    assert rows["Wk RMS m/s²"][-2:] == [f"{r['wk_rms_saddle_ms2']:.3f}" for r in result["rides"]]
    t, _ = result["parameters"]["sky_gain"]["changes"][1][0]
    assert rows["sky_gain"][1:] == ["500", "uA/mm/s", "900", "uA/mm/s", "→", "1200", "uA/mm/s", "at", f"{t:g}", "s"]


def test_a_truncated_ride_is_compared_on_its_whole_pages(two_rides, tmp_path, mrs_here):
    _, files, _ = two_rides
    cut = tmp_path / "cut.bin"
    data = files[1].read_bytes()
    cut.write_bytes(data[:len(data) - 500])
    result, err = compared(mrs_here, files[0], cut)
    assert "the file is truncated: its last 556 bytes are not a whole page, read up to them" in err
    kept = len(data) - 500
    pages = ridefile.decode(data[:kept // R.PAGE_SIZE * R.PAGE_SIZE])       # its whole pages
    assert result["rides"][1]["duration_s"] == pages.duration_s < ridefile.load(files[1]).duration_s
    assert len(result["rides"]) == 2


def test_a_ride_too_short_to_score_is_left_out(two_rides, tmp_path, mrs_here):
    _, files, _ = two_rides
    stub = tmp_path / "stub.bin"
    stub.write_bytes(files[1].read_bytes()[:2 * R.PAGE_SIZE])        # its setup and first records
    result, err = compared(mrs_here, files[0], stub)
    assert [r["ride"] for r in result["rides"]] == [1]
    assert "too short to score" in err and "(left out)" in err and err.count("\n") == 1
    code, out, err = mrs_here("logs", "review", stub, "--out", tmp_path / "r.html")
    assert code == 2 and err.endswith("none of the rides is long enough to score\n")
    assert not (tmp_path / "r.html").exists()


def test_a_file_that_is_no_ride_is_left_out_and_none_is_one_line(two_rides, tmp_path, mrs_here):
    _, files, _ = two_rides
    junk = tmp_path / "junk.bin"
    junk.write_bytes(bytes(range(256)) * 9)
    result, err = compared(mrs_here, files[0], junk)
    assert len(result["rides"]) == 1 and "no valid ride log page" in err and "(left out)" in err
    code, out, err = mrs_here("logs", "compare", junk, tmp_path / "missing.bin")
    assert code == 2 and err.strip().endswith("none of the ride files reads")
    assert err.count("\n") == 3        # a line for each file, one for the verdict


def test_rides_of_two_revisions_say_so(two_rides, tmp_path, mrs_here):
    """A ride of a rev-1 board (no stroke sensor) beside a rev-2 one: compared, the travel
    on rev 2 only, and a line."""
    from firmware.app import main as firmware
    from tools.bench import recording, scenarios
    from tools.logs import rides
    _, files, _ = two_rides
    (tmp_path / "board").mkdir()
    board = recording.board_for(tmp_path / "board", scenarios.SCENARIOS["root-garden"], 1,
                                recording.user_block(1, "skyhook-cont"))
    board.boot(firmware)
    board.run(3.0)
    board.main_loop.__self__.logger.stop()
    board.run(0.1)
    board.close()
    rev1 = tmp_path / "rev1.bin"
    rev1.write_bytes(rides.DumpRides(tmp_path / "board").data(1))
    result, _ = compared(mrs_here, rev1, files[1])
    assert [r["board"] for r in result["rides"]] == ["rev1", "rev2"]
    assert result["rides"][0]["travel"] is None and result["rides"][1]["travel"] is not None
    assert any("different board revisions" in n for n in result["notes"])
    code, out, err = mrs_here("logs", "compare", rev1, files[1])
    assert code == 0 and "note: rides of different board revisions" in out
    rows = {line.strip().split("  ")[0]: line.split() for line in out.splitlines()}
    assert rows["bottom-outs"][-2] == "-"                    # rev 1: not measured


def test_review_refuses_to_write_over_a_ride_and_writes_whole(two_rides, tmp_path, mrs_here):
    _, files, _ = two_rides
    before = files[0].read_bytes()
    code, out, err = mrs_here("logs", "review", *files, "--out", files[0])
    assert code == 2 and "that is one of the rides read" in err and err.count("\n") == 1
    assert files[0].read_bytes() == before
    page = tmp_path / "review.html"
    code, out, err = mrs_here("logs", "review", *files, "--out", page)
    assert code == 0, err
    assert page.stat().st_size <= 10e6 and not list(tmp_path.glob("*.part"))
    code, out, err = mrs_here("logs", "review", *files, "--out", tmp_path / "nowhere" / "r.html")
    assert code == 2 and "cannot write" in err and err.count("\n") == 1


def test_review_reviews_what_reads(two_rides, tmp_path, mrs_here):
    """A truncated ride, a later format's page, a file that is no ride: each a line, the
    readable rides on the page."""
    _, files, _ = two_rides
    data = files[1].read_bytes()
    later = bytearray(data[R.PAGE_SIZE:2 * R.PAGE_SIZE])
    later[:4] = b"MRL2"
    odd = tmp_path / "odd.bin"
    odd.write_bytes(data[:R.PAGE_SIZE] + bytes(later) + data[2 * R.PAGE_SIZE:len(data) - 100])
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\0" * 5000)
    page = tmp_path / "r.html"
    code, out, err = mrs_here("logs", "review", files[0], odd, junk, "--out", page)
    assert code == 0, err
    assert "2 ride(s)" in out
    lines = err.splitlines()
    assert any("odd.bin: page 1: log format 2, newer than this mrs reads (1): update mrs" in w for w in lines)
    assert any("odd.bin: the file is truncated: its last 956 bytes" in w for w in lines)
    assert any("junk.bin" in w and "(left out)" in w for w in lines)
    text = page.read_text()
    rides = json.loads(text.split('<script id="review-data" type="application/json">')[1].split("</script>")[0])["rides"]
    assert [r["label"] for r in rides] == ["ride 1 (ride-0001.bin)", "ride 2 (odd.bin)"]


def test_no_command_writes_over_a_ride_or_a_file_it_did_not_make(two_rides, tmp_path, mrs_here):
    """export onto its own ride (or its CSV sidecar onto it), review onto a file that is not
    a review page: refused in one line, the file as it was; a plot to a suffix matplotlib
    does not write: one line; an npz goes exactly where --out says."""
    import shutil
    _, files, _ = two_rides
    ride = tmp_path / "ride.bin"
    shutil.copy(files[0], ride)
    before = ride.read_bytes()
    for fmt in ("csv", "parquet", "npz"):
        code, out, err = mrs_here("logs", "export", ride, "--format", fmt, "--out", ride)
        assert code == 2 and "would write over the ride" in err and err.count("\n") == 1, err
    sidecar_clash = tmp_path / "ride.setup.bin"
    shutil.copy(files[0], sidecar_clash)
    code, _, err = mrs_here("logs", "export", sidecar_clash, "--format", "csv", "--out", tmp_path / "ride.csv")
    assert code == 0                                     # its sidecar is ride.setup.csv: no clash
    kept = tmp_path / "notes.txt"
    kept.write_text("mine")
    code, _, err = mrs_here("logs", "review", ride, "--out", kept)
    assert code == 2 and "is not a review page" in err and kept.read_text() == "mine"
    page = tmp_path / "review.html"
    assert mrs_here("logs", "review", ride, "--out", page)[0] == 0
    assert mrs_here("logs", "review", ride, "--out", page)[0] == 0      # a review page: replaced
    code, _, err = mrs_here("logs", "plot", ride, "--out", tmp_path / "x.bin")
    assert code == 2 and "x.bin" in err and "not supported" in err and err.count("\n") == 1
    assert mrs_here("logs", "export", ride, "--format", "npz", "--out", tmp_path / "plain")[0] == 0
    assert (tmp_path / "plain").is_file() and not (tmp_path / "plain.npz").exists()
    assert ride.read_bytes() == before
