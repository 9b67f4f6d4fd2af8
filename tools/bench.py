"""``mrs bench``: the HIL bench — the firmware in the loop on the emulated board, every
(scenario, strategy) pair, ISO 2631-1 indices, a comparison table and a report with plots.

    mrs bench [--scenario NAME ...] [--road FILE --speed V] [--strategy NAME ...]
              [--duration S] [--seed N] [--jobs N] [--out DIR] [--json]
    mrs bench --profile [--json]

Each pair boots ``firmware.app.main`` on a fresh ``EmulatedBoard`` whose user block holds
the calibration (made once at rest with the same seed) and the strategy, rides the
scenario, and samples the plant once per tick; indices are taken after ``SETTLE_S`` (the
bike starts at static equilibrium, the road does not start flat under the rear wheel).
Runs are deterministic for a seed, so ``--jobs`` (processes) changes nothing but the time.
"""
import json
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from emulator.board import EmulatedBoard
from emulator.plant import layout as L
from firmware.app import main as firmware
from firmware.params import BY_NAME, STRATEGIES, Params
from firmware.telemetry import MAX_HZ as TELEMETRY_MAX_HZ
from protocol import commands as C
from tools import metrics, scenarios
from tools.errors import UserError, folder

SETTLE_S = 0.5
JSON_KEYS = ("wk_rms_saddle_ms2", "vdv_saddle", "peak_saddle_ms2", "rear_travel_max_m",
             "bottom_outs", "contact_loss_s", "tyre_load_rms_n", "bob_energy_j", "coil_energy_j")
PASSIVE = tuple(s for s in STRATEGIES if s.startswith("passive"))


def register(sub):
    p = sub.add_parser("bench", help="HIL bench: firmware in the loop on the emulated board",
                       description=__doc__.splitlines()[0])
    p.add_argument("--scenario", nargs="+", metavar="NAME", help="scenarios (default: all)")
    p.add_argument("--road", metavar="FILE.csv", help="a road file (header x_m,z_m) to ride")
    p.add_argument("--speed", type=float, metavar="M/S", help="speed on --road")
    p.add_argument("--strategy", nargs="+", metavar="NAME", help="strategies (default: all)")
    p.add_argument("--duration", type=float, metavar="S", help="override every scenario's duration")
    p.add_argument("--seed", type=int, default=1, help="board seed: sensor units and noise (default 1)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="processes (default 1)")
    p.add_argument("--out", metavar="DIR", help="write report.md and PNG plots here")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--profile", action="store_true", help="real-time factor and where the time goes")
    p.set_defaults(run=run)


# --- one pair -----------------------------------------------------------------------------
@dataclass
class Result:
    scenario: str
    strategy: str
    metrics: dict
    t: np.ndarray
    acc: np.ndarray
    travel: np.ndarray
    force: np.ndarray
    stroke_vel: np.ndarray


def user_block(seed, strategy, **values):
    """The user block of a calibrated board with ``strategy`` (and any other parameter
    values) saved in its parameters."""
    with tempfile.TemporaryDirectory() as folder:
        board = EmulatedBoard(folder, seed=seed)
        board.boot(firmware)
        board.main_loop.__self__.request_calibration()
        board.run(0.6)
        params = Params()
        params.set("strategy", STRATEGIES.index(strategy))
        for name, value in values.items():
            params.set(name, value)
        params.save(board.nvm)
        return board.nvm.read(0, 4096)


class Recording:
    """The plant sampled after every frame of a ride, and its state when the indices
    start (``SETTLE_S``) and at the end: what the indices are taken from. The same for
    an in-process ride and for the agent's board behind a serial link."""

    def __init__(self, board, scenario, duration):
        self.board, self.scenario = board, scenario
        self.ticks = round(duration / board.period.seconds)
        self.settle = int(SETTLE_S / board.period.seconds)
        self.obs = np.empty((self.ticks, L.NOUTPUT))
        self.states = np.empty((2, L.NSTATE))
        self.frames = 0
        self._now = board.plant.obs[0]          # the plant's observables, updated in place
        if self.settle == 0:
            self.states[0] = board.plant.S[0]

    @property
    def complete(self):
        return self.frames >= self.ticks

    def after_frame(self):
        k = self.frames
        if k >= self.ticks:
            return
        self.obs[k] = self._now
        self.frames = k + 1
        if self.frames == self.settle:
            self.states[0] = self.board.plant.S[0]
        if self.frames == self.ticks:
            self.states[1] = self.board.plant.S[0]

    def indices(self):
        p = self.board.plant.P[0]
        return metrics.indices(self.obs[self.settle:], self.states, 1.0 / self.board.period.seconds,
                               p[L.P_TRAVEL_F], p[L.P_TRAVEL_R], p[L.P_BS_ENGAGE],
                               self.scenario.pedalling)


def board_for(folder, scenario, seed, block=None):
    """A fresh emulated board riding ``scenario``, its user block ``block`` (if given)."""
    if block is not None:
        (Path(folder) / "userblock.bin").write_bytes(block)
    return EmulatedBoard(folder, ride=scenario.ride(), seed=seed)


def ride(scenario, strategy, seed, duration, block, instrument=None, booted=None):
    """Boot the firmware on a board riding ``scenario``; returns the Recording.
    ``instrument(board)`` runs before the boot, ``booted(app)`` after it."""
    with tempfile.TemporaryDirectory() as folder:
        board = board_for(folder, scenario, seed, block)
        if instrument:
            instrument(board)
        board.boot(firmware)
        if booted:
            booted(board.main_loop.__self__)
        rec = Recording(board, scenario, duration)
        while not rec.complete:
            board.frame()
            rec.after_frame()
        board.close()
        return rec


def run_pair(pair):
    scenario, strategy, seed, duration, block = pair
    return result(ride(scenario, strategy, seed, duration, block), strategy)


def result(rec, strategy, indices=None):
    """A Result from a Recording (with its indices, or indices computed elsewhere)."""
    period = rec.board.period.seconds
    obs = rec.obs[rec.settle:]
    t = rec.settle * period + np.arange(len(obs)) * period
    return Result(rec.scenario.name, strategy, indices or rec.indices(), t, obs[:, L.O_ACC_SADDLE],
                  obs[:, L.O_TRAVEL_R], obs[:, L.O_DAMPER_F], obs[:, L.O_STROKE_VEL])


# --- the suite ---------------------------------------------------------------------------------
def choose(args):
    if args.road is not None:
        if args.speed is None:
            raise UserError("--road needs --speed M/S")
        chosen = [scenarios.from_csv(args.road, args.speed, args.duration)]
        chosen += scenarios.pick(args.scenario) if args.scenario else []
    else:
        if args.speed is not None:
            raise UserError("--speed goes with --road")
        chosen = scenarios.pick(args.scenario or list(scenarios.SCENARIOS))
    strategies = pick_strategies(args.strategy)
    check_duration(args.duration)
    if not 1 <= args.jobs <= 64:
        raise UserError(f"--jobs {args.jobs} is out of range (1 to 64)")
    return chosen, strategies


def pick_strategies(names):
    """The named strategies (all of them for None); an unknown name lists the valid ones."""
    for s in names or ():
        if s not in STRATEGIES:
            raise UserError(f"unknown strategy '{s}'; valid: {', '.join(STRATEGIES)}")
    return list(names or STRATEGIES)


def check_duration(duration):
    if duration is not None and not (SETTLE_S + 0.5 <= duration <= 600):
        raise UserError(f"--duration {duration} s is out of range ({SETTLE_S + 0.5} to 600)")


def suite(chosen, strategies, seed, duration=None, jobs=1, progress=True):
    blocks = {s: user_block(seed, s) for s in strategies}
    pairs = [(sc, st, seed, duration or sc.duration_s, blocks[st]) for sc in chosen for st in strategies]
    bar = tqdm(total=len(pairs), desc="bench", unit="run", disable=not progress, file=sys.stderr)
    results = []
    if jobs == 1:
        for pair in pairs:
            results.append(run_pair(pair))
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for r in pool.map(run_pair, pairs):
                results.append(r)
                bar.update()
    bar.close()
    return results


def run(args):
    if args.profile:
        return profile(args)
    chosen, strategies = choose(args)
    if args.out:
        folder(args.out, "--out")
    results = suite(chosen, strategies, args.seed, args.duration, args.jobs,
                    progress=not args.json)
    if args.json:
        print(json.dumps({"results": [{"scenario": r.scenario, "strategy": r.strategy,
                                       "metrics": {k: r.metrics[k] for k in JSON_KEYS}}
                                      for r in results]}))
    else:
        print(table(results))
    if args.out:
        from tools import report
        path = report.write(results, Path(args.out), args.seed)
        if not args.json:
            print(f"report written to {path}")
    return 0


def table(results):
    lines = []
    for name in dict.fromkeys(r.scenario for r in results):
        rows = [r for r in results if r.scenario == name]
        lines.append(f"\n{name}")
        lines.append(f"  {'strategy':<15}{'Wk rms':>8}{'VDV':>7}{'peak':>7}{'rear max':>9}"
                     f"{'bottom':>7}{'air s':>7}{'tyre N':>8}{'bob J':>7}{'coil J':>7}")
        for r in rows:
            m = r.metrics
            lines.append(f"  {r.strategy:<15}{m['wk_rms_saddle_ms2']:>8.3f}{m['vdv_saddle']:>7.2f}"
                         f"{m['peak_saddle_ms2']:>7.1f}{m['rear_travel_max_m'] * 1000:>8.1f}m"
                         f"{m['bottom_outs']:>7d}{m['contact_loss_s']:>7.3f}{m['tyre_load_rms_n']:>8.0f}"
                         f"{m['bob_energy_j']:>7.2f}{m['coil_energy_j']:>7.2f}")
        lines.append("  " + verdict(rows))
    return "\n".join(lines).lstrip("\n")


def verdict(rows):
    """Best semi-active against best passive on Wk RMS (with bottom-outs beside it)."""
    passive = [r for r in rows if r.strategy in PASSIVE]
    active = [r for r in rows if r.strategy not in PASSIVE]
    if not passive or not active:
        return ""
    bp = min(passive, key=lambda r: r.metrics["wk_rms_saddle_ms2"])
    ba = min(active, key=lambda r: r.metrics["wk_rms_saddle_ms2"])
    gain = 1 - ba.metrics["wk_rms_saddle_ms2"] / bp.metrics["wk_rms_saddle_ms2"]
    return (f"best semi-active {ba.strategy} vs best passive {bp.strategy}: Wk RMS "
            f"{abs(gain):.1%} {'lower' if gain >= 0 else 'higher'}, bottom-outs "
            f"{ba.metrics['bottom_outs']} vs {bp.metrics['bottom_outs']}")


# --- where the time goes -------------------------------------------------------------------------
PROFILE_RIDES = 5


def field(app):
    """What a board does in the field besides its strategy: TELEMETRY streaming at its
    highest rate to a laptop (the panel runs its menu anyway, logging is on by default)."""
    app.telemetry.handler(C.TELEMETRY.pack(rate_hz=TELEMETRY_MAX_HZ))


def profile(args):
    """Real-time factor of one pair at 1 kHz as a board in the field runs — logging at
    the default rate, the panel's menu, TELEMETRY at 100 Hz — and without logging, side
    by side (the median of PROFILE_RIDES rides each, alternated: the machines are
    shared), then where its time goes (one more, instrumented ride, logging): the plant
    and sensors kernel, the board (its frame loop, SPI drivers and chip models) and the
    firmware's own code."""
    scenario, strategy, seconds = scenarios.SCENARIOS["iso-c-5"], "skyhook-cont", 10.0
    block = user_block(args.seed, strategy)
    quiet = user_block(args.seed, strategy, log_hz=0)
    log_hz = BY_NAME["log_hz"].default
    factors, quiet_factors = [], []
    for _ in range(PROFILE_RIDES):
        for b, out in ((block, factors), (quiet, quiet_factors)):
            t0 = time.perf_counter()
            ride(scenario, strategy, args.seed, seconds, b, booted=field)
            out.append(seconds / (time.perf_counter() - t0))
    factor = float(np.median(factors))
    quiet_factor = float(np.median(quiet_factors))
    spent = {"plant": 0.0, "hal": 0.0, "firmware": 0.0}

    def instrument(board):
        timed(board, "_analog_period", spent, "plant")
        timed(board.adc, "scan", spent, "hal")
        timed(board.dac, "write", spent, "hal")
        boot = board.boot

        def timed_boot(entry):
            def timed_entry(b):
                loop = entry(b)
                b.tick_handler = timing(b.tick_handler, spent, "firmware")
                return timing(loop, spent, "firmware")
            boot(timed_entry)
        board.boot = timed_boot

    t1 = time.perf_counter()
    ride(scenario, strategy, args.seed, seconds, block, instrument, booted=field)
    total = time.perf_counter() - t1
    parts = {"plant": spent["plant"], "firmware": spent["firmware"] - spent["hal"]}
    parts["board"] = total - parts["plant"] - parts["firmware"]
    result = {"scenario": scenario.name, "strategy": strategy, "tick_hz": 1000,
              "simulated_s": seconds, "log_hz": log_hz, "telemetry_hz": TELEMETRY_MAX_HZ,
              "realtime_factor": factor,
              "realtime_factor_rides": factors, "realtime_factor_no_log": quiet_factor,
              "realtime_factor_no_log_rides": quiet_factors,
              "breakdown_ms_per_simulated_s": {k: 1e3 * v / seconds for k, v in parts.items()},
              "breakdown_share": {k: v / total for k, v in parts.items()}}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{scenario.name}, {strategy}, {seconds:g} s at 1 kHz, logging at {log_hz} Hz, "
              f"telemetry at {TELEMETRY_MAX_HZ} Hz: "
              f"real-time factor {factor:.1f}x (median of {len(factors)} rides, "
              f"{min(factors):.1f}-{max(factors):.1f}x); without logging {quiet_factor:.1f}x "
              f"({min(quiet_factors):.1f}-{max(quiet_factors):.1f}x)")
        for k, v in parts.items():
            print(f"  {k:<9}{1e3 * v / seconds:8.1f} ms per simulated s  {v / total:6.1%}")
    return 0


def timing(fn, spent, key):
    def timed_call(*a, **k):
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            spent[key] += time.perf_counter() - t
    timed_call.__self__ = getattr(fn, "__self__", None)   # a timed main loop is still the App's
    return timed_call


def timed(obj, name, spent, key):
    setattr(obj, name, timing(getattr(obj, name), spent, key))
