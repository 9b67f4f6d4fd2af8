"""The damper's driver: the LORD Wonder Box (0-5 V in → 0-2 A closed-loop coil current),
or an ideal voltage source (Spencer 1997 drove his damper's model input in volts).

The W-Box current loop is first order: d(i)/dt = (g·v − i)/τ with the target clipped to
[0, i_max]. The coil dissipates i²·R (or v²/R behind a voltage source): ``coil_power``.
"""
import numpy as np
from numba.extending import register_jitable

from emulator.plant.layout import DRV, P_COIL_K, P_DRV_GAIN, P_DRV_IDEAL, P_DRV_MAX, P_DRV_RATE


@register_jitable
def target(p, cmd):
    """The output the driver settles to for the command cmd in volts."""
    return np.minimum(np.maximum(p[P_DRV_GAIN] * cmd, 0.0), p[P_DRV_MAX])


@register_jitable
def drive(s, p, cmd):
    """(driver output that eq 15 follows, its rate) for the command cmd in volts."""
    goal = target(p, cmd)
    ideal = p[P_DRV_IDEAL]
    out = ideal * goal + (1.0 - ideal) * s[DRV]
    return out, (1.0 - ideal) * p[P_DRV_RATE] * (goal - s[DRV])


@register_jitable
def coil_power(out, p):
    """Electrical power in the coil (W)."""
    return p[P_COIL_K] * out * out
