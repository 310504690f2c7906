"""Plain-NumPy reference implementation of the MPS operators (d = 2).

This module is the slow, readable kernel that checks the compiled one (``wcmps._core``).
It uses no neighbour list of its own design: pairs come from a brute-force O(N^2)
distance matrix for small point sets, or from :class:`scipy.spatial.cKDTree` for larger
ones, and every sum is written directly from the formula:

- kernel            ``W(r) = (1 - r/re)^3`` for ``r < re``, else 0
- number density    ``n_i = sum_{j != i} W(r_ij)``
- gradient          ``<grad f>_i = (d/n0) sum_j (f_j - f_i) (r_j - r_i) / r_ij^2 W(r_ij)``
- Laplacian         ``<lap f>_i = (2d/(lambda n0)) sum_j (f_j - f_i) W(r_ij)``
- pressure term     ``-(1/rho) <grad p>_i`` with ``(p_j - p_i)`` (standard),
  ``(p_j - min p)`` (min, the minimum over the neighbours within ``re`` and ``p_i``) or
  ``(p_j + p_i)`` (symmetric)
- divergence        ``<div u>_i = (d/n0) sum_j (u_j - u_i).(r_j - r_i) / r_ij^2 W(r_ij)``
- bulk viscosity    ``-(1/rho) <grad (-rho zeta div u)>`` in the symmetric pair form
  ``-(d/(n0 rho)) sum_j -rho zeta (div_j + div_i) (r_j - r_i) / r_ij^2 W(r_ij)``, which is
  minus the adjoint of the divergence (it only dissipates)
- Tait EOS          ``p = (rho c0^2 / gamma) [(n/n0)^gamma - 1]``, negatives clipped, and
  the compression energy it stores, ``B [(r^(gamma-1) - 1)/(gamma - 1) + 1/r - 1]`` per
  unit volume (``B = rho c0^2 / gamma``, ``r = n / n0``)
- wall friction     ``-(u*^2 / l0) U_t / |U_t|``, ``u* = kappa |U_t| / max(2, ln(30 y / k_s))``
  for a particle in the first layer at a wall (within 1.5 l0 of the wall points; normal from
  the kernel-weighted unit vectors of the wall points, ``y`` to the wall surface half a
  spacing in front of the nearest one)

Coincident points (``r_ij = 0``) give non-finite gradients, exactly as in the compiled
core; the number density and Laplacian count them with ``W(0) = 1``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

__all__ = [
    "DIM",
    "kernel",
    "lattice_constants",
    "kernel_integrals",
    "pairs",
    "number_density",
    "gradient",
    "laplacian",
    "pressure_acceleration",
    "divergence",
    "bulk_viscous_acceleration",
    "tait_pressure",
    "wall_friction_acceleration",
]

DIM: int = 2
"""Spatial dimension d of the operators."""

Variant = Literal["standard", "min", "symmetric"]

_BRUTE_FORCE_MAX = 1000  # up to this many points the pair search is an O(N^2) matrix


def _as_1d(name: str, a: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    return arr


def _check_points(x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    xa, ya = _as_1d("x", x), _as_1d("y", y)
    if xa.shape != ya.shape:
        raise ValueError(f"x and y differ in length ({xa.size} vs {ya.size})")
    if not (np.all(np.isfinite(xa)) and np.all(np.isfinite(ya))):
        raise ValueError("coordinates must be finite")
    return xa, ya


def _check_field(name: str, f: ArrayLike, n: int) -> NDArray[np.float64]:
    fa = _as_1d(name, f)
    if fa.size != n:
        raise ValueError(f"{name} has {fa.size} values for {n} points")
    return fa


def _positive(name: str, value: float) -> float:
    """A positive finite number (text and booleans refused): the constants the operators
    divide by, so a 0 gives a message instead of a ZeroDivisionError."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


def _check_radius(re: float) -> float:
    r = float(re)
    if not (math.isfinite(r) and r > 0.0):
        raise ValueError(f"re must be a positive finite number, got {re!r}")
    return r


def kernel(r: ArrayLike, re: float) -> NDArray[np.float64]:
    """Kernel ``W(r) = (1 - r/re)^3`` for ``0 <= r < re``, 0 for ``r >= re``.

    Args:
        r: distances (any shape).
        re: effective radius (> 0).

    Returns:
        The weights, same shape as ``r``; NaN where ``r`` is NaN.

    Raises:
        ValueError: a negative distance (W would exceed 1: a sign error in the caller).
    """
    re = _check_radius(re)
    ra = np.asarray(r, dtype=np.float64)
    if np.any(ra < 0.0):
        raise ValueError(f"distances r must be >= 0, got a minimum of {float(np.nanmin(ra)):g}")
    s = 1.0 - ra / re
    return np.where(ra < re, s * s * s, np.where(np.isnan(ra), np.nan, 0.0))


#: the largest re / l0 :func:`lattice_constants` sums over (its cost grows as (re/l0)^2)
MAX_LATTICE_RATIO = 100.0


def lattice_constants(re: float, l0: float) -> tuple[float, float]:
    """``(n0, lambda)`` of a full square lattice of spacing ``l0``, origin excluded.

    ``n0 = sum_j W(|r_j|)`` and ``lambda = sum_j |r_j|^2 W(|r_j|) / sum_j W(|r_j|)``
    (Koshizuka & Oka 1996), the sums over all lattice points ``l0 (i, j) != 0``.
    ``lambda`` is dimensional (m^2); it is 0 when no lattice point lies within ``re``.
    Raises ValueError for ``re / l0`` beyond :data:`MAX_LATTICE_RATIO`.
    """
    re = _check_radius(re)
    l0 = float(l0)
    if not (math.isfinite(l0) and l0 > 0.0):
        raise ValueError(f"l0 must be a positive finite number, got {l0!r}")
    # the sum runs over (2 re/l0 + 3)^2 points: re/l0 = 1e4 took minutes and gigabytes
    if not re / l0 <= MAX_LATTICE_RATIO:
        raise ValueError(f"re / l0 = {re / l0:.3g} is beyond {MAX_LATTICE_RATIO} (the solver's re/l0 is at"
                         " most 8): check the units of re and l0")
    m = int(math.ceil(re / l0)) + 1
    k = np.arange(-m, m + 1, dtype=np.float64)
    I, J = np.meshgrid(k, k, indexing="ij")
    r2 = (I * I + J * J) * (l0 * l0)
    w = kernel(np.sqrt(r2), re)
    w[m, m] = 0.0  # the origin (the particle itself) is excluded
    sw = float(np.sum(w))
    sr2w = float(np.sum(r2 * w))
    return sw, (sr2w / sw if sw > 0.0 else 0.0)


def kernel_integrals(re: float) -> tuple[float, float, float]:
    """Closed forms of the continuous 2D kernel moments.

    Returns:
        ``(I0, I2, lam)`` with ``I0 = int W dA = pi re^2 / 10``,
        ``I2 = int r^2 W dA = pi re^4 / 70`` and ``lam = I2 / I0 = re^2 / 7``
        (from ``int_0^1 (1-s)^3 s ds = 1/20`` and ``int_0^1 (1-s)^3 s^3 ds = 1/140``).
    """
    re = _check_radius(re)
    return math.pi * re**2 / 10.0, math.pi * re**4 / 70.0, re**2 / 7.0


def pairs(x: ArrayLike, y: ArrayLike, radius: float) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """All ordered pairs ``(i, j)``, ``i != j``, with ``dx^2 + dy^2 < radius^2``.

    The test is on squared distances with ``dx = x[j] - x[i]``, the same expression as
    the compiled search. Pairs are sorted by ``i`` then ``j``.
    """
    xa, ya = _check_points(x, y)
    radius = _check_radius(radius)
    n = xa.size
    r2max = radius * radius
    if n <= _BRUTE_FORCE_MAX:
        dx = xa[None, :] - xa[:, None]
        dy = ya[None, :] - ya[:, None]
        close = dx * dx + dy * dy < r2max
        np.fill_diagonal(close, False)
        i, j = np.nonzero(close)
        return i.astype(np.intp), j.astype(np.intp)
    # large sets: candidate pairs from a k-d tree with a slightly larger radius, then the
    # exact squared-distance test above
    tree = cKDTree(np.column_stack([xa, ya]))
    cand = tree.query_pairs(radius * (1.0 + 1e-9), output_type="ndarray")
    if cand.size == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    i = np.concatenate([cand[:, 0], cand[:, 1]])
    j = np.concatenate([cand[:, 1], cand[:, 0]])
    dx = xa[j] - xa[i]
    dy = ya[j] - ya[i]
    keep = dx * dx + dy * dy < r2max
    i, j = i[keep], j[keep]
    order = np.lexsort((j, i))
    return i[order].astype(np.intp), j[order].astype(np.intp)


def _pair_geometry(xa: NDArray[np.float64], ya: NDArray[np.float64], re: float):
    i, j = pairs(xa, ya, re)
    dx = xa[j] - xa[i]
    dy = ya[j] - ya[i]
    r2 = dx * dx + dy * dy
    w = kernel(np.sqrt(r2), re)
    return i, j, dx, dy, r2, w


def _row_sum(i: NDArray[np.intp], values: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    return np.bincount(i, weights=values, minlength=n).astype(np.float64, copy=False)


def _weights(weight: ArrayLike | None, n: int) -> NDArray[np.float64] | None:
    if weight is None:
        return None
    wa = _check_field("weight", weight, n)
    if np.any(wa <= 0.0):
        raise ValueError("weight must be > 0 (a particle's area over l0^2)")
    return wa


def number_density(x: ArrayLike, y: ArrayLike, re: float, weight: ArrayLike | None = None) -> NDArray[np.float64]:
    """Particle number density ``n_i = sum_{j != i} m_j W(r_ij)``, with the weight ``m_j``
    of each neighbour (1 without ``weight``; ``1 / m^2`` for walls refined m times, see
    ``SolverParams.wall_refinement``)."""
    xa, ya = _check_points(x, y)
    re = _check_radius(re)
    wa = _weights(weight, xa.size)
    i, j, _, _, _, w = _pair_geometry(xa, ya, re)
    return _row_sum(i, w if wa is None else wa[j] * w, xa.size)


def gradient(x: ArrayLike, y: ArrayLike, f: ArrayLike, re: float,
             n0: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """MPS gradient ``(d/n0) sum_j (f_j - f_i) (r_j - r_i) / r_ij^2 W(r_ij)``.

    Returns:
        ``(gx, gy)``, one value per point.
    """
    xa, ya = _check_points(x, y)
    fa = _check_field("f", f, xa.size)
    re = _check_radius(re)
    i, j, dx, dy, r2, w = _pair_geometry(xa, ya, re)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (fa[j] - fa[i]) * w / r2
    c = DIM / _positive("n0", n0)
    n = xa.size
    return c * _row_sum(i, a * dx, n), c * _row_sum(i, a * dy, n)


def laplacian(x: ArrayLike, y: ArrayLike, f: ArrayLike, re: float, n0: float,
              lam: float) -> NDArray[np.float64]:
    """MPS Laplacian ``(2d/(lambda n0)) sum_j (f_j - f_i) W(r_ij)``."""
    xa, ya = _check_points(x, y)
    fa = _check_field("f", f, xa.size)
    re = _check_radius(re)
    i, j, _, _, _, w = _pair_geometry(xa, ya, re)
    c = 2.0 * DIM / (_positive("lam", lam) * _positive("n0", n0))
    return c * _row_sum(i, (fa[j] - fa[i]) * w, xa.size)


def pressure_acceleration(x: ArrayLike, y: ArrayLike, p: ArrayLike, re: float, n0: float, rho: float,
                          variant: Variant = "standard",
                          weight: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pressure acceleration ``-(1/rho) <grad p>`` by the MPS gradient.

    Args:
        variant: ``"standard"`` uses ``(p_j - p_i)``; ``"min"`` uses ``(p_j - p_min,i)``
            with ``p_min,i`` the minimum of ``p_i`` and the ``p_j`` of the neighbours
            within ``re`` (Koshizuka & Oka 1996); ``"symmetric"`` uses ``(p_j + p_i)``.
        weight: each neighbour's weight ``m_j`` on its pair term (as :func:`number_density`).

    Returns:
        ``(ax, ay)``, one value per point.
    """
    xa, ya = _check_points(x, y)
    pa = _check_field("p", p, xa.size)
    re = _check_radius(re)
    n = xa.size
    i, j, dx, dy, r2, w = _pair_geometry(xa, ya, re)
    if variant == "standard":
        pref = pa
    elif variant == "min":
        pref = pa.copy()
        np.minimum.at(pref, i, pa[j])
    elif variant == "symmetric":
        pref = -pa
    else:
        raise ValueError(f"variant must be 'standard', 'min' or 'symmetric', got {variant!r}")
    wa = _weights(weight, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (pa[j] - pref[i]) * (w if wa is None else wa[j] * w) / r2
    c = -DIM / (_positive("n0", n0) * _positive("rho", rho))
    return c * _row_sum(i, a * dx, n), c * _row_sum(i, a * dy, n)


def _mask(name: str, m: ArrayLike | None, n: int) -> NDArray[np.bool_]:
    if m is None:
        return np.ones(n, dtype=bool)
    ma = np.asarray(m, dtype=bool)
    if ma.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {ma.shape}")
    return ma


def _divergence_of_pairs(i, j, dx, dy, r2, w, ua, va, keep, n: int, n0: float) -> NDArray[np.float64]:
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(keep[j], w / r2, 0.0)
    return DIM / float(n0) * _row_sum(i, a * ((ua[j] - ua[i]) * dx + (va[j] - va[i]) * dy), n)


def divergence(x: ArrayLike, y: ArrayLike, u: ArrayLike, v: ArrayLike, re: float, n0: float,
               neighbours: ArrayLike | None = None) -> NDArray[np.float64]:
    """MPS velocity divergence ``(d/n0) sum_j (u_j - u_i).(r_j - r_i) / r_ij^2 W(r_ij)``.

    Args:
        neighbours: optional mask; only neighbours ``j`` with ``neighbours[j]`` count (the
            core counts water neighbours only). Every row ``i`` is computed.
    """
    xa, ya = _check_points(x, y)
    ua, va = _check_field("u", u, xa.size), _check_field("v", v, xa.size)
    keep = _mask("neighbours", neighbours, xa.size)
    n0 = _positive("n0", n0)
    return _divergence_of_pairs(*_pair_geometry(xa, ya, _check_radius(re)), ua, va, keep, xa.size, n0)  # type: ignore[call-arg]  # _pair_geometry's (i, j, dx, dy, r2, w) fill the first parameters


def bulk_viscous_acceleration(x: ArrayLike, y: ArrayLike, u: ArrayLike, v: ArrayLike, re: float, n0: float,
                              zeta: float, water: ArrayLike | None = None
                              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bulk-viscosity acceleration of the corrector, ``-(1/rho) <grad (-rho zeta div u)>``.

    The pair form is symmetric, ``(div_j + div_i)``, with the divergence of
    :func:`divergence` over water neighbours (and zero on rows that are not water), summed
    over water neighbours only: minus the adjoint of the divergence, so that
    ``sum_i u_i . a_i = -zeta sum_i (div u)_i^2``. The density cancels.

    Args:
        zeta: bulk kinematic viscosity [m^2/s] (the core's ``alpha_b c0 l0``).
        water: mask of the water particles (fluid, inflow); all points when omitted.

    Returns:
        ``(ax, ay)``, one value per point.
    """
    xa, ya = _check_points(x, y)
    ua, va = _check_field("u", u, xa.size), _check_field("v", v, xa.size)
    water_m = _mask("water", water, xa.size)
    n0 = _positive("n0", n0)
    i, j, dx, dy, r2, w = pg = _pair_geometry(xa, ya, _check_radius(re))  # one pair search for both sums
    div = np.where(water_m, _divergence_of_pairs(*pg, ua, va, water_m, xa.size, n0), 0.0)  # type: ignore[call-arg]  # as above
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(water_m[j], -float(zeta) * (div[j] + div[i]) * w / r2, 0.0)
    c = -DIM / float(n0)
    return c * _row_sum(i, t * dx, xa.size), c * _row_sum(i, t * dy, xa.size)


def tait_pressure(n: ArrayLike, n0: float, rho: float, c0: float, gamma: float,
                  clip: bool = True) -> NDArray[np.float64]:
    """Tait equation of state ``p = (rho c0^2 / gamma) [(n/n0)^gamma - 1]``.

    Args:
        n: number densities.
        clip: set negative pressures to 0 (tension-free fluid).
    """
    na = np.asarray(n, dtype=np.float64)
    rho, c0, gamma, n0 = (_positive(k, v) for k, v in (("rho", rho), ("c0", c0), ("gamma", gamma), ("n0", n0)))
    p = float(rho) * float(c0) ** 2 / float(gamma) * ((na / float(n0)) ** float(gamma) - 1.0)
    if clip:
        p = np.where(p < 0.0, 0.0, p)
    return np.asarray(p, dtype=np.float64)


def tait_internal_energy(p: ArrayLike, rho: float, c0: float, gamma: float) -> NDArray[np.float64]:
    """Compression (internal) energy the Tait equation of state stores, per unit reference
    volume [J/m3], at pressures ``p`` [Pa]: with ``B = rho c0^2 / gamma`` and the density
    ratio read back from the pressure, ``r = (1 + p / B)^(1 / gamma)``,

    ``rho int_1^r (p(s) / (rho s^2)) ds = B [(r^(gamma - 1) - 1) / (gamma - 1) + 1 / r - 1]``,

    about ``p^2 / (2 rho c0^2)`` for small ``p``. It is 0 at ``p = 0`` (a free-surface or
    clipped particle) and positive on both sides of it; NaN for ``p <= -B`` (no density
    gives that pressure). Times a particle's reference volume ``l0^2`` it is the energy
    the particle gives back as it expands to ``p = 0``.
    """
    pa = np.asarray(p, dtype=np.float64)
    rho, c0, gamma = (_positive(k, v) for k, v in (("rho", rho), ("c0", c0), ("gamma", gamma)))
    b = float(rho) * float(c0) ** 2 / float(gamma)
    g = float(gamma)
    with np.errstate(invalid="ignore", divide="ignore"):
        base = 1.0 + pa / b
        r = np.where(base > 0.0, base, np.nan) ** (1.0 / g)
        e = b * ((r ** (g - 1.0) - 1.0) / (g - 1.0) + 1.0 / r - 1.0)
    return np.asarray(np.maximum(e, 0.0), dtype=np.float64)  # rounding near p = 0; NaN stays NaN


def wall_friction_acceleration(x: ArrayLike, y: ArrayLike, u: ArrayLike, v: ArrayLike, wall: ArrayLike,
                               re: float, l0: float, ks: float
                               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rough-wall friction of the viscous pass (``SolverParams.wall_roughness``), for every
    point that is not a wall point (zero for those out of the first layer).

    For point i, the wall normal ``e`` is the normalised sum over the wall points within
    ``re`` of ``W(r_ij) (r_i - r_j) / r_ij``; ``d = (r_i - r_w).e`` for the nearest wall
    point ``w``, and ``y = d - l0/2`` the distance to the wall surface (half a spacing in front
    of the wall points); when ``0 < d < 1.5 l0`` and the tangential velocity
    ``U_t = u - (u.e) e`` is not zero, ``a_i = -kappa^2 |U_t| U_t / (l0 L^2)`` with
    ``L = max(2, ln(30 y / ks))`` (2 for ``y <= 0``),
    ``kappa = 0.41`` (the fully rough law of the wall as a stress ``rho u*^2`` over the wall
    length ``l0``).

    Args:
        wall: mask of the wall points (static, velocity 0).
        ks: sand roughness k_s [m], > 0.

    Returns:
        ``(ax, ay)``, one value per point.
    """
    xa, ya = _check_points(x, y)
    ua, va = _check_field("u", u, xa.size), _check_field("v", v, xa.size)
    wm = _mask("wall", wall, xa.size)
    rad = _check_radius(re)
    ks, l0 = _positive("ks", ks), _positive("l0", l0)
    ax, ay = np.zeros(xa.size), np.zeros(xa.size)
    wi = np.flatnonzero(wm)
    for i in np.flatnonzero(~wm):
        dx, dy = xa[i] - xa[wi], ya[i] - ya[wi]
        r = np.hypot(dx, dy)
        w = kernel(r, rad)
        near = (w > 0) & (r > 0)
        if not np.any(near):
            continue
        ex, ey = np.sum(w[near] * dx[near] / r[near]), np.sum(w[near] * dy[near] / r[near])
        en = math.hypot(ex, ey)
        if not en > 0:
            continue
        ex, ey = ex / en, ey / en
        k = int(np.argmin(np.where(near, r, np.inf)))
        dist = dx[k] * ex + dy[k] * ey
        if not (0 < dist < 1.5 * l0):
            continue
        yw = dist - 0.5 * l0
        un = ua[i] * ex + va[i] * ey
        tx, ty = ua[i] - un * ex, va[i] - un * ey
        ut = math.hypot(tx, ty)
        if not ut > 0:
            continue
        lg = max(2.0, math.log(30.0 * yw / ks)) if yw > 0 else 2.0
        f = 0.41**2 * ut / (lg * lg * l0)
        ax[i], ay[i] = -f * tx, -f * ty
    return ax, ay
