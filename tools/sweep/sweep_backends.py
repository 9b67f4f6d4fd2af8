"""Where a sweep's rides run: local processes (``--jobs N``, ``concurrent.futures``), or a
Dask cluster — ``--cluster local`` starts a ``distributed.LocalCluster`` of ``--jobs``
single-threaded worker processes here, ``--cluster tcp://HOST:PORT`` submits to a
running scheduler (its workers started with the project installed). Dask, not Ray: the
rides are independent calls of one importable function, which is what Dask's futures
are, its LocalCluster is the same code path as a remote cluster, and it installs as
pure Python wheels beside numpy.

``run`` yields ``(ride, row, tries)`` as rides finish (row None: it failed). A ride
whose worker died under it is ridden once more; lost a second time it is reported
failed and the sweep goes on. On local processes one death breaks the pool, so every
ride in flight then (up to two a worker) is ridden again, each counted; a LocalCluster is told to
give up on a task at its first worker lost (``allowed-failures`` 0) so that it is
counted here; a remote scheduler applies its own setting, and a ride it retried by
itself is not seen.
"""
import signal
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from tools.bench import suite
from tools.bench.recording import user_block
from tools.errors import UserError
from tools.bench.metrics import KEYS

TRIES = 2


def ride_row(job):
    """The indices of one ride (``job``: a sweep_plan.Ride, the duration or None, the
    bike, the board revision): the bench's own ride (``tools.bench.suite.run_pair``), the
    ride's values in its user block."""
    ride, duration, bike, revision = job
    sc = ride.ridden()
    block = user_block(ride.seed, ride.strategy, bike=bike, revision=revision, **dict(ride.values))
    m = suite.run_pair((sc, ride.strategy, ride.seed, duration or sc.duration_s, block, bike,
                        revision)).metrics
    return {k: m[k] for k in KEYS}


class Local:
    name = "local processes"

    def __init__(self, jobs):
        self.jobs = jobs
        self._pool = None                    # forked at the first ride, kept for the next batches

    def run(self, rides, duration, bike, revision=1):
        pending = deque(rides)
        tries = {}
        in_flight = {}
        try:
            while pending or in_flight:
                if self._pool is None:
                    self._pool = ProcessPoolExecutor(self.jobs, initializer=_ignore_interrupts)
                # two a worker: the next ride waits in the pool's queue, not on this loop
                while pending and len(in_flight) < 2 * self.jobs:
                    ride = pending.popleft()
                    tries[ride.key] = tries.get(ride.key, 0) + 1
                    in_flight[self._pool.submit(ride_row, (ride, duration, bike, revision))] = ride
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                broken = False
                for future in done:
                    ride = in_flight.pop(future)
                    try:
                        yield ride, future.result(), tries[ride.key]
                    except BrokenProcessPool:
                        broken = True
                        if tries[ride.key] < TRIES:
                            pending.appendleft(ride)
                        else:
                            yield ride, None, tries[ride.key]
                if broken:
                    # the others in flight went down with the pool: ridden again too
                    for future, ride in in_flight.items():
                        if tries[ride.key] < TRIES:
                            pending.appendleft(ride)
                        else:
                            yield ride, None, tries[ride.key]
                    in_flight = {}
                    self.close()
        except BaseException:
            self.close()                     # an interrupt: the rides in flight are not waited for
            raise

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None


def _ignore_interrupts():
    """A worker leaves Ctrl-C (sent to the whole terminal's process group) to the sweep,
    which stops them and says how to resume, rather than each printing its traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Dask:
    def __init__(self, address, jobs):
        try:
            import dask
            import distributed
        except ImportError:
            raise UserError("--cluster needs Dask: pip install 'mtb-mrs[cluster]' "
                            "(dask and distributed)") from None
        self._distributed = distributed
        self.cluster = None
        if address == "local":
            # On 2 cores the cluster's own processes take CPU from the rides, so:
            # glibc's own trim threshold (Dask's 64 KiB, against memory held by long-lived
            # workers, made a ride 10 % slower; a ride frees what it allocates); no
            # statistical profiler (it samples each ride's stack every 10 ms for a
            # dashboard that is not started: 5 % of the rides' rate); the event-loop
            # watch and the system monitor (also the dashboard's) at 200 ms and 5 s, not
            # 20 ms and 0.5 s (the scheduler idled at 4 % of a core, now 2 %)
            with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                                  "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                                  "distributed.worker.profile.enabled": False,
                                  "distributed.admin.tick.interval": "200ms",
                                  "distributed.admin.system-monitor.interval": "5s"}):
                self.cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1,
                                                        processes=True, dashboard_address=None)
            self.client = distributed.Client(self.cluster)
            self.name = f"a Dask LocalCluster of {jobs} workers"
        else:
            if not address.startswith("tcp://"):
                raise UserError(f"--cluster {address!r}: give local or tcp://HOST:PORT")
            try:
                self.client = distributed.Client(address, timeout="3s")
            except (OSError, TimeoutError) as e:
                raise UserError(f"--cluster {address}: cannot reach the scheduler ({e})") from None
            self.name = f"the Dask scheduler at {address}"

    def run(self, rides, duration, bike, revision=1):
        distributed = self._distributed
        tries = {}
        futures = {}

        def submit(ride):
            tries[ride.key] = tries.get(ride.key, 0) + 1
            f = self.client.submit(ride_row, (ride, duration, bike, revision), pure=False)
            futures[f] = ride
            return f

        ready = distributed.as_completed([submit(r) for r in rides])
        for future in ready:
            ride = futures.pop(future)
            try:
                row = future.result()
            except distributed.KilledWorker:
                if tries[ride.key] < TRIES:
                    ready.add(submit(ride))
                else:
                    yield ride, None, tries[ride.key]
                continue
            yield ride, row, tries[ride.key]

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def backend(cluster, jobs):
    return Local(jobs) if cluster is None else Dask(cluster, jobs)
