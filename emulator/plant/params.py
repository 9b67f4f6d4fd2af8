"""Parameter sets of the plant: bikes and dampers, as TOML data files.

Every value is a table ``{ value = …, unit = "…", source = "…" }`` so that each number
carries where it comes from (a datasheet, a paper, or ``estimate: …``); optional ``min``
and ``max`` say the range the value is known to lie in (the bounds ``mrs identify grey``
fits within). ``load_bike`` and
``load_damper`` take a name from ``data/`` or a path, check every key against the schema
below (present, a number, physical) and raise ``ParamError`` naming the file and the key.
``vector`` turns a (bike, damper) pair into the parameter row of ``layout``.
"""
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from emulator.plant import layout as L

DATA = Path(__file__).with_name("data")


class ParamError(ValueError):
    """A parameter file is missing, malformed or non-physical."""


POSITIVE, NONNEGATIVE, ANY = "positive", "non-negative", "any"

BIKE_SCHEMA = {
    "mass.sprung_kg": POSITIVE, "mass.pitch_inertia_kgm2": POSITIVE,
    "mass.front_unsprung_kg": POSITIVE, "mass.rear_unsprung_kg": POSITIVE,
    "mass.gravity_ms2": POSITIVE,
    "geometry.wheelbase_m": POSITIVE,
    "geometry.r1_m": POSITIVE, "geometry.alpha_1r_deg": ANY,
    "geometry.r3_m": POSITIVE, "geometry.alpha_2r_deg": ANY,
    "geometry.r_mg_m": NONNEGATIVE, "geometry.alpha_mg_deg": ANY,
    "fork.rate_n_per_m": POSITIVE, "fork.preload_n": NONNEGATIVE,
    "fork.damping_ns_per_m": NONNEGATIVE, "fork.travel_m": POSITIVE,
    "rear.wheel_travel_m": POSITIVE, "rear.shock_stroke_m": POSITIVE,
    "rear.wheel_rate_n_per_m": POSITIVE, "rear.spring_preload_n": NONNEGATIVE,
    "stops.engage_m": POSITIVE, "stops.bump_k_n_per_m": POSITIVE,
    "stops.bump_k3_n_per_m3": NONNEGATIVE, "stops.topout_k_n_per_m": POSITIVE,
    "stops.topout_k3_n_per_m3": NONNEGATIVE,
    "tyre.rate_n_per_m": POSITIVE, "tyre.damping_ns_per_m": NONNEGATIVE,
}
DAMPER_SCHEMA = {
    "body.stroke_m": POSITIVE,
    "model.c0a": POSITIVE, "model.c0b": NONNEGATIVE, "model.k0": NONNEGATIVE,
    "model.c1a": POSITIVE, "model.c1b": NONNEGATIVE, "model.k1": NONNEGATIVE,
    "model.x0": ANY, "model.alpha_a": NONNEGATIVE, "model.alpha_b": NONNEGATIVE,
    "model.gamma": POSITIVE, "model.beta": ANY, "model.A": POSITIVE, "model.n": POSITIVE,
    "model.eta": POSITIVE,
    "driver.gain": POSITIVE, "driver.output_max": POSITIVE, "driver.tau_s": NONNEGATIVE,
    "driver.coil_ohm": POSITIVE, "driver.command_max_v": POSITIVE,
}
DRIVERS = ("wonder-box", "voltage")


@dataclass(frozen=True)
class ParamSet:
    """A checked parameter file: its name, kind, text fields and numeric values."""
    name: str
    path: Path
    kind: str
    text: dict
    values: dict
    limits: dict = field(default_factory=dict)     # key → (min, max) where the file gives them

    def __getitem__(self, key):
        return self.values[key]


def names(kind):
    """The parameter sets shipped in ``data/`` of a kind ("bike" or "damper")."""
    return sorted(p.stem for p in DATA.glob("*.toml") if _read(p).get("kind") == kind)


_PARSED = {}


def _read(path):
    """A parameter file's document, parsed once per version of the file (every board
    builds a plant from the same few files; callers only read the document)."""
    try:
        st = Path(path).stat()
        key = (str(Path(path).resolve()), st.st_mtime_ns, st.st_size)
        doc = _PARSED.get(key)
        if doc is None:
            with open(path, "rb") as fh:
                doc = _PARSED[key] = tomllib.load(fh)
        return doc
    except OSError as e:
        raise ParamError(f"{path}: cannot read ({e.strerror})") from None
    except tomllib.TOMLDecodeError as e:
        raise ParamError(f"{path}: not valid TOML ({e})") from None


def _resolve(name_or_path, kind, base=None):
    p = Path(name_or_path)
    if base is not None and not p.is_absolute() and (Path(base) / p).exists():
        return Path(base) / p
    if p.suffix == ".toml" or p.exists():
        return p
    candidate = DATA / f"{name_or_path}.toml"
    if candidate.exists() and _read(candidate).get("kind") == kind:
        return candidate
    raise ParamError(f"unknown {kind} '{name_or_path}'; valid: {', '.join(names(kind))}")


def _load(name_or_path, kind, schema, text_keys):
    path = _resolve(name_or_path, kind)
    doc = _read(path)
    if doc.get("kind") != kind:
        raise ParamError(f"{path}: key 'kind' must be \"{kind}\"")
    values, limits = {}, {}
    for key, rule in schema.items():
        section, field = key.split(".")
        entry = doc.get(section, {}).get(field) if isinstance(doc.get(section), dict) else None
        if entry is None:
            raise ParamError(f"{path}: missing key '{key}'")
        if not isinstance(entry, dict) or "value" not in entry or "source" not in entry:
            raise ParamError(f"{path}: key '{key}' must be {{ value = …, source = \"…\" }}")
        v = entry["value"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ParamError(f"{path}: key '{key}' must be a finite number, not {v!r}")
        if rule == POSITIVE and v <= 0 or rule == NONNEGATIVE and v < 0:
            raise ParamError(f"{path}: key '{key}' must be {rule}, not {v}")
        values[key] = float(v)
        lo, hi = entry.get("min", -math.inf), entry.get("max", math.inf)
        for bound in (lo, hi):
            if isinstance(bound, bool) or not isinstance(bound, (int, float)) or math.isnan(bound):
                raise ParamError(f"{path}: key '{key}': min and max must be numbers, not {bound!r}")
        if "min" in entry or "max" in entry:
            if not lo <= v <= hi:
                raise ParamError(f"{path}: key '{key}' = {v} lies outside its min {lo} .. max {hi}")
            limits[key] = (float(lo), float(hi))
    text = {}
    for key in text_keys:
        section, field = key.split(".")
        v = doc.get(section, {}).get(field)
        if not isinstance(v, str):
            raise ParamError(f"{path}: missing key '{key}' (a string)")
        text[key] = v
    return ParamSet(path.stem, path, kind, text, values, limits)


def load_damper(name_or_path):
    d = _load(name_or_path, "damper", DAMPER_SCHEMA, ("driver.kind",))
    if d.text["driver.kind"] not in DRIVERS:
        raise ParamError(f"{d.path}: key 'driver.kind' must be one of {', '.join(DRIVERS)}")
    if d["model.n"] != 2:
        raise ParamError(f"{d.path}: key 'model.n' must be 2 (the exact Bouc-Wen flow is for n = 2)")
    if abs(d["model.beta"]) > d["model.gamma"]:
        raise ParamError(f"{d.path}: key 'model.beta' must satisfy |beta| <= gamma (a passive damper)")
    if d.text["driver.kind"] == "wonder-box" and d["driver.tau_s"] <= 0:
        raise ParamError(f"{d.path}: key 'driver.tau_s' must be positive for a wonder-box")
    return d


def load_bike(name_or_path):
    b = _load(name_or_path, "bike", BIKE_SCHEMA, ("rear.damper",))
    if b["stops.engage_m"] >= min(b["fork.travel_m"], b["rear.wheel_travel_m"]):
        raise ParamError(f"{b.path}: key 'stops.engage_m' must be shorter than the travel")
    return b


def bike_damper(bike):
    """The damper a bike's ``rear.damper`` names: a shipped name, or a file path taken
    relative to the bike's own file (an identified bike and its damper travel together)."""
    return load_damper(_resolve(bike.text["rear.damper"], "damper", base=bike.path.parent))


def damper_vector(d, p=None):
    """Fill the damper's slots of a parameter row."""
    p = np.zeros(L.NPARAM) if p is None else p
    for slot, key in ((L.P_C0A, "c0a"), (L.P_C0B, "c0b"), (L.P_K0, "k0"), (L.P_C1A, "c1a"),
                      (L.P_C1B, "c1b"), (L.P_K1, "k1"), (L.P_X0, "x0"), (L.P_ALA, "alpha_a"),
                      (L.P_ALB, "alpha_b"), (L.P_GAMMA, "gamma"), (L.P_BETA, "beta"),
                      (L.P_A, "A"), (L.P_ETA, "eta")):
        p[slot] = d["model." + key]
    ideal = d.text["driver.kind"] == "voltage"
    r = d["driver.coil_ohm"]
    p[L.P_DRV_GAIN] = d["driver.gain"]
    p[L.P_DRV_MAX] = d["driver.output_max"]
    p[L.P_DRV_IDEAL] = 1.0 if ideal else 0.0
    p[L.P_DRV_RATE] = 0.0 if ideal else 1.0 / d["driver.tau_s"]
    p[L.P_COIL_K] = 1.0 / r if ideal else r
    return p


def vector(bike, damper):
    """The parameter row (NPARAM,) of a bike fitted with a damper."""
    b = bike
    p = damper_vector(damper)

    def arm(r, deg):
        a = math.radians(b[deg])
        return b[r] * math.cos(a), b[r] * math.sin(a)

    lever = b["rear.wheel_travel_m"] / b["rear.shock_stroke_m"]
    p[L.P_MR] = b["mass.sprung_kg"]
    p[L.P_J] = b["mass.pitch_inertia_kgm2"]
    p[L.P_M2] = b["mass.front_unsprung_kg"]
    p[L.P_M3] = b["mass.rear_unsprung_kg"]
    p[L.P_G] = b["mass.gravity_ms2"]
    p[L.P_F_AX], p[L.P_F_AZ] = arm("geometry.r1_m", "geometry.alpha_1r_deg")
    p[L.P_R_AX], p[L.P_R_AZ] = arm("geometry.r3_m", "geometry.alpha_2r_deg")
    p[L.P_G_AX], p[L.P_G_AZ] = arm("geometry.r_mg_m", "geometry.alpha_mg_deg")
    p[L.P_KF] = b["fork.rate_n_per_m"]
    p[L.P_PF] = b["fork.preload_n"]
    p[L.P_DF] = b["fork.damping_ns_per_m"]
    p[L.P_TRAVEL_F] = b["fork.travel_m"]
    p[L.P_LEVER] = lever
    p[L.P_KS] = b["rear.wheel_rate_n_per_m"] * lever * lever
    p[L.P_PS] = b["rear.spring_preload_n"]
    p[L.P_TRAVEL_R] = b["rear.wheel_travel_m"]
    p[L.P_BS_K] = b["stops.bump_k_n_per_m"]
    p[L.P_BS_K3] = b["stops.bump_k3_n_per_m3"]
    p[L.P_BS_ENGAGE] = b["stops.engage_m"]
    p[L.P_TO_K] = b["stops.topout_k_n_per_m"]
    p[L.P_TO_K3] = b["stops.topout_k3_n_per_m3"]
    p[L.P_KT] = b["tyre.rate_n_per_m"]
    p[L.P_CT] = b["tyre.damping_ns_per_m"]
    return p
