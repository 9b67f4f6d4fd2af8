"""An optimal law for a bike's model (seed §4.2, eqs 16-17), realised as the gains of the
``clipped-optimal`` strategy.

"To obtain linear state space description of the bicycle behavior the plant could be
linearized assuming the damping coefficient of the MR damper is constant ... and that
hysteresis is omitted": the plant's own rates (``bicycle.evaluate``) differentiated at
static equilibrium over the frame's heave and pitch and the two axles (positions and
velocities), with the damper's Bouc-Wen element and inner spring taken out, so that it
is the viscous c0·c1/(c0 + c1) of its soft setting; u, the control force, acts across the
rear strut at the wheel (up on the frame at the rear point, down on the rear axle).

The index is ISO 2631-1's: ∫ (a_w² + ρ·u²) dt with a_w the Wk-weighted saddle acceleration
(Wk's analog filter, ``tools.bench.metrics.wk_analog``, appended to the state), solved as a
continuous Riccati equation with the cross term a_w carries from u. ρ is chosen by
bisection so that the law's demand on a reference road (ISO 8608 class C at 5 m/s: a
white road velocity, the rear wheel one wheelbase behind) has the RMS current ``effort``.

Realisation: the damper only dissipates, so the firmware's clipped-optimal law applies
the demand only where the damper can ("clipped optimal", Sammier/Savaresi); its demand is
linear in the four signals the board estimates — frame velocity and strut rate, saddle
and rear axle accelerations — so the full-state u = −K·x is projected onto them by least
squares over the reference road's closed-loop response, and turned into a current by the
damper's force per ampere at that road's strut rate (α_b·z_max + c0_b·|v| at the wheel).
"""
from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal

from emulator.plant import integrator, layout as L
from emulator.plant.equilibrium import equilibrium
from emulator.plant.params import bike_damper, vector
from firmware.params import BY_NAME
from tools.bench import metrics

MECH = (L.ZR, L.PHI, L.Z2, L.Z3, L.VZR, L.VPHI, L.VZ2, L.VZ3)
ISO_C_GD = 256e-6                # m³, Gd(n0) of class C (ISO 8608), n0 = 0.1 cycles/m
N0 = 0.1
REFERENCE_SPEED = 5.0
FS = 1000.0


@dataclass
class Linear:
    A: np.ndarray                # (8, 8) mechanical states MECH
    B: np.ndarray                # (8,) the control force u
    E: np.ndarray                # (8, 4) road front, front rate, rear, rear rate
    saddle: tuple                # (C (8,), D) of the saddle's acceleration
    rear_axle: tuple
    arm4: float
    wheelbase: float


def linearise(bike):
    """The linear model of ``bike`` (a ParamSet) about its static equilibrium."""
    damper = bike_damper(bike)
    p = vector(bike, damper)
    p[L.P_ALA] = p[L.P_ALB] = 0.0          # hysteresis omitted
    p[L.P_K0] = 0.0                        # the damper is then viscous, c0·c1/(c0 + c1)
    s0 = equilibrium(p)
    inp0 = np.zeros(L.NINPUT)              # at rest on the flat road at height 0

    def rates(s, inp):
        d, o = integrator.observe(s[None], p[None], inp[None], [0.0])
        return d[0][list(MECH)], o[0]

    base_d, base_o = rates(s0, inp0)
    n = len(MECH)
    A = np.zeros((n, n))
    Ca, Cr = np.zeros(n), np.zeros(n)
    for c, i in enumerate(MECH):
        e = 1e-7
        sp, sm = s0.copy(), s0.copy()
        sp[i] += e
        sm[i] -= e
        (dp, op), (dm, om) = rates(sp, inp0), rates(sm, inp0)
        A[:, c] = (dp - dm) / (2 * e)
        Ca[c] = (op[L.O_ACC_SADDLE] - om[L.O_ACC_SADDLE]) / (2 * e)
        Cr[c] = (op[L.O_ACC_REAR_AXLE] - om[L.O_ACC_REAR_AXLE]) / (2 * e)
    E = np.zeros((n, 4))
    for c, slot in enumerate((L.RF, L.RFD, L.RR, L.RRD)):
        e = 1e-7
        ip, im = inp0.copy(), inp0.copy()
        ip[slot] += e
        im[slot] -= e
        E[:, c] = (rates(s0, ip)[0] - rates(s0, im)[0]) / (2 * e)
    arm4 = p[L.P_R_AX] * np.cos(s0[L.PHI]) - p[L.P_R_AZ] * np.sin(s0[L.PHI])
    B = np.zeros(n)
    B[4] = 1.0 / p[L.P_MR]                 # heave
    B[5] = arm4 / p[L.P_J]                 # pitch, at the rear point
    B[7] = -1.0 / p[L.P_M3]                # the rear axle
    da = B[4] + arm4 * B[5]                # the saddle sits at the rear point
    return Linear(A, B, E, (Ca, da), (Cr, B[7]), arm4, bike["geometry.wheelbase_m"])


def weighted(lin):
    """(A, B, C, D) of the plant with Wk appended: output a_w, the weighted saddle."""
    wa, wb, wc, wd = signal.tf2ss(*metrics.wk_analog())
    # the companion form of an eighth-order filter spans 10^20 in its coefficients: balanced
    # (a diagonal similarity), the Riccati equation stays well conditioned
    _, (scale, _) = linalg.matrix_balance(wa, separate=True)
    wa, wb, wc = wa * scale[None, :] / scale[:, None], wb / scale[:, None], wc * scale[None, :]
    n, m = len(MECH), wa.shape[0]
    Ca, da = lin.saddle
    A = np.zeros((n + m, n + m))
    A[:n, :n] = lin.A
    A[n:, :n] = np.outer(wb[:, 0], Ca)
    A[n:, n:] = wa
    B = np.concatenate((lin.B, wb[:, 0] * da))
    C = np.concatenate((wd[0, 0] * Ca, wc[0]))
    D = wd[0, 0] * da
    return A, B, C, D


def gain(lin, rho):
    """K of u = −K·x minimising ∫ a_w² + ρ·u² (x: MECH then Wk's states)."""
    A, B, C, D = weighted(lin)
    Q = np.outer(C, C)
    R = np.array([[D * D + rho]])
    N = (C * D)[:, None]
    P = linalg.solve_continuous_are(A, B[:, None], Q, R, s=N)
    return np.linalg.solve(R, B[None] @ P + N.T)[0]


def reference_road(lin, seconds=60.0, seed=0):
    """Road inputs (T, 4) of ISO 8608 class C at REFERENCE_SPEED, sampled at FS."""
    v = REFERENCE_SPEED
    psd = (2 * np.pi) ** 2 * ISO_C_GD * N0 ** 2 * v          # one-sided, (m/s)²/Hz: white
    rng = np.random.default_rng(seed)
    delay = int(round(lin.wheelbase / v * FS))
    n = int(seconds * FS) + delay
    rate = rng.standard_normal(n) * np.sqrt(psd * FS / 2)
    rate -= signal.lfilter([1.0], [1.0, -0.999], rate) * 0.001   # no drift over a minute
    height = np.cumsum(rate) / FS
    front = np.stack((height[delay:], rate[delay:]), axis=1)
    rear = np.stack((height[:n - delay], rate[:n - delay]), axis=1)
    return np.hstack((front, rear))


def closed_loop(lin, K, road):
    """States (T, 8+m) and demand u (T,) of the linear loop u = −K·x on ``road``."""
    A, B, C, D = weighted(lin)
    E = np.vstack((lin.E, np.zeros((A.shape[0] - len(MECH), 4))))   # the road moves the axles only
    Acl = A - np.outer(B, K)
    sysd = signal.cont2discrete((Acl, E, np.eye(len(A)), np.zeros((len(A), 4))), 1 / FS, method="zoh")
    Ad, Ed = sysd[0], sysd[1]
    # x[k+1] = Ad·x[k] + Ed·road[k] in the modes of Ad: one first-order filter each
    lam, V = np.linalg.eig(Ad)
    w = (np.linalg.inv(V) @ Ed) @ road.T
    modes = np.array([signal.lfilter([0.0, 1.0], [1.0, -l], wi) for l, wi in zip(lam, w)])
    x = np.real(V @ modes).T
    return x, -x @ K


def signals(lin, x, u):
    """The board's four estimates (T, 4) in SI: frame velocity at the saddle, strut rate
    (frame minus rear wheel), saddle and rear axle accelerations."""
    mech = x[:, :len(MECH)]
    v_saddle = mech[:, 4] + lin.arm4 * mech[:, 5]
    v_rel = v_saddle - mech[:, 7]
    a_saddle = mech @ lin.saddle[0] + lin.saddle[1] * u
    a_rear = mech @ lin.rear_axle[0] + lin.rear_axle[1] * u
    return np.stack((v_saddle, v_rel, a_saddle, a_rear), axis=1)


@dataclass
class Design:
    rho: float
    K: np.ndarray
    gains: dict                  # the clipped-optimal rows, raw (as the table stores them)
    fit_r2: float                # how much of u the four signals carry
    demand_rms_ma: float
    clipped: list                # rows that met a bound of the table


def design(bike, effort_ma=100.0):
    lin = linearise(bike)
    damper = bike_damper(bike)
    road = reference_road(lin)
    alpha_b, c0b = damper["model.alpha_b"], damper["model.c0b"]
    z_max = np.sqrt(damper["model.A"] / (damper["model.gamma"] + damper["model.beta"]))
    lever = bike["rear.wheel_travel_m"] / bike["rear.shock_stroke_m"]

    def attempt(rho):
        K = gain(lin, rho)
        x, u = closed_loop(lin, K, road)
        sig = signals(lin, x, u)
        v_shock = np.sqrt(np.mean(sig[:, 1] ** 2)) / lever
        n_per_ma = (alpha_b * z_max + c0b * v_shock) / lever / 1000     # at the wheel
        d = -u / n_per_ma                  # mA, with skyhook's sign (see clipped_optimal)
        return K, sig, d

    lo, hi = -12.0, 0.0                    # log10 ρ: the demand falls as ρ grows
    for _ in range(24):                    # log10 ρ to 1e-6
        mid = (lo + hi) / 2
        _, _, d = attempt(10 ** mid)
        if np.sqrt(np.mean(d ** 2)) > effort_ma:
            lo = mid
        else:
            hi = mid
    rho = 10 ** hi
    K, sig, d = attempt(rho)
    g, *_ = np.linalg.lstsq(sig, d, rcond=None)
    r2 = 1 - np.var(d - sig @ g) / np.var(d)
    raw = {"co_v_saddle": g[0], "co_v_rel": g[1], "co_a_saddle": g[2] * 10, "co_a_rear": g[3] * 10}
    gains, clipped = {}, []
    for name, value in raw.items():
        p = BY_NAME[name]
        v = int(round(value))
        if not p.min <= v <= p.max:
            clipped.append(name)
            v = min(max(v, p.min), p.max)
        gains[name] = v
    return Design(rho, K, gains, float(r2), float(np.sqrt(np.mean(d ** 2))), clipped)
