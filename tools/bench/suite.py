"""The bench's suite: every (scenario, strategy) pair ridden (``tools.bench.recording``), on one
process or several (rides are deterministic, so ``jobs`` changes nothing but the time),
and the comparison table with its verdict — the best semi-active strategy against the
best passive setting on Wk RMS.
"""
import sys
from concurrent.futures import ProcessPoolExecutor

from tqdm import tqdm

from firmware.params import STRATEGIES, Params
from tools.bench import scenarios
from tools.bikes import DEFAULT as DEFAULT_BIKE
from tools.errors import UserError
from tools.field import parameters
from tools.bench.recording import SETTLE_S, result, ride, user_block

JSON_KEYS = ("wk_rms_saddle_ms2", "vdv_saddle", "peak_saddle_ms2", "rear_travel_max_m",
             "bottom_outs", "contact_loss_s", "tyre_load_rms_n", "bob_energy_j", "coil_energy_j")
PASSIVE = tuple(s for s in STRATEGIES if s.startswith("passive"))
# not in the default set: an excitation for identification rides, and a law whose
# coefficients only ``mrs design shape`` gives (at its defaults it holds sh_bias_ma)
BY_NAME_ONLY = ("identify", "shaped")


def run_pair(pair):
    scenario, strategy, seed, duration, block, bike, revision = pair
    return result(ride(scenario, strategy, seed, duration, block, bike=bike, revision=revision), strategy)


def choose(args):
    if args.road is not None:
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
    """The named strategies (for None all but BY_NAME_ONLY); an unknown name lists the
    valid ones."""
    for s in names or ():
        if s not in STRATEGIES:
            raise UserError(f"unknown strategy '{s}'; valid: {', '.join(STRATEGIES)}")
    return list(names or (s for s in STRATEGIES if s not in BY_NAME_ONLY))


def check_duration(duration):
    if duration is not None and not (SETTLE_S + 0.5 <= duration <= 600):
        raise UserError(f"--duration {duration} s is out of range ({SETTLE_S + 0.5} to 600)")


def user_values(path, texts):
    """{name: raw} for the rides' user block: a parameter file's values (its strategy
    aside), then each ``NAME=VALUE`` over them; UserError in one line."""
    rows = parameters.table_rows(Params().values)
    values = {}
    if path:
        values = {n: raw for n, raw in parameters.file_values(path, rows).items() if n != "strategy"}
    given = set()
    for text in texts:
        name, sep, value = text.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise UserError(f"--param {text!r}: give NAME=VALUE (physical units, as mrs param)")
        row = parameters.find(rows, name.strip())
        if row.name == "strategy":
            raise UserError("--param strategy: choose strategies with --strategy")
        if row.name in given:
            raise UserError(f"--param {text}: {row.name} is given twice")
        if "," in value or ":" in value:
            raise UserError(f"--param {text}: the bench takes one value (mrs sweep rides ranges and lists)")
        given.add(row.name)
        values[row.name] = row.parse(value)
    return values


def suite(chosen, strategies, seed, duration=None, jobs=1, progress=True, bike=DEFAULT_BIKE, values=None,
          revision=1):
    blocks = {s: user_block(seed, s, bike=bike, revision=revision, **(values or {})) for s in strategies}
    pairs = [(sc, st, seed, duration or sc.duration_s, blocks[st], bike, revision)
             for sc in chosen for st in strategies]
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


def best(rows, passive):
    """The row of least Wk RMS among the passive settings (``passive``) or the others."""
    pool = [r for r in rows if (r.strategy in PASSIVE) == passive]
    return min(pool, key=lambda r: r.metrics["wk_rms_saddle_ms2"]) if pool else None


def verdict(rows):
    """Best semi-active against best passive on Wk RMS (with bottom-outs beside it)."""
    bp, ba = best(rows, passive=True), best(rows, passive=False)
    if bp is None or ba is None:
        return ""
    gain = 1 - ba.metrics["wk_rms_saddle_ms2"] / bp.metrics["wk_rms_saddle_ms2"]
    return (f"best semi-active {ba.strategy} vs best passive {bp.strategy}: Wk RMS "
            f"{abs(gain):.1%} {'lower' if gain >= 0 else 'higher'}, bottom-outs "
            f"{ba.metrics['bottom_outs']} vs {bp.metrics['bottom_outs']}")
