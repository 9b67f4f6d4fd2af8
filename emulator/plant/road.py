"""Road profiles under the wheels: height z(x) and slope dz/dx along the trail.

The front wheel is at distance x = x0 + v·t, the rear wheel one wheelbase behind, so the
rear input is the front one delayed by τ = wheelbase / v (docs/plant.md).

- ``HalfSineBump``: a single bump (or, with a negative height, a dip).
- ``Iso8608``: a random road of an ISO 8608 class as a sum of harmonics with seeded random
  phases, displacement PSD Gd(n) = Gd(n0)·(n/n0)^-2 with n0 = 0.1 cycles/m and Gd(n0) the
  class's *geometric mean* value (16·4^k × 10⁻⁶ m³ for classes A, B, …; not the class's
  upper limit, which is twice that).
- ``Profile``: piecewise-linear samples (x_m, z_m), e.g. from a CSV.
- ``Flat``: z = 0.

The road's matrix products are small (200 harmonics × 64 points): BLAS on one thread.
A second OpenBLAS thread only spins beside the simulation on a 2-core host (bench rides
with OPENBLAS_NUM_THREADS=1 against without, alternated, medians: 52.4x against 45.7x
real time); ``threadpoolctl`` sets the same from within.
"""
import numpy as np
from threadpoolctl import threadpool_limits

GRID_BLOCK = 64
threadpool_limits(limits=1, user_api="blas")
ISO8608_GD_N0 = {c: 16e-6 * 4 ** k for k, c in enumerate("ABCDEFGH")}
N0 = 0.1


class Flat:
    def profile(self, x):
        return self.height(x), self.slope(x)

    def height(self, x):
        return np.zeros_like(np.asarray(x, dtype=float))

    def slope(self, x):
        return np.zeros_like(np.asarray(x, dtype=float))


class HalfSineBump:
    """A half sine of ``height_m`` over ``length_m``, starting at ``start_m``."""

    def __init__(self, height_m=0.05, length_m=0.3, start_m=1.0):
        self.h, self.l, self.x0 = height_m, length_m, start_m

    def _phase(self, x):
        xi = (np.asarray(x, dtype=float) - self.x0) / self.l
        return xi, (xi > 0.0) & (xi < 1.0)

    def profile(self, x):
        return self.height(x), self.slope(x)

    def height(self, x):
        xi, on = self._phase(x)
        return np.where(on, self.h * np.sin(np.pi * xi), 0.0)

    def slope(self, x):
        xi, on = self._phase(x)
        return np.where(on, self.h * np.pi / self.l * np.cos(np.pi * xi), 0.0)


class Iso8608:
    """ISO 8608 random road of class ``road_class`` between n_min and n_max cycles/m."""

    def __init__(self, road_class="C", seed=0, n_min=0.05, n_max=10.0, harmonics=200):
        if road_class not in ISO8608_GD_N0:
            raise ValueError(f"unknown ISO 8608 class {road_class!r}; valid: A-H")
        edges = np.geomspace(n_min, n_max, harmonics + 1)
        n = np.sqrt(edges[1:] * edges[:-1])
        gd = ISO8608_GD_N0[road_class] * (n / N0) ** -2
        self.k = 2.0 * np.pi * n
        self.amp = np.sqrt(2.0 * gd * np.diff(edges))
        self.phase = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, harmonics)
        # the road starts at height 0 so that a ride starts from static equilibrium
        self.offset = float(np.sum(self.amp * np.cos(self.phase)))
        # the harmonics' complex amplitudes of the height and of the slope
        self._coef = np.stack([self.amp * np.exp(1j * self.phase),
                               1j * self.k * self.amp * np.exp(1j * self.phase)])
        self._grid_key = self._grid = None

    def height(self, x):
        return self.profile(x)[0]

    def slope(self, x):
        return self.profile(x)[1]

    def profile(self, x):
        """(height, slope) at the points x: the real parts of Σ c_k·e^{i·k·x} with
        c_k = a_k·e^{iφ_k} and of its derivative Σ i·k·c_k·e^{i·k·x}.

        Rides sample the road on a uniform grid x_n = x_0 + n·dx; there the phases
        factor into per-block rows (a running product) times one small matrix
        W[k, j] = e^{i·k·j·dx}, j < GRID_BLOCK, that stays in cache — two small matrix
        products instead of len(x)·harmonics cosines.
        """
        x = np.asarray(x, dtype=float)
        flat = x.reshape(-1)
        coef = self._coef
        dx = flat[1] - flat[0] if flat.size > GRID_BLOCK else 0.0
        # np.allclose(..., rtol=0) without its generality: a board samples a chunk a second
        uniform = dx != 0 and np.abs(flat - (flat[0] + dx * np.arange(flat.size))).max() <= \
            1e-9 * max(1.0, abs(flat[-1]))
        if uniform:
            key = round(dx, 12)   # front and rear grids differ in the last bits
            if self._grid_key != key:
                self._grid_key = key
                self._grid = np.exp(1j * np.outer(self.k, dx * np.arange(GRID_BLOCK)))
                self._block_step = np.exp(1j * self.k * dx * GRID_BLOCK)
            blocks = -(-flat.size // GRID_BLOCK)
            phases = np.empty((blocks, self.k.size), dtype=complex)
            phases[0] = np.exp(1j * self.k * flat[0])
            phases[1:] = self._block_step
            np.cumprod(phases, axis=0, out=phases)
            out = np.stack([((phases * c) @ self._grid).reshape(-1)[:flat.size] for c in coef])
        else:
            out = coef @ np.exp(1j * np.multiply.outer(self.k, flat))
        return (out[0].real - self.offset).reshape(x.shape), out[1].real.reshape(x.shape)


class Profile:
    """A measured or drawn road: heights z at distances x, linear in between."""

    def __init__(self, x_m, z_m):
        self.x = np.asarray(x_m, dtype=float)
        self.z = np.asarray(z_m, dtype=float)
        self.dz = np.diff(self.z) / np.diff(self.x)

    def profile(self, x):
        return self.height(x), self.slope(x)

    def height(self, x):
        return np.interp(x, self.x, self.z)

    def slope(self, x):
        i = np.clip(np.searchsorted(self.x, x, side="right") - 1, 0, len(self.dz) - 1)
        inside = (np.asarray(x) >= self.x[0]) & (np.asarray(x) < self.x[-1])
        return np.where(inside, self.dz[i], 0.0)
