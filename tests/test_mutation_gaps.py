"""Checks that a mutation-testing campaign found missing: deliberate bugs in the physics
of the compiled core and in the input checks of the Python layer that the rest of the suite
let through. Each test asserts a documented behaviour or a physical property (an operator
against its analytic value, a conservation law, a clear error for bad input), not numbers
copied from a run; each one fails on the bug it was written for."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from wcmps import Kind, ParameterError, ParticleSet, Rectangle, Scene, Simulation, SolverParams, WcmpsWarning
from wcmps import reference as R
from wcmps.defaults import default_params
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.probes import grid_field, pressure_at, section
from wcmps.section_flux import SectionFlux

L0 = 0.02


# ============================================================================ parameter checks
@pytest.mark.parametrize("kw, match", [
    ({"beta": 0.0}, "beta"), ({"beta": -0.5}, "beta"),  # n* < beta n0 <= 0: no particle is ever free surface
    ({"bulk_viscosity": -0.05}, "bulk_viscosity"),  # a negative bulk viscosity feeds the acoustic noise
    ({"bulk_viscosity": 1.5}, "bulk_viscosity"),
    ({"smagorinsky_cs": -0.1}, "smagorinsky_cs"),  # would switch the turbulence model off without a word
])
def test_out_of_range_parameters_are_refused(kw: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        SolverParams(spacing=L0, c0=10.0, **kw)


def test_a_sound_speed_below_ten_times_the_velocity_scale_warns() -> None:
    with pytest.warns(WcmpsWarning, match="below 10 x velocity_scale"):
        SolverParams(spacing=L0, c0=5.0, velocity_scale=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # at the limit, and for the derived c0: no warning
        SolverParams(spacing=L0, c0=10.0, velocity_scale=1.0)
        default_params(L0, velocity_scale=1.0)


def test_a_negative_store_is_refused_by_name() -> None:
    scene = Scene(spacing=L0)
    scene.add_wall(np.array([[-0.3, 0.0], [0.8, 0.0]]))
    scene.add_fluid(Rectangle(0.0, 0.0, 0.4, 0.06))
    params = default_params(L0, velocity_scale=1.0, threads=1)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.06, velocity=0.5)
    with pytest.raises(ParameterError, match="store must be a non-negative integer"):
        open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.6, y_min=-0.1)], store=-1)


# ============================================================================ probes
@pytest.fixture(scope="module")
def tank() -> Simulation:
    """Water 0.2 m deep in a 0.4 m wide tank whose walls stand 0.2 m above it, after a few
    steps (pressure built up in the water and on the wetted walls)."""
    scene = Scene(spacing=L0)
    scene.add_box(0.0, 0.0, 0.4, 0.4)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.4, 0.2))
    sim = Simulation(scene, default_params(L0, velocity_scale=math.sqrt(9.81 * 0.2), threads=1))
    sim.run(1e9, max_steps=30)
    return sim


def _fluid_weight(sim: Simulation, pts: np.ndarray) -> np.ndarray:
    """Kernel weight sum of the FLUID particles at each point (the probes' support)."""
    k = sim.view("kind") == Kind.FLUID
    x, y = sim.view("x")[k], sim.view("y")[k]
    r = np.hypot(x[None, :] - pts[:, 0:1], y[None, :] - pts[:, 1:2])
    return R.kernel(r, sim.params.re).sum(axis=1)


def test_a_probe_at_a_dry_wall_is_nan_not_the_walls_pressure(tank: Simulation) -> None:
    # on the inner face of the side wall, 0.1 m above the water: wall particles all around,
    # no water within re
    pts = np.array([[0.0, 0.3], [0.4, 0.35], [0.2, 0.0]])  # two dry wall points, the wet floor
    assert np.all(_fluid_weight(tank, pts[:2]) == 0.0)
    p = pressure_at(tank, pts)
    assert np.isnan(p[:2]).all()
    assert p[2] > 0.5 * 1000.0 * 9.81 * 0.2  # the floor under 0.2 m of water carries pressure


def test_probes_are_nan_where_the_fluid_support_is_below_min_support(tank: Simulation) -> None:
    # points above the free surface at rising heights: the fluid weight falls from full
    # support to none; every point below min_support n0 must be NaN, every one above finite
    ys = np.linspace(0.15, 0.3, 61)
    pts = np.column_stack([np.full(ys.size, 0.2), ys])
    wf = _fluid_weight(tank, pts)
    weak = (wf > 0.0) & (wf < 0.2 * tank.n0)
    strong = wf >= 0.2 * tank.n0 * (1 + 1e-9)
    assert weak.sum() >= 3 and strong.sum() >= 3  # both kinds of point are probed
    g = grid_field(tank, "u", np.array([0.2]), ys)[:, 0]
    assert np.isnan(g[weak | (wf == 0.0)]).all() and np.isfinite(g[strong]).all()
    p = pressure_at(tank, pts, include_walls=False)
    assert np.isnan(p[weak | (wf == 0.0)]).all() and np.isfinite(p[strong]).all()


def test_a_section_bed_above_the_water_gives_no_depth_not_a_negative_one(tank: Simulation) -> None:
    s = section(tank, 0.2, bed=0.3)  # the water's top is at 0.2 m
    assert math.isnan(s["depth"]) and math.isnan(s["velocity"])
    assert math.isfinite(s["q"])  # the strip still has water: its discharge stands
    wet = section(tank, 0.2, bed=0.0)
    assert wet["depth"] == pytest.approx(0.2, abs=L0)


def test_outflow_buffer_particles_count_as_water_crossing_a_section() -> None:
    c = SectionFlux(1.0)
    ids = np.arange(4)
    kind = np.full(4, Kind.OUTFLOW, dtype=np.int8)
    assert c.update(0.0, ids, np.array([0.9, 0.95, 0.98, 1.2]), np.zeros(4), kind, 0.01) == 0
    # three outflow particles cross forward, the fourth crosses back
    assert c.update(0.1, ids, np.array([1.05, 1.1, 1.2, 0.9]), np.zeros(4), kind, 0.01) == 2
    # a fluid particle that turns into outflow as it crosses (an outlet at the section) counts too
    d = SectionFlux(1.0)
    d.update(0.0, ids[:1], np.array([0.99]), np.zeros(1), np.array([Kind.FLUID], dtype=np.int8), 0.01)
    assert d.update(0.1, ids[:1], np.array([1.01]), np.zeros(1), np.array([Kind.OUTFLOW], dtype=np.int8), 0.01) == 1


# ============================================================================ compiled core
def _free_block(u: np.ndarray | float, v: np.ndarray | float = 0.0, nx: int = 24, ny: int = 16,
                l0: float = 0.01) -> ParticleSet:
    """A block of fluid particles on the square lattice (centres at (i + 1/2) l0), no walls,
    with the given velocity field (arrays over the particles, or constants)."""
    k = (np.arange(max(nx, ny)) + 0.5) * l0
    X, Y = np.meshgrid(k[:nx], k[:ny])
    x, y = X.ravel(), Y.ravel()
    n = x.size
    return ParticleSet(x=x, y=y, u=np.broadcast_to(u, (n,)).astype(float), v=np.broadcast_to(v, (n,)).astype(float),
                       kind=np.full(n, Kind.FLUID, np.int8), wall_of=np.full(n, -1, np.int32), spacing=l0,
                       bounds=(-1.0, -1.0, 1.0 + nx * l0, 1.0 + ny * l0), layers=4)


def _quiet(l0: float = 0.01, **kw: object) -> SolverParams:
    """Everything but what a test switches on is off: no gravity, no viscosity, no bulk
    term, no shifting, no wall contact."""
    base: dict[str, object] = dict(spacing=l0, re_ratio=3.1, c0=10.0, viscosity=0.0, bulk_viscosity=0.0, shifting=0.0,
                                   wall_contact=0.0, gravity=(0.0, 0.0), threads=1)
    base.update(kw)
    return SolverParams(**base)  # type: ignore[arg-type]


def _one_step_du(ps: ParticleSet, prm: SolverParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(du/dt, dv/dt) of every particle over one step, with the start positions (x, y)."""
    sim = Simulation(ps, prm)
    s0 = sim.state()
    sim.run(1e9, max_steps=1)
    s1 = sim.state()
    a, b = np.argsort(s0.id), np.argsort(s1.id)
    dt = prm.fixed_dt
    return (s1.u[b] - s0.u[a]) / dt, (s1.v[b] - s0.v[a]) / dt, s0.x[a], s0.y[a]


@pytest.mark.parametrize("nu, alpha, free_slip", [(1e-3, 0.0, False), (1e-3, 0.0, True), (2e-4, 5e-3, False)])
def test_viscous_acceleration_is_nu_times_the_laplacian(nu: float, alpha: float, free_slip: bool) -> None:
    # u = a y^2: nu lap u = 2 a nu, exact for the MPS Laplacian on the lattice; the numerical
    # viscosity nu_art = alpha c0 l0 adds to it between fluid particles (no walls here, so
    # no-slip and free-slip walls agree)
    a, l0 = 10.0, 0.01
    ps = _free_block(0.0)
    ps.u[:] = a * ps.y ** 2
    prm = _quiet(l0, viscosity=nu, artificial_viscosity=alpha, free_slip=free_slip, fixed_dt=1e-6)
    du, dv, x, y = _one_step_du(ps, prm)
    re = prm.re
    inner = (x > re) & (x < 24 * l0 - re) & (y > re) & (y < 16 * l0 - re)
    assert inner.sum() > 100
    nu_eff = nu + alpha * prm.sound_speed * l0
    np.testing.assert_allclose(du[inner], 2.0 * a * nu_eff, rtol=1e-4)
    np.testing.assert_allclose(dv[inner], 0.0, atol=1e-6 * a * nu_eff)
    # the viscous exchange between particles conserves momentum over the whole block
    assert abs(du.sum()) < 1e-6 * np.abs(du).sum()


def test_smagorinsky_eddy_viscosity_follows_the_strain_rate() -> None:
    # u = a y^2 (y > 0): |S| = sqrt(2 S:S) = du/dy = 2 a y, nu_t = (Cs l0)^2 2 a y, and the
    # MPS viscous term (pair viscosity nu + (nu_t,i + nu_t,j)/2) is div(nu_t grad u) =
    # (Cs l0)^2 8 a^2 y, exact on the lattice for these fields: nu_t where the kernel
    # support is whole (re from the edges), the acceleration where every neighbour's is (2 re)
    a, l0, cs, nx, ny = 50.0, 0.01, 0.15, 24, 20
    ps = _free_block(0.0, nx=nx, ny=ny)
    ps.u[:] = a * ps.y ** 2
    prm = _quiet(l0, smagorinsky_cs=cs, fixed_dt=1e-6)
    re = prm.re

    def inside(x: np.ndarray, y: np.ndarray, d: float) -> np.ndarray:
        return (x > d) & (x < nx * l0 - d) & (y > d) & (y < ny * l0 - d)

    du, _, x, y = _one_step_du(ps, prm)
    deep = inside(x, y, 2 * re)
    assert deep.sum() >= 50
    np.testing.assert_allclose(du[deep], (cs * l0) ** 2 * 8.0 * a * a * y[deep], rtol=1e-4)
    sim = Simulation(ps, prm)
    sim.run(1e9, max_steps=1)
    k = sim.view("kind") == Kind.FLUID
    nut, xs, ys = sim.view("nut")[k], sim.view("x")[k], sim.view("y")[k]
    # nu_t of the step, from its start velocities and positions (v = 0: the rows only slid along x)
    m = inside(xs, ys, re)
    np.testing.assert_allclose(nut[m], (cs * l0) ** 2 * 2.0 * a * ys[m], rtol=1e-4)


def test_the_time_step_is_the_smallest_of_its_three_documented_limits() -> None:
    l0 = 0.01
    # a block moving at U: after a step the CFL limit C l0 / (c0 + u_max) sees the flow speed
    U = 4.0
    sim = Simulation(_free_block(U), _quiet(l0, courant=0.2))
    assert sim.dt == pytest.approx(0.2 * l0 / 10.0, rel=1e-12)  # the first step takes u_max = 0 (docs/architecture.md)
    sim.run(1e9, max_steps=1)
    assert sim.dt == pytest.approx(0.2 * l0 / (10.0 + U), rel=1e-9)
    # the viscous limit 0.125 l0^2 / (nu + nu_art + zeta) where it is the smaller one
    prm = _quiet(l0, viscosity=0.2, artificial_viscosity=0.1, bulk_viscosity=0.3)
    nu_all = 0.2 + (0.1 + 0.3) * 10.0 * l0
    assert 0.125 * l0 * l0 / nu_all < 0.2 * l0 / 10.0
    assert Simulation(_free_block(0.0), prm).dt == pytest.approx(0.125 * l0 * l0 / nu_all, rel=1e-12)
    # the gravity limit 0.25 sqrt(l0 / |g|) where it is the smaller one (a slow sound speed)
    prm = _quiet(l0, c0=0.5, courant=0.5, gravity=(3.0, -9.0))
    assert 0.25 * math.sqrt(l0 / math.hypot(3.0, 9.0)) < 0.5 * l0 / 0.5
    assert Simulation(_free_block(0.0), prm).dt == pytest.approx(0.25 * math.sqrt(l0 / math.hypot(3.0, 9.0)),
                                                                 rel=1e-12)


def test_gravity_is_ramped_in_with_the_documented_cosine() -> None:
    # a lone particle (no neighbour: free surface, p = 0) falls with dv/dt = g f(t),
    # f = (1 - cos(pi t / T)) / 2 up to T, 1 after it
    T, dt, g = 0.01, 1e-3, -9.81
    ps = _free_block(0.0, nx=1, ny=1)
    sim = Simulation(ps, _quiet(gravity=(0.0, g), gravity_ramp=T, fixed_dt=dt))
    for _ in range(14):
        t, v = sim.time, float(sim.view("v")[0])
        sim.run(1e9, max_steps=1)
        f = 0.5 * (1.0 - math.cos(math.pi * t / T)) if t < T else 1.0
        assert (float(sim.view("v")[0]) - v) / dt == pytest.approx(g * f, rel=1e-9, abs=1e-12)


def test_particle_shifting_is_capped_at_a_twentieth_of_the_spacing_per_step() -> None:
    # one particle pushed 0.3 l0 towards its neighbour: the number-density gradient asks for
    # shifts of more than 0.05 l0 (kappa = 1); the shift of each particle away from the free
    # surface is -kappa l0^2 grad n / n0 with its length capped at 0.05 l0; surface particles
    # and those with one within re stay put (beta = 0.8: the hole the pushed particle leaves
    # is no free surface)
    l0, nx = 0.01, 16
    ps = _free_block(0.0, nx=nx, ny=nx, l0=l0)
    a = int(np.argmin(np.hypot(ps.x - 8.5 * l0, ps.y - 8.5 * l0)))
    ps.x[a] += 0.3 * l0
    prm = _quiet(l0, shifting=1.0, beta=0.8, fixed_dt=1e-8)
    sim = Simulation(ps, prm)
    x0, y0 = ps.x.copy(), ps.y.copy()  # the input order is the id order
    sim.run(1e9, max_steps=1)
    s = sim.state()
    o = np.argsort(s.id)
    dx, dy = s.x[o] - x0, s.y[o] - y0
    re, n0 = prm.re, sim.n0
    i, j = R.pairs(x0, y0, re)
    rx, ry = x0[j] - x0[i], y0[j] - y0[i]
    r = np.hypot(rx, ry)
    q = np.clip(1.0 - r / re, 0.0, None)
    gnx = np.bincount(i, weights=3.0 * q * q / re / r * rx, minlength=x0.size)
    gny = np.bincount(i, weights=3.0 * q * q / re / r * ry, minlength=x0.size)
    surface = R.number_density(x0, y0, re) < prm.beta * n0
    near = surface.copy()
    near[i[(q > 0.0) & surface[j]]] = True
    sx, sy = -l0 * l0 / n0 * gnx, -l0 * l0 / n0 * gny
    d = np.hypot(sx, sy)
    f = np.where(d > 0.05 * l0, 0.05 * l0 / np.where(d > 0, d, 1.0), 1.0)
    capped = ~near & (d > 0.05 * l0)
    assert capped[a] and capped.sum() >= 2  # the pushed particle and its neighbour
    assert np.count_nonzero(~near & ~capped & (d > 1e-3 * l0)) >= 4  # and shifts below the cap
    tol = 1e-9 * l0  # the corrector's dt^2 a is far below this
    np.testing.assert_allclose(dx[~near], (f * sx)[~near], rtol=0, atol=tol)
    np.testing.assert_allclose(dy[~near], (f * sy)[~near], rtol=0, atol=tol)
    assert np.all(np.hypot(dx, dy) <= 0.05 * l0 + tol)
    np.testing.assert_allclose(np.hypot(dx[near], dy[near]), 0.0, atol=tol)


@pytest.mark.parametrize("gamma", [1.0, 3.0])
def test_the_compiled_eos_takes_the_exponent_it_is_given(gamma: float) -> None:
    # p = (rho c0^2 / gamma) [(n/n0)^gamma - 1]: for any gamma the same sound speed,
    # dp/d(n/n0) = rho c0^2 at n0; the solver's pressures after a few steps in a tank
    scene = Scene(spacing=L0)
    scene.add_box(0.0, 0.0, 0.4, 0.4)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.4, 0.2))
    prm = SolverParams(spacing=L0, c0=15.0, gamma=gamma, threads=1, wall_pressure="eos")
    sim = Simulation(scene, prm)
    sim.run(1e9, max_steps=10)
    s = sim.state()
    inner = (s.kind != Kind.GHOST) & (s.surface == 0)
    ref = R.tait_pressure(s.n, sim.n0, prm.density, prm.sound_speed, gamma)
    assert np.count_nonzero(ref[inner] > 100.0) > 20
    np.testing.assert_allclose(s.p[inner], ref[inner], rtol=1e-12, atol=1e-9)


def test_an_outlet_y_min_removes_water_only_downstream_of_y_min_from_x() -> None:
    # two pools on one floor, both below y_min = 0.1 m; y_min applies beyond x = 0.5 m only:
    # the pool there is removed at the first step, the one upstream is left alone
    scene = Scene(spacing=L0)
    scene.add_box(0.0, 0.0, 1.0, 0.4)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.4, 0.08))
    scene.add_fluid(Rectangle(0.6, 0.0, 0.8, 0.08))
    params = default_params(L0, velocity_scale=1.0, threads=1)
    with pytest.warns(WcmpsWarning, match="below its y_min = 0.1 m downstream of x = 0.5 m"):
        sim = open_simulation(scene, params, outlets=[Outlet(x=0.95, y_min=0.1, y_min_from_x=0.5)])
    fluid = sim.view("kind") == Kind.FLUID
    upstream = int(np.count_nonzero(fluid & (sim.view("x") < 0.5)))
    downstream = int(np.count_nonzero(fluid & (sim.view("x") > 0.5)))
    assert upstream > 0 and downstream > 0
    sim.run(1e9, max_steps=1)
    x = sim.view("x")[sim.view("kind") == Kind.FLUID]
    assert np.count_nonzero(x < 0.5) == upstream
    assert np.count_nonzero(x > 0.5) == 0
    assert sim.core.removed == downstream


def test_each_inlet_row_takes_a_particle_every_spacing_it_travels() -> None:
    # a velocity profile (each lattice row its own speed): a row that has travelled s_k since
    # its last entry has its newest particle at x_start + s_k and the others one spacing apart
    # behind it, and the distance travelled is all accounted for: sum_k (s_k - s_k(0)) +
    # l0 * entered = t * sum_k u_k (a row that dropped the remainder at an entry would
    # deliver less than the prescribed discharge sum_k u_k l0)
    l0 = 0.01
    scene = Scene(spacing=l0, domain=(-0.45, -0.2, 0.85, 0.6))
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(Rectangle(0.0, 0.0, 0.5, 0.05, velocity=(0.7, 0.0)))
    params = default_params(l0, velocity_scale=2.0, threads=1)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=lambda eta: 0.5 + 10.0 * eta)
    sim = open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.55, y_min=-0.1)])
    ry, ru = inlet.rows(l0)
    assert np.ptp(ru) > 0.3  # the rows differ
    s0 = np.array(sim.core.inlet_travel)
    sim.run(0.05)
    s = np.array(sim.core.inlet_travel)
    assert sim.core.entered >= 15
    assert np.sum(s - s0) + l0 * sim.core.entered == pytest.approx(sim.time * np.sum(ru), rel=1e-9)
    x_start = inlet.buffer_start(params)
    kind, x, y = sim.view("kind"), sim.view("x"), sim.view("y")
    for k in range(ry.size):
        row = np.sort(x[(kind == Kind.INFLOW) & (np.abs(y - ry[k]) < 1e-9)])
        assert row.size >= 3
        assert row[0] == pytest.approx(x_start + s[k], abs=1e-9)
        np.testing.assert_allclose(np.diff(row), l0, rtol=0, atol=1e-9)
