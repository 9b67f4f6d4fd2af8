"""Static equilibrium of the bicycle on a flat road, solved analytically.

At rest the damper's Bouc-Wen and inner-spring forces cancel (ẏ = 0 ⇒ α·z = −k0·(x − y))
and the strut carries only its springs and the accumulator k1·(x − x0). Forces and the
pitch moment about the reference point then give the load split by the lever rule,
    F_f + F_r = m·g,    arm1(φ)·F_f + arm4(φ)·F_r = m·g·arm_g(φ),
each strut's compression follows from its (monotonic) spring law, each tyre's from its
load, and φ from the two attachment heights — one scalar root in φ (the lever arms depend
on it), found by bracketing.
"""
import numpy as np
from scipy.optimize import brentq

from emulator.plant import wonder_box
from emulator.plant.layout import (DRV, NSTATE, P_F_AX, P_F_AZ, P_G, P_G_AX, P_G_AZ, P_K1,
                                   P_KF, P_KS, P_KT, P_LEVER, P_M2, P_M3, P_MR, P_PF, P_PS,
                                   P_R_AX, P_R_AZ, P_TRAVEL_F, P_TRAVEL_R, P_X0, PHI, U, Y,
                                   Z2, Z3, ZBW, ZR)
from emulator.plant.bicycle import stops


def _dz(ax, az, phi):
    return ax * np.sin(phi) + az * (np.cos(phi) - 1.0)


def _arm(ax, az, phi):
    return ax * np.cos(phi) - az * np.sin(phi)


def loads(p, phi):
    """(front, rear) strut forces at the wheels that hold the sprung mass at pitch φ."""
    w = p[P_MR] * p[P_G]
    a1, a4 = _arm(p[P_F_AX], p[P_F_AZ], phi), _arm(p[P_R_AX], p[P_R_AZ], phi)
    ag = _arm(p[P_G_AX], p[P_G_AZ], phi)
    ff = w * (ag - a4) / (a1 - a4)
    return ff, w - ff


def compressions(p, ff, fr):
    """Front and rear wheel compressions carrying the strut forces ff, fr."""
    travel_f, travel_r, lever = p[P_TRAVEL_F], p[P_TRAVEL_R], p[P_LEVER]

    def front(c):
        return p[P_PF] + p[P_KF] * c + stops(c, travel_f, p) - ff

    def rear(c):
        s = c / lever
        return (p[P_PS] + p[P_KS] * s + p[P_K1] * (s + p[P_X0])) / lever + stops(c, travel_r, p) - fr

    return (brentq(front, -0.05, 2 * travel_f, xtol=1e-14),
            brentq(rear, -0.05, 2 * travel_r, xtol=1e-14))


def equilibrium(p, cmd=0.0):
    """The state (NSTATE,) at rest on a flat road at height 0, command cmd held."""
    def sides(phi):
        ff, fr = loads(p, phi)
        cf, cr = compressions(p, ff, fr)
        z2 = -(ff + p[P_M2] * p[P_G]) / p[P_KT]
        z3 = -(fr + p[P_M3] * p[P_G]) / p[P_KT]
        return z2 - cf, z3 - cr, z2, z3, cr

    def mismatch(phi):
        z1, z4, *_ = sides(phi)
        return (_dz(p[P_F_AX], p[P_F_AZ], phi) - _dz(p[P_R_AX], p[P_R_AZ], phi)) - (z1 - z4)

    phi = brentq(mismatch, -0.3, 0.3, xtol=1e-15)
    z1, z4, z2, z3, cr = sides(phi)
    s = np.zeros(NSTATE)
    s[ZR] = z1 - _dz(p[P_F_AX], p[P_F_AZ], phi)
    s[PHI] = phi
    s[Z2], s[Z3] = z2, z3
    s[Y] = -cr / p[P_LEVER]
    s[ZBW] = 0.0
    s[DRV] = s[U] = wonder_box.target(p, cmd)
    return s
