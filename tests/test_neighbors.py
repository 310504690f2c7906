"""The cell-linked neighbour search ``wcmps._core.neighbor_pairs`` against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wcmps import _core
from wcmps import reference as R

SETTINGS = settings(max_examples=50, deadline=None)


def brute_pairs(x: np.ndarray, y: np.ndarray, radius: float) -> set[tuple[int, int]]:
    """O(N^2) loop, same squared-distance test as the contract: dx^2 + dy^2 < radius^2."""
    out = set()
    r2 = radius * radius
    for i in range(len(x)):
        for j in range(len(x)):
            if i != j:
                dx, dy = x[j] - x[i], y[j] - y[i]
                if dx * dx + dy * dy < r2:
                    out.add((i, j))
    return out


def compiled_pairs(x: np.ndarray, y: np.ndarray, radius: float) -> list[tuple[int, int]]:
    I, J = _core.neighbor_pairs(x, y, radius)
    assert I.dtype == np.int32 and J.dtype == np.int32 and I.shape == J.shape
    return list(zip(I.tolist(), J.tolist()))


def check_cloud(x: np.ndarray, y: np.ndarray, radius: float) -> None:
    got = compiled_pairs(x, y, radius)
    assert len(got) == len(set(got)), "a pair is listed twice"
    assert all(i != j for i, j in got), "self pair"
    gs = set(got)
    assert gs == {(j, i) for i, j in gs}, "pairs not symmetric"
    assert gs == brute_pairs(x, y, radius)
    # the reference module's pair search agrees too (it is used by the operator references)
    ri, rj = R.pairs(x, y, radius)
    assert set(zip(ri.tolist(), rj.tolist())) == gs


# ---------------------------------------------------------------------------- clouds
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 60), span=st.floats(1e-3, 1e3),
       radius_frac=st.floats(0.01, 1.5))
def test_random_clouds(seed: int, n: int, span: float, radius_frac: float) -> None:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-span, span, n) + 0.3 * span
    y = rng.uniform(-span, span, n) - 7.0 * span
    check_cloud(x, y, radius_frac * span)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 30), copies=st.integers(1, 4),
       radius=st.floats(0.05, 2.0))
def test_clouds_with_duplicate_points(seed: int, n: int, copies: int, radius: float) -> None:
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 3, n)
    y = rng.uniform(0, 3, n)
    pick = rng.integers(0, n, size=copies * 3)
    x = np.concatenate([x, x[pick]])
    y = np.concatenate([y, y[pick]])
    perm = rng.permutation(len(x))
    check_cloud(x[perm], y[perm], radius)


@SETTINGS
@given(ij=st.lists(st.tuples(st.integers(-16, 16), st.integers(-16, 16)), min_size=1, max_size=60),
       radius=st.sampled_from([0.125, 0.25, 0.5, 1.0]))
def test_points_on_cell_boundaries(ij: list[tuple[int, int]], radius: float) -> None:
    """Dyadic coordinates: points sit exactly on cell faces (cell side = radius, grid origin
    at the smallest coordinate) and many pairs are exactly ``radius`` apart (excluded)."""
    a = np.asarray(ij, dtype=float) / 8.0
    check_cloud(a[:, 0], a[:, 1], radius)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 60), tight=st.floats(1e-9, 0.2))
def test_clustered_points(seed: int, n: int, tight: float) -> None:
    """Most points in a cluster far smaller than the radius, a few far away (sparse grid)."""
    rng = np.random.default_rng(seed)
    radius = 0.1
    x = 5.0 + tight * radius * rng.standard_normal(n)
    y = -2.0 + tight * radius * rng.standard_normal(n)
    far = rng.random(n) < 0.15
    x[far] += rng.uniform(-500, 500, far.sum()) * radius
    y[far] += rng.uniform(-500, 500, far.sum()) * radius
    check_cloud(x, y, radius)


def test_single_point_and_empty() -> None:
    assert compiled_pairs(np.array([0.3]), np.array([-1.2]), 0.1) == []
    assert compiled_pairs(np.zeros(0), np.zeros(0), 0.1) == []


def test_two_points_threshold_is_strict() -> None:
    x = np.array([0.0, 0.5])
    y = np.array([0.0, 0.0])
    assert compiled_pairs(x, y, 0.5) == []
    assert sorted(compiled_pairs(x, y, 0.5000001)) == [(0, 1), (1, 0)]


def test_lattice_neighbour_counts() -> None:
    """Interior points of a square lattice have the lattice's neighbour count within re."""
    k = np.arange(12, dtype=float)
    X, Y = np.meshgrid(k, k)
    x, y = X.ravel(), Y.ravel()
    I, _ = _core.neighbor_pairs(x, y, 3.1)
    counts = np.bincount(I, minlength=len(x))
    interior = (x >= 4) & (x <= 7) & (y >= 4) & (y <= 7)
    # lattice points with 0 < i^2 + j^2 < 3.1^2 = 9.61: 28
    assert np.all(counts[interior] == 28)


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_coordinates_raise(bad: float) -> None:
    x = np.array([0.0, 1.0, 2.0])
    y = np.array([0.0, 1.0, 2.0])
    x2 = x.copy()
    x2[1] = bad
    with pytest.raises(ValueError):
        _core.neighbor_pairs(x2, y, 1.5)
    y2 = y.copy()
    y2[2] = bad
    with pytest.raises(ValueError):
        _core.neighbor_pairs(x, y2, 1.5)


@pytest.mark.parametrize("radius", [0.0, -1.0, np.nan, np.inf])
def test_bad_radius_raises(radius: float) -> None:
    with pytest.raises(ValueError):
        _core.neighbor_pairs(np.array([0.0, 1.0]), np.array([0.0, 0.0]), radius)


def test_mismatched_or_bad_shapes_raise() -> None:
    with pytest.raises(ValueError):
        _core.neighbor_pairs(np.zeros(3), np.zeros(4), 1.0)
    with pytest.raises(ValueError):
        _core.neighbor_pairs(np.zeros((2, 2)), np.zeros((2, 2)), 1.0)


def test_grid_too_fine_for_the_cloud_raises() -> None:
    with pytest.raises(ValueError):
        _core.neighbor_pairs(np.array([0.0, 1.0]), np.array([0.0, 0.0]), 1e-6)


# ---------------------------------------------------------------------------- known bug
def test_pair_just_inside_radius_across_two_cell_faces() -> None:
    h, xi, xj = 1.7218589515456644, 55.09948644946126, 56.82134540100692
    x = np.array([0.0, xi, xj])
    y = np.zeros(3)
    assert (xj - xi) ** 2 < h * h  # the pair is inside the radius
    assert sorted(compiled_pairs(x, y, h)) == [(1, 2), (2, 1)]


# ------------------------------------------------------------- row order and prefixes
# The solver's list is built with a skin (search radius re + skin) and reused while the
# particles move less than skin / 2; its rows are ordered by distance level, and a pair loop with
# interaction radius re visits only the prefix of each row that can be within re now
# (NeighborList::prefix). These check that contract on its own binding.
def _rows(I: np.ndarray, J: np.ndarray) -> dict[int, list[int]]:
    rows: dict[int, list[int]] = {}
    for i, j in zip(I.tolist(), J.tolist()):
        rows.setdefault(i, []).append(j)
    return rows


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 150), skin_frac=st.floats(0.02, 0.6))
def test_prefixes_grow_with_reach_and_end_as_the_whole_row(seed: int, n: int, skin_frac: float) -> None:
    """Unmoved points: the prefix for reach r holds every pair within inner + r, prefixes
    grow with r (each the start of the row), and a reach of the whole skin gives every pair."""
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(0, 5, n), rng.uniform(0, 5, n)
    inner = 1.0
    skin = skin_frac * inner
    radius = inner + skin
    I, J = _core.neighbor_prefix_pairs(x, y, radius, inner, np.inf)
    assert set(zip(I.tolist(), J.tolist())) == brute_pairs(x, y, radius)
    full = _rows(I, J)
    for reach in np.linspace(0.0, skin, 9):
        Ir, Jr = _core.neighbor_prefix_pairs(x, y, radius, inner, reach)
        assert brute_pairs(x, y, inner + reach) <= set(zip(Ir.tolist(), Jr.tolist()))
        for i, row in _rows(Ir, Jr).items():
            assert row == full[i][: len(row)], f"row {i}: the prefix is not the start of the row"


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 150), skin_frac=st.floats(0.05, 0.6),
       move_frac=st.floats(0.0, 1.0))
def test_prefix_holds_every_pair_now_within_the_radius(seed: int, n: int, skin_frac: float,
                                                       move_frac: float) -> None:
    """Points built at (xb, yb), then moved by at most d <= skin / 2: every pair now within
    the interaction radius is in the prefix for reach = 2 d, and the prefix is part of the row."""
    rng = np.random.default_rng(seed)
    xb, yb = rng.uniform(0, 4, n), rng.uniform(0, 4, n)
    inner = 1.0
    skin = skin_frac * inner
    d = move_frac * skin / 2
    ang = rng.uniform(0, 2 * np.pi, n)
    mag = d * np.sqrt(rng.uniform(0, 1, n))
    mag[rng.integers(n)] = d  # one point moves the whole bound
    x, y = xb + mag * np.cos(ang), yb + mag * np.sin(ang)
    moved = float(np.max(np.hypot(x - xb, y - yb)))
    I, J = _core.neighbor_prefix_pairs(xb, yb, inner + skin, inner, 2 * moved)
    prefix = set(zip(I.tolist(), J.tolist()))
    assert prefix <= brute_pairs(xb, yb, inner + skin)
    assert brute_pairs(x, y, inner) <= prefix


def test_prefix_at_zero_reach_is_the_pairs_within_the_radius() -> None:
    rng = np.random.default_rng(7)
    x, y = rng.uniform(0, 6, 400), rng.uniform(0, 6, 400)
    I, J = _core.neighbor_prefix_pairs(x, y, 1.3, 1.0, 0.0)
    assert set(zip(I.tolist(), J.tolist())) == brute_pairs(x, y, 1.0)
    # a reach short of the skin trims the rows; the skin's worth gives them whole
    assert len(_core.neighbor_prefix_pairs(x, y, 1.3, 1.0, 0.1)[0]) < len(_core.neighbor_pairs(x, y, 1.3)[0])
    assert len(_core.neighbor_prefix_pairs(x, y, 1.3, 1.0, 0.3)[0]) == len(_core.neighbor_pairs(x, y, 1.3)[0])


@pytest.mark.parametrize("args", [(1.0, 1.5, 0.0), (1.0, 0.0, 0.0), (1.0, 0.5, -1.0), (1.0, 0.5, np.nan)])
def test_prefix_pairs_bad_arguments_raise(args: tuple[float, float, float]) -> None:
    with pytest.raises(ValueError):
        _core.neighbor_prefix_pairs(np.zeros(3), np.arange(3.0), *args)
