"""Star clusters in equilibrium, for gravitation scenes (numpy only).

The Plummer sphere (Plummer 1911) of total mass M and scale radius a has density
ρ(r) = (3M / 4πa³)(1 + r²/a²)^{−5/2} and potential Φ(r) = −GM / √(r² + a²). Positions come
from its cumulative mass M(r)/M = r³/(r² + a²)^{3/2} inverted, velocities from its distribution
function by rejection (Aarseth, Hénon & Wielen 1974): speed q v_esc with q drawn from
g(q) ∝ q² (1 − q²)^{7/2}, v_esc = √(−2Φ). Isotropic directions; the centre of mass is put at
rest at the origin. In equilibrium 2K + W = 0 (the virial theorem); the N-body ("Hénon")
units G = M = 1 with a = 3π/16 make the total energy −1/4 and the crossing time 2√2.
"""
import numpy as np


def isotropic(rng, n: int) -> np.ndarray:
    """n unit vectors (n, 3) uniform on the sphere."""
    z = rng.uniform(-1.0, 1.0, n)
    phi = rng.uniform(0.0, 2 * np.pi, n)
    s = np.sqrt(1 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def plummer_sphere(n: int, total_mass: float = 1.0, scale: float = 3 * np.pi / 16, G: float = 1.0,
                   rng=None, r_max: float = 10.0):
    """(positions (n, 3) [m], velocities (n, 3) [m/s], masses (n,) [kg]) of a Plummer sphere,
    radii cut at r_max scale radii (the outermost 0.2 % of the mass is redrawn)."""
    rng = np.random.default_rng(0) if rng is None else rng
    m = total_mass / n
    radii = np.empty(0)
    while len(radii) < n:
        u = rng.uniform(1e-10, 1.0, 2 * n)
        r = 1.0 / np.sqrt(u ** (-2.0 / 3.0) - 1.0)  # in units of a
        radii = np.concatenate([radii, r[r < r_max]])
    r = radii[:n] * scale
    x = r[:, None] * isotropic(rng, n)
    q = np.empty(0)
    while len(q) < n:
        trial, y = rng.uniform(0, 1, 2 * n), rng.uniform(0, 0.1, 2 * n)
        q = np.concatenate([q, trial[y < trial**2 * (1 - trial**2) ** 3.5]])
    v_escape = np.sqrt(2 * G * total_mass) * (r**2 + scale**2) ** -0.25
    v = (q[:n] * v_escape)[:, None] * isotropic(rng, n)
    x -= x.mean(axis=0)
    v -= v.mean(axis=0)
    return x, v, np.full(n, m)
