"""Rides per second of ``mrs sweep``'s backends, side by side in one run.

    .venv/bin/python benchmarks/sweep.py [--rides N] [--duration S] [--rounds N]   (~3 minutes on 2 cores)

The same plan of bench rides (clipped-optimal on iso-c-5, ``--duration`` s each, a
different co_v_saddle per ride) is ridden in this process, one after another (the
rides' own cost), then on local processes with 1 and 2 workers and on a Dask
LocalCluster with 1 and 2 workers (``tools.sweep.sweep_backends``, as ``mrs sweep`` rides).
Each backend is timed from its first ride submitted to its last row back (its start —
forking the pool, starting the cluster — and one warm-up ride per worker, so that the
numba kernels' load is not counted, are printed apart), in ``--rounds`` interleaved
rounds (the machine is shared: medians). Printed: rides/s, the ratio
of 2 workers to 1 (goal ≥ 1.8), of the cluster to local processes (goal within 10 %),
and the scheduling overhead per ride: a 1-worker backend's time per ride less the
in-process time per ride, and the CPU this process spends a ride (on 2 cores, the
LocalCluster's scheduler takes it from the workers).
"""
import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tools.sweep import sweep_backends  # noqa: E402
from tools.bikes import DEFAULT  # noqa: E402
from tools.sweep.sweep_plan import Ride  # noqa: E402


def rides(n, offset=0):
    return [Ride("clipped-optimal", "iso-c-5", 1, (("co_v_saddle", 500 + offset + k),)) for k in range(n)]


def timed(backend, plan, duration):
    """Wall time of the plan on the backend, and the CPU time this process spent on it
    (its share of the 2 cores: the scheduler's, in a LocalCluster)."""
    t0, c0 = time.perf_counter(), time.process_time()
    rows = list(backend.run(plan, duration, DEFAULT))
    assert all(row is not None for _, row, _ in rows)
    return time.perf_counter() - t0, time.process_time() - c0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rides", type=int, default=48)
    ap.add_argument("--duration", type=float, default=8.0, help="seconds a ride (default 8: an ISO road of the bench)")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args(argv)
    plan = rides(a.rides)
    sweep_backends.ride_row((plan[0], a.duration, DEFAULT))         # this process's kernels loaded
    makers = {"in this process": None,
              "local 1": lambda: sweep_backends.Local(1), "local 2": lambda: sweep_backends.Local(2),
              "LocalCluster 1": lambda: sweep_backends.Dask("local", 1),
              "LocalCluster 2": lambda: sweep_backends.Dask("local", 2)}
    walls = {label: [] for label in makers}
    starts = {label: [] for label in makers}
    cpus = {label: [] for label in makers}
    for _ in range(a.rounds):                    # interleaved: the machine's drift hits them all
        for label, make in makers.items():
            if make is None:
                t0 = time.perf_counter()
                for ride in plan:
                    sweep_backends.ride_row((ride, a.duration, DEFAULT))
                walls[label].append(time.perf_counter() - t0)
                continue
            t0 = time.perf_counter()
            backend = make()
            timed(backend, rides(int(label[-1]), offset=-400), a.duration)     # warm every worker
            starts[label].append(time.perf_counter() - t0)
            wall, cpu = timed(backend, plan, a.duration)
            walls[label].append(wall)
            cpus[label].append(cpu)
            backend.close()
    rate = {label: a.rides / statistics.median(w) for label, w in walls.items()}
    per = {label: statistics.median(w) / a.rides for label, w in walls.items()}
    inproc = per["in this process"]
    print(f"{a.rides} rides of {a.duration:g} s, medians of {a.rounds} interleaved rounds:")
    for label, r in rate.items():
        spread = ", ".join(f"{a.rides / w:.2f}" for w in walls[label])
        warm = (f"; start and warm-up {statistics.median(starts[label]):.1f} s, this process's CPU "
                f"{1000 * statistics.median(cpus[label]) / a.rides:.1f} ms a ride" if starts[label] else "")
        print(f"  {label:15} {r:5.2f} rides/s ({spread}){warm}")
    print(f"2 workers / 1: local {rate['local 2'] / rate['local 1']:.2f}x, "
          f"LocalCluster {rate['LocalCluster 2'] / rate['LocalCluster 1']:.2f}x (goal >= 1.8)")
    print(f"LocalCluster 2 / local 2: {rate['LocalCluster 2'] / rate['local 2']:.2f} (goal within 10 %)")
    print(f"scheduling overhead per ride: local {1000 * (per['local 1'] - inproc):+.1f} ms, "
          f"LocalCluster {1000 * (per['LocalCluster 1'] - inproc):+.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
