"""Lattice sums next to a flat wall (wcmps.lattice): the number density of rows of fluid
over a wall at the fluid's spacing and over refined walls, against the compiled core's, and
the row heights at which every row has n0 (where the inlet lays its rows over refined walls)."""

from __future__ import annotations

import numpy as np
import pytest

from wcmps import Kind, Rectangle, Scene, Simulation, lattice
from wcmps.defaults import default_params
from wcmps.open_boundary import Inlet, Outlet, open_simulation

L0 = 0.01


def _tank(m: int, rows: int = 8, re_ratio: float = 3.1) -> Simulation:
    scene = Scene(spacing=L0)
    scene.add_box(0.0, 0.0, 0.6, 0.3)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.6, rows * L0))
    return Simulation(scene, default_params(L0, velocity_scale=1.0, threads=1, wall_refinement=m, re_ratio=re_ratio))


@pytest.mark.parametrize("re_ratio", [2.1, 3.1, 4.0])
@pytest.mark.parametrize("m", [1, 2, 3])
def test_the_row_sums_are_the_cores_number_density_over_a_flat_bed(m: int, re_ratio: float) -> None:
    sim = _tank(m, re_ratio=re_ratio)
    ps = sim.particles
    sim.run(1e-9, max_steps=1)  # the core's n of the starting positions (the first step's)
    s = sim.state()
    mid = (ps.kind == Kind.FLUID) & (np.abs(ps.x - 0.305) < 0.6 * L0)  # one column in the middle
    heights = np.sort(ps.y[mid]) / L0
    wall = (ps.kind == Kind.WALL) & (ps.y < 0) & (np.abs(ps.x - 0.3) < 0.05)
    phase = float(np.min(np.abs(ps.x[wall] - 0.305))) / L0  # a wall particle's x from the column's
    want = lattice.row_number_density(heights, re_ratio, m, phase=phase)
    got = s.n[mid][np.argsort(ps.y[mid])] / sim.n0
    np.testing.assert_allclose(got, want, rtol=1e-6)


def test_refined_walls_compress_the_rows_next_to_them_and_the_fluids_spacing_does_not() -> None:
    rows = np.arange(30) + 0.5  # deep: the top rows (a free surface) are not looked at
    for re_ratio in (2.1, 3.1, 4.0):
        flat = lattice.row_number_density(rows, re_ratio, 1, phase=0.0)
        np.testing.assert_allclose(flat[:20], 1.0, atol=1e-12)  # the wall continues the lattice
        for m in (2, 3, 4):
            n = lattice.row_number_density(rows, re_ratio, m)
            assert n[0] > 1.005  # 0.8-5.6 % more than n0 in the first row
            np.testing.assert_allclose(n[6:20], 1.0, atol=1e-12)  # rows beyond the kernel's reach: n0


@pytest.mark.parametrize("re_ratio", [2.1, 3.1, 4.0])
@pytest.mark.parametrize("m", [2, 3, 4])
def test_settled_rows_have_n0_at_every_row_and_phase(m: int, re_ratio: float) -> None:
    lift = lattice.settled_row_offsets(30, re_ratio, m)
    assert np.all(lift > 0) and np.all(lift < 0.1)
    np.testing.assert_allclose(lift[10:], lift[-1], atol=1e-12)  # a uniform lift beyond the first rows
    rows = np.arange(30) + 0.5 + lift
    np.testing.assert_allclose(lattice.row_number_density(rows, re_ratio, m)[:20], 1.0, atol=1e-5)
    for phase in (0.0, 0.3 / m):  # a refined wall's ripple along x is a few 1e-5 of n0
        np.testing.assert_allclose(lattice.row_number_density(rows, re_ratio, m, phase=phase)[:20], 1.0, atol=5e-5)
    np.testing.assert_array_equal(lattice.settled_row_offsets(5, re_ratio, 1), 0.0)


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="rows"):
        lattice.settled_row_offsets(-1, 3.1, 2)
    for re_ratio, m in ((1.0, 2), (9.0, 2), (3.1, 0), (3.1, 5), (3.1, 2.5)):
        with pytest.raises(ValueError, match="re_ratio must be in"):
            lattice.settled_row_offsets(3, re_ratio, m)  # type: ignore[arg-type]
        with pytest.raises(ValueError, match="re_ratio must be in"):
            lattice.row_number_density(np.array([0.5]), re_ratio, m)  # type: ignore[arg-type]


@pytest.mark.parametrize("m", [1, 2])
def test_the_inlet_lays_its_rows_where_they_have_n0(m: int) -> None:
    scene = Scene(spacing=L0)
    scene.add_wall(np.array([[-0.2, 0.0], [0.6, 0.0], [0.6, -0.2]]))
    scene.add_fluid(Rectangle(0.0, 0.0, 0.59, 0.05, velocity=(1.0, 0.0)))
    params = default_params(L0, velocity_scale=2.0, threads=1, wall_refinement=m)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)
    sim = open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.6 + 0.5 * params.re, y_min=-0.15)])
    ps = sim.particles
    buf = ps.kind == Kind.INFLOW
    got = np.unique(np.round(ps.y[buf] / L0, 9))
    lattice_rows = inlet.rows(L0)[0] / L0
    np.testing.assert_allclose(got, lattice_rows + lattice.settled_row_offsets(5, 3.1, m), atol=1e-9)
    if m == 1:
        np.testing.assert_array_equal(got, np.unique(np.round(lattice_rows, 9)))  # as before refined walls
    sim.run(0.03)  # new particles enter on the same rows
    s = sim.state()
    entered = (s.kind == Kind.INFLOW) & (s.x < inlet.buffer_start(params) + 0.5 * L0)
    assert np.any(entered)
    np.testing.assert_allclose(np.unique(np.round(s.y[entered] / L0, 9)), got, atol=1e-9)


def test_stacked_inlets_share_the_lift_of_the_column() -> None:
    scene = Scene(spacing=L0)
    scene.add_wall(np.array([[-0.2, 0.0], [0.6, 0.0], [0.6, -0.2]]))
    scene.add_fluid(Rectangle(0.0, 0.0, 0.59, 0.05, velocity=(1.0, 0.0)))
    params = default_params(L0, velocity_scale=2.0, threads=1, wall_refinement=2)
    low = Inlet(x=0.0, bed=0.0, depth=0.03, velocity=1.0)
    high = Inlet(x=0.0, bed=0.03, depth=0.02, velocity=0.5)
    sim = open_simulation(scene, params, inlets=[high, low], outlets=[Outlet(x=0.6 + 0.5 * params.re, y_min=-0.15)])
    ps = sim.particles
    got = np.unique(np.round(ps.y[ps.kind == Kind.INFLOW] / L0, 9))
    np.testing.assert_allclose(got, np.arange(5) + 0.5 + lattice.settled_row_offsets(5, 3.1, 2), atol=1e-9)
