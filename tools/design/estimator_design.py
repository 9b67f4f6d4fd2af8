"""``mrs design estimator``: the observer's estimator (``firmware.estimator``) for a bike
on board revision 2 — its leverage from the bike's linkage, its crossover from rides.

- ``leverage``: the rear wheel's travel over the shock's stroke (the plant's linkage is
  linear, so is the estimator's), to the parameter's 0.001.
- ``est_blend`` = b: the complementary filter's corner at fs/(2π·2^b); below it the rate
  is the potentiometer's difference, above it the integrated relative acceleration. A
  lower corner trusts the accelerometers for longer (their bias and the saddle's lag
  behind the strut creep in); a higher one lets the potentiometer's noise, over a tick,
  through. b is where the rate's RMS error against the plant's strut is least, in
  proportion to the rate's spread, summed over emulated rides of the bike on a rev-2
  board: ISO 8608 C and D at 5 m/s, their road seeds shifted by DESIGN_SEED_SHIFT and
  the board's seed DESIGN_BOARD, so the design sees neither the bench's roads nor its
  board. Each ride's ADC codes, as the firmware read them, are replayed through the
  firmware's own ``sensing.Pipeline`` and ``Estimator`` at every b the parameter allows:
  the board's integer arithmetic, its quantisation and saturation in the figures.
"""
import dataclasses
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

import hal
from emulator.plant import layout as L
from emulator.plant.params import bike_damper, load_bike, vector
from firmware.estimator import Estimator
from firmware.params import BY_NAME
from firmware.sensing import Pipeline
from tools.bench import recording, scenarios
from tools.errors import UserError

ROADS = ("iso-c-5", "iso-d-5")
DESIGN_SEED_SHIFT = 2000
DESIGN_BOARD = 5
REVISION = 2
STRATEGY = "observer"           # the rides as the estimator will be used: feeding the law it designs


@dataclass
class Ride:
    """One design ride: what the estimator was fed each tick, and the plant's strut."""
    name: str
    signals: list               # per tick: the pipeline's stroke_um, a_saddle, a_rear, v_saddle, v_rel
    x_true: np.ndarray          # from tick 1: extension past the mean, µm at the wheel
    v_true: np.ndarray          # from tick 1: rate, mm/s at the wheel, extending positive
    period_ns: int
    settle: int


@dataclass
class Design:
    leverage_milli: int
    blend: int
    table: dict                 # b → [(v RMS mm/s, v sd mm/s, x RMS mm) per road]
    crossover_hz: dict          # b → Hz


def leverage(bike):
    """The bike's leverage in the parameter's units (0.001), as its plant row has it."""
    lever = vector(bike, bike_damper(bike))[L.P_LEVER]
    milli = round(1000 * lever)
    if not BY_NAME["leverage"].allows(milli):
        raise UserError(f"{bike.path}: a leverage of {lever:.3f} is outside the estimator's 1.000 .. 4.000")
    return milli, lever


def design_scenario(name):
    """A bench scenario with its road seed shifted by DESIGN_SEED_SHIFT."""
    sc = scenarios.SCENARIOS[name]
    return dataclasses.replace(sc, road={**sc.road, "seed": sc.road["seed"] + DESIGN_SEED_SHIFT})


def ride(bike_path, sc, board_seed, seconds, lever, revision=REVISION, booted=None):
    """What the estimator is fed on a ride of ``seconds`` of scenario ``sc`` with the
    observer (its ``leverage`` the bike's) on a board (its seed and revision) of a bike
    whose leverage is ``lever``; ``booted(app)`` runs after the boot."""
    codes, apps = [], []

    def instrument(board):
        scan = board.adc.scan

        def scanned():
            c = scan()
            codes.append(c)
            return c
        board.adc.scan = scanned

    def boot(app):
        apps.append(app)
        if booted:
            booted(app)
    block = recording.user_block(board_seed, STRATEGY, bike=bike_path, revision=revision,
                                 leverage=round(1000 * lever))
    rec = recording.ride(sc, STRATEGY, board_seed, seconds, block, instrument, booted=boot,
                         bike=bike_path, revision=revision)
    app = apps[0]
    pipe = Pipeline(app.offsets, app.period_ns, app.params["tick_hz"], revision)
    signals = []
    for c in codes:
        s = pipe.step(c)
        signals.append(SimpleNamespace(stroke_um=s.stroke_um, a_saddle=s.a_saddle, a_rear=s.a_rear,
                                       v_saddle=s.v_saddle, v_rel=s.v_rel))
    # a tick reads the codes the last frame left: tick k against the plant after frame k − 1
    n = min(len(codes), rec.frames) - 1
    truth = rec.obs[:n]
    x_true = -lever * 1e6 * truth[:, L.O_STROKE]
    return Ride(sc.name, signals[:n + 1], x_true - x_true[rec.settle:].mean(),
                -lever * 1e3 * truth[:, L.O_STROKE_VEL], app.period_ns, rec.settle)


def replay(r, leverage_milli, blend):
    """(x µm, v mm/s) the firmware's estimator gives on a ride's signals."""
    est = Estimator(r.period_ns, leverage_milli, blend)
    out = np.empty((len(r.signals), 2))
    for k, s in enumerate(r.signals):
        est.step(s)
        out[k] = est.x, est.v
    return out


def compare(r, est):
    """(x corr, x RMS mm, v corr, v RMS mm/s, v sd mm/s) of a replay against the plant's
    strut after the ride's settling, x about its mean (its corr NaN where x is held)."""
    keep = slice(r.settle, None)
    est = est[1:]                               # tick k against the truth after frame k − 1
    x, v = est[keep, 0], est[keep, 1]
    x_true, v_true = r.x_true[keep], r.v_true[keep]
    cx = float(np.corrcoef(x, x_true)[0, 1]) if x.any() else float("nan")
    return (cx, float(np.sqrt(np.mean((x - x.mean() - x_true) ** 2))) / 1000,
            float(np.corrcoef(v, v_true)[0, 1]), float(np.sqrt(np.mean((v - v_true) ** 2))), float(v_true.std()))


def least(table):
    """The shift whose rate error, in proportion to the rate's spread, sums least over the
    roads (a rough road's larger errors do not outvote a smooth one's)."""
    return min(table, key=lambda b: sum(rms / sd for rms, sd, _ in table[b]))


def design(bike_name, seconds):
    """The estimator's parameters for a bike (a name or a file): a Design."""
    bike = load_bike(bike_name)
    milli, lever = leverage(bike)
    span_um = hal.POT_TRAVEL_UM - hal.POT_TOPOUT_UM
    if bike["rear.shock_stroke_m"] * 1e6 > span_um:
        raise UserError(f"{bike.path}: a {bike['rear.shock_stroke_m'] * 1000:g} mm shock stroke is past what "
                        f"rev 2's potentiometer measures ({span_um / 1000:g} mm: its {hal.POT_TRAVEL_UM / 1000:g} "
                        f"mm track, mounted {hal.POT_TOPOUT_UM / 1000:g} mm in)")
    p = BY_NAME["est_blend"]
    shifts = range(p.min, p.max + 1)
    table = {b: [] for b in shifts}
    period_ns = None
    for name in ROADS:
        r = ride(str(bike.path), design_scenario(name), DESIGN_BOARD, seconds, lever)
        period_ns = r.period_ns
        for b in shifts:
            _, x_rms, _, v_rms, v_sd = compare(r, replay(r, milli, b))
            if not v_sd > 0:
                raise UserError(f"{bike.path}: the strut did not move on the {name} design ride")
            table[b].append((v_rms, v_sd, x_rms))
    best = least(table)
    fs = 1e9 / period_ns
    return Design(milli, best, table, {b: fs / (2 * np.pi * 2 ** b) for b in shifts})
