"""``mrs sweep``: the same table on local processes and on a Dask LocalCluster, each row
the bench's own figure of that ride; a sweep interrupted or with a worker killed under
it completes to the same table; bad input is one line and exit 2."""
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tools.sweep import sweep_journal
from tools.sweep.sweep_journal import read_table

ROOT = Path(__file__).resolve().parents[2]
GRID = ["--param", "co_v_saddle=1000,2000", "--scenario", "iso-c-5", "iso-d-5", "--seeds", "1-2",
        "--duration", "2"]
# long enough rides to stop a sweep in the middle of
SLOW = ["--param", "co_v_saddle=1000,1500,2000", "--scenario", "iso-c-5", "--seeds", "1-2",
        "--duration", "30"]


def start(*args):
    # Ctrl-C as a terminal sends it: a runner in the background (``cmd &``) ignores SIGINT,
    # and a Python started so never raises KeyboardInterrupt
    return subprocess.Popen([sys.executable, "-m", "tools.cli", "sweep", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def journaled(folder, lines, proc, timeout=120):
    """Wait until ``folder``'s journal holds ``lines`` rides."""
    path = folder / sweep_journal.JOURNAL
    deadline = time.monotonic() + timeout
    while not (path.exists() and len(path.read_text().splitlines()) >= lines):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.02)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "whole"
    p = start(*SLOW, "--jobs", "2", "--out", out)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    return read_table(out / "rides.parquet")


def test_two_processes_and_a_local_cluster_give_one_table_of_the_benchs_figures(tmp_path, mrs_here):
    tables = {}
    for backend in (["--jobs", "2"], ["--jobs", "2", "--cluster", "local"]):
        out = tmp_path / backend[-1]
        code, text, err = mrs_here("sweep", *GRID, *backend, "--out", out)
        assert code == 0, err
        assert "8 of 8 rides in rides.parquet; 0 ridden again" in text
        tables[backend[-1]] = read_table(out / "rides.parquet")
        assert (out / "report.md").read_text().count("Best: `co_v_saddle` =") == 2
        assert (out / "iso-d-5-clipped-optimal-co_v_saddle.png").stat().st_size > 5000
    assert tables["2"] == tables["local"] and len(tables["2"]) == 8
    for gain in (1000, 2000):
        for seed in (1, 2):
            code, text, err = mrs_here("bench", "--scenario", "iso-c-5", "iso-d-5", "--strategy",
                                       "clipped-optimal", "--duration", "2", "--seed", seed,
                                       "--param", f"co_v_saddle={gain}", "--json")
            assert code == 0, err
            for r in json.loads(text)["results"]:
                (row,) = [t for t in tables["2"] if (t["scenario"], t["seed"], t["co_v_saddle"]) ==
                          (r["scenario"], seed, gain)]
                assert {k: row[k] for k in r["metrics"]} == r["metrics"]
    assert len({t["wk_rms_saddle_ms2"] for t in tables["2"]}) == 8


def test_an_interrupted_sweep_resumes_and_rides_only_what_is_missing(tmp_path, uninterrupted):
    out = tmp_path / "cut"
    p = start(*SLOW, "--jobs", "1", "--out", out)
    journaled(out, 2, p)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "Traceback" not in err and "run again with the same arguments" in err
    kept = len((out / sweep_journal.JOURNAL).read_text().splitlines())
    assert 2 <= kept < 6 and not (out / "rides.parquet").exists()
    p = start(*SLOW, "--jobs", "2", "--out", out)
    text, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert f"6 rides on local processes; {kept} already in" in text
    assert len((out / sweep_journal.JOURNAL).read_text().splitlines()) == 6
    assert read_table(out / "rides.parquet") == uninterrupted


def is_worker(pid, sweep_pid):
    """A local pool's workers are forks of the sweep (its command line); a LocalCluster's are
    spawned (multiprocessing's spawn_main); multiprocessing's resource tracker is neither."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except FileNotFoundError:                  # gone since pgrep listed it
        return False
    return cmdline == Path(f"/proc/{sweep_pid}/cmdline").read_bytes() or b"spawn_main" in cmdline


@pytest.mark.parametrize("backend", [[], ["--cluster", "local"]], ids=["local", "LocalCluster"])
def test_a_worker_killed_under_a_ride_costs_that_ride_not_the_sweep(tmp_path, uninterrupted, backend):
    out = tmp_path / "killed"
    p = start(*SLOW, "--jobs", "2", *backend, "--out", out)
    journaled(out, 1, p)
    children = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
    workers = [c for c in children if is_worker(c, p.pid)]
    assert len(workers) == 2
    subprocess.run(["kill", "-9", workers[0]], check=True)
    text, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    retried = int(re.search(r"(\d+) ridden again after their worker died", text)[1])
    assert 1 <= retried <= 4 and "0 failed" in text         # in flight: up to two a worker
    assert f"{retried} ridden again after their worker died" in (out / "report.md").read_text()
    assert read_table(out / "rides.parquet") == uninterrupted


def test_the_same_arguments_or_none_on_a_sweeps_folder(tmp_path, mrs_here):
    out = tmp_path / "one"
    args = ["--param", "co_v_saddle=1000,2000", "--scenario", "iso-c-5", "--duration", "2", "--out", out]
    assert mrs_here("sweep", *args)[0] == 0
    code, text, _ = mrs_here("sweep", *args)
    assert code == 0 and "2 rides on local processes; 2 already in" in text
    assert len((out / sweep_journal.JOURNAL).read_text().splitlines()) == 2
    code, _, err = mrs_here("sweep", *args[:-2], "--seeds", "2", "--out", out)
    assert code == 2 and "holds another sweep" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("args, says", [
    (["--param", "nope=1,2"], "unknown parameter 'nope'"),
    (["--param", "co_v_saddle=0:9000:1000"], "co_v_saddle 6000: out of range -5000 .. 5000"),
    (["--param", "co_v_saddle=1000:2000"], "a range is START:STOP:STEP"),
    (["--param", "co_v_saddle=1,x"], "co_v_saddle 'x': not a number"),
    (["--param", "sh_gain=1.0,1.25"], "sh_gain 1.25: finer than its step of 0.1"),
    (["--param", "co_v_saddle=1,2", "--seeds", "3-1"], "--seeds '3-1'"),
    (["--param", "co_v_saddle=1,2", "--cluster", "tcp://127.0.0.1:9"], "cannot reach the scheduler"),
    (["--param", "co_v_saddle=1,2", "--index", "comfort"], "--index comfort: no such index"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, mrs_here, args, says):
    code, _, err = mrs_here("sweep", *args, "--out", tmp_path / "bad")
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "bad").exists()


def test_without_pyarrow_the_table_is_csv(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    rows = [{"strategy": "skyhook", "seed": 1, "wk_rms_saddle_ms2": 2.5}, {"strategy": "onoff", "seed": 2,
                                                                          "wk_rms_saddle_ms2": 3.25}]
    path = sweep_journal.write_table(tmp_path, rows)
    assert path.name == "rides.csv"
    assert read_table(path) == [{k: str(v) for k, v in r.items()} for r in rows]


def test_a_torn_last_line_of_the_journal_is_ridden_again(tmp_path):
    spec = {"a": 1}
    j = sweep_journal.Journal(tmp_path, spec)
    j.add("k1", {"x": 1.0}, 1)
    j.add("k2", {"x": 2.0}, 1)
    j.close()
    path = tmp_path / sweep_journal.JOURNAL
    path.write_bytes(path.read_bytes()[:-7])
    j = sweep_journal.Journal(tmp_path, spec)
    assert set(j.done) == {"k1"}
    j.add("k3", {"x": 3.0}, 1)
    j.close()
    assert set(sweep_journal.Journal(tmp_path, spec).done) == {"k1", "k3"}


def test_optimize_finds_a_gain_whose_score_the_bench_confirms_and_resumes(tmp_path, mrs_here):
    """Differential evolution on one gain, its populations ridden as batches: the best
    candidate's score is the bench's own figure for it (Wk RMS against passive-soft on
    the same road and board, %), no candidate scored better, and the same command again
    rides nothing new and finds the same."""
    out = tmp_path / "opt"
    args = ["sweep", "--optimize", "--param", "co_v_saddle=0:3000:1", "--scenario", "iso-c-5",
            "--strategy", "clipped-optimal", "--seeds", "2", "--duration", "3", "--generations", "2",
            "--popsize", "3", "--jobs", "2", "--out", out]
    code, text, err = mrs_here(*args)
    assert code == 0, err
    found = json.loads((out / "optimize.json").read_text())
    gain = found["best_raw"]["co_v_saddle"]
    assert 0 <= gain <= 3000 and len(found["candidates"]) >= 5
    assert found["score_pct"] == min(s for _, s in found["candidates"])
    wk = {}
    for strategy, extra in (("clipped-optimal", ["--param", f"co_v_saddle={gain}"]), ("passive-soft", [])):
        code, text, err = mrs_here("bench", "--scenario", "iso-c-5", "--strategy", strategy, "--duration", "3",
                                   "--seed", "2", *extra, "--json")
        assert code == 0, err
        wk[strategy] = json.loads(text)["results"][0]["metrics"]
    want = 100 * (wk["clipped-optimal"]["wk_rms_saddle_ms2"] / wk["passive-soft"]["wk_rms_saddle_ms2"] - 1) \
        + 50 * wk["clipped-optimal"]["bottom_outs"]
    assert found["score_pct"] == pytest.approx(want, abs=1e-9)
    lines = len((out / sweep_journal.JOURNAL).read_text().splitlines())
    assert lines == 1 + len(found["candidates"])          # passive-soft once, each candidate once
    code, text, err = mrs_here(*args)
    assert code == 0 and json.loads((out / "optimize.json").read_text())["best_raw"] == found["best_raw"]
    assert len((out / sweep_journal.JOURNAL).read_text().splitlines()) == lines


def test_without_dask_a_cluster_is_one_line(tmp_path, mrs_here, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    code, _, err = mrs_here("sweep", "--param", "co_v_saddle=1,2", "--cluster", "local", "--out", tmp_path / "x")
    assert code == 2 and "--cluster needs Dask: pip install 'mtb-mrs[cluster]'" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "x").exists()


def test_a_parameter_file_holds_every_ride_and_the_swept_values_are_over_it(tmp_path, mrs_here):
    """``--params``: the file's values unlike the defaults ride as one-value axes (its
    strategy aside; a swept name keeps its --param values), and each ride is the bench's
    with the same values."""
    designed = tmp_path / "designed.toml"
    designed.write_text('strategy = "groundhook"\nsoft_ma = 150\nco_v_saddle = 500\nsky_gain = 500\n')
    code, _, err = mrs_here("sweep", "--param", "co_v_saddle=1000,2000", "--params", designed,
                            "--strategy", "clipped-optimal", "--scenario", "bump-50", "--duration", "1.2",
                            "--out", tmp_path / "s")
    assert code == 0, err
    rows = read_table(tmp_path / "s" / "rides.parquet")
    assert sorted(float(r["co_v_saddle"]) for r in rows) == [1000, 2000]
    assert {float(r["soft_ma"]) for r in rows} == {150}
    assert "sky_gain" not in rows[0]                                 # 500 is the default: no axis
    assert {r["strategy"] for r in rows} == {"clipped-optimal"}       # the file's groundhook aside
    code, out, _ = mrs_here("bench", "--scenario", "bump-50", "--strategy", "clipped-optimal",
                            "--duration", "1.2", "--param", "co_v_saddle=2000", "--param", "soft_ma=150",
                            "--json")
    bench = json.loads(out)["results"][0]["metrics"]["wk_rms_saddle_ms2"]
    assert [float(r["wk_rms_saddle_ms2"]) for r in rows if float(r["co_v_saddle"]) == 2000] == [bench]
