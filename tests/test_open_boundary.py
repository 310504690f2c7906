"""Open boundaries: inflow by particle recycling, outflow to the store."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wcmps
import wcmps.probes  # used as wcmps.probes.section: imported here, not left to an earlier test file
from wcmps.defaults import default_params
from wcmps.errors import GeometryError, ParameterError, SimulationDiverged
from wcmps.io import STATE_FIELDS
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.params import WcmpsWarning
from wcmps.scene import Kind

L0 = 0.01


def _channel(store: int | None = None, u: float = 1.0, outlet_x: float = 0.55) -> wcmps.Simulation:
    # Headroom above the 5 cm layer: the inflow at 1 m/s into still water starts a surge
    # (Fr 1.4) whose front throws a few particles several depths high before the flow settles.
    scene = wcmps.Scene(spacing=L0, domain=(-0.45, -0.2, 0.85, 0.6))
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
    params = default_params(L0, velocity_scale=2 * u, threads=1)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=u)
    with warnings.catch_warnings():
        # an outlet inside the 0.5 m of starting water (outlet_x < 0.5) trims it at the first
        # step, on purpose here: particles leave from the start (the warning has its own test)
        warnings.filterwarnings("ignore", ".*fluid particles lie where the outlet", WcmpsWarning)
        return open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=outlet_x, y_min=-0.1)], store=store)


def test_inlet_delivers_the_prescribed_discharge_and_particles_are_conserved() -> None:
    sim = _channel()
    n_start = sim.n_active
    kind = sim.view("kind")
    assert np.count_nonzero(kind == Kind.INFLOW) == 5 * int(np.ceil((sim.params.re + L0) / L0))
    t_end = 0.2
    sim.run(t_end)
    entered, removed = sim.core.entered, sim.core.removed
    # 5 rows at u = 1 m/s: one particle per row every l0/u seconds
    expected = 5 * 1.0 * t_end / L0
    assert abs(entered - expected) <= 5
    assert sim.n_active == n_start + entered - removed
    assert Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0).discharge(L0) == pytest.approx(0.05)
    st = sim.state()
    assert len(np.unique(st.id)) == st.id.size  # ids stay unique
    # inflow particles keep their prescribed velocity, fluid left of the inlet is none
    infl = st.kind == Kind.INFLOW
    np.testing.assert_allclose(st.u[infl], 1.0)
    assert np.all(st.x[infl] <= 0.0 + 1e-12 + 1.0 * sim.dt)


def test_outlet_removes_fluid_downstream() -> None:
    sim = _channel(outlet_x=0.3)
    sim.run(0.05)
    assert sim.core.removed > 0
    st = sim.state()
    assert np.all(st.x[st.kind == Kind.FLUID] <= 0.3 + 1e-12)


def test_store_running_out_is_a_clear_error() -> None:
    sim = _channel(store=10)
    with pytest.raises(SimulationDiverged, match="store"):
        sim.run(0.2)


def _no_outlet(store: int | None) -> wcmps.Simulation:
    scene = wcmps.Scene(spacing=L0, domain=(-0.45, -0.2, 1.6, 0.6))
    scene.add_wall(np.array([[-0.3, 0.0], [1.5, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.2, 0.05))
    params = default_params(L0, velocity_scale=2.0, threads=1)
    return open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)], store=store)


def test_a_store_too_small_without_an_outlet_is_refused_before_the_run() -> None:
    # 5 rows at 1 m/s take 5 / l0 = 500 particles per second and none come back
    sim = _no_outlet(store=120)
    with pytest.raises(ParameterError, match=r"store holds 120 spare.*need up to 255 .*store=255"):
        sim.run(0.5)
    assert sim.step == 0 and sim.core.entered == 0  # nothing stepped
    sim.run(0.2)  # 105 at most: enough
    assert sim.core.entered == pytest.approx(100, abs=5)
    with pytest.raises(ParameterError, match="from t = 0.2 s"):
        sim.run(0.5)  # the store left (about 20) cannot feed another 0.3 s
    ok = _no_outlet(store=255)
    ok.run(0.5)  # exactly the bound: runs out never (the bound is an upper one)
    assert ok.core.entered <= 255


def _bed_scene(**scene_kw: object) -> tuple[wcmps.Scene, wcmps.SolverParams]:
    """A 1 m bed with a 5 cm layer of water from x = 0 (no inlet, no outlet yet)."""
    scene = wcmps.Scene(spacing=L0, **scene_kw)  # type: ignore[arg-type]
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
    return scene, default_params(L0, velocity_scale=2.0, threads=1)


def test_open_simulation_refuses_a_capacity() -> None:
    scene, params = _bed_scene()
    with pytest.raises(ParameterError, match="pass store="):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)], capacity=10_000)


def test_bad_open_boundary_input_is_rejected() -> None:
    with pytest.raises(ParameterError):
        Inlet(x=0.0, bed=0.0, depth=-1.0, velocity=1.0)
    with pytest.raises(ParameterError):
        Inlet(x=0.0, bed=0.0, depth=0.05, velocity=-1.0)
    with pytest.raises(ParameterError):
        Inlet(x=float("nan"), bed=0.0, depth=0.05, velocity=1.0)
    with pytest.raises(ParameterError):
        Inlet(x=0.0, bed=0.0, depth=0.05, velocity=lambda eta: -eta).rows(L0)
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(-0.1, 0.0, 0.5, 0.05))
    params = default_params(L0, velocity_scale=2.0, threads=1)
    with pytest.raises(GeometryError, match="inlet buffer"):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)])
    scene2 = wcmps.Scene(spacing=L0)
    scene2.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene2.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
    with pytest.raises(GeometryError, match="outlet"):
        open_simulation(scene2, params, outlets=[Outlet(x=50.0)])
    with pytest.raises(ParameterError):
        open_simulation(scene2, params, store=-3)


def test_zero_depth_or_velocity_and_an_inlet_outside_the_domain_are_rejected() -> None:
    """The issue's bad-input list, each before a run: a depth of zero, a velocity (or a
    profile) of zero, an inlet section or buffer outside the scene's domain box."""
    for kw in ({"depth": 0.0, "velocity": 1.0}, {"depth": 0.05, "velocity": 0.0}):
        with pytest.raises(ParameterError, match="positive"):
            Inlet(x=0.0, bed=0.0, **kw)
    with pytest.raises(ParameterError, match="positive"):
        Inlet.from_discharge(x=0.0, bed=0.0, depth=0.0, discharge=0.05)
    with pytest.raises(ParameterError, match="positive"):
        Inlet(x=0.0, bed=0.0, depth=0.05, velocity=lambda eta: 0.0 * eta).rows(L0)
    scene = wcmps.Scene(spacing=L0, domain=(-0.45, -0.2, 0.85, 0.6))
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
    params = default_params(L0, velocity_scale=2.0, threads=1)
    for x in (0.9, -0.42):  # the section beyond the box; the buffer (about 4 l0 long) starting before it
        with pytest.raises(GeometryError, match="outside the scene's domain"):
            open_simulation(scene, params, inlets=[Inlet(x=x, bed=0.0, depth=0.05, velocity=1.0)])


@pytest.mark.parametrize("kw", [{"buffer_length": 1e4}, {"depth": 2e4}])
def test_an_inlet_far_beyond_the_domain_is_refused_before_its_buffer_is_built(kw: dict[str, float]) -> None:
    """The domain-box check comes from the row count alone: a buffer 1e4 m long (or a
    depth of 2e4 m) built its whole lattice, about 400 MB, before the error."""
    import tracemalloc

    scene = wcmps.Scene(spacing=L0, domain=(-0.45, -0.2, 0.85, 0.6))
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
    params = default_params(L0, velocity_scale=2.0, threads=1)
    inlet = Inlet(x=0.0, bed=0.0, **{"depth": 0.05, "velocity": 1.0, **kw})
    tracemalloc.start()
    try:
        with pytest.raises(GeometryError, match="outside the scene's domain"):
            open_simulation(scene, params, inlets=[inlet])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50e6, f"{peak / 1e6:.0f} MB allocated before the error"


@pytest.mark.parametrize("gravity", [(0.0, 0.0), (0.0, 9.81), (1.0, -9.81)])
def test_open_boundaries_refuse_gravity_other_than_down_y(gravity: tuple[float, float]) -> None:
    """With gy >= 0 an imposed-level outlet's hydrostatic pressure is 0 everywhere: the level
    would impose nothing, silently."""
    scene = wcmps.Scene(spacing=L0, domain=(-0.45, -0.2, 0.85, 0.6))
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
    params = default_params(L0, velocity_scale=2.0, threads=1, gravity=gravity)
    with pytest.raises(ParameterError, match="gravity along -y"):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)],
                        outlets=[Outlet(x=0.55, level=0.05)])


@pytest.mark.parametrize("values", [lambda eta: ["1.5"] * len(eta), lambda eta: (1.0 + 0.5j) * np.ones_like(eta),
                                    lambda eta: np.ones(len(eta), dtype=bool), lambda eta: [object()] * len(eta)])
def test_a_velocity_profile_that_is_not_real_numbers_is_refused(values: object) -> None:
    """Text, complex numbers (NumPy dropped the imaginary part with a warning only), booleans
    or objects: numbers NumPy would otherwise coerce without a word."""
    with pytest.raises(ParameterError, match="real numbers"):
        Inlet(x=0.0, bed=0.0, depth=0.05, velocity=values).rows(L0)  # type: ignore[arg-type]


def test_open_boundaries_are_deterministic() -> None:
    a, b = _channel(), _channel()
    a.run(0.05)
    b.run(0.05)
    sa, sb = a.state(), b.state()
    np.testing.assert_array_equal(sa.id, sb.id)
    np.testing.assert_array_equal(sa.x, sb.x)


def test_readme_open_boundary_example_runs() -> None:
    from pathlib import Path

    readme = Path(__file__).resolve().parents[1] / "README.md"
    text = readme.read_text()
    block = text.split("## Inlets and outlets", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    ns: dict[str, object] = {}
    exec(compile(block.replace("print(", "_ = ("), "README-inlets", "exec"), ns)
    q = ns["probes"].section(ns["sim"], 0.75)["q"]  # type: ignore[attr-defined]
    assert abs(q / 0.2 - 1.0) < 0.05


def test_inlet_crossing_a_wall_and_outlet_upstream_are_rejected() -> None:
    scene, params = _bed_scene()
    with pytest.raises(GeometryError, match="crosses a wall"):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=-0.03, depth=0.05, velocity=1.0)])
    with pytest.raises(GeometryError, match="upstream of the inlet"):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)],
                        outlets=[Outlet(x=-0.1)])
    with pytest.raises(ParameterError):
        Outlet(x=1.0, y_min_from_x=0.5)


def test_an_inlet_buffer_wholly_inside_a_solid_is_refused() -> None:
    """A buffer that lies behind a wall surface, not just across it: inside a raised block,
    behind an end wall and under the bed (each used to be accepted and put water in the
    solid); the buffer on the water's side of the same walls is accepted."""
    def channel() -> wcmps.Scene:
        scene = wcmps.Scene(spacing=L0)
        # end wall at x = -0.3, bed at 0, a block 0.3 < x < 0.7 up to 0.2, bed on to 1.2
        scene.add_wall(np.array([[-0.3, 0.4], [-0.3, 0.0], [0.3, 0.0], [0.3, 0.2], [0.7, 0.2], [0.7, 0.0],
                                 [1.2, 0.0]]))
        scene.add_fluid(wcmps.Rectangle(0.8, 0.0, 1.0, 0.05))
        return scene
    params = default_params(L0, velocity_scale=2.0, threads=1)
    for inlet in (Inlet(x=0.5, bed=0.0, depth=0.05, velocity=1.0),    # inside the block
                  Inlet(x=-0.4, bed=0.0, depth=0.05, velocity=1.0),   # behind the end wall
                  Inlet(x=0.2, bed=-0.15, depth=0.05, velocity=1.0)):  # under the bed, below its layers
        with pytest.raises(GeometryError, match="inside a solid|crosses a wall"):
            open_simulation(channel(), params, inlets=[inlet])
    with pytest.raises(GeometryError, match="inside a solid"):
        open_simulation(channel(), params, inlets=[Inlet(x=0.5, bed=0.05, depth=0.05, velocity=1.0)])
    sim = open_simulation(channel(), params, inlets=[Inlet(x=0.2, bed=0.0, depth=0.05, velocity=1.0)])
    assert sim.n_fluid > 0


def test_an_outlet_y_min_that_would_take_the_inflow_out_at_once_is_refused() -> None:
    """y_min removes fluid below it wherever x > y_min_from_x: above an inlet's lowest row and
    applying at the inlet, it took the whole inflow out (a discharge of 1e-17 instead of
    0.1); downstream of the inlet, or below its rows, it is a nappe's outlet and accepted."""
    scene, params = _bed_scene()
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)
    for out in (Outlet(x=0.55, y_min=0.02), Outlet(x=0.55, y_min=0.02, y_min_from_x=-0.1)):
        with pytest.raises(GeometryError, match="would remove the inflow"):
            open_simulation(scene, params, inlets=[inlet], outlets=[out])
    for out in (Outlet(x=0.55, y_min=0.02, y_min_from_x=0.5), Outlet(x=0.55, y_min=-0.1)):
        scene, params = _bed_scene()
        assert open_simulation(scene, params, inlets=[inlet], outlets=[out]).n_fluid > 0


def _subcritical(level: bool) -> wcmps.Simulation:
    scene = wcmps.Scene(spacing=L0)
    params = default_params(L0, velocity_scale=1.0, threads=1)
    end = 0.6 + (2 * params.re + 2 * L0 if level else 0.0)  # the bed continues under the buffer
    scene.add_wall(np.array([[-0.3, 0.0], [end, 0.0], [end, -0.2]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.6 - L0, 0.05, velocity=(0.3, 0.0)))
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.3)
    out = Outlet(x=0.6, level=0.05, y_min=-0.15) if level else Outlet(x=0.6 + 0.5 * params.re, y_min=-0.15)
    return open_simulation(scene, params, inlets=[inlet], outlets=[out])


def test_imposed_level_outlet_holds_a_subcritical_depth() -> None:
    # Fr = 0.43: a free overfall draws the flow down towards critical depth (0.031 m at the
    # brink); an outlet imposing the inflow depth keeps it uniform.
    held, free = _subcritical(True), _subcritical(False)
    held.run(1.0)
    free.run(1.0)
    d_held = [wcmps.probes.section(held, x)["depth"] for x in (0.3, 0.5, 0.55)]
    d_free = wcmps.probes.section(free, 0.55)["depth"]
    assert all(abs(d - 0.05) < 0.4 * L0 for d in d_held), d_held
    assert d_free < 0.04
    st = held.state()
    out = st.kind == Kind.OUTFLOW
    assert np.any(out)
    # the buffer carries the hydrostatic pressure under the level, and ends where it should
    np.testing.assert_allclose(st.p[out], np.maximum(0.0, 1000.0 * 9.81 * (0.05 - st.y[out])), atol=1e-9)
    assert np.all(st.x[out] >= 0.6) and np.all(st.x[out] <= 0.6 + held.params.re + L0 + 1e-12)
    assert np.all(st.x[st.kind == Kind.FLUID] <= 0.6 + 1e-12)
    assert np.all(st.u[out] >= 0.0)


def test_imposed_level_outlet_input_is_checked() -> None:
    with pytest.raises(ParameterError, match="level"):
        Outlet(x=1.0, buffer_length=0.05)
    with pytest.raises(ParameterError):
        Outlet(x=1.0, level=float("inf"))
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(np.array([[-0.3, 0.0], [0.6, 0.0]]))  # the bed stops at the outlet
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
    params = default_params(L0, velocity_scale=1.0, threads=1)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.3)
    with pytest.raises(GeometryError, match="no wall lies under the outlet buffer"):
        open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.58, level=0.05, buffer_length=0.08)])
    with pytest.raises(GeometryError, match="must end inside the domain box"):
        open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.55, level=0.05, buffer_length=5.0)])
    with pytest.raises(GeometryError, match="level"):
        open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.5, level=50.0)])


def test_inlet_buffer_matches_the_fluid_lattice_at_the_section() -> None:
    # Fluid starting 0.3 l0 downstream of the section: the buffer's columns shift with it, so
    # the first fluid column sits one spacing from the last buffer column and nothing is
    # thrown up at start-up (with the gap of 0.8 l0 the pair's EOS pressure threw the top
    # particles up at several m/s).
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.003 - 0.5 * L0 + 0.5 * L0, 0.0, 0.5, 0.05))
    params = default_params(L0, velocity_scale=2.0, threads=1)
    sim = open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.2)])
    st = sim.state()
    gap = st.x[st.kind == Kind.FLUID].min() - st.x[st.kind == Kind.INFLOW].max()
    assert gap == pytest.approx(L0, abs=1e-9)
    sim.run(0.01)
    st = sim.state()
    f = st.kind == Kind.FLUID
    assert np.hypot(st.u[f], st.v[f]).max() < 0.5
    # the entering discharge is unchanged by the phase
    sim.run(0.2)
    assert abs(sim.core.entered - 5 * 0.2 * 0.2 / L0) <= 5


def test_fluid_above_the_inlet_buffer_stays_downstream_of_the_section() -> None:
    # A 5 cm inlet at 0.2 m/s into water standing 10 cm deep: the water above the buffer's
    # top presses back against the section, which acts as a wall there (fluid coming back
    # over the buffer is put back downstream of it, its mass kept).
    scene = wcmps.Scene(spacing=L0, domain=(-0.45, -0.2, 0.85, 0.6))
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.1))
    params = default_params(L0, velocity_scale=1.5, threads=1)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.2)
    sim = open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.55, y_min=-0.1)])
    n_start = sim.n_active
    above_near_section = 0
    for _ in range(10):
        sim.run(sim.time + 0.02)
        st = sim.state()
        fl = st.kind == Kind.FLUID
        assert np.all(st.x[fl] >= 0.0), "fluid upstream of the inlet section"
        above_near_section += int(np.count_nonzero(fl & (st.y > 0.06) & (st.x < 2 * L0)))
    assert above_near_section > 0  # the case does put water against the section above the buffer
    assert sim.n_active == n_start + sim.core.entered - sim.core.removed


@given(rows=st.floats(0.6, 60.0), l0=st.floats(1e-3, 0.5), q=st.floats(1e-4, 50.0))
def test_from_discharge_delivers_the_asked_discharge_at_any_spacing(rows: float, l0: float, q: float) -> None:
    # the depth need not be a whole number of rows (ties at half rows included): the
    # velocity follows the rounded depth, so sum_k u_k l0 is q
    inlet = Inlet.from_discharge(x=0.0, bed=0.0, depth=rows * l0, discharge=q)
    y, u = inlet.rows(l0)
    assert inlet.discharge(l0) == pytest.approx(q, rel=1e-12)
    assert np.all(u == u[0]) and u[0] > 0
    assert abs(len(y) - max(rows, 1.0)) <= 0.5 + 1e-9  # the depth rounded to whole rows


def test_inlet_discharge_with_a_velocity_profile_is_rejected() -> None:
    with pytest.raises(ParameterError, match="not both"):
        Inlet(x=0.0, bed=0.0, depth=0.05, velocity=lambda eta: 1.0 + eta, q=0.05)
    with pytest.raises(ParameterError, match="Inlet.q"):
        Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0, q=-1.0)


# ---------------------------------------------------------------- checkpoints with open boundaries
_STATE = tuple(STATE_FIELDS)  # the checkpoint's state arrays


def _continue_from(path, sim: wcmps.Simulation, t_end: float) -> dict[str, np.ndarray]:
    from wcmps.io import load_checkpoint

    load_checkpoint(sim, path)
    sim.run(t_end)
    return {k: np.array(sim.view(k)) for k in _STATE}


def test_checkpoint_restores_the_inlets_state_bitwise(tmp_path) -> None:
    # 0.0437 s: the rows are part-way to their next entry (travel not a whole spacing), and
    # particles have entered (ids past the scene's) and left through the outlet
    from wcmps.io import save_checkpoint

    a = _channel(outlet_x=0.3)
    a.run(0.0437)
    assert a.core.entered > 0 and a.core.removed > 0
    f = save_checkpoint(a, tmp_path / "c.h5")
    travel, next_id = list(a.core.inlet_travel), a.core.next_id
    a.run(0.08)
    ref = {k: np.array(a.view(k)) for k in _STATE}
    for store in (None, 5000):          # the same store, and a larger one (capacity may grow between runs)
        b = _channel(outlet_x=0.3, store=store)
        got = _continue_from(f, b, 0.08)
        for k in _STATE:
            np.testing.assert_array_equal(got[k], ref[k], err_msg=f"{k}, store={store}")
        assert len(np.unique(got["id"])) == got["id"].size
    c = _channel(outlet_x=0.3)
    from wcmps.io import load_checkpoint, read_snapshot

    load_checkpoint(c, f)
    assert list(c.core.inlet_travel) == travel and c.core.next_id == next_id
    ob = read_snapshot(f)["open_boundaries"]
    assert ob["entered"] > 0 and ob["removed"] > 0 and ob["next_id"] == next_id


def test_checkpoint_refuses_other_open_boundaries_or_a_store_too_small(tmp_path) -> None:
    from wcmps.errors import CheckpointError
    from wcmps.io import load_checkpoint, save_checkpoint

    a = _channel(outlet_x=0.3)
    a.run(0.02)
    f = save_checkpoint(a, tmp_path / "c.h5")
    with pytest.raises(CheckpointError, match="outlet 0 differs in x"):
        load_checkpoint(_channel(outlet_x=0.35), f)
    full = _channel()                   # outlet beyond the water: particles enter, none leave yet
    full.run(0.02)
    assert full.n_active > len(full.particles)
    g = save_checkpoint(full, tmp_path / "full.h5")
    with pytest.raises(CheckpointError, match="capacity"):
        load_checkpoint(_channel(store=0), g)
    # the same scene without its inlet and outlet
    b = _channel(outlet_x=0.3)
    plain = wcmps.Simulation(b.particles, b.params, capacity=int(b.core.capacity))
    with pytest.raises(CheckpointError, match="the simulation has none"):
        load_checkpoint(plain, f)


def test_checkpoint_without_the_open_boundary_state_is_refused(tmp_path, monkeypatch) -> None:
    # a file from before format version 2 did not hold the inlets' state: continuing it would
    # give duplicate particle ids and another entry phase, so it does not load into an open run
    from wcmps import io
    from wcmps.errors import CheckpointError

    a = _channel(outlet_x=0.3)
    a.run(0.02)
    monkeypatch.setattr(io, "FORMAT_VERSION", 1)
    monkeypatch.setattr(io, "_open_boundary_state", lambda sim: None)
    f = io.save_checkpoint(a, tmp_path / "old.h5")
    monkeypatch.undo()
    assert io.read_snapshot(f)["format_version"] == 1
    with pytest.raises(CheckpointError, match="format version 1"):
        io.load_checkpoint(_channel(outlet_x=0.3), f)


def test_a_checkpoint_taken_right_after_an_entry_restarts_bitwise(tmp_path) -> None:
    # the step that lets a particle enter (or leave) marks the neighbour list for a full
    # rebuild at the next step: the checkpoint carries that, so the restart rebuilds too
    from wcmps.io import save_checkpoint

    a = _channel(outlet_x=0.3)
    a.run(0.03)
    for _ in range(200):
        e0, r0 = a.core.entered, a.core.removed
        a.run(1.0, max_steps=1)
        if (a.core.entered, a.core.removed) != (e0, r0):
            break
    assert a.core.list_dirty
    f = save_checkpoint(a, tmp_path / "dirty.h5")
    t_end = a.time + 0.02
    a.run(t_end)
    got = _continue_from(f, _channel(outlet_x=0.3), t_end)
    for k in _STATE:
        np.testing.assert_array_equal(got[k], a.view(k), err_msg=k)


def test_the_density_guard_restores_the_inlets_with_the_particles() -> None:
    # a bound just above n0 trips within the first chunks; the state handed back (and
    # written by on_divergence) is the last good one, the inlets' travel and ids included
    scene = wcmps.Scene(spacing=L0, domain=(-0.45, -0.2, 0.85, 0.6))
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
    params = default_params(L0, velocity_scale=2.0, threads=1)
    sim = open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)],
                          outlets=[Outlet(x=0.55, y_min=-0.1)], density_bound=1.0005)
    seen: dict[int, tuple[list[float], int]] = {}
    sim.add_callback(wcmps.Every(steps=1), lambda s: seen.setdefault(s.step, (list(s.core.inlet_travel),
                                                                               int(s.core.next_id))))
    with pytest.raises(SimulationDiverged, match="number-density collapse") as exc:
        sim.run(0.5)
    assert sim.step == exc.value.good_step and sim.step in seen
    assert (list(sim.core.inlet_travel), int(sim.core.next_id)) == seen[sim.step]
    assert exc.value.step > exc.value.good_step  # the rows had travelled on in the steps rolled back


@pytest.mark.parametrize("bed, depth", [(0.6, 0.05), (-0.5, 0.05), (0.0, 0.7)])
def test_an_inlet_above_or_below_the_domain_box_is_refused(bed: float, depth: float) -> None:
    scene, params = _bed_scene(domain=(-0.45, -0.2, 0.85, 0.6))
    with pytest.raises(GeometryError, match="outside the scene's domain box"):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=bed, depth=depth, velocity=1.0)],
                        outlets=[Outlet(x=0.55, y_min=-0.1)])


def test_an_inlet_shallower_than_half_a_spacing_is_refused_not_rounded_up() -> None:
    # it used to become one row, delivering l0 u instead of depth u (12.5 times the discharge)
    with pytest.raises(ParameterError, match="no lattice row"):
        Inlet(x=0.0, bed=0.0, depth=0.001, velocity=2.0).discharge(0.0125)
    with pytest.raises(ParameterError, match="no lattice row"):
        Inlet.from_discharge(x=0.0, bed=0.0, depth=0.004, discharge=0.01).rows(L0)
    assert Inlet(x=0.0, bed=0.0, depth=0.006, velocity=2.0).discharge(L0) == pytest.approx(2.0 * L0)
    scene, params = _bed_scene()
    with pytest.raises(ParameterError, match="no lattice row"):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.004, velocity=1.0)])


def test_inlets_and_outlets_must_be_lists() -> None:
    scene, params = _bed_scene()
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)
    with pytest.raises(ParameterError, match=r"wrap a single one in \[\.\.\.\]"):
        open_simulation(scene, params, inlets=inlet)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="outlets must be a list"):
        open_simulation(scene, params, inlets=[inlet], outlets=Outlet(x=0.6))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="inlets must be a list"):
        open_simulation(scene, params, inlets="inlet")  # type: ignore[arg-type]


def test_overlapping_inlet_buffers_are_refused() -> None:
    scene, params = _bed_scene(domain=(-0.45, -0.2, 0.85, 0.6))
    a = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)
    with pytest.raises(GeometryError, match="overlap"):
        open_simulation(scene, params, inlets=[a, a])
    with pytest.raises(GeometryError, match="overlap"):  # a shifted copy still shares buffer cells
        open_simulation(scene, params, inlets=[a, Inlet(x=-0.02, bed=0.02, depth=0.05, velocity=1.0)])
    # two inlets stacked one above the other (a profile in two pieces) are fine
    sim = open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.03, velocity=1.0),
                                                 Inlet(x=0.0, bed=0.03, depth=0.02, velocity=1.0)])
    assert int(np.count_nonzero(sim.state().kind == Kind.INFLOW)) > 0


def test_an_imposed_level_needs_a_bed_below_it_under_the_whole_buffer() -> None:
    # a bed that ends in a drop: its face reaches below any level, but only at one x
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0], [0.7, -0.3]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
    params = default_params(L0, velocity_scale=1.0, threads=1)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.3)
    with pytest.raises(GeometryError, match="no wall lies under the outlet buffer"):  # level below the bed
        open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.55, level=-0.2)])
    sim = open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.55, level=0.05)])
    assert sim.outlets[0].level == 0.05


def test_open_simulation_can_trim_fluid_behind_a_wall() -> None:
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(0.0, -0.02, 0.5, 0.05))  # its lowest rows inside the bed
    params = default_params(L0, velocity_scale=2.0, threads=1)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)
    with pytest.raises(GeometryError, match="inside a wall"):
        open_simulation(scene, params, inlets=[inlet])
    sim = open_simulation(scene, params, inlets=[inlet], trim_fluid=True)
    st = sim.state()
    assert np.all(st.y[st.kind == Kind.FLUID] > 0.0)
    with pytest.raises(ParameterError, match="trim_fluid"):
        open_simulation(scene, params, inlets=[inlet], trim_fluid="yes")  # type: ignore[arg-type]


@settings(max_examples=25, deadline=None, database=None)
@given(xb=st.one_of(st.just(0.0), st.floats(-0.12, 0.0)), bed=st.floats(0.0, 0.1), rows=st.integers(1, 4))
def test_a_second_inlet_is_refused_exactly_when_the_buffers_overlap_or_stand_elsewhere(
        xb: float, bed: float, rows: int) -> None:
    """Buffers that overlap are refused; so are inlets at different sections (the core would
    throw one's water across the other's buffer); stacked at one section they are fine."""
    scene, params = _bed_scene(domain=(-0.6, -0.2, 0.85, 0.6))
    a = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)
    b = Inlet(x=xb, bed=bed, depth=rows * L0, velocity=1.0)
    ncol = max(2, int(np.ceil((params.re + L0) / L0)))  # the default buffer: re + l0, whole spacings
    tol = 1e-6 * L0
    overlap = (xb - ncol * L0 < -tol and -ncol * L0 < xb - tol and bed < 0.05 - tol and 0.0 < bed + rows * L0 - tol)
    if overlap:
        with pytest.raises(GeometryError, match="overlap"):
            open_simulation(scene, params, inlets=[a, b])
    elif abs(xb) > tol:
        with pytest.raises(GeometryError, match="different sections"):
            open_simulation(scene, params, inlets=[a, b])
    else:
        sim = open_simulation(scene, params, inlets=[a, b])
        assert int(np.count_nonzero(sim.state().kind == Kind.INFLOW)) == 5 * ncol + rows * ncol



def test_a_section_reaching_into_a_buffer_or_past_the_outlet_is_refused() -> None:
    """The strip probe counts FLUID particles only: at the inlet section half its strip lies
    in the buffer (a fresh-user audit read q = 0.100 of 0.2 m2/s there, with no word)."""
    from wcmps.probes import section

    sim = _channel()
    sim.run(0.05)
    inlet = sim.inlets[0]
    assert inlet.buffer_start(sim.params) == pytest.approx(-L0 * np.ceil((sim.params.re + L0) / L0))
    for x, where in ((0.0, "inlet buffer"), (-0.02, "inlet buffer"), (0.5 * L0, "inlet buffer"),
                     (0.55, "past the outlet"), (0.55 - 0.5 * L0, "past the outlet")):
        with pytest.raises(ParameterError, match=where):
            section(sim, x)
    assert section(sim, L0)["q"] > 0  # the strip [0, 2 l0] touches the section, not the buffer
    with pytest.raises(ParameterError, match="inlet buffer"):
        section(sim, 3 * L0, width=4 * L0)  # a wider strip reaches back in
    mid = section(sim, 0.25)
    assert math.isfinite(mid["q"]) and mid["depth"] > 0


def test_starting_water_an_outlet_removes_at_once_is_named() -> None:
    """A y_min set too high emptied a reservoir's lower layers at the first step without a word."""
    def build(**outlet: object) -> wcmps.Simulation:
        scene = wcmps.Scene(spacing=L0, domain=(-0.45, -0.2, 0.85, 0.6))
        scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
        scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.05))
        inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)
        return open_simulation(scene, default_params(L0, velocity_scale=2.0, threads=1), inlets=[inlet],
                               outlets=[Outlet(**outlet)])

    with pytest.warns(WcmpsWarning, match=r"100 of the scene's 250 fluid particles .*\(100 beyond x = 0\.3 m\)"):
        sim = build(x=0.3)
    with pytest.warns(WcmpsWarning, match=r"below its y_min = 0.02 m downstream of x = 0.2 m"):
        build(x=0.55, y_min=0.02, y_min_from_x=0.2)
    n0 = sim.n_active
    sim.run(0.0, max_steps=1)
    sim.run(1e-3, max_steps=1)
    assert sim.core.removed >= 100 and sim.n_active <= n0 - 100 + sim.core.entered  # what the warning said
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build(x=0.55, y_min=-0.1)  # the channel's own outlet: nothing to say


def test_fluid_put_past_an_imposed_level_section_at_rest_stays_fluid_until_it_moves_on() -> None:
    # Particle shifting or a wall contact can move a fluid particle past the section without
    # a downstream velocity. As an OUTFLOW particle it kept u = 0 (its backward velocity
    # dropped) and never reached the buffer's end; it now stays fluid until it moves on.
    sim = _subcritical(True)
    sim.run(0.3)
    core = sim.core
    kind, x, u = core.view("kind"), core.view("x"), core.view("u")
    fluid = np.nonzero(kind == Kind.FLUID)[0]
    i = fluid[np.argmax(x[fluid])]  # the fluid particle nearest the section
    pid = int(core.view("id")[i])
    x[i] = 0.6 + 0.05 * L0
    u[i] = -0.02
    sim.run(sim.time + 1e-9, max_steps=1)  # one step: the open-boundary pass sees it past x
    st = sim.state()
    j = np.nonzero(st.id == pid)[0]
    assert j.size == 1 and st.kind[j[0]] == Kind.FLUID and st.u[j[0]] <= 0.0 and st.x[j[0]] > 0.6
    sim.run(sim.time + 0.5)
    st = sim.state()
    out = st.kind == Kind.OUTFLOW
    assert np.any(out) and np.all(st.u[out] > 0.0)  # every buffer particle moves on
    j = np.nonzero(st.id == pid)[0]
    assert j.size == 0 or st.kind[j[0]] == Kind.FLUID or st.u[j[0]] > 0.0


def test_outflow_particles_move_horizontally_and_stay_in_the_water() -> None:
    # Nearly still tailwater at the imposed level (a user audit): buffer particles kept the
    # vertical velocity they came with, drifted through the bed or up out of the water, and
    # one left the domain box at t = 4.2 s. They now move horizontally at their entry height.
    l0, h = 0.02, 0.16
    scene = wcmps.Scene(spacing=l0)
    scene.add_wall(np.array([[-0.3, 0.4], [-0.3, 0.0], [1.3, 0.0], [1.3, -0.3]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 1.0 - l0, h))
    sim = open_simulation(scene, default_params(l0, velocity_scale=2.0, threads=1),
                          inlets=[Inlet.from_discharge(x=0.0, bed=0.0, depth=h, discharge=0.01)],
                          outlets=[Outlet(x=1.0, level=h)])
    seen = []

    def look(s: wcmps.Simulation) -> None:
        st = s.state()
        out = st.kind == Kind.OUTFLOW
        seen.append((np.count_nonzero(out), st.v[out].copy(), st.y[out].copy(), st.u[out].copy()))

    sim.add_callback(wcmps.Every(dt=0.05), look)
    sim.run(1.5)
    assert sum(n for n, *_ in seen) > 0
    for _, v, y, u in seen:
        assert np.all(v == 0.0) and np.all(u > 0.0)
        assert np.all(y > 0.0) and np.all(y < h + L0 * 2)  # between the bed and just above the level


def test_an_outlet_level_at_the_bed_or_a_buffer_inside_a_solid_is_refused() -> None:
    scene, params = _bed_scene()
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.3)
    with pytest.raises(GeometryError, match="less than half a spacing above the bed"):
        open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.55, level=0.4 * L0)])
    open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=0.55, level=0.6 * L0)])  # one row: fine
    blocked, params = _bed_scene()
    blocked.add_wall(wcmps.Polyline(np.array([[0.62, 0.3], [0.62, 0.02], [0.54, 0.02], [0.54, 0.3], [0.62, 0.3]])))
    with pytest.raises(GeometryError, match="inside a solid"):
        open_simulation(blocked, params, inlets=[inlet], outlets=[Outlet(x=0.55, level=0.1)])


def test_an_inlet_at_or_near_the_sound_speed_is_refused_or_warned_of() -> None:
    scene, params = _bed_scene()
    c0 = params.sound_speed
    with pytest.raises(ParameterError, match="not below the sound speed"):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.01 * c0)])
    with pytest.warns(WcmpsWarning, match="above c0 / 10"):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.2 * c0)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.09 * c0)])


def test_an_inlet_bed_above_the_real_bed_is_warned_of_and_a_0d_array_is_a_number() -> None:
    # A user audit: bed = 0.1 over a bed at 0 went through without a word (the buffer floats).
    scene, params = _bed_scene()
    with pytest.warns(WcmpsWarning, match="enters as a jet above the bed"):
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.1, depth=0.05, velocity=0.3)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.3)])
        inlet = Inlet.from_discharge(x=0.0, bed=np.array(0.0), depth=np.array(0.05), discharge=np.array(0.015))
    assert inlet.discharge(L0) == pytest.approx(0.015)
    with pytest.raises(ParameterError, match="must be a real number"):
        Inlet.from_discharge(x=0.0, bed=0.0, depth=0.05, discharge=np.array([0.015]))
    with pytest.raises(ParameterError, match="must be a real number"):
        Inlet(x=0.0, bed=0.0, depth=0.05, velocity=np.bool_(True))


def test_the_jet_warning_reads_the_surface_of_a_refined_bed() -> None:
    # a refined bed's first wall row lies l0 / 4 behind its surface, not l0 / 2: read as l0 / 2,
    # an inlet 1.1 l0 above the surface looked like 0.85 l0 above it and went unwarned
    scene, _ = _bed_scene()
    params = default_params(L0, velocity_scale=2.0, threads=1, wall_refinement=2)
    with warnings.catch_warnings(record=True) as got:  # the bed under its buffer is not level either
        warnings.simplefilter("always")
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=1.1 * L0, depth=0.05, velocity=0.3)])
    assert any("enters as a jet above the bed" in str(w.message) for w in got), [str(w.message) for w in got]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.3)])


@pytest.mark.parametrize("m", [1, 2])
def test_a_bed_that_is_not_level_under_the_inlet_buffer_is_warned_of(m: int) -> None:
    # the open-channel rung's 2 % slope ran on under the buffer: its horizontal rows met a bed
    # 0.09 l0 higher at the buffer's upstream end, and the inlet noise read 0.98 of the mean
    params = default_params(L0, velocity_scale=2.0, threads=1, wall_refinement=m)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.05, velocity=0.5)
    for bed, warned in (([[-0.3, 0.006], [1.0, -0.02]], True),  # 2 % on under the buffer
                        ([[-0.3, 0.0], [0.0, 0.0], [1.0, -0.02]], False)):  # level, then the slope
        scene = wcmps.Scene(spacing=L0)
        scene.add_wall(np.array(bed))
        scene.add_fluid(wcmps.Rectangle(0.0, -0.01, 0.5, 0.04, velocity=(0.5, 0.0)))
        with warnings.catch_warnings(record=True) as got:
            warnings.simplefilter("always")
            open_simulation(scene, params, inlets=[inlet], trim_fluid=True)
        level = [w for w in got if "the bed under the inlet buffer" in str(w.message)]
        assert bool(level) == warned, [str(w.message) for w in got]
        if warned:  # 0.09-0.10 l0 higher at the buffer's upstream end (its first wall column)
            assert issubclass(level[0].category, WcmpsWarning)
            assert re.search(r"\((0\.09|0\.10) l0\)", str(level[0].message)), str(level[0].message)


def _step_channel(face: float) -> wcmps.Scene:
    """A bed at 0 from x = -0.3 with a step up to 0.06 at x = ``face``, on to 1.6 m."""
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(np.array([[-0.3, 0.4], [-0.3, 0.0], [face, 0.0], [face, 0.06], [1.6, 0.06]]))
    scene.add_fluid(wcmps.Rectangle(max(face, 0.0) + 0.1, 0.06, 0.9, 0.12))
    return scene


@pytest.mark.parametrize("face", [-0.005, 0.0])
def test_a_wall_face_at_the_inlet_section_is_refused(face: float) -> None:
    """An audit: a sill face at, or half a spacing upstream of, the inlet section was
    accepted and the run diverged (left_domain at 0.29 s, velocity_bound at 0.025 s) with
    advice about the domain box and the Courant number."""
    params = default_params(L0, velocity_scale=2.0, threads=1)
    with pytest.raises(GeometryError, match="a wall stands at the inlet section"):
        open_simulation(_step_channel(face), params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.1, velocity=0.4)])
    ok = open_simulation(_step_channel(0.1), params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.1, velocity=0.4)])
    assert ok.n_fluid > 0


def test_a_step_inside_an_imposed_level_outlet_buffer_is_refused() -> None:
    """An audit: a step face inside the buffer was accepted and up to 10 OUTFLOW particles
    ran through the solid."""
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(np.array([[-0.3, 0.4], [-0.3, 0.0], [1.38, 0.0], [1.38, 0.06], [1.8, 0.06]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 1.2, 0.1))
    params = default_params(L0, velocity_scale=2.0, threads=1)
    inlet = Inlet(x=0.0, bed=0.0, depth=0.1, velocity=0.4)
    with pytest.raises(GeometryError, match="a wall stands inside the outlet buffer"):
        open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=1.36, level=0.1)])
    assert open_simulation(scene, params, inlets=[inlet], outlets=[Outlet(x=1.2, level=0.1)]).n_fluid > 0
