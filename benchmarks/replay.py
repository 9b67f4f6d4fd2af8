"""How close is ``mrs logs replay``'s road to the true one? Emulated rides, where the road is known.

    .venv/bin/python benchmarks/replay.py [--revision 2] [--seconds 30] [--log-hz 1000] [--advise]
    .venv/bin/python benchmarks/replay.py --long [--minutes 60]

Each scenario (the ISO C and D roads and a root garden as long as the ride, each at 3, 5
and 8 m/s) is ridden on an emulated board (skyhook, the board's seed 1) with the log at
``--log-hz``; the ride file is replayed as ``mrs logs replay`` does, and against the
scenario's own road printed: the speed read off the log, each wheel's road error (RMS
over the road's, both band-passed 0.5-20 Hz, zero phase), the PSD's ratio in the octave
bands 0.5-1 … 16-20 Hz (dB, worst of the two wheels), and the shock's stroke when the
logged ride is ridden again on the replay (``--check``'s figure).

``--advise``: each of the bench's strategies at its shipped values ridden on the replay
and on the scenario's own road (same board seed and duration): Kendall's τ between the
two rankings by Wk RMS, and the worst of the replay's Wk RMS against the true ride's.

``--long``: the time ``mrs logs replay`` and ``mrs logs advise`` take on a rev-2 log of
``--minutes`` (a 30 s ride at 200 Hz, its pages repeated end to end as a board logging
that long writes them; the chip holds 61 min at 200 Hz, 12 at the tick rate), as
processes.
"""
import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import signal, stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from firmware.app import main as firmware  # noqa: E402
from emulator.plant.params import load_bike  # noqa: E402
from tools.bench import recording, scenarios, suite  # noqa: E402
from tools.logs import rides, ridefile  # noqa: E402
from tools.replay import replay  # noqa: E402
from tools.errors import UserError  # noqa: E402

BANDS = ((0.5, 1), (1, 2), (2, 4), (4, 8), (8, 16), (16, 20))
SPEEDS = (3.0, 5.0, 8.0)


def cases(seconds):
    sc = scenarios.SCENARIOS
    for speed in SPEEDS:
        for name in ("iso-c-5", "iso-d-5"):
            yield f"{name[:5]}-{speed:g}", dataclasses.replace(sc[name], speed_ms=speed)
        roots = sc["root-garden"]
        count = int(seconds * speed / 0.9) + 2          # roots 0.4-1.4 m apart: the whole ride
        yield f"roots-{speed:g}", dataclasses.replace(roots, speed_ms=speed,
                                                      road={**roots.road, "count": count})


def logged(scenario, seconds, revision, log_hz, folder):
    block = recording.user_block(1, "skyhook", revision=revision, log_hz=log_hz)
    board = recording.board_for(folder, scenario, 1, block, revision=revision)
    board.boot(firmware)
    app = board.main_loop.__self__
    board.run(seconds)
    app.logger.stop()
    board.run(0.1)
    board.close()
    return ridefile.decode(rides.DumpRides(folder).data(1))


def band(x, fs):
    sos = signal.butter(4, BANDS[0][0:1] + BANDS[-1][1:], "bandpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, x)


def score(estimate, truth, fs, trim):
    a, b = band(estimate, fs)[trim:-trim], band(truth, fs)[trim:-trim]
    f, pa = signal.welch(estimate[trim:-trim], fs, nperseg=int(8 * fs))
    _, pb = signal.welch(truth[trim:-trim], fs, nperseg=int(8 * fs))
    db = [10 * np.log10(pa[(f >= lo) & (f < hi)].sum() / pb[(f >= lo) & (f < hi)].sum()) for lo, hi in BANDS]
    return float(np.std(a - b) / np.std(b)), db


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revision", type=int, default=2, choices=(1, 2))
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--log-hz", type=int, default=1000)
    ap.add_argument("--advise", action="store_true")
    ap.add_argument("--long", action="store_true")
    ap.add_argument("--minutes", type=float, default=60.0)
    a = ap.parse_args(argv)
    if a.long:
        return long_log(a.minutes)
    wheelbase = load_bike("g-zero")["geometry.wheelbase_m"]
    print(f"rev {a.revision}, {a.seconds:g} s rides logged at {a.log_hz} Hz, skyhook")
    print(f"{'ride':<12} {'speed':>7} {'front err':>9} {'rear err':>9} {'road err':>9} {'worst band dB':>14} "
          f"{'stroke again':>13}")
    for label, scenario in cases(a.seconds):
        with tempfile.TemporaryDirectory() as folder:
            rf = logged(scenario, a.seconds, a.revision, a.log_hz, Path(folder))
        given = scenario.speed_ms if a.log_hz < 500 and a.revision == 1 else None     # rev 1 cannot tell it
        try:
            rp = replay.replay(rf, label, "g-zero", given)
        except UserError as e:
            print(f"{label:<12} not replayed: {e}", flush=True)
            continue
        fs = rf.record_hz
        t = rf.t[0] + rp.roads.t
        road = scenario.ride().road
        x0 = scenario.ride().start_m
        trim = int(2 * fs)
        front_err, front_db = score(rp.roads.front, road.height(x0 + scenario.speed_ms * t), fs, trim)
        rear_err, rear_db = score(rp.roads.rear, road.height(x0 + scenario.speed_ms * t - wheelbase), fs, trim)
        # the road file as the bench rides it: at the speed read off the log, in time
        ridden = np.interp(rp.speed_ms * t, rp.x, rp.z)
        ridden_err, ridden_db = score(ridden, road.height(x0 + scenario.speed_ms * t), fs, trim)
        worst = max(ridden_db, key=abs)
        again = replay.ride_again(rf, rp, "g-zero")
        stroke = "-" if again is None else f"{np.std(again[1] - again[0]) / np.std(again[0]):.0%}"
        print(f"{label:<12} {rp.speed_ms / scenario.speed_ms - 1:>+7.2%} {front_err:>9.1%} "
              f"{rear_err if rp.both else float('nan'):>9.1%} {ridden_err:>9.1%} {worst:>+14.2f} {stroke:>13}",
              flush=True)
        if a.advise:
            ranking(label, scenario, rp, a.seconds, a.revision)
    return 0


def ranking(label, scenario, rp, seconds, revision):
    strategies = suite.pick_strategies(None)
    wk = {}
    for name, sc in (("true", scenario), ("replay", rp.scenario(seconds))):
        results = suite.suite([sc], strategies, 1, seconds, progress=False, revision=revision)
        wk[name] = np.array([r.metrics["wk_rms_saddle_ms2"] for r in results])
    tau = stats.kendalltau(wk["true"], wk["replay"]).statistic
    off = wk["replay"] / wk["true"] - 1
    worst = int(np.argmax(np.abs(off)))
    print(f"{'':<12} advice: Kendall tau {tau:.3f} over {len(strategies)} strategies; Wk RMS on the replay "
          f"{np.median(np.abs(off)):.1%} off (median), {off[worst]:+.1%} the worst ({strategies[worst]})", flush=True)


def long_log(minutes):
    from tests.ride_files import repeated
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        sc = scenarios.SCENARIOS["iso-c-5"]
        (folder / "board").mkdir()
        logged(sc, 30.0, 2, 200, folder / "board")
        data = rides.DumpRides(folder / "board").data(1)
        path = folder / "long.bin"
        path.write_bytes(repeated(data, max(1, round(minutes * 2))))
        rf = ridefile.load(path)
        print(f"a log of {rf.duration_s / 60:.1f} min at {rf.record_hz:.0f} Hz, {path.stat().st_size / 1e6:.1f} MB")
        for action in ("replay", "advise"):
            t0 = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "tools.cli", "logs", action, str(path), "--json"],
                                  check=True, capture_output=True, text=True)
            speed = json.loads(done.stdout)["speed_ms"]
            print(f"mrs logs {action}: {time.perf_counter() - t0:.1f} s (speed read off the log: {speed:.2f} m/s, "
                  "ridden at 5)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
