"""Refined walls (SolverParams.wall_refinement): wall and ghost particles at l0 / m, each
weighted 1 / m^2 in the pair sums. The scene they build, the parameter and input checks,
the weighted number density against the flat-wall lattice sums, and what the option is
for: a flow sliding over a wall feels a wall lattice at l0 / 2 as a far smaller ripple,
so its pressure noise falls (the compiled weighted step against the NumPy step is in
test_step_reference.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wcmps
from wcmps import Every, Kind, Polygon, Rectangle, Scene, Simulation, probes
from wcmps.defaults import default_params
from wcmps.errors import GeometryError, ParameterError
from wcmps.params import MAX_WALL_REFINEMENT

L0 = 0.01


def _tank(fluid_depth: float = 0.1) -> Scene:
    scene = Scene(spacing=L0)
    scene.add_box(0.0, 0.0, 0.4, 0.3)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.4, fluid_depth))
    return scene


@pytest.mark.parametrize("m", [1, 2, 3])
def test_the_bed_gets_m_times_the_rows_at_l0_over_m_over_the_same_band(m: int) -> None:
    ps = _tank().build(3.1, wall_refinement=m)
    assert ps.wall_refinement == m
    mid = (ps.x > 0.1) & (ps.x < 0.3) & (ps.y < 0.0)  # under the middle of the bed
    rows = np.unique(np.round(ps.y[mid] / L0, 6))
    # 4 layers of l0 (re/l0 = 3.1) in 4 m rows, the first l0 / (2 m) behind the surface
    np.testing.assert_allclose(np.sort(-rows), (np.arange(4 * m) + 0.5) / m, atol=1e-5)
    wall = np.unique(np.round(ps.y[mid & (ps.kind == Kind.WALL)] / L0, 6))
    np.testing.assert_allclose(np.sort(-wall), (np.arange(m) + 0.5) / m, atol=1e-5)  # the first l0: WALL
    cols = np.unique(np.round(ps.x[mid & (np.abs(ps.y + 0.5 * L0 / m) < 1e-9)] / L0, 6))
    np.testing.assert_allclose(np.diff(cols), 1.0 / m, atol=1e-5)
    g = np.nonzero(ps.kind == Kind.GHOST)[0]
    assert np.all(ps.kind[ps.wall_of[g]] == Kind.WALL)
    assert ps.n_fluid == _tank().build(3.1).n_fluid  # the fluid is not touched


@pytest.mark.parametrize("bad", [0, 5, 2.0, True, "2", None])
def test_bad_refinements_are_refused_by_the_scene_and_the_parameters(bad: object) -> None:
    with pytest.raises(GeometryError, match="wall_refinement"):
        _tank().build(3.1, wall_refinement=bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="wall_refinement"):
        default_params(L0, velocity_scale=1.0, wall_refinement=bad)
    assert MAX_WALL_REFINEMENT == 4


def test_rough_walls_need_the_fluid_spacing() -> None:
    with pytest.raises(ParameterError, match="wall_roughness needs walls at the fluid's spacing"):
        default_params(L0, velocity_scale=1.0, wall_refinement=2, wall_roughness=1e-4)
    cfg = wcmps._core.Config()
    cfg.l0, cfg.c0, cfg.wall_roughness, cfg.static_weight = L0, 10.0, 1e-4, 0.25
    with pytest.raises(ValueError, match="static_weight"):  # the core's own floor
        wcmps._core.Solver(cfg, [0.0], [0.0], [0.0], [0.0], [0], [-1], 1, 1)
    cfg.wall_roughness, cfg.static_weight = 0.0, 0.0
    with pytest.raises(ValueError, match="static_weight"):
        wcmps._core.Solver(cfg, [0.0], [0.0], [0.0], [0.0], [0], [-1], 1, 1)


def test_eos_wall_pressure_is_refused_with_refined_walls() -> None:
    # a refined wall particle's own number density is not the fluid's: measured n/n0 = 1.23
    # under still water at m = 2, an EOS pressure of 430 kPa under 0.1 m of water
    with pytest.raises(ParameterError, match="needs the extrapolated wall pressure"):
        default_params(L0, velocity_scale=1.0, wall_refinement=2, wall_pressure="eos")
    for wp in ("extrapolated", "dynamic"):
        default_params(L0, velocity_scale=1.0, wall_refinement=2, wall_pressure=wp)


def test_a_particle_set_must_match_the_parameters_refinement() -> None:
    ps = _tank().build(3.1, wall_refinement=2)
    with pytest.raises(ParameterError, match="wall_refinement"):
        Simulation(ps, default_params(L0, velocity_scale=1.0))
    sim = Simulation(ps, default_params(L0, velocity_scale=1.0, wall_refinement=2))
    assert sim.particles.wall_refinement == 2
    # a Scene builds its walls with the parameters' refinement
    assert Simulation(_tank(), default_params(L0, velocity_scale=1.0, wall_refinement=3)).particles.wall_refinement == 3


@pytest.mark.parametrize("m", [1, 2])
def test_the_weighted_number_density_is_the_lattice_one_away_from_the_wall(m: int) -> None:
    # One step from rest: the interior is n0 whatever the wall; next to the bed the weighted
    # wall of l0 / 2 gives the half-plane sum of its finer lattice, within 2 % of n0 (the
    # fluid lattice's own sum errs there, which the wall at l0 matches exactly)
    params = default_params(L0, velocity_scale=1.0, fixed_dt=1e-6, wall_refinement=m)
    sim = Simulation(_tank(), params)
    sim.run(1e-6)
    s = sim.state()
    f = (s.kind == Kind.FLUID) & (s.x > 0.1) & (s.x < 0.3)
    n = s.n[f] / sim.n0
    row = np.round(s.y[f] / L0 - 0.5).astype(int)
    first, interior = n[row == 0], n[(row >= 4) & (row <= 5)]
    np.testing.assert_allclose(interior, 1.0, atol=1e-9)
    if m == 1:
        np.testing.assert_allclose(first, 1.0, atol=1e-9)
    else:
        assert np.all((first > 1.0) & (first < 1.02))
        assert np.ptp(first) < 1e-6  # no ripple along the bed


def _slug_noise(m: int) -> tuple[float, float]:
    """A slug of water 8 spacings deep sliding at 1 m/s over a long bed (no inlet, no
    outlet): the mean and standard deviation of the pressure at mid-depth in its middle,
    over rho g h, after the start."""
    h, l0, u = 0.08, 0.01, 1.0
    scene = Scene(spacing=l0)
    scene.add_wall(np.array([[-0.6, 0.2], [-0.6, 0.0], [2.0, 0.0], [2.0, 0.2]]))
    scene.add_fluid(Polygon(np.array([[-0.5, 0.0], [0.7, 0.0], [0.7, h], [-0.5, h]]), velocity=(u, 0.0)))
    params = default_params(l0, velocity_scale=2.0, threads=2, wall_refinement=m)
    sim = Simulation(scene, params)
    rec: list[tuple[float, float]] = []
    sim.add_callback(Every(steps=4), lambda s: rec.append((s.time, float(probes.pressure_at(s, [[0.4, 0.5 * h]])[0]))))
    sim.run(0.25)
    a = np.array(rec)
    p = a[a[:, 0] > 0.1, 1] / (1000.0 * 9.81 * h)
    return float(np.mean(p)), float(np.std(p))


def test_a_finer_wall_lattice_quiets_a_flow_sliding_over_it() -> None:
    mean1, noise1 = _slug_noise(1)
    mean2, noise2 = _slug_noise(2)
    assert math.isclose(mean1, 0.5, abs_tol=0.1) and math.isclose(mean2, 0.5, abs_tol=0.1)  # hydrostatic
    assert noise1 > 0.1  # the row-passing oscillation of the wall at l0
    assert noise2 < 0.5 * noise1


def test_a_self_contained_checkpoint_of_refined_walls_continues_bitwise(tmp_path) -> None:
    from wcmps import io

    params = default_params(L0, velocity_scale=1.5, wall_refinement=2)
    scene = Scene(spacing=L0)
    scene.add_box(0.0, 0.0, 0.4, 0.3)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.12, 0.2))
    ref = Simulation(scene, params)
    ref.run(1.0, max_steps=40)
    path = io.save_checkpoint(ref, tmp_path / "c.h5")
    assert io.read_snapshot(path)["initial_particles"].wall_refinement == 2
    sim = io.simulation_from_snapshot(path)  # the stored particle set carries its refinement
    ref.run(1.0, max_steps=40)
    sim.run(1.0, max_steps=40)
    for k in ("x", "y", "u", "v", "p"):
        assert np.array_equal(sim.view(k), ref.view(k)), k
    # and a simulation with walls at the fluid's spacing does not take it
    with pytest.raises(wcmps.CheckpointError):
        io.load_checkpoint(Simulation(scene, default_params(L0, velocity_scale=1.5)), path)


def test_an_open_channel_builds_and_runs_with_refined_walls() -> None:
    # open_simulation rebuilds the particle set with its inlet buffers: it once dropped the
    # refinement there, and the simulation refused the set it had just built
    from wcmps.open_boundary import Inlet, Outlet, open_simulation

    l0 = 0.01
    scene = Scene(spacing=l0)
    scene.add_wall(np.array([[-0.2, 0.0], [0.6, 0.0], [0.6, -0.2]]))
    scene.add_fluid(Rectangle(0.0, 0.0, 0.59, 0.05, velocity=(1.0, 0.0)))
    params = default_params(l0, velocity_scale=2.0, threads=1, wall_refinement=2)
    sim = open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)],
                          outlets=[Outlet(x=0.6 + 0.5 * params.re, y_min=-0.15)])
    assert sim.particles.wall_refinement == 2
    bed = (sim.particles.kind == Kind.WALL) & (sim.particles.x > 0.1) & (sim.particles.x < 0.5)
    np.testing.assert_allclose(np.unique(np.round(sim.particles.y[bed] / l0, 6)), [-0.75, -0.25], atol=1e-5)
    sim.run(0.05)
    assert sim.core.entered > 0
