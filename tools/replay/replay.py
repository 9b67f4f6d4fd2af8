"""``mrs logs replay``: a ride log made into a bench scenario — the road reconstructed
(``tools.replay.road``), the speed read off the log, written as a road file the bench
and the sweep ride (``mrs bench --road FILE``) — and the ride ridden again on it to see
that the reconstruction gives back the ride (``ride_again``).
"""
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

import hal
from emulator.plant import layout as L
from emulator.plant.params import bike_damper, load_bike, vector
from firmware import params as table
from tools.bench import recording, scenarios
from tools.replay import road
from tools.errors import UserError

MIN_CORRELATION = 0.5        # below it the two wheels' roads do not line up: no speed to trust
EDGE_S = 2.0
# what the bench sets itself (its tick, its log) or the rider's board alone needs
SKIPPED = ("tick_hz", "log_hz", "log_auto", "strategy", "watchdog")


@dataclass
class Replay:
    name: str
    revision: int
    rate_hz: float
    duration_s: float
    speed_ms: float
    correlation: float           # of the two wheels' roads at the lag found
    both: bool                   # both wheels' readings averaged (else the front's alone)
    roads: object                # road.Roads
    x: np.ndarray
    z: np.ndarray
    notes: list = field(default_factory=list)

    @property
    def rms_mm(self):
        return float(1000 * np.nanstd(self.z))

    def scenario(self, duration_s=None):
        return scenarios.profile(self.name, self.x, self.z, self.speed_ms, duration_s or self.duration_s, 0.0)

    def write(self, path):
        scenarios.write_csv(path, self.x, self.z, [f"mrs logs replay of {self.name}"] + self.notes,
                            self.speed_ms)


def replay(rf, name, bike_path, speed=None):
    """The replay of ride file ``rf`` (named ``name``) on the bike of ``bike_path``; the
    speed read off the log, or ``speed`` (m/s) where it is given."""
    if speed is not None and not 0.5 <= speed <= 20.0:
        raise UserError(f"--speed {speed} m/s is out of range (0.5 to 20)")
    road.check(rf, name)
    bike = load_bike(bike_path)
    p = vector(bike, bike_damper(bike))
    roads = road.reconstruct(rf, p)
    wheelbase = bike["geometry.wheelbase_m"]
    notes = []
    both = rf.record_hz >= road.ALIASED_BELOW_HZ or roads.rear_by_stroke
    if roads.rear_by_stroke:
        notes.append(f"logged at {rf.record_hz:.0f} Hz: the rear axle's transients alias below "
                     f"{road.ALIASED_BELOW_HZ} Hz, so the rear wheel's road is the frame's plus the shock's "
                     "stroke (log at the tick rate for the best: mrs param set log_hz 1000)")
    if not both:
        if speed is None:
            raise UserError(f"{name}: logged at {rf.record_hz:.0f} Hz on a board without a stroke sensor, where "
                            "the rear axle's transients alias and the speed cannot be read off the wheels' lag: "
                            "log at the tick rate (mrs param set log_hz 1000) and ride again, or give --speed M/S")
        notes.append(f"logged at {rf.record_hz:.0f} Hz: the rear axle's transients alias below "
                     f"{road.ALIASED_BELOW_HZ} Hz, so the road is the front wheel's alone and the speed "
                     "the one given")
    if speed is None:
        speed, peak = road.speed(roads, wheelbase)
        if peak < MIN_CORRELATION:
            raise UserError(f"{name}: the rear wheel's road does not follow the front's (correlation "
                            f"{peak:.2f} at best): no speed can be read off this ride (a wheel in the air, "
                            "or a sensor beyond its range most of the ride); give --speed M/S")
    else:
        peak = float("nan")
        if both:
            notes.append("the speed is the one given, not read off the log")
    if rf.revision == 1:
        notes.append("revision 1: the ±2 g axle sensors clip on rough ground; the road is good where "
                     "they did not (docs/replay.md gives the accuracy)")
    if roads.saturated > 0.001:
        notes.append(f"{roads.saturated:.1%} of the records had a sensor beyond its full scale: where it "
                     "clipped the road is restored from the records around, not measured")
    if roads.airborne > 0.001:
        notes.append(f"a wheel was in the air for {roads.airborne:.1%} of the ride: the axle's path is "
                     "written there, not the ground")
    x, z = road.profile(roads, speed, wheelbase, both)
    z = z - np.interp(0.0, x, z)             # the front wheel starts at height 0, at rest
    return Replay(name, rf.revision, rf.record_hz, rf.duration_s, speed, peak, both, roads, x, z, notes)


def ride_again(rf, rp, bike_path, seed=1):
    """The logged ride ridden again on its replay: the same board revision, strategy and
    setup (the log's, ``setup``), on the bench. Returns (logged stroke, replayed stroke)
    in mm at the log's records, each band-passed to 0.5-20 Hz (the replay's band) and
    EDGE_S left out at either end (where the road's zero-phase filters start and stop,
    and the bike settles from rest: on ISO C at 5 m/s those seconds took the stroke's
    difference from 3.7 % to 22 %), or None on a board without a stroke sensor."""
    if hal.BOARDS[rf.revision].stroke_channel is None:
        return None
    strategy, values = setup(rf)
    block = recording.user_block(seed, strategy, bike=bike_path, revision=rf.revision, **values)
    rec = recording.ride(rp.scenario(), strategy, seed, rp.duration_s, block, bike=bike_path,
                         revision=rf.revision)
    period = rec.board.period.seconds
    ticks = np.round((rf.t - rf.t[0]) / period).astype(int)
    ticks = ticks[ticks < len(rec.obs)]
    replayed = rec.obs[ticks, L.O_STROKE] * 1000.0
    logged = rf.stroke_mm[:len(ticks)]
    sos = signal.butter(4, (0.5, min(20.0, 0.45 * rf.record_hz)), "bandpass", fs=rf.record_hz, output="sos")
    edge = int(EDGE_S * rf.record_hz)
    return tuple(signal.sosfiltfilt(sos, s - s.mean())[edge:len(s) - edge] for s in (logged, replayed))


def setup(rf):
    """(strategy, {name: raw}) of the log's setup page that this firmware's bench can
    ride: the values unlike the defaults, SKIPPED aside; one line for a log without a
    setup page, or one naming a strategy, a parameter or a value this firmware lacks."""
    if rf.setup is None:
        raise UserError("the log has no setup page (a firmware before format 1's setup pages): the rider's "
                        "setting is not known; update the firmware and ride again")
    strategy = rf.strategy_name
    if strategy not in table.STRATEGIES:
        raise UserError(f"the log's strategy ({strategy}) is not one this mrs knows: update mrs")
    values = {}
    for name, raw in rf.setup.items():
        p = table.BY_NAME.get(name)
        if p is None:
            raise UserError(f"the log's setup holds {name}, which this mrs does not know: update mrs")
        if name in SKIPPED or int(raw) == p.default:
            continue
        if not p.allows(int(raw)):
            raise UserError(f"the log's setup has {name} = {raw}, outside this firmware's {p.span()}: update mrs")
        values[name] = int(raw)
    return strategy, values
