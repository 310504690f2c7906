"""What an adversarial audit of the Python API found (2026-12-25): parameters that could be
replaced mid-run (the core kept the old ones, the energy and the checkpoints read the new),
a scene edited after the build that changed what the checkpoints recorded, moving walls
accepted and held still, probe coordinates that overflowed SciPy, inputs the scene took that
the rest of the API refuses, a spacing mismatch reported late, a memory guard blind to the
process's own limits, and wall distances whose scratch grew with the wall's vertex count."""
from __future__ import annotations

import math
import resource
from pathlib import Path

import numpy as np
import pytest

import wcmps
from wcmps import Kind, ParticleSet, Rectangle, Scene, Simulation, SolverParams, geometry
from wcmps import simulation as simulation_module
from wcmps.errors import GeometryError, InputArrayError, ParameterError
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.probes import grid_field, pressure_at, water_level

L0 = 0.02


def _scene() -> Scene:
    scene = Scene(spacing=L0)
    scene.add_box(0.0, 0.0, 0.3, 0.3)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.12, 0.12))
    return scene


def _sim(**kw: object) -> Simulation:
    return Simulation(_scene(), SolverParams(spacing=L0, c0=10.0, threads=1, **kw))  # type: ignore[arg-type]


def test_params_cannot_be_replaced_on_a_built_simulation() -> None:
    """``sim.params = ...`` was accepted: the core kept stepping with the old gravity and
    density while ``energies()`` and the checkpoints used the new ones."""
    sim = _sim()
    before = sim.params
    with pytest.raises(ParameterError, match="fixed at construction"):
        sim.params = before.replace(density=1.0)  # type: ignore[misc]
    assert sim.params is before
    with pytest.raises(AttributeError):
        sim.particles = sim.particles  # type: ignore[misc]
    with pytest.raises(AttributeError):
        sim.scene = None  # type: ignore[misc]


def test_set_threads_changes_the_core_and_the_recorded_params() -> None:
    sim = _sim()
    sim.set_threads(2)
    assert sim.threads == 2 and sim.params.threads == 2
    with pytest.raises(ParameterError):
        sim.set_threads(-1)
    assert sim.threads == 2 and sim.params.threads == 2
    # the same steps on 1 thread and on 1 -> 2 -> 1: the count changes no physics here (and
    # the core's results are the same for these counts, identical_1_vs_2 in the performance rung)
    a, b = _sim(), _sim()
    a.run(1.0, max_steps=20)
    b.run(1.0, max_steps=10)
    b.set_threads(2)
    b.set_threads(1)
    b.run(1.0, max_steps=10)
    assert a.step == b.step
    np.testing.assert_array_equal(a.state().x, b.state().x)


def test_the_scene_is_copied_at_construction(tmp_path: Path) -> None:
    """Editing the caller's scene after the build changed the fingerprint every later
    checkpoint recorded, so a simulation rebuilt from the scene that ran refused them."""
    scene = _scene()
    sim = Simulation(scene, SolverParams(spacing=L0, c0=10.0, threads=1))
    fp = scene.fingerprint()
    scene.add_fluid(Rectangle(0.2, 0.0, 0.28, 0.05))
    assert sim.scene is not scene and sim.scene is not None and sim.scene.fingerprint() == fp
    sim.run(1.0, max_steps=5)
    path = sim.save_checkpoint(tmp_path / "ck.h5")
    again = Simulation(_scene(), SolverParams(spacing=L0, c0=10.0, threads=1))
    again.load_checkpoint(path)
    assert again.step == 5


def test_moving_wall_particles_are_refused() -> None:
    """Wall and ghost velocities in a hand-made ParticleSet were accepted and zeroed by the
    core: a user meaning a moving wall got the still wall's result."""
    ps = _scene().build(3.1)
    u = ps.u.copy()
    u[0] = 0.5  # a wall particle (walls come first)
    assert ps.kind[0] in (Kind.WALL, Kind.GHOST)
    bad = ParticleSet(x=ps.x, y=ps.y, u=u, v=ps.v, kind=ps.kind, wall_of=ps.wall_of, spacing=ps.spacing,
                      bounds=ps.bounds, layers=ps.layers)
    with pytest.raises(InputArrayError, match="nonzero velocity .* index 0"):
        Simulation(bad, SolverParams(spacing=L0, c0=10.0, threads=1))
    # fluid velocities stay the user's
    uf = ps.u.copy()
    uf[ps.kind == Kind.FLUID] = 0.1
    ok = ParticleSet(x=ps.x, y=ps.y, u=uf, v=ps.v, kind=ps.kind, wall_of=ps.wall_of, spacing=ps.spacing,
                     bounds=ps.bounds, layers=ps.layers)
    Simulation(ok, SolverParams(spacing=L0, c0=10.0, threads=1))


def test_degenerate_particle_set_bounds_say_what_is_wrong() -> None:
    ps = _scene().build(3.1)
    flat = ParticleSet(x=ps.x, y=ps.y, u=ps.u, v=ps.v, kind=ps.kind, wall_of=ps.wall_of, spacing=ps.spacing,
                       bounds=(0.0, 0.0, 0.0, 1.0), layers=ps.layers)
    with pytest.raises(InputArrayError, match="xmax > xmin"):
        Simulation(flat, SolverParams(spacing=L0, c0=10.0, threads=1))


@pytest.mark.parametrize("coord", [1e10, 1e155, -1e300])
def test_probe_coordinates_beyond_the_bound_are_refused(coord: float) -> None:
    """From about 1e154 m SciPy's k-d tree raised a bare overflow error; 1e9 m is the bound
    every scene keeps to."""
    sim = _sim()
    with pytest.raises(InputArrayError, match="beyond 1e\\+09 m"):
        pressure_at(sim, [[coord, 0.05]])
    with pytest.raises(InputArrayError, match="beyond 1e\\+09 m"):
        water_level(sim, [coord])
    with pytest.raises(InputArrayError):
        grid_field(sim, "p", np.array([0.0, coord]), np.array([0.0, 0.1]))
    assert np.isnan(pressure_at(sim, [[0.9e9, 0.05]])[0])  # within the bound: dry, NaN


@pytest.mark.parametrize("spacing", [True, "0.1", 1j, None])
def test_scene_spacing_must_be_a_real_number(spacing: object) -> None:
    with pytest.raises(GeometryError, match="spacing must be a real number"):
        Scene(spacing=spacing)  # type: ignore[arg-type]


@pytest.mark.parametrize("vertices", [[["0", "0"], ["1", "0"], ["1", "1"]],
                                      [[True, False], [True, True], [False, True]],
                                      [[0j, 0], [1, 0], [1, 1 + 1j]]])
def test_vertices_must_be_real_numbers(vertices: list[list[object]]) -> None:
    """Texts and flags were read as numbers and complex vertices lost their imaginary part
    with only NumPy's warning."""
    with pytest.raises(InputArrayError, match="real numbers"):
        wcmps.Polygon(vertices)
    with pytest.raises(InputArrayError, match="real numbers"):
        wcmps.Polyline(np.array(vertices) if not isinstance(vertices[0][0], str) else vertices)


def test_open_simulation_checks_the_spacing_first(recwarn: pytest.WarningsRecorder) -> None:
    """The inlet checks ran at the wrong spacing (a spurious bed warning) and the error named
    a ParticleSet the user never made."""
    scene = Scene(spacing=0.01)
    scene.add_wall(np.array([[-0.2, 0.3], [-0.2, 0.0], [1.0, 0.0], [1.0, -0.1]]))
    scene.add_fluid(Rectangle(0.0, 0.0, 0.5, 0.1))
    params = SolverParams(spacing=0.02, c0=20.0, threads=1)
    with pytest.raises(ParameterError, match="scene spacing 0.01 differs from params.spacing 0.02"):
        open_simulation(scene, params, inlets=[Inlet.from_discharge(x=0.0, bed=0.0, depth=0.1, discharge=0.1)],
                        outlets=[Outlet(x=0.9)])
    assert not [w for w in recwarn if issubclass(w.category, wcmps.WcmpsWarning)]


def test_the_memory_guard_reads_the_address_space_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    """Under ``ulimit -v`` the core's allocation failed as a bare ``std::bad_alloc``: a limit
    of 64 kB refuses even this small tank, naming the limit (the machine's memory would not)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = 64 * 1024
    monkeypatch.setattr(resource, "getrlimit", lambda which: (limit, hard) if which == resource.RLIMIT_AS
                        else (soft, hard))
    have, what = simulation_module._memory_limit()  # type: ignore[misc]
    assert have == limit and "ulimit -v" in what
    with pytest.raises(ParameterError, match="ulimit -v"):
        _sim()


def test_the_memory_guard_reads_a_control_group_limit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    f = tmp_path / "memory.max"
    f.write_text("65536\n")  # 64 kB
    monkeypatch.setattr(simulation_module, "_CGROUP_LIMIT_FILES", (str(f),))
    have, what = simulation_module._memory_limit()  # type: ignore[misc]
    assert have == 65536 and "control group" in what
    with pytest.raises(ParameterError, match="control group"):
        _sim()
    f.write_text("max\n")  # no limit: the physical memory (or ulimit) decides
    have2, what2 = simulation_module._memory_limit()  # type: ignore[misc]
    assert "control group" not in what2 and have2 > 65536
    _sim()


def test_wall_distance_scratch_is_bounded_and_chunking_changes_no_result() -> None:
    """2048 points per chunk against every segment: 1.3 GB on a wall of 9000 vertices. The
    rows per chunk now shrink with the segment count; each point's distance is its own."""
    assert geometry._chunk_rows(2048, 10) == 2048
    assert geometry._chunk_rows(2048, 9000) * 9000 <= geometry._MAX_CHUNK_PAIRS
    assert geometry._chunk_rows(2048, 10**8) == 1
    theta = np.linspace(0.0, math.pi, 3001)
    poly = np.column_stack([np.cos(theta), np.sin(theta)])
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1.5, 1.5, size=(1500, 2))
    a, ea = geometry.signed_distance_to_polyline(pts, poly, with_ends=True)  # type: ignore[misc]
    b, eb = geometry.signed_distance_to_polyline(pts, poly, chunk=7, with_ends=True)  # type: ignore[misc]
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ea, eb)
    np.testing.assert_array_equal(geometry.distance_to_polyline(pts, poly),
                                  geometry.distance_to_polyline(pts, poly, chunk=5))
    # against the analytic distance to the upper unit half circle (ends at (+-1, 0))
    r = np.hypot(pts[:, 0], pts[:, 1])
    upper = pts[:, 1] >= 0
    exact = np.where(upper, np.abs(r - 1.0),
                     np.minimum(np.hypot(pts[:, 0] - 1, pts[:, 1]), np.hypot(pts[:, 0] + 1, pts[:, 1])))
    np.testing.assert_allclose(np.abs(a), exact, atol=2e-6)


def test_section_flux_refuses_non_finite_positions_and_a_spacing_change() -> None:
    """A NaN position counted as upstream of the section, and a spacing changed within a
    series weighted every earlier crossing with the last spacing."""
    from wcmps.section_flux import SectionFlux

    f = SectionFlux(x=0.1)
    ids, kind = np.array([1, 2]), np.full(2, int(Kind.FLUID))
    f.update(0.0, ids, np.array([0.0, 0.05]), np.zeros(2), kind, 0.02)
    with pytest.raises(InputArrayError, match="finite"):
        f.update(0.1, ids, np.array([np.nan, 0.2]), np.zeros(2), kind, 0.02)
    with pytest.raises(ParameterError, match="spacing changed from 0.02 to 0.05"):
        f.update(0.1, ids, np.array([0.0, 0.2]), np.zeros(2), kind, 0.05)
    assert f.update(0.1, ids, np.array([0.0, 0.2]), np.zeros(2), kind, 0.02) == 1  # one crossed downstream
