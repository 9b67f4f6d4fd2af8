"""The bicycle linearised by hand about static equilibrium (an independent reference).

Small motions about rest on a flat road: struts inside their travel (no stop engaged),
tyres in contact, the command held (u constant), and the Bouc-Wen state near 0, where
eq (10) reduces to ż = A·(ẋ − ẏ) because its |z|^n terms are of second order. The pitch
row keeps the geometric stiffness of the lever arms, d(arm)/dφ times the static forces.
"""
import numpy as np

from emulator.plant import layout as L
from emulator.plant.equilibrium import loads

STATES = (L.ZR, L.PHI, L.Z2, L.Z3, L.VZR, L.VPHI, L.VZ2, L.VZ3, L.Y, L.ZBW)


def matrix(p, s_eq):
    phi = s_eq[L.PHI]
    ff0, fr0 = loads(p, phi)
    u = s_eq[L.U]
    alpha = p[L.P_ALA] + p[L.P_ALB] * u
    c0 = p[L.P_C0A] + p[L.P_C0B] * u
    c1 = p[L.P_C1A] + p[L.P_C1B] * u

    def arm(ax, az):
        return ax * np.cos(phi) - az * np.sin(phi), -ax * np.sin(phi) - az * np.cos(phi)

    a1, h1 = arm(p[L.P_F_AX], p[L.P_F_AZ])
    a4, h4 = arm(p[L.P_R_AX], p[L.P_R_AZ])
    _, hg = arm(p[L.P_G_AX], p[L.P_G_AZ])
    lever, m, g = p[L.P_LEVER], p[L.P_MR], p[L.P_G]

    def rates(x):
        zr, ph, z2, z3, vzr, vph, vz2, vz3, y, zb = x
        cf, cfd = z2 - (zr + a1 * ph), vz2 - (vzr + a1 * vph)
        cr, crd = z3 - (zr + a4 * ph), vz3 - (vzr + a4 * vph)
        xs, xsd = -cr / lever, -crd / lever
        yd = (alpha * zb + c0 * xsd + p[L.P_K0] * (xs - y)) / (c0 + c1)
        f = c1 * yd + p[L.P_K1] * xs
        ff = p[L.P_KF] * cf + p[L.P_DF] * cfd
        fr = (p[L.P_KS] * (-xs) - f) / lever
        ftf = -p[L.P_KT] * z2 - p[L.P_CT] * vz2
        ftr = -p[L.P_KT] * z3 - p[L.P_CT] * vz3
        return np.array([
            vzr, vph, vz2, vz3,
            (ff + fr) / m,
            (a1 * ff + a4 * fr + (h1 * ff0 + h4 * fr0 - m * g * hg) * ph) / p[L.P_J],
            (ftf - ff) / p[L.P_M2],
            (ftr - fr) / p[L.P_M3],
            yd,
            p[L.P_A] * (xsd - yd),
        ])

    return np.column_stack([rates(e) for e in np.eye(len(STATES))])
