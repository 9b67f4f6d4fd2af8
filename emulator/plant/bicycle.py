"""The bicycle of seed eqs (1)-(8) with the MR rear strut, the fork, bump stops and tyres.

Generalised coordinates: heave ``zr`` and pitch ``phi`` of frame + rider, front and rear
unsprung masses ``z2``, ``z3`` (deviations from the reference geometry, see ``layout``).
A body point at horizontal offset a_x and height a_z from the frame's reference point
moves by a_x·sin φ + a_z·(cos φ − 1), which is eqs (7)-(8) with r = |(a_x, a_z)| and the
paper's angle; its lever arm is the derivative a_x·cos φ − a_z·sin φ (virtual work), so the
moment equation (4) and the heave equation (1) come from one potential and the model
conserves energy exactly (the energy-balance test checks it).

What a real bike adds to the seed's model (docs/plant.md):
- front strut: linear spring with preload + linear damper (the fork is passive);
- rear strut: coil spring + MR damper acting on the shock, which moves 1/L of the wheel
  (L = leverage ratio, wheel travel / shock stroke); the damper's force at the wheel is f/L;
- both struts: progressive bump stop (k·e + k3·e³) over the last ``engage`` metres of
  travel and beyond, and a top-out stop of the same shape at full extension;
- tyres: a spring-damper that only pushes (no tension; force 0 once the wheel leaves);
- rider forces C1 (bars, at the front point), C2 (saddle, at the rear point) and C3
  (pedals, at the reference point), positive downwards, as in eqs (1) and (4).
"""
import numpy as np
from numba.extending import register_jitable

from emulator.plant import mr_damper, wonder_box
from emulator.plant.layout import (
    C1, C2, C3, DRV, E_COIL, E_DISS, E_FIELD, E_MR, E_RIDER, E_ROAD, O_ACC_BARS,
    O_ACC_FRONT_AXLE, O_ACC_REAR_AXLE, O_ACC_SADDLE, O_COIL_W, O_DAMPER_F, O_DAMPER_W,
    O_DRIVE, O_PHI_ACC, O_STROKE, O_STROKE_VEL, O_TRAVEL_F, O_TRAVEL_R, O_TYRE_F, O_TYRE_R,
    P_A, P_ALA, P_ALB, P_BS_ENGAGE, P_BS_K, P_BS_K3, P_CT, P_DF, P_ETA, P_F_AX, P_F_AZ, P_G,
    P_G_AX, P_G_AZ, P_J, P_KF, P_KS, P_KT, P_LEVER, P_M2, P_M3, P_MR, P_PF, P_PS, P_R_AX,
    P_R_AZ, P_TO_K, P_TO_K3, P_TRAVEL_F, P_TRAVEL_R, P_K0, P_K1, P_X0, PHI, RF, RFD, RR, RRD, U, VPHI, VZ2,
    VZ3, VZR, Y, Z2, Z3, ZBW, ZR)


@register_jitable
def point(s, ax, az, sphi, cphi):
    """(displacement, velocity, lever arm) of a body point of the frame."""
    arm = ax * cphi - az * sphi
    return s[ZR] + ax * sphi + az * (cphi - 1.0), s[VZR] + arm * s[VPHI], arm


@register_jitable
def site_velocities(s, p, v):
    """Vertical velocities into ``v`` of the four sites whose accelerations the plant
    observes (O_ACC_FRONT_AXLE, O_ACC_BARS, O_ACC_SADDLE, O_ACC_REAR_AXLE, in that
    order): their change over a tick is the tick's mean acceleration, exactly."""
    sphi = np.sin(s[PHI])
    cphi = np.cos(s[PHI])
    v[0] = s[VZ2]
    v[1] = point(s, p[P_F_AX], p[P_F_AZ], sphi, cphi)[1]
    v[2] = point(s, p[P_R_AX], p[P_R_AZ], sphi, cphi)[1]
    v[3] = s[VZ3]


@register_jitable
def stops(c, travel, p):
    """Bump-stop (compression beyond travel − engage) and top-out (c < 0) force, N."""
    eb = np.maximum(c - (travel - p[P_BS_ENGAGE]), 0.0)
    et = np.maximum(-c, 0.0)
    return p[P_BS_K] * eb + p[P_BS_K3] * eb * eb * eb - p[P_TO_K] * et - p[P_TO_K3] * et * et * et


@register_jitable
def rear_stroke(s, p):
    """(shock compression, its rate) from the rear wheel's travel through the leverage."""
    sphi = np.sin(s[PHI])
    cphi = np.cos(s[PHI])
    z4, v4, _ = point(s, p[P_R_AX], p[P_R_AZ], sphi, cphi)
    return (s[Z3] - z4) / p[P_LEVER], (s[VZ3] - v4) / p[P_LEVER]


@register_jitable
def bw_relative_velocity(s, p, inp):
    """(ẋ − ẏ across the Bouc-Wen element, its derivative in z), for the exact flow."""
    stroke, stroke_vel = rear_stroke(s, p)
    return mr_damper.relative_velocity(-stroke, -stroke_vel, s[Y], s[ZBW], s[U], p)


@register_jitable
def tyre(road, road_rate, z, vz, p):
    """(force, dissipated power) of a tyre that pushes but never pulls."""
    pen = road - z
    rate = road_rate - vz
    contact = pen > 0.0
    f = np.maximum(p[P_KT] * pen + p[P_CT] * rate, 0.0) * contact
    return f, (f - p[P_KT] * pen * contact) * rate


@register_jitable(inline="always")
def evaluate(s, p, inp, cmd, ds, obs):
    """Time derivatives ``ds`` of the state ``s`` and the observables ``obs``.

    ``inp`` holds road heights and rates and the rider forces, ``cmd`` the driver command (V).
    """
    sphi = np.sin(s[PHI])
    cphi = np.cos(s[PHI])
    z1, v1, arm1 = point(s, p[P_F_AX], p[P_F_AZ], sphi, cphi)
    z4, v4, arm4 = point(s, p[P_R_AX], p[P_R_AZ], sphi, cphi)
    arm_g = p[P_G_AX] * cphi - p[P_G_AZ] * sphi

    # front strut: compression at the wheel, upward force on the frame
    cf = s[Z2] - z1
    cfd = s[VZ2] - v1
    ff = p[P_PF] + p[P_KF] * cf + p[P_DF] * cfd + stops(cf, p[P_TRAVEL_F], p)

    # rear strut: coil spring and MR damper on the shock (x = extension = −stroke)
    lever = p[P_LEVER]
    cr = s[Z3] - z4
    crd = s[VZ3] - v4
    stroke = cr / lever
    stroke_vel = crd / lever
    x = -stroke
    xd = -stroke_vel
    alpha, c0, c1 = mr_damper.coefficients(s[U], p)
    yd = mr_damper.inner_rate(x, xd, s[Y], s[ZBW], alpha, c0, c1, p)
    f = mr_damper.force(x, yd, c1, p)
    fr = (p[P_PS] + p[P_KS] * stroke - f) / lever + stops(cr, p[P_TRAVEL_R], p)

    ftf, dtf = tyre(inp[RF], inp[RFD], s[Z2], s[VZ2], p)
    ftr, dtr = tyre(inp[RR], inp[RRD], s[Z3], s[VZ3], p)

    m = p[P_MR]
    g = p[P_G]
    azr = (ff + fr - inp[C1] - inp[C2] - inp[C3]) / m - g
    aphi = (arm1 * (ff - inp[C1]) + arm4 * (fr - inp[C2]) - m * g * arm_g) / p[P_J]
    az2 = (ftf - ff) / p[P_M2] - g
    az3 = (ftr - fr) / p[P_M3] - g

    out, out_rate = wonder_box.drive(s, p, cmd)
    ud = -p[P_ETA] * (s[U] - out)
    w = xd - yd

    ds[ZR] = s[VZR]
    ds[PHI] = s[VPHI]
    ds[Z2] = s[VZ2]
    ds[Z3] = s[VZ3]
    ds[VZR] = azr
    ds[VPHI] = aphi
    ds[VZ2] = az2
    ds[VZ3] = az3
    ds[Y] = yd
    ds[ZBW] = mr_damper.bw_rate(s[ZBW], w, p)
    ds[U] = ud
    ds[DRV] = out_rate

    p_mr = c0 * w * w + c1 * yd * yd + mr_damper.hysteretic_power(s[ZBW], w, alpha, p)
    coil = wonder_box.coil_power(out, p)
    ds[E_ROAD] = ftf * inp[RFD] + ftr * inp[RRD]
    ds[E_RIDER] = -inp[C1] * v1 - inp[C2] * v4 - inp[C3] * s[VZR]
    ds[E_FIELD] = p[P_ALB] * ud * s[ZBW] * s[ZBW] / (2.0 * p[P_A])
    ds[E_MR] = p_mr
    ds[E_DISS] = p_mr + p[P_DF] * cfd * cfd + dtf + dtr
    ds[E_COIL] = coil

    # the second derivative of a body point: arm·φ̈ − (a_x sin φ + a_z cos φ)·φ̇²
    w2 = s[VPHI] * s[VPHI]
    obs[O_ACC_SADDLE] = azr + arm4 * aphi - (p[P_R_AX] * sphi + p[P_R_AZ] * cphi) * w2
    obs[O_ACC_BARS] = azr + arm1 * aphi - (p[P_F_AX] * sphi + p[P_F_AZ] * cphi) * w2
    obs[O_ACC_FRONT_AXLE] = az2
    obs[O_ACC_REAR_AXLE] = az3
    obs[O_PHI_ACC] = aphi
    obs[O_TRAVEL_F] = cf
    obs[O_TRAVEL_R] = cr
    obs[O_STROKE] = stroke
    obs[O_STROKE_VEL] = stroke_vel
    obs[O_DAMPER_F] = f
    obs[O_TYRE_F] = ftf
    obs[O_TYRE_R] = ftr
    obs[O_DRIVE] = out
    obs[O_COIL_W] = coil
    obs[O_DAMPER_W] = f * xd


def stored_energy(s, p, road_front=0.0, road_rear=0.0):
    """Kinetic + potential energy held by the model (J): masses, gravity, springs, stops,
    tyres and the damper's internal springs and Bouc-Wen element (α·z²/2A).

    Plain numpy, for the energy balance: work in = Δ(stored) + dissipated.
    """
    sphi, cphi = np.sin(s[PHI]), np.cos(s[PHI])
    z1, _, _ = point(s, p[P_F_AX], p[P_F_AZ], sphi, cphi)
    z4, _, _ = point(s, p[P_R_AX], p[P_R_AZ], sphi, cphi)
    g = p[P_G]
    kinetic = 0.5 * (p[P_MR] * s[VZR] ** 2 + p[P_J] * s[VPHI] ** 2
                     + p[P_M2] * s[VZ2] ** 2 + p[P_M3] * s[VZ3] ** 2)
    gravity = g * (p[P_MR] * (s[ZR] + p[P_G_AX] * sphi + p[P_G_AZ] * (cphi - 1.0))
                   + p[P_M2] * s[Z2] + p[P_M3] * s[Z3])

    def stop_energy(c, travel):
        eb = np.maximum(c - (travel - p[P_BS_ENGAGE]), 0.0)
        et = np.maximum(-c, 0.0)
        return (0.5 * p[P_BS_K] * eb ** 2 + 0.25 * p[P_BS_K3] * eb ** 4
                + 0.5 * p[P_TO_K] * et ** 2 + 0.25 * p[P_TO_K3] * et ** 4)

    cf = s[Z2] - z1
    cr = s[Z3] - z4
    stroke = cr / p[P_LEVER]
    x = -stroke
    alpha = p[P_ALA] + p[P_ALB] * s[U]
    springs = (p[P_PF] * cf + 0.5 * p[P_KF] * cf ** 2 + stop_energy(cf, p[P_TRAVEL_F])
               + p[P_PS] * stroke + 0.5 * p[P_KS] * stroke ** 2 + stop_energy(cr, p[P_TRAVEL_R]))
    damper = (0.5 * p[P_K0] * (x - s[Y]) ** 2 + 0.5 * p[P_K1] * (x - p[P_X0]) ** 2
              + alpha * s[ZBW] ** 2 / (2.0 * p[P_A]))
    tyres = 0.5 * p[P_KT] * (np.maximum(road_front - s[Z2], 0.0) ** 2
                             + np.maximum(road_rear - s[Z3], 0.0) ** 2)
    return kinetic + gravity + springs + damper + tyres
