"""MPS operators: consistency on lattices, the compiled operators against the NumPy
reference on random point sets, pressure-gradient variants and the Tait EOS."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wcmps
from wcmps import _core
from wcmps import reference as R

SETTINGS = settings(max_examples=40, deadline=None)
VARIANTS = {"standard": 0, "min": 1, "symmetric": 2}


def lattice(n_side: int, jitter: float = 0.0, seed: int = 0, size: float = 1.0):
    """Square lattice of n_side^2 points on [0, size]^2 (centres at (i + 1/2) l0), with an
    optional uniform random displacement of +-jitter*l0 per coordinate."""
    l0 = size / n_side
    k = (np.arange(n_side) + 0.5) * l0
    X, Y = np.meshgrid(k, k)
    x, y = X.ravel(), Y.ravel()
    if jitter:
        rng = np.random.default_rng(seed)
        x = x + jitter * l0 * rng.uniform(-1, 1, x.size)
        y = y + jitter * l0 * rng.uniform(-1, 1, y.size)
    return x, y, l0


def interior(x: np.ndarray, y: np.ndarray, re: float, size: float = 1.0) -> np.ndarray:
    """Points whose kernel support lies inside the point set (at least re from the edge)."""
    return (x >= re) & (x <= size - re) & (y >= re) & (y <= size - re)


RESOLUTIONS = [20, 40, 80]


# ---------------------------------------------------------------------------- lattice consistency
@pytest.mark.parametrize("n_side", RESOLUTIONS)
def test_gradient_of_linear_field_exact_on_lattice(n_side: int) -> None:
    x, y, l0 = lattice(n_side)
    re = 3.1 * l0
    n0, _ = _core.lattice_constants(re, l0)
    f = 0.7 * x - 1.3 * y + 2.0
    m = interior(x, y, re)
    for gx, gy in (_core.gradient(x, y, f, re, n0), R.gradient(x, y, f, re, n0)):
        np.testing.assert_allclose(gx[m], 0.7, rtol=0, atol=1e-12)
        np.testing.assert_allclose(gy[m], -1.3, rtol=0, atol=1e-12)


@pytest.mark.parametrize("n_side", RESOLUTIONS)
def test_laplacian_of_quadratic_exact_on_lattice(n_side: int) -> None:
    """lap(x^2 + 2 y^2 + 0.5 x y + x) = 6: the lattice's 4-fold symmetry and the lambda
    normalisation make the MPS Laplacian exact for quadratics (round-off only)."""
    x, y, l0 = lattice(n_side)
    re = 3.1 * l0
    n0, lam = _core.lattice_constants(re, l0)
    f = x * x + 2 * y * y + 0.5 * x * y + x
    m = interior(x, y, re)
    for lap in (_core.laplacian(x, y, f, re, n0, lam), R.laplacian(x, y, f, re, n0, lam)):
        # round-off: f ~ 1 differenced over l0^2 -> eps / l0^2 ~ 1e-12 at l0 = 1/80
        np.testing.assert_allclose(lap[m], 6.0, rtol=0, atol=1e-9)


@pytest.mark.parametrize("n_side", RESOLUTIONS)
def test_reference_divergence_of_linear_field_exact_on_lattice(n_side: int) -> None:
    """div (0.7 x - 0.2 y, 0.4 x - 1.3 y) = -0.6 in the interior of a lattice (the bulk
    viscosity's divergence; the core's term is checked against this reference in
    test_bulk_viscosity.py), and only the masked neighbours count."""
    x, y, l0 = lattice(n_side)
    re = 3.1 * l0
    n0, _ = _core.lattice_constants(re, l0)
    u, v = 0.7 * x - 0.2 * y, 0.4 * x - 1.3 * y
    m = interior(x, y, re)
    np.testing.assert_allclose(R.divergence(x, y, u, v, re, n0)[m], -0.6, rtol=0, atol=1e-12)
    # masking out every neighbour leaves nothing; a mask of the wrong shape is an error
    assert np.all(R.divergence(x, y, u, v, re, n0, np.zeros(x.size, bool)) == 0.0)
    with pytest.raises(ValueError, match="neighbours"):
        R.divergence(x, y, u, v, re, n0, np.ones(3, bool))


def test_smooth_field_errors_shrink_second_order_on_lattice() -> None:
    """f = sin(pi x) sin(pi y) on a fixed domain at three resolutions, re = 3.1 l0: the
    interior error of the gradient and of the Laplacian falls ~4x per halving of l0."""
    eg, el = [], []
    for n_side in RESOLUTIONS:
        x, y, l0 = lattice(n_side)
        re = 3.1 * l0
        n0, lam = _core.lattice_constants(re, l0)
        f = np.sin(math.pi * x) * np.sin(math.pi * y)
        m = interior(x, y, re)
        gx, gy = _core.gradient(x, y, f, re, n0)
        ex = math.pi * np.cos(math.pi * x) * np.sin(math.pi * y)
        ey = math.pi * np.sin(math.pi * x) * np.cos(math.pi * y)
        eg.append(max(np.max(np.abs(gx[m] - ex[m])), np.max(np.abs(gy[m] - ey[m]))))
        lap = _core.laplacian(x, y, f, re, n0, lam)
        el.append(np.max(np.abs(lap[m] + 2 * math.pi**2 * f[m])))
    assert el[0] < 0.01 * 2 * math.pi**2  # 1 % of max|lap f| already at 20 points per unit
    assert eg[0] < 0.01 * math.pi
    for errs in (eg, el):
        for a, b in zip(errs, errs[1:]):
            assert 3.5 < a / b < 4.5


@pytest.mark.parametrize("jitter", [0.02, 0.1])
def test_gradient_of_linear_field_bounded_on_jittered_lattice(jitter: float) -> None:
    """The MPS gradient is not exact on irregular points; its error for a linear field is
    O(jitter) relative and does not grow with resolution."""
    errs = []
    a = np.array([0.7, -1.3])
    for n_side in RESOLUTIONS:
        x, y, l0 = lattice(n_side, jitter, seed=n_side)
        re = 3.1 * l0
        n0, _ = _core.lattice_constants(re, l0)
        f = a[0] * x + a[1] * y + 2.0
        m = interior(x, y, re)
        gx, gy = _core.gradient(x, y, f, re, n0)
        errs.append(float(np.max(np.hypot(gx[m] - a[0], gy[m] - a[1]))))
    assert max(errs) < 3.0 * jitter * np.hypot(*a)
    assert errs[-1] < 1.5 * errs[0]


def test_laplacian_of_quadratic_on_jittered_lattice() -> None:
    """Irregular points: the MPS Laplacian error is bounded at a fixed resolution and
    proportional to the jitter; with jitter in units of l0 fixed it grows like 1/l0 (the
    first-order term sum_j (grad f . r_ij) W_ij no longer cancels - a known property of
    the MPS Laplacian, not a bug)."""
    errs = {}
    for n_side in (20, 40):
        for jitter in (0.005, 0.02):
            x, y, l0 = lattice(n_side, jitter, seed=7)
            re = 3.1 * l0
            n0, lam = _core.lattice_constants(re, l0)
            f = x * x + 2 * y * y + 0.5 * x * y + x
            gmax = float(np.max(np.hypot(2 * x + 0.5 * y + 1, 4 * y + 0.5 * x)))
            m = interior(x, y, re)
            lap = _core.laplacian(x, y, f, re, n0, lam)
            err = float(np.max(np.abs(lap[m] - 6.0)))
            assert err < 3.0 * jitter * gmax / l0 + 0.5 * jitter * 6.0
            errs[n_side, jitter] = err
    for n_side in (20, 40):
        assert 2.5 < errs[n_side, 0.02] / errs[n_side, 0.005] < 5.5  # linear in the jitter


# ---------------------------------------------------------------------------- compiled vs reference
@st.composite
def point_sets(draw, dedupe: bool):
    """Random N <= 60 points in a box, a radius re, and a field; sometimes snapped to a
    lattice (many equal distances) or clustered."""
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(1, 60))
    box = draw(st.floats(0.1, 10.0))
    re = draw(st.floats(0.05, 0.8)) * box
    mode = draw(st.sampled_from(["uniform", "lattice", "cluster"]))
    rng = np.random.default_rng(seed)
    if mode == "uniform":
        x, y = rng.uniform(0, box, n), rng.uniform(0, box, n)
    elif mode == "lattice":
        k = 8
        x = np.floor(rng.uniform(0, k, n)) * box / k
        y = np.floor(rng.uniform(0, k, n)) * box / k
    else:
        x = 0.5 * box + 0.1 * box * rng.standard_normal(n)
        y = 0.5 * box + 0.1 * box * rng.standard_normal(n)
    if dedupe:  # the gradient divides by r^2: drop points (almost) on top of another
        keep = np.ones(n, dtype=bool)
        for i in range(n):
            if keep[i]:
                d2 = (x[i + 1:] - x[i]) ** 2 + (y[i + 1:] - y[i]) ** 2
                keep[i + 1:] &= d2 > (1e-3 * re) ** 2
        x, y = x[keep], y[keep]
    f = rng.uniform(-1, 1, x.size) * draw(st.sampled_from([1.0, 1e5]))
    return x, y, f, re


def _gradient_scale(x, y, f, re, n0):
    """(d/n0) sum_j |f_j - f_i| W / r per row: the size of the terms, for round-off bounds."""
    i, j = R.pairs(x, y, re)
    r = np.hypot(x[j] - x[i], y[j] - y[i])
    s = np.abs(f[j] - f[i]) * R.kernel(r, re) / r
    return 2.0 / n0 * np.bincount(i, weights=s, minlength=x.size)


@SETTINGS
@given(ps=point_sets(dedupe=False))
def test_number_density_matches_reference(ps) -> None:
    x, y, _, re = ps
    got = _core.number_density(x, y, re)
    ref = R.number_density(x, y, re)
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-13)


@SETTINGS
@given(ps=point_sets(dedupe=True))
def test_gradient_matches_reference(ps) -> None:
    x, y, f, re = ps
    n0 = 4.7
    gx, gy = _core.gradient(x, y, f, re, n0)
    rx, ry = R.gradient(x, y, f, re, n0)
    tol = 1e-12 * _gradient_scale(x, y, f, re, n0) + 1e-300
    assert np.all(np.abs(gx - rx) <= tol)
    assert np.all(np.abs(gy - ry) <= tol)


@SETTINGS
@given(ps=point_sets(dedupe=False))
def test_laplacian_matches_reference(ps) -> None:
    x, y, f, re = ps
    n0, lam = 4.7, 0.31 * re * re
    got = _core.laplacian(x, y, f, re, n0, lam)
    ref = R.laplacian(x, y, f, re, n0, lam)
    i, j = R.pairs(x, y, re)
    scale = 4.0 / (lam * n0) * np.bincount(i, weights=np.abs(f[j] - f[i]), minlength=x.size)
    assert np.all(np.abs(got - ref) <= 1e-12 * scale + 1e-300)


@SETTINGS
@given(ps=point_sets(dedupe=True), variant=st.sampled_from(sorted(VARIANTS)))
def test_pressure_gradient_matches_reference(ps, variant: str) -> None:
    x, y, p, re = ps
    p = np.abs(p)  # pressures are >= 0 in the solver (clipped EOS); signs are tested below
    n0, rho = 4.7, 998.0
    if variant == "min":
        # A pair exactly at re (a lattice with re a whole number of spacings) is within re
        # or not by rounding, and the min form's reference pressure min(p_i, p_j) jumps with
        # it: the core (W / r^2 > 0 in float) and the reference (r < re) may round it apart.
        # Move re off such a tie; every other variant is continuous there (W -> 0).
        i, j = R.pairs(x, y, 1.01 * re)
        if np.any(np.abs(np.hypot(x[j] - x[i], y[j] - y[i]) / re - 1.0) < 1e-9):
            re *= 1.0 + 1e-6
    ax, ay = _core.pressure_gradient(x, y, p, re, n0, rho, VARIANTS[variant])
    rx, ry = R.pressure_acceleration(x, y, p, re, n0, rho, variant)
    scale = _gradient_scale(x, y, p, re, n0) / rho
    if variant != "standard":  # terms (p_j + p_i) W / r (symmetric), (p_j - min p) W / r (min)
        i, j = R.pairs(x, y, re)
        r = np.hypot(x[j] - x[i], y[j] - y[i])
        if variant == "symmetric":
            dp = p[j] + p[i]
        else:
            pmin = p.copy()
            np.minimum.at(pmin, i, p[j])
            dp = p[j] - pmin[i]
        scale = 2.0 / (n0 * rho) * np.bincount(i, weights=dp * R.kernel(r, re) / r, minlength=x.size)
    tol = 1e-6 * scale + 1e-300  # the pair term W / r^2 is cached in float (about 6e-8 relative)
    assert np.all(np.abs(ax - rx) <= tol)
    assert np.all(np.abs(ay - ry) <= tol)


def test_pressure_gradient_rejects_unknown_variant() -> None:
    x = np.array([0.0, 0.1])
    with pytest.raises(ValueError):
        _core.pressure_gradient(x, x, x, 0.3, 1.0, 1.0, 3)
    with pytest.raises(ValueError):
        R.pressure_acceleration(x, x, x, 0.3, 1.0, 1.0, "max")  # type: ignore[arg-type]


# ---------------------------------------------------------------------------- variants
def _pair_setup():
    # two particles 0.5 re apart along x
    re = 1.0
    x = np.array([0.0, 0.5])
    y = np.array([0.0, 0.0])
    return x, y, re


def test_pressure_variants_on_a_pair() -> None:
    x, y, re = _pair_setup()
    n0, rho = 2.0, 1000.0
    p = np.array([3000.0, 1000.0])
    w = 0.125  # W(re/2)
    c = -2.0 / (n0 * rho)
    # standard: a_0 = c (p1 - p0) dx W / r^2, dx = +0.5, r^2 = 0.25
    std = R.pressure_acceleration(x, y, p, re, n0, rho, "standard")[0]
    np.testing.assert_allclose(std, [c * (1000 - 3000) * 0.5 * w / 0.25, c * (3000 - 1000) * -0.5 * w / 0.25])
    # min: p_min = 1000 for both -> particle 1 (the low one) feels nothing, 0 is pushed to -x
    mn = R.pressure_acceleration(x, y, p, re, n0, rho, "min")[0]
    np.testing.assert_allclose(mn, [c * (1000 - 1000) * 0.5 * w / 0.25, c * (3000 - 1000) * -0.5 * w / 0.25])
    # symmetric: (p_j + p_i): equal and opposite -> momentum conserving
    sy = R.pressure_acceleration(x, y, p, re, n0, rho, "symmetric")[0]
    np.testing.assert_allclose(sy, [c * 4000 * 0.5 * w / 0.25, c * 4000 * -0.5 * w / 0.25])
    assert sy[0] == -sy[1]
    for name, ref in (("standard", std), ("min", mn), ("symmetric", sy)):
        got = _core.pressure_gradient(x, y, p, re, n0, rho, VARIANTS[name])[0]
        np.testing.assert_allclose(got, ref, rtol=1e-15)


def test_min_variant_is_repulsive_and_uses_neighbours_within_re() -> None:
    """The min form only pushes particles apart, and its minimum ignores particles beyond
    re (here a zero-pressure particle at 1.5 re)."""
    rng = np.random.default_rng(3)
    x, y, l0 = lattice(9, jitter=0.1, seed=3)
    re = 3.1 * l0
    p = rng.uniform(100.0, 200.0, x.size)
    far = np.array([x.mean() + 50 * re]), np.array([y.mean()])
    xa, ya = np.concatenate([x, far[0]]), np.concatenate([y, far[1]])
    pa = np.concatenate([p, [0.0]])
    n0, rho = 5.0, 1000.0
    ax, ay = _core.pressure_gradient(xa, ya, pa, re, n0, rho, VARIANTS["min"])
    rx, ry = R.pressure_acceleration(xa, ya, pa, re, n0, rho, "min")
    np.testing.assert_allclose(ax[:-1], rx[:-1], rtol=0, atol=1e-6 * np.max(np.abs(rx)))  # float pair-term cache
    np.testing.assert_allclose(ay[:-1], ry[:-1], rtol=0, atol=1e-6 * np.max(np.abs(ry)))  # float pair-term cache
    # identical to the same set without the far particle
    bx, _ = _core.pressure_gradient(x, y, p, re, n0, rho, VARIANTS["min"])
    np.testing.assert_array_equal(ax[:-1], bx)
    # repulsive: every pair term (p_j - p_min,i) W / r^2 (r_j - r_i) has p_j - p_min,i >= 0,
    # so a particle alone with one higher-pressure neighbour is pushed away from it
    px, py = np.array([0.0, 0.3 * re]), np.array([0.0, 0.4 * re])
    qx, qy = _core.pressure_gradient(px, py, np.array([10.0, 50.0]), re, n0, rho, VARIANTS["min"])
    assert qx[0] < 0 and qy[0] < 0 and qx[1] == 0.0 and qy[1] == 0.0


def test_symmetric_variant_conserves_momentum() -> None:
    x, y, l0 = lattice(10, jitter=0.2, seed=11)
    re = 3.1 * l0
    p = np.random.default_rng(11).uniform(0.0, 500.0, x.size)
    ax, ay = _core.pressure_gradient(x, y, p, re, 5.0, 1000.0, VARIANTS["symmetric"])
    scale = np.sum(np.abs(ax)) + np.sum(np.abs(ay))
    assert abs(np.sum(ax)) < 1e-13 * scale
    assert abs(np.sum(ay)) < 1e-13 * scale
    sx, sy = _core.pressure_gradient(x, y, p, re, 5.0, 1000.0, VARIANTS["standard"])
    assert abs(np.sum(sx)) > 1e-6 * scale  # the standard form does not (check the check)


def test_uniform_pressure_gives_no_standard_or_min_force() -> None:
    x, y, l0 = lattice(8, jitter=0.1, seed=1)
    p = np.full(x.size, 1234.5)
    for v in ("standard", "min"):
        ax, ay = _core.pressure_gradient(x, y, p, 3.1 * l0, 5.0, 1000.0, VARIANTS[v])
        assert np.all(ax == 0.0) and np.all(ay == 0.0)


# ---------------------------------------------------------------------------- EOS
def test_tait_pressure_values() -> None:
    rho, c0, gamma, n0 = 1000.0, 20.0, 7.0, 8.75
    B = rho * c0**2 / gamma
    assert R.tait_pressure(n0, n0, rho, c0, gamma) == 0.0
    # 1.01^7 by the binomial expansion, independent of pow()
    p101 = B * (sum(math.comb(7, k) * 0.01**k for k in range(8)) - 1.0)
    assert R.tait_pressure(1.01 * n0, n0, rho, c0, gamma) == pytest.approx(p101, rel=1e-12)
    assert p101 == pytest.approx(4122.02, abs=0.01)
    # small compression: p ~ rho c0^2 (n/n0 - 1) (the linearised EOS)
    assert R.tait_pressure(1.0001 * n0, n0, rho, c0, gamma) == pytest.approx(rho * c0**2 * 1e-4, rel=1e-3)
    # expansion: clipped to 0, or negative without clipping
    assert R.tait_pressure(0.99 * n0, n0, rho, c0, gamma) == 0.0
    unclipped = R.tait_pressure(0.99 * n0, n0, rho, c0, gamma, clip=False)
    assert unclipped == pytest.approx(B * (0.99**7 - 1.0), rel=1e-12) and unclipped < 0
    np.testing.assert_array_equal(R.tait_pressure(np.array([0.0, n0, 2 * n0]), n0, rho, c0, gamma),
                                  [0.0, 0.0, B * 127.0])
    # gamma = 1: linear
    assert R.tait_pressure(1.5, 1.0, rho, c0, 1.0) == pytest.approx(rho * c0**2 * 0.5, rel=1e-15)


def _tank_sim(threads: int = 1, wall_pressure: wcmps.WallPressure = wcmps.WallPressure.EOS) -> wcmps.Simulation:
    scene = wcmps.Scene(spacing=0.02)
    scene.add_box(0.0, 0.0, 0.4, 0.4)
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.4, 0.2))
    params = wcmps.SolverParams(spacing=0.02, c0=15.0, threads=threads, wall_pressure=wall_pressure)
    return wcmps.Simulation(scene, params)


@functools.lru_cache(maxsize=None)
def _settled_tank(mode: wcmps.WallPressure) -> tuple[wcmps.Simulation, wcmps.State]:
    """A 0.4 x 0.2 m water column in a box with the ladder's defaults, settled for 1 s
    (~7 sqrt(H/g)); cached, so the tests reading one mode share its run (read only)."""
    from wcmps.defaults import default_params

    scene = wcmps.Scene(spacing=0.02)
    scene.add_box(0.0, 0.0, 0.4, 0.4)
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.4, 0.2))
    params = default_params(0.02, velocity_scale=math.sqrt(9.81 * 0.2), gravity_ramp=0.3, wall_pressure=mode,
                            threads=1)
    sim = wcmps.Simulation(scene, params)
    sim.run(1.0)
    return sim, sim.state()


def test_extrapolated_wall_pressure_follows_the_fluid() -> None:
    """With WallPressure.EXTRAPOLATED a wall particle holds the kernel average of its fluid
    neighbours' pressure carried hydrostatically to it: 0 where no fluid is near, about
    rho g H under the column, and smoother along the bed than the EOS wall pressure."""
    out = {mode: _settled_tank(mode) for mode in (wcmps.WallPressure.EXTRAPOLATED, wcmps.WallPressure.EOS)}
    sim, s = out[wcmps.WallPressure.EXTRAPOLATED]
    prm = sim.params
    re = prm.re  # effective radius [m]
    fluid = s.kind == wcmps.Kind.FLUID
    walls = np.nonzero(s.kind == wcmps.Kind.WALL)[0]
    far = [i for i in walls if np.min(np.hypot(s.x[fluid] - s.x[i], s.y[fluid] - s.y[i])) > 2 * re]
    assert len(far) >= 4
    assert np.all(s.p[far] == 0.0)
    def bed(state):
        m = (state.kind == wcmps.Kind.WALL) & (np.abs(state.y + 0.5 * prm.spacing) < 1e-9)
        m &= (state.x > 0.1) & (state.x < 0.3)
        return state.p[m]
    pb = bed(s)
    assert pb.size > 5
    assert np.mean(pb) == pytest.approx(prm.density * 9.81 * 0.2, rel=0.2)
    pe = bed(out[wcmps.WallPressure.EOS][1])
    assert np.std(pb) < np.std(pe)


def test_dynamic_wall_pressure_is_the_static_one_in_still_water() -> None:
    """In settled water the fluid's acceleration is ~0, so WallPressure.DYNAMIC reads the
    same bed pressure as EXTRAPOLATED (rho g H) and 0 on the dry walls."""
    beds = {}
    for mode in (wcmps.WallPressure.EXTRAPOLATED, wcmps.WallPressure.DYNAMIC):
        sim, s = _settled_tank(mode)
        m = (s.kind == wcmps.Kind.WALL) & (np.abs(s.y + 0.01) < 1e-9) & (s.x > 0.1) & (s.x < 0.3)
        beds[mode] = float(np.mean(s.p[m]))
        dry = (s.kind == wcmps.Kind.WALL) & (s.y > 0.35)
        assert np.all(s.p[dry] == 0.0)
    ext, dyn = beds[wcmps.WallPressure.EXTRAPOLATED], beds[wcmps.WallPressure.DYNAMIC]
    assert ext == pytest.approx(1000.0 * 9.81 * 0.2, rel=0.2)
    assert dyn == pytest.approx(ext, rel=0.02)


def _spinning_disc(mode: str) -> float:
    """Mean pressure of the first wall layer around a disc of water spun up as a solid body
    (no gravity), after 0.15 s."""
    R, l0, om = 0.1, 0.005, 10.0
    th = np.linspace(0.0, 2.0 * math.pi, 181)
    circ = np.c_[R * np.cos(th), R * np.sin(th)]
    scene = wcmps.Scene(spacing=l0)
    scene.add_wall(circ, fluid_side="left")
    scene.add_fluid(wcmps.Polygon(circ[:-1]))
    params = wcmps.SolverParams(spacing=l0, c0=20.0, gravity=(0.0, 0.0), wall_pressure=mode, threads=1,
                                bulk_viscosity=0.05)
    sim = wcmps.Simulation(scene, params)
    kind, x, y = (np.asarray(sim.view(k)) for k in ("kind", "x", "y"))
    u, v = sim.core.view("u"), sim.core.view("v")
    f = kind == wcmps.Kind.FLUID
    u[f], v[f] = -om * y[f], om * x[f]
    sim.run(0.15)
    s = sim.state()
    first = (s.kind == wcmps.Kind.WALL) & (np.hypot(s.x, s.y) < R + 0.6 * l0)
    return float(np.mean(s.p[first]))


def test_dynamic_wall_pressure_sees_the_centripetal_rise_on_a_concave_wall() -> None:
    """Water turning along a concave wall accelerates towards the centre, so the pressure
    rises towards the wall faster than gravity alone says: the dynamic extrapolation
    reads the rim higher than the static one (by rho omega^2 R times the kernel-weighted
    distance, about 5 % here)."""
    static, dynamic = _spinning_disc("extrapolated"), _spinning_disc("dynamic")
    assert static > 0.0
    assert dynamic > 1.02 * static


@pytest.mark.parametrize("kw, match", [
    ({"wall_pressure_floor": 1.0}, "wall_pressure_floor"),
    ({"wall_pressure_floor": math.nan}, "wall_pressure_floor"),
    ({"wall_pressure_floor": -math.inf}, "wall_pressure_floor"),
    ({"wall_pressure_floor": "low"}, "wall_pressure_floor"),
    ({"wall_pressure_floor": -100.0, "wall_pressure": "eos"}, "extrapolated"),
])
def test_bad_wall_pressure_floor_is_a_clear_error(kw: dict, match: str) -> None:
    with pytest.raises(wcmps.ParameterError, match=match):
        wcmps.SolverParams(spacing=0.01, c0=10.0, **kw)


def test_dynamic_wall_pressure_round_trips_through_the_params_dict() -> None:
    p = wcmps.SolverParams(spacing=0.01, c0=10.0, wall_pressure="dynamic", wall_pressure_floor=-500)
    assert p.wall_pressure is wcmps.WallPressure.DYNAMIC and p.wall_pressure_floor == -500.0
    d = p.to_dict()
    assert d["wall_pressure"] == "dynamic" and d["wall_pressure_floor"] == -500.0
    assert wcmps.SolverParams(**d) == p


def test_compiled_eos_and_ghost_pressure_in_the_solver() -> None:
    """After a step, every fluid/wall particle not flagged free-surface holds the Tait
    pressure of its number density (the compiled EOS = the reference one), surface
    particles hold 0, and ghosts hold max(0, p_wall + rho g.(r_ghost - r_wall)) or 0."""
    sim = _tank_sim()
    sim.run(10 * sim.dt, max_steps=10)
    s = sim.state()
    prm = sim.params
    kind = s.kind
    solid_or_fluid = kind != wcmps.Kind.GHOST
    ref = R.tait_pressure(s.n, sim.n0, prm.density, prm.sound_speed, prm.gamma)
    inner = solid_or_fluid & (s.surface == 0)
    assert np.count_nonzero(inner & (kind == wcmps.Kind.FLUID)) > 100
    assert np.count_nonzero(ref[inner] > 0) > 50
    # (n/n0)^gamma - 1 cancels: an ulp of pow() is B * 1e-16 absolute, B = rho c0^2 / gamma
    B = prm.density * prm.sound_speed**2 / prm.gamma
    np.testing.assert_allclose(s.p[inner], ref[inner], rtol=1e-12, atol=1e-13 * B)
    surf = solid_or_fluid & (s.surface == 1)
    assert np.all(s.p[surf] == 0.0)
    assert np.all(s.n[surf] < prm.beta * sim.n0)
    # ghosts (ids are input indices; static particles keep them)
    wall_of = sim.particles.wall_of
    g = np.nonzero(kind == wcmps.Kind.GHOST)[0]
    w = wall_of[s.id[g]]
    gx, gy = prm.gravity
    pw = s.p[w]
    expect = np.where(pw > 0, np.maximum(0.0, pw + prm.density * (gx * (s.x[g] - s.x[w]) + gy * (s.y[g] - s.y[w]))),
                      0.0)
    np.testing.assert_allclose(s.p[g], expect, rtol=1e-12, atol=1e-9)
    assert np.count_nonzero(expect > 0) > 10
