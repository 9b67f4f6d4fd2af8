"""The bench's scenarios (tools/scenarios.toml) and roads from CSV files, as plant Rides."""
import csv
import functools
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from emulator.plant.ride import Ride
from emulator.plant.rider import Braking, Pedalling, Still
from emulator.plant.road import Flat, HalfSineBump, Iso8608, Profile
from tools.errors import UserError

FILE = Path(__file__).with_name("scenarios.toml")


class Roots:
    """A root garden: seeded half-sine roots of 30-80 mm, 0.1-0.2 m long, 0.3-1.2 m apart."""

    def __init__(self, seed, count, start_m):
        rng = np.random.default_rng(seed)
        x = start_m
        self.bumps = []
        for _ in range(count):
            length = rng.uniform(0.1, 0.2)
            self.bumps.append(HalfSineBump(rng.uniform(0.03, 0.08), length, x))
            x += length + rng.uniform(0.3, 1.2)

    def profile(self, x):
        parts = [b.profile(x) for b in self.bumps]
        return sum(p[0] for p in parts), sum(p[1] for p in parts)

    def height(self, x):
        return self.profile(x)[0]

    def slope(self, x):
        return self.profile(x)[1]


def drop(height_m, start_m):
    """A ledge: flat, then down by height_m over 1 cm, then flat."""
    return Profile([-1e3, start_m, start_m + 0.01, 1e4], [0.0, 0.0, -height_m, -height_m])


ROADS = {
    "flat": lambda: Flat(),
    "iso8608": lambda **k: Iso8608(k["class"], seed=k["seed"]),
    "bump": lambda **k: HalfSineBump(k["height_m"], k["length_m"], k["start_m"]),
    "drop": lambda **k: drop(k["height_m"], k["start_m"]),
    "roots": lambda **k: Roots(k["seed"], k["count"], k["start_m"]),
}
RIDERS = {
    "still": lambda: Still(),
    "pedalling": lambda **k: Pedalling(**k),
    "braking": lambda **k: Braking(**k),
}


@dataclass(frozen=True)
class Scenario:
    name: str
    road: dict
    speed_ms: float
    duration_s: float
    rider: dict

    @property
    def pedalling(self):
        return self.rider.get("kind") == "pedalling"

    def ride(self):
        road = dict(self.road)
        rider = dict(self.rider)
        return Ride(road=ROADS[road.pop("kind")](**road), speed_ms=self.speed_ms,
                    rider=RIDERS[rider.pop("kind")](**rider))


def load():
    doc = tomllib.loads(FILE.read_text())
    return {name: Scenario(name, s["road"], float(s["speed_ms"]), float(s["duration_s"]),
                           s.get("rider", {"kind": "still"}))
            for name, s in doc.items()}


SCENARIOS = load()


def pick(names):
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        raise UserError(f"unknown scenario '{unknown[0]}'; valid: {', '.join(SCENARIOS)}")
    return [SCENARIOS[n] for n in names]


HEADER_KEYS = ("speed_ms", "start_m")
ROAD_PREFIX = "road:"


def named(name):
    """A scenario by the name a sweep's rides carry: the bench's own, or ``road:PATH``, a
    road file (ridden at its own speed_ms)."""
    if name.startswith(ROAD_PREFIX):
        path = name[len(ROAD_PREFIX):]
        try:
            stat = Path(path).stat()
        except OSError as e:
            raise UserError(f"--road {path}: cannot read ({e.strerror})") from None
        return _road_file(path, stat.st_mtime_ns, stat.st_size)
    return pick([name])[0]


@functools.lru_cache(maxsize=16)
def _road_file(path, _mtime_ns, _size):
    """A road file read once a process while it is unchanged: a worker rides many rides
    of it (an hour's road file is 700 000 lines)."""
    return from_csv(path)


def short(name):
    """A scenario's name for a file name or a table: a road file's stem."""
    return Path(name[len(ROAD_PREFIX):]).stem if name.startswith(ROAD_PREFIX) else name


def from_csv(path, speed_ms=None, duration_s=None):
    """A scenario from a road file: ``# key = value`` lines first (optional: ``speed_ms``,
    the speed to ride it at unless ``speed_ms`` is given, and ``start_m``, where the front
    wheel starts, else at the first point), then the header ``x_m,z_m``, then distance
    and height in metres, distance increasing. Every mistake names the file and the line."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise UserError(f"--road {path}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise UserError(f"--road {path}: not a text file") from None
    lines = text.splitlines()
    given = {}
    first = 0
    while first < len(lines) and lines[first].startswith("#"):
        key, sep, value = lines[first][1:].partition("=")
        if sep and key.strip() in HEADER_KEYS:
            try:
                given[key.strip()] = float(value)
            except ValueError:
                raise UserError(f"{path}:{first + 1}: {key.strip()} is not a number") from None
        first += 1
    rows = list(csv.reader(lines[first:]))
    if not rows or [c.strip() for c in rows[0]] != ["x_m", "z_m"]:
        raise UserError(f"{path}:{first + 1}: the header must be x_m,z_m")
    xs, zs = [], []
    for line, row in enumerate(rows[1:], start=first + 2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 2:
            raise UserError(f"{path}:{line}: expected 2 values (x_m,z_m), got {len(row)}")
        try:
            x, z = float(row[0]), float(row[1])
        except ValueError:
            raise UserError(f"{path}:{line}: not a number: {','.join(row)}") from None
        if not (np.isfinite(x) and np.isfinite(z)):
            raise UserError(f"{path}:{line}: not a finite number: {','.join(row)}")
        if xs and x <= xs[-1]:
            raise UserError(f"{path}:{line}: x_m must increase ({x} after {xs[-1]})")
        xs.append(x)
        zs.append(z)
    if len(xs) < 2:
        raise UserError(f"{path}: needs at least two points")
    where = "--speed"
    if speed_ms is None:
        speed_ms, where = given.get("speed_ms"), f"{path}: speed_ms"
    if speed_ms is None:
        raise UserError(f"--road {path}: the file gives no speed_ms: give mrs bench --speed M/S, or write a "
                        "'# speed_ms = V' line before its header")
    if not (0.5 <= speed_ms <= 20.0):
        raise UserError(f"{where} {speed_ms} m/s is out of range (0.5 to 20)")
    start = given.get("start_m", xs[0])
    return profile(path.stem, xs, zs, speed_ms, duration_s or max(1.0, (xs[-1] - start) / speed_ms), start)


def profile(name, x, z, speed_ms, duration_s, start_m):
    """A scenario of a drawn or measured road (heights ``z`` at distances ``x``, m), the
    front wheel starting at ``start_m``, no rider forces."""
    return CsvScenario(name, {"kind": "profile", "x": list(x), "z": list(z), "start_m": start_m}, speed_ms,
                       duration_s, {"kind": "still"})


def write_csv(path, x, z, notes, speed_ms, start_m=0.0):
    """A road file ``from_csv`` reads: ``notes`` (lines) and the speed and start as
    ``#`` lines, then x_m,z_m in metres (to the micrometre)."""
    head = [f"# {line}" for line in notes] + [f"# speed_ms = {speed_ms:.4f}", f"# start_m = {start_m:.4f}"]
    body = "\n".join(f"{a:.4f},{b:.6f}" for a, b in zip(x, z))
    Path(path).write_text("\n".join(head + ["x_m,z_m", body]) + "\n")


class CsvScenario(Scenario):
    def ride(self):
        return Ride(road=Profile(self.road["x"], self.road["z"]), speed_ms=self.speed_ms,
                    start_m=self.road.get("start_m", self.road["x"][0]))
