"""What a sweep rides: the grid of ``--param`` values (physical units, as ``mrs param``
takes them), scenarios, strategies and board seeds, in a fixed order, each ride named by
a key that does not depend on the order (the journal's, ``tools.sweep.sweep_journal``).

    --param co_v_saddle=0:3000:500      START:STOP:STEP, STOP included when on the step
    --param hybrid_alpha=0.3,0.5,0.7    a list
    --seeds 1-4                         board seeds A to B (or one: 3)
"""
import dataclasses
import itertools
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation

from firmware import params as table
from tools.bench import scenarios
from tools.field import parameters
from tools.errors import UserError

MAX_RIDES = 1_000_000


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its row and its values (raw, as the firmware stores them)."""
    row: parameters.Row
    raws: tuple

    @property
    def name(self):
        return self.row.name

    def show(self, raw):
        return self.row.show(raw)


@dataclass(frozen=True)
class Ride:
    """One ride of a sweep: the bench's own, with these parameter values in the user block,
    its road's seed shifted by ``road_shift`` (0: the bench's own road)."""
    strategy: str
    scenario: str
    seed: int
    values: tuple                # ((name, raw), ...) in the axes' order
    road_shift: int = 0

    @property
    def key(self):
        return "|".join([self.strategy, self.scenario, str(self.seed), f"road+{self.road_shift}"] +
                        [f"{n}={r}" for n, r in self.values])

    def ridden(self):
        """The scenario as ridden: the bench's, its road's seed shifted."""
        sc = scenarios.named(self.scenario)
        if not self.road_shift or "seed" not in sc.road:
            return sc
        return dataclasses.replace(sc, road={**sc.road, "seed": sc.road["seed"] + self.road_shift})


def rows():
    return parameters.table_rows(table.Params().values)


def axis(text, known=None):
    """An Axis from ``NAME=START:STOP:STEP`` or ``NAME=v1,v2,…``; UserError in one line."""
    name, sep, spec = text.partition("=")
    if not sep or not name or not spec:
        raise UserError(f"--param {text!r}: give NAME=START:STOP:STEP or NAME=V1,V2,…")
    row = parameters.find(known or rows(), name.strip())
    if row.name == "strategy":
        raise UserError("--param strategy: sweep strategies with --strategy")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise UserError(f"--param {text!r}: a range is START:STOP:STEP")
        try:
            start, stop, step = (Decimal(p.strip()) for p in parts)
        except InvalidOperation:
            raise UserError(f"--param {text!r}: START, STOP and STEP must be numbers") from None
        if step <= 0 or stop < start:
            raise UserError(f"--param {text!r}: STEP must be positive and STOP not below START")
        count = int((stop - start) / step) + 1
        if count > MAX_RIDES:
            raise UserError(f"--param {text!r}: {count} values")
        texts = [str(start + i * step) for i in range(count)]
    else:
        texts = [t.strip() for t in spec.split(",")]
        if not all(texts):
            raise UserError(f"--param {text!r}: an empty value in the list")
    raws = tuple(dict.fromkeys(row.parse(t) for t in texts))     # checked against the bounds
    return Axis(row, raws)


def fixed(path, swept):
    """One-value axes from a parameter file: its values unlike the firmware's defaults,
    but for ``swept`` names and the strategy (``--strategy`` chooses)."""
    known = rows()
    return [Axis(row, (raw,)) for name, raw in parameters.file_values(path, known).items()
            if (row := parameters.find(known, name)).name not in swept and name != "strategy"
            and raw != row.default]


def seeds(text):
    """Board seeds from ``A-B`` or ``A``."""
    a, sep, b = text.partition("-")
    try:
        lo, hi = int(a), int(b) if sep else int(a)
    except ValueError:
        raise UserError(f"--seeds {text!r}: give A-B (board seeds, e.g. 1-4) or one seed") from None
    if lo < 0 or hi < lo:
        raise UserError(f"--seeds {text!r}: A-B with 0 <= A <= B")
    return list(range(lo, hi + 1))


def plan(axes, names, strategies, seed_list, road_shift=0):
    """Every ride, strategy-major, then scenario (``names``), seed and the axes' grid."""
    grid = list(itertools.product(*(a.raws for a in axes)))
    count = len(grid) * len(names) * len(strategies) * len(seed_list)
    if count > MAX_RIDES:
        raise UserError(f"{count} rides: more than {MAX_RIDES} in one sweep")
    swept = [a.name for a in axes]
    return [Ride(st, sc, seed, tuple(zip(swept, point)), road_shift)
            for st in strategies for sc in names for seed in seed_list for point in grid]
