"""The MR damper: Spencer, Dyke, Sain & Carlson (1997) phenomenological model, seed eqs (9)-(15).

    f  = c1(u)·ẏ + k1·(x − x0)                                   (9)
    ż  = −γ|ẋ−ẏ|·z·|z|^(n−1) − β(ẋ−ẏ)|z|^n + A(ẋ−ẏ)               (10)
    ẏ  = [α(u)·z + c0(u)·ẋ + k0(x − y)] / (c0(u) + c1(u))          (11)
    α(u) = αa + αb·u,  c1(u) = c1a + c1b·u,  c0(u) = c0a + c0b·u   (12)-(14)
    u̇  = −η(u − v)                                                 (15)

x is the damper's extension (m) and f the force that moves it (N), as in Spencer's paper.
The Bouc-Wen state z is stiff: its rate scales with γ·|ẋ−ẏ|·|z| ~ 1e5 s⁻¹ at 1 m/s. For
n = 2 (Spencer's value, and every parameter file here) eq (10) with the relative velocity
w = ẋ−ẏ held over a step is a Riccati equation in the travelled distance S = |w|·h, and
``bw_flow`` advances it *exactly*, so the integrator never has to resolve that time scale.

Every function here works on scalars (compiled, one bike) and on numpy rows (N bikes)
alike: no branches, only arithmetic, min/max and numpy ufuncs.
"""
import numpy as np
from numba.extending import register_jitable

from emulator.plant.layout import (P_A, P_ALA, P_ALB, P_BETA, P_C0A, P_C0B, P_C1A, P_C1B,
                                   P_GAMMA, P_K0, P_K1, P_X0)

_TINY = 1e-300


@register_jitable
def coefficients(u, p):
    """α, c0, c1 at the filtered command u (eqs 12-14)."""
    return (p[P_ALA] + p[P_ALB] * u, p[P_C0A] + p[P_C0B] * u, p[P_C1A] + p[P_C1B] * u)


@register_jitable
def inner_rate(x, xd, y, z, alpha, c0, c1, p):
    """ẏ of eq (11)."""
    return (alpha * z + c0 * xd + p[P_K0] * (x - y)) / (c0 + c1)


@register_jitable
def relative_velocity(x, xd, y, z, u, p):
    """(w = ẋ − ẏ, dw/dz): ẏ of eq (11) is linear in z with slope α/(c0 + c1)."""
    alpha, c0, c1 = coefficients(u, p)
    return xd - inner_rate(x, xd, y, z, alpha, c0, c1, p), -alpha / (c0 + c1)


@register_jitable
def force(x, yd, c1, p):
    """f of eq (9): the force needed to move the damper at extension x."""
    return c1 * yd + p[P_K1] * (x - p[P_X0])


@register_jitable
def bw_rate(z, w, p):
    """ż of eq (10) for n = 2, at relative velocity w = ẋ − ẏ."""
    return -p[P_GAMMA] * np.abs(w) * z * np.abs(z) - p[P_BETA] * w * z * z + p[P_A] * w


@register_jitable
def hysteretic_power(z, w, alpha, p):
    """Power the Bouc-Wen element dissipates (W, ≥ 0 when γ ≥ |β|).

    From eq (10): α·z·w = d/dt(α·z²/2A) − α̇·z²/2A + (α/A)(γ|w||z|³ + β·w·z³).
    """
    az = np.abs(z)
    return alpha / p[P_A] * (p[P_GAMMA] * np.abs(w) * az * az * az + p[P_BETA] * w * z * z * z)


@register_jitable
def _tanc(x):
    x = x + _TINY
    return np.tan(x) / x


@register_jitable
def _atanc(x):
    x = x + _TINY
    return np.arctan(x) / x


@register_jitable
def bw_flow(z, w, h, p):
    """Exact solution of eq (10), n = 2, after time h with w held constant.

    With σ = sign(w), ζ = σ·z and S = |w|·h, eq (10) becomes dζ/dS = A − (γ·sign(ζ) + β)·ζ².
    While ζ < 0 the coefficient is β − γ ≤ 0 (a tangent solution, linear when γ = β) until
    ζ reaches 0 at S0; from then on it is γ + β > 0 and ζ = a·tanh(k·S + atanh(ζ/a)),
    a = √(A/(γ+β)), k = √(A(γ+β)), written with the tanh addition theorem so that it stays
    finite at |ζ| = a.
    """
    A = p[P_A]
    m = p[P_GAMMA] - p[P_BETA]
    cp = p[P_GAMMA] + p[P_BETA]
    sigma = np.copysign(1.0, w)
    zeta = sigma * z
    S = np.abs(w) * h
    neg = np.maximum(-zeta, 0.0)
    s0 = neg / A * _atanc(neg * np.sqrt(m / A))
    s1 = np.minimum(S, s0)
    t = _tanc(np.sqrt(A * m) * s1)
    mid = (zeta + A * s1 * t) / (1.0 - zeta * m * s1 * t)
    crossed = (S >= s0) * (zeta < 0.0)
    mid = mid * (1.0 - crossed)
    a = np.sqrt(A / cp)
    q = mid / a
    t2 = np.tanh(np.sqrt(A * cp) * (S - s1))
    return sigma * a * (q + t2) / (1.0 + q * t2)
