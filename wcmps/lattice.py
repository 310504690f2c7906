"""Lattice sums next to a flat wall: where rows of fluid particles have the number density n0.

The fluid starts on a square lattice of spacing l0, and n0 is that lattice's sum of the
kernel. A flat wall whose particles continue the fluid's lattice (``wall_refinement`` 1)
gives every row above it n0 exactly. A wall at l0 / m (refined walls, each particle
weighted 1 / m^2) is a finer quadrature of the same half-plane, so the rows next to it sum
to more than n0: 1.5 % for the first row, 0.8 % for the second at re = 3.1 l0 and m = 2.
Left on the lattice, those rows are compressed, and the weakly compressible pressure pushes
them out until they settle a few hundredths of a spacing further from the wall.

An inlet's buffer particles are held on their rows, so they cannot settle:
:func:`settled_row_offsets` gives the row heights at which a semi-infinite column of rows
over a flat refined wall has n = n0 at every row. A uniform lift of all rows (the wall's
effective surface moving out) and a small correction on the first few rows are solved
together, so the rows above keep the fluid's spacing. The sum is averaged over the wall's
x-phase, because a buffer slides over the wall particles and sees every phase.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .reference import kernel, lattice_constants

__all__ = ["row_number_density", "settled_row_offsets"]

#: the wall's x-phase is averaged over this many evenly spaced offsets of its period l0 / m
PHASES = 32


def _reach(re_ratio: float) -> int:
    return int(math.ceil(re_ratio)) + 1


def _check(re_ratio: float, wall_refinement: int) -> tuple[float, int]:
    """re/l0 in (1, 8] and an integer refinement in [1, 4], as SolverParams takes them."""
    re, m = float(re_ratio), int(wall_refinement)
    if not (1.0 < re <= 8.0) or m != wall_refinement or not (1 <= m <= 4):
        raise ValueError(f"re_ratio must be in (1, 8] and wall_refinement an integer in [1, 4], got"
                         f" {re_ratio!r} and {wall_refinement!r}")
    return re, m


def row_number_density(heights: ArrayLike, re_ratio: float, wall_refinement: int, *,
                       phase: float | None = None) -> NDArray[np.float64]:
    """The number density, over the lattice's n0, at a particle of each fluid row above a
    flat wall (units of l0: the wall surface at y = 0, its particles in rows l0 / m apart
    below it with the first at -l0 / (2 m), weighted 1 / m^2; fluid rows at ``heights``,
    each a row of particles l0 apart, one of them at x = 0). ``phase``: the x of a wall
    particle (units of l0); None averages over the wall's period (:data:`PHASES` phases)."""
    re, m = _check(re_ratio, wall_refinement)
    y = np.asarray(heights, dtype=float)
    reach = _reach(re)
    n0, _ = lattice_constants(re, 1.0)
    dx = np.arange(-reach, reach + 1, dtype=float)
    # fluid: every row, the particle's own position left out
    dy = y[None, :] - y[:, None]  # (row of the particle, row of the neighbour)
    r = np.hypot(dx[None, None, :], dy[:, :, None])
    w = kernel(r, re)
    w[np.arange(y.size), np.arange(y.size), reach] = 0.0  # dx = 0 in its own row: itself
    n = w.sum(axis=(1, 2))
    # wall: rows below the surface within the kernel's reach, averaged over the x-phase
    ls = 1.0 / m
    wy = -(np.arange(int(math.ceil(re * m)) + 1) + 0.5) * ls
    ph = (np.arange(PHASES) + 0.5) / PHASES * ls if phase is None else np.array([float(phase) % ls])
    wx = (np.arange(-reach * m - 1, reach * m + 2) * ls)[None, :] + ph[:, None]  # (phase, column)
    rw = np.hypot(wx[None, :, :, None], (wy[None, None, None, :] - y[:, None, None, None]))
    n_wall = kernel(rw, re).sum(axis=(2, 3)).mean(axis=1) / m**2
    return (n + n_wall) / n0


@functools.lru_cache(maxsize=None)
def _solved(re_ratio: float, wall_refinement: int) -> tuple[float, tuple[float, ...]]:
    from scipy.optimize import least_squares

    reach = _reach(re_ratio)
    k = reach + 1  # rows with their own correction
    rows = k + 3 * reach  # a column deep enough that its top rows do not see the wall
    base = np.arange(rows) + 0.5
    checked = k + reach  # rows whose number density is solved for

    def residual(p: NDArray[np.float64]) -> NDArray[np.float64]:
        y = base + p[0]
        y[:k] += p[1:]
        return row_number_density(y, re_ratio, wall_refinement)[:checked] - 1.0

    sol = least_squares(residual, np.zeros(k + 1), xtol=1e-13, ftol=1e-13, gtol=1e-13)
    left = float(np.max(np.abs(residual(sol.x))))
    if left > 1e-5:  # the lift and corrections should meet n0 to rounding level
        raise RuntimeError(f"settled_row_offsets: no row heights give n0 over a wall at l0/{wall_refinement}"
                           f" (re/l0 = {re_ratio:g}): {left:.2e} left")
    return float(sol.x[0]), tuple(float(v) for v in sol.x[1:])


def settled_row_offsets(rows: int, re_ratio: float, wall_refinement: int) -> NDArray[np.float64]:
    """How far (in units of l0) each of ``rows`` lattice rows above a flat wall must be
    lifted for every row to have the lattice's n0 (:func:`row_number_density` within 1e-5).

    With ``wall_refinement`` 1 the wall continues the fluid's lattice and the rows already
    have n0 at its phase: all zeros. For m > 1 every row is lifted by the same amount (the
    refined wall's effective surface lies that much further out: 0.027 l0 at re = 3.1 l0,
    m = 2) and the rows within the kernel's reach get a correction of their own (at most
    0.012 l0 there)."""
    n = int(rows)
    if n < 0:
        raise ValueError(f"rows must be >= 0, got {rows!r}")
    re, m = _check(re_ratio, wall_refinement)
    if m == 1:
        return np.zeros(n)
    lift, corr = _solved(re, m)
    out = np.full(n, lift)
    c = min(n, len(corr))
    out[:c] += corr[:c]
    return out
