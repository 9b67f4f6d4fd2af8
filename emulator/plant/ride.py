"""What a bike rides through: a road at a speed and a rider, as plant inputs over time."""
from dataclasses import dataclass, field

import numpy as np

from emulator.plant import layout as L
from emulator.plant.road import Flat
from emulator.plant.rider import Still


@dataclass
class Ride:
    """Road under the wheels at ``speed_ms`` (front wheel at ``start_m`` at t = 0) and rider."""
    road: object = field(default_factory=Flat)
    speed_ms: float = 5.0
    rider: object = field(default_factory=Still)
    start_m: float = 0.0

    def inputs(self, t, wheelbase_m):
        """Input vectors (len(t), NINPUT) at times t: the rear wheel is one wheelbase behind."""
        t = np.asarray(t, dtype=float)
        xf = self.start_m + self.speed_ms * t
        xr = xf - wheelbase_m
        out = np.empty(t.shape + (L.NINPUT,))
        out[..., L.RF], slope_f = self.road.profile(xf)
        out[..., L.RR], slope_r = self.road.profile(xr)
        out[..., L.RFD] = self.speed_ms * slope_f
        out[..., L.RRD] = self.speed_ms * slope_r
        out[..., L.C1], out[..., L.C2], out[..., L.C3] = self.rider.forces(t)
        return out


@dataclass
class Replay:
    """A ride of ``duration_s`` ridden over and over (``loop``), or once and then at
    rest where it ended: the road under the wheels held, its rates and the rider's
    forces zero. With ``loop`` the road starts again from its beginning (a step of the
    road's height when the profile does not end where it began)."""
    ride: object
    duration_s: float
    loop: bool = False

    def inputs(self, t, wheelbase_m):
        t = np.asarray(t, dtype=float)
        if self.loop:
            return self.ride.inputs(np.mod(t, self.duration_s), wheelbase_m)
        out = self.ride.inputs(np.minimum(t, self.duration_s), wheelbase_m)
        still = t >= self.duration_s
        out[still, L.RFD] = 0.0
        out[still, L.RRD] = 0.0
        out[still, L.C1:] = 0.0
        return out
