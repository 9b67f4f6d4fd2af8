"""Plant-only speed: real-time factor of one bike and of a batch of 100, beside solve_ivp.

    .venv/bin/python benchmarks/plant.py [--seconds S] [--batch N] [--json]

Every figure is measured in this run, side by side, on the same ride (an ISO 8608 class C
road at 5 m/s, W-Box at 2 V) and at the accuracy the tests hold the plant to (within 1 %
of Radau, rtol 1e-9; printed below as the worst relative difference of the ride figures).
Timings are the best of a few repeats, to keep the machine's noise out of the ratios.
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emulator.plant import bicycle, integrator, reference  # noqa: E402
from emulator.plant import layout as L  # noqa: E402
from emulator.plant.ride import Ride  # noqa: E402
from emulator.plant.road import Iso8608  # noqa: E402
from emulator.plant.simulation import Plant, ride_inputs, simulate  # noqa: E402

RIDE = Ride(road=Iso8608("C", seed=1), speed_ms=5.0)
CMD = 2.0


def best(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def tick_by_tick(plant, u, ticks, cmd):
    sub = plant.substeps
    for k in range(ticks):
        plant.tick(u[:, k * sub:(k + 1) * sub + 1], cmd)


def figures(obs):
    return np.array([np.sqrt(np.mean(obs[:, L.O_ACC_SADDLE] ** 2)), obs[:, L.O_TRAVEL_R].max(),
                     np.abs(obs[:, L.O_DAMPER_F]).max()])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--batch", type=int, default=100, help="bikes in the batch")
    ap.add_argument("--reference-seconds", type=float, default=1.0,
                    help="simulated seconds for solve_ivp (it is slow)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)

    t0 = time.perf_counter()
    warm = Plant(n=1)
    tick_by_tick(warm, ride_inputs(warm, RIDE, 2), 2, np.full(1, CMD))
    startup = time.perf_counter() - t0

    ticks = int(a.seconds * 1000)
    rows = {}
    for label, n in (("one bike", 1), (f"batch of {a.batch}", a.batch)):
        plant = Plant(n=n)
        u = ride_inputs(plant, RIDE, ticks)
        cmd = np.full(n, CMD)

        def per_tick():
            plant.rest(CMD)
            tick_by_tick(plant, u, ticks, cmd)

        def one_call():
            plant.rest(CMD)
            integrator.advance(plant.S, plant.P, u, cmd, plant.h)

        for mode, fn in (("tick by tick", per_tick), ("one call", one_call)):
            dt = best(fn, 3 if n == 1 else 2)
            rows[f"{label}, {mode}"] = a.seconds * n / dt

    # accuracy of the fixed-step plant and the cost of the reference on the same ride
    ref_s = a.reference_seconds
    plant = Plant(n=1)
    s0 = plant.S[0].copy()
    t, obs, _ = simulate(plant, RIDE, ref_s, CMD)
    t1 = time.perf_counter()
    _, ref = reference.solve(bicycle.evaluate, s0, plant.P[0],
                             lambda tt: RIDE.inputs(tt, plant.wheelbase_m), CMD, t)
    ref_rtf = ref_s / (time.perf_counter() - t1)
    err = np.abs(figures(obs[:, 0]) / figures(ref) - 1).max()

    one, batch = rows["one bike, tick by tick"], rows[f"batch of {a.batch}, tick by tick"]
    result = {
        "step_s": plant.h, "substeps_per_tick": plant.substeps, "simulated_s": a.seconds,
        "startup_s": startup,
        "realtime_factor": {k: round(v, 1) for k, v in rows.items()},
        "solve_ivp_radau_realtime_factor": round(ref_rtf, 3),
        "ratios": {
            "one bike tick by tick / solve_ivp": round(one / ref_rtf, 1),
            "batch per bike / one bike (tick by tick)": round(batch / one, 2),
            "batch per bike / one bike (one call)":
                round(rows[f"batch of {a.batch}, one call"] / rows["one bike, one call"], 2),
        },
        "worst_figure_error_vs_radau": float(err),
    }
    if a.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"plant: step {plant.h * 1e3:g} ms ({plant.substeps} per 1 ms tick), ride ISO 8608 C at 5 m/s, "
          f"{a.seconds:g} s simulated; start-up (import + compile or cache) {startup:.2f} s")
    print(f"{'run':<34}{'real-time factor per bike':>28}")
    for k, v in rows.items():
        print(f"{k:<34}{v:>26.0f}x")
    print(f"{'solve_ivp Radau rtol 1e-9, one bike':<34}{ref_rtf:>26.3f}x")
    for k, v in result["ratios"].items():
        print(f"ratio {k}: {v:g}")
    print(f"accuracy: worst ride-figure difference vs Radau {err * 100:.3f} % (goal < 1 %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
