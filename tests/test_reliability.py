"""Reliability (issue 9): input validation with named errors, property-based tests over
scene and parameter construction, the divergence guard, thread safety and memory."""

from __future__ import annotations

import gc
import math
import os
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import wcmps
from wcmps import (CheckpointError, Every, GeometryError, InputArrayError, Kind, ParameterError, ParticleSet,
                   Polygon, Polyline, Rectangle, Scene, Simulation, SimulationDiverged, SolverParams, WcmpsError,
                   WcmpsWarning)
from wcmps import io

# Bounded and deterministic by default (CI); WCMPS_FUZZ_EXAMPLES=2000 runs a longer,
# randomised search.
_FUZZ_N = int(os.environ.get("WCMPS_FUZZ_EXAMPLES", "0"))
FUZZ = settings(max_examples=_FUZZ_N or 60, deadline=None, derandomize=not _FUZZ_N, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
T_END = 10.0


def small_params(**kw) -> SolverParams:
    base = dict(spacing=0.02, c0=10.0, artificial_viscosity=0.05, threads=1)
    base.update(kw)
    return SolverParams(**base)


def tank(l0: float = 0.02, w: float = 0.2, h: float = 0.1) -> Scene:
    s = Scene(spacing=l0)
    s.add_box(0.0, 0.0, w, 2 * h)
    s.add_fluid(Rectangle(0.0, 0.0, w, h))
    return s


def assert_sane(sim: Simulation) -> None:
    for k in ("x", "y", "u", "v", "p", "n"):
        assert np.all(np.isfinite(sim.view(k))), f"{k} holds NaN/inf without a divergence error"


def run_few(sim: Simulation, steps: int = 5) -> str:
    """A few steps: they either run sanely or stop with the divergence error."""
    try:
        sim.run(T_END, max_steps=steps)
        outcome = "ran"
    except SimulationDiverged as exc:
        assert exc.step >= 1 and exc.status
        outcome = f"diverged: {exc.status}"
    assert_sane(sim)
    return outcome


# ============================================================================ geometry
@pytest.mark.parametrize("verts, match", [
    ([[0, 0], [1, 0], [2, 0]], "zero area"),                              # collinear
    ([[0, 0], [1, 0], [1, 0], [0, 0]], "3 distinct|zero area"),            # repeated points
    ([[0, 0], [1, 1], [1, 0], [0, 1]], "self-intersecting"),              # bow tie
    ([[0, 0], [2, 0], [2, 2], [1, -1], [0, 2]], "self-intersecting"),
    ([[0, 0], [1e-9, 0], [0, 1e-9]], "zero area"),
    ([[0, 0], [1, 0]], "at least 3"),
])
def test_degenerate_polygons_raise(verts, match) -> None:
    with pytest.raises((GeometryError, InputArrayError), match=match):
        Polygon(np.array(verts, dtype=float))


def _crosses_brute_force(v: np.ndarray) -> bool:
    """Every pair of non-adjacent edges of the closed polygon tested (the reference)."""
    n = len(v)
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            p, r = v[i], v[(i + 1) % n] - v[i]
            q, s = v[j], v[(j + 1) % n] - v[j]
            rxs = r[0] * s[1] - r[1] * s[0]
            if abs(rxs) <= 1e-15:
                continue
            t = ((q - p)[0] * s[1] - (q - p)[1] * s[0]) / rxs
            u = ((q - p)[0] * r[1] - (q - p)[1] * r[0]) / rxs
            if 1e-12 < t < 1 - 1e-12 and 1e-12 < u < 1 - 1e-12:
                return True
    return False


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6)), min_size=4, max_size=12, unique=True))
def test_self_intersection_matches_brute_force(pts) -> None:
    from wcmps.geometry import _self_intersects

    v = np.array(pts, dtype=float)
    assert _self_intersects(v) == _crosses_brute_force(v)


@pytest.mark.parametrize("n", [1500, 5000, 40_000])
def test_self_intersection_is_found_on_outlines_of_many_vertices(n: int) -> None:
    # a wavy star-shaped outline (simple), then the same with two vertices swapped (crossing)
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = 1.0 + 0.2 * np.sin(7 * th)
    v = np.column_stack([r * np.cos(th), r * np.sin(th)])
    Polygon(v)  # simple: accepted
    bad = v.copy()
    bad[[n // 3, n // 3 + 2]] = bad[[n // 3 + 2, n // 3]]
    with pytest.raises(GeometryError, match="self-intersecting"):
        Polygon(bad)


@pytest.mark.parametrize("bad, exc", [
    ([[0, np.nan], [1, 0], [0, 1]], InputArrayError),
    ([[0, np.inf], [1, 0], [0, 1]], InputArrayError),
    ([0, 1, 2], InputArrayError),
    (np.zeros((3, 3)), InputArrayError),
    ([["a", "b"], ["c", "d"], ["e", "f"]], InputArrayError),
    ([[1 + 2j, 0], [1, 0], [0, 1]], InputArrayError),
    ("triangle", InputArrayError),
    (None, InputArrayError),
])
def test_bad_vertex_arrays_raise(bad, exc) -> None:
    with pytest.raises(exc):
        Polygon(bad)
    with pytest.raises(exc):
        Scene(spacing=0.01).add_fluid(bad)
    with pytest.raises((InputArrayError, GeometryError)):
        Polyline(bad)


@pytest.mark.filterwarnings("ignore::numpy.exceptions.ComplexWarning")
def test_bad_rectangles_scenes_walls_raise() -> None:
    for args in ((0, 0, 0, 1), (0, 0, 1, -1), (0, 0, np.nan, 1), (0, 0, math.inf, 1), ("a", 0, 1, 1),
                 (None, 0, 1, 1), (True, 0, 1, 1)):
        with pytest.raises(GeometryError, match="rectangle"):
            Rectangle(*args)  # type: ignore[arg-type]
    for vel in ((np.nan, 0.0), (1.0,), "fast", (1.0, 2.0, 3.0)):
        with pytest.raises(GeometryError, match="velocity"):
            Rectangle(0, 0, 1, 1, velocity=vel)  # type: ignore[arg-type]
        with pytest.raises(GeometryError, match="velocity"):
            Polygon(np.array([[0, 0], [1, 0], [0, 1.0]]), velocity=vel)  # type: ignore[arg-type]
    for sp in (0, -1, np.nan, math.inf, "x", None):
        with pytest.raises(GeometryError, match="spacing"):
            Scene(spacing=sp)  # type: ignore[arg-type]
    for dom in ((0, 0, 0, 1), (0, 0, 1), ("a", 0, 1, 1), (0, 0, np.nan, 1), None.__class__):
        with pytest.raises(GeometryError, match="domain"):
            Scene(spacing=0.01, domain=dom)  # type: ignore[arg-type]
    for layers in (0, -1, 2.5, True, 10**6):
        with pytest.raises(GeometryError, match="layers"):
            Polyline(np.array([[0, 0], [1, 0.0]]), layers=layers)  # type: ignore[arg-type]
    with pytest.raises(GeometryError, match="fluid_side"):
        Polyline(np.array([[0, 0], [1, 0.0]]), fluid_side="up")  # type: ignore[arg-type]
    with pytest.raises(GeometryError, match="two distinct"):
        Polyline(np.array([[0, 0], [0, 0.0]]))
    with pytest.raises(GeometryError, match="corner_angle"):
        Polyline(np.array([[0, 0], [1, 0.0]]), corner_angle=-3)
    # scene-level problems
    with pytest.raises(GeometryError, match="no fluid"):
        Scene(spacing=0.01).build(3.1)
    s = Scene(spacing=0.01).add_fluid(Rectangle(0, 0, 0.1, 0.1))
    for rr in (np.nan, 0.5, 100, "x"):
        with pytest.raises(GeometryError, match="re_ratio"):
            s.build(rr)  # type: ignore[arg-type]
    with pytest.raises(GeometryError, match="no particle"):
        Scene(spacing=1.0).add_fluid(Rectangle(0.2, 0.2, 0.3, 0.3)).build(3.1)
    with pytest.raises(GeometryError, match="5e7"):
        Scene(spacing=1e-6).add_fluid(Rectangle(0, 0, 1, 1)).build(3.1)
    with pytest.raises(GeometryError, match="5e7"):  # (x - origin) / l0 overflows: was an OverflowError
        Scene(spacing=5e-324).add_fluid(Rectangle(0, 0, 0.5, 0.1)).build(3.1)
    with pytest.raises(GeometryError, match="5e7 particles"):
        Scene(spacing=1e-6).add_fluid(Rectangle(0, 0, 1e-4, 1e-4)).add_wall([[0, 0], [100.0, 0]]).build(3.1)
    for huge in (1e300, 1e160, 2e9):  # squared distances overflowed in SciPy's tree (1e160) or nearly
        with pytest.raises(GeometryError, match="at most 1e\\+09 m"):
            Scene(spacing=huge)
    assert Scene(spacing=1e9).spacing == 1e9
    with pytest.raises(GeometryError, match="inside a wall.*Scene.build.*trim_fluid=True.*open_simulation"):
        Scene(spacing=0.01).add_box(0, 0, 1, 1).add_fluid(Rectangle(-0.5, 0, 0.5, 0.5)).build(3.1)
    with pytest.raises(GeometryError, match="fluid_side='right'"):  # a bed drawn right to left faces down
        Scene(spacing=0.01).add_wall([[1.0, 0.0], [0.0, 0.0]]).add_fluid(Rectangle(0, 0, 0.5, 0.2)).build(3.1)
    with pytest.raises(GeometryError, match="asks for 1 particle layers"):
        Scene(spacing=0.01).add_fluid(Rectangle(0, 0, 0.1, 0.1)).add_wall([[1, 0], [0, 0.0]], layers=1).build(3.1)
    with pytest.raises(GeometryError, match="outside the domain"):
        Scene(spacing=0.01, domain=(0, 0, 0.05, 0.05)).add_fluid(Rectangle(0, 0, 0.1, 0.1)).build(3.1)


def test_simulation_inputs_raise() -> None:
    p = small_params()
    with pytest.raises(ParameterError, match="SolverParams"):
        Simulation(tank(), {"spacing": 0.02})  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="Scene or a ParticleSet"):
        Simulation("tank", p)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="differs from params.spacing"):
        Simulation(tank(l0=0.01), p)
    for cap in (10, 2.5, "big", True):
        with pytest.raises(ParameterError, match="capacity"):
            Simulation(tank(), p, capacity=cap)  # type: ignore[arg-type]
    with pytest.raises(GeometryError, match="neighbour cells"):
        Simulation(Scene(spacing=0.02, domain=(-1e4, -1e4, 1e4, 1e4)).add_fluid(Rectangle(0, 0, 0.1, 0.1)), p)
    for db in (1.0, 0.5, np.nan, "x"):
        with pytest.raises(ParameterError, match="density_bound"):
            Simulation(tank(), p, density_bound=db)  # type: ignore[arg-type]
    sim = Simulation(tank(), p)
    for t_end in (np.nan, math.inf, "1.0", None, -1.0):
        with pytest.raises(ParameterError, match="t_end"):
            sim.run(t_end)  # type: ignore[arg-type]
    for ms in (-1, 2.5, "10"):
        with pytest.raises(ParameterError, match="max_steps"):
            sim.run(1.0, max_steps=ms)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="callable"):
        sim.add_callback(Every(steps=1), 42)  # type: ignore[arg-type]
    for every in (10, 0.1, None, {"steps": 1}):
        with pytest.raises(ParameterError, match="must be an Every"):
            sim.add_callback(every, lambda s: None)  # type: ignore[arg-type]
    for kw in ({}, {"steps": 1, "dt": 0.1}, {"steps": 0}, {"steps": 1.5}, {"steps": True}, {"dt": -1.0},
               {"dt": np.nan}, {"dt": "0.1"}):
        with pytest.raises(ParameterError, match="Every"):
            Every(**kw)  # type: ignore[arg-type]
    assert sim.step == 0


def _particle_set(**changes) -> ParticleSet:
    ps = tank().build(3.1)
    d = dict(x=ps.x, y=ps.y, u=ps.u, v=ps.v, kind=ps.kind, wall_of=ps.wall_of, spacing=ps.spacing,
             bounds=ps.bounds, layers=ps.layers)
    d.update(changes)
    return ParticleSet(**d)


def test_bad_particle_sets_raise() -> None:
    ps = tank().build(3.1)
    n = len(ps)
    x_nan = ps.x.copy()
    x_nan[-1] = np.nan
    kind_bad = ps.kind.copy()
    kind_bad[-1] = 9
    kind_mixed = ps.kind.copy()
    kind_mixed[0] = Kind.FLUID
    wall_of_bad = ps.wall_of.copy()
    wall_of_bad[ps.kind == Kind.GHOST] = n + 5
    cases = [
        (dict(x=x_nan), "NaN or inf"),
        (dict(y=ps.y[:-1]), "entries but x has"),
        (dict(u=ps.u.reshape(-1, 1)), "1-D"),
        (dict(v=np.array(["a"] * n)), "numeric"),
        (dict(kind=kind_bad), "Kind codes"),
        (dict(kind=kind_mixed), "come first"),
        (dict(wall_of=wall_of_bad), "WALL particle"),
        (dict(kind=np.where(ps.kind == Kind.FLUID, Kind.WALL, ps.kind).astype(np.int8)), "no fluid"),
        (dict(bounds=(0, 0, np.nan, 1)), "bounds"),
        (dict(bounds=(0.0, 0.0, 0.01, 0.01)), "outside its bounds"),
        (dict(x=ps.x[:0], y=ps.y[:0], u=ps.u[:0], v=ps.v[:0], kind=ps.kind[:0], wall_of=ps.wall_of[:0]), "empty"),
        (dict(spacing="0.02"), "spacing must be a number"), (dict(spacing=None), "spacing must be a number"),
        (dict(layers=-1), "layers"), (dict(layers=2.5), "layers"), (dict(layers=None), "layers"),
    ]
    for changes, match in cases:
        with pytest.raises(InputArrayError, match=match):
            Simulation(_particle_set(**changes), small_params())
    with pytest.raises(ParameterError, match="spacing"):
        Simulation(_particle_set(spacing=0.03), small_params())
    run_few(Simulation(_particle_set(kind=ps.kind.astype(np.int64), x=list(ps.x)), small_params()))
    run_few(Simulation(_particle_set(notes=None, layers=np.int64(ps.layers)), small_params()))  # lenient where harmless


# ============================================================================ parameters
@pytest.mark.parametrize("kw, match", [
    ({"spacing": 0}, "spacing"), ({"spacing": np.nan}, "spacing"), ({"spacing": "1cm"}, "spacing"),
    ({"c0": -1}, "c0"), ({"c0": math.inf}, "c0"), ({"c0": None}, "c0 .artificial sound speed. or velocity_scale"),
    ({"re_ratio": 0.5}, "re_ratio"), ({"re_ratio": 20}, "re_ratio"), ({"courant": 0}, "courant"),
    ({"courant": 1.5}, "courant"), ({"beta": 1.0}, "beta"), ({"gamma": 0}, "gamma"), ({"density": -1}, "density"),
    ({"viscosity": -1e-6}, "viscosity"), ({"smagorinsky_cs": 2}, "smagorinsky_cs"),
    ({"artificial_viscosity": -0.1}, "artificial_viscosity"), ({"shifting": 5}, "shifting"),
    ({"gravity": (0, np.nan)}, "gravity"), ({"gravity": (1, 2, 3)}, "gravity"), ({"gravity": 9.81}, "gravity"),
    ({"gravity_ramp": -1}, "gravity_ramp"), ({"fixed_dt": -1}, "fixed_dt"), ({"fixed_dt": np.inf}, "fixed_dt"),
    ({"pressure_gradient": "best"}, "pressure_gradient"), ({"wall_pressure": "magic"}, "wall_pressure"),
    ({"threads": -1}, "threads"), ({"threads": 1.5}, "threads"), ({"velocity_bound": 0}, "velocity_bound"),
    ({"wall_contact": 0.3}, "wall_contact"), ({"wall_contact": 1.0}, "wall_contact"),
    ({"wall_contact": np.nan}, "wall_contact"),
    ({"threads": np.bool_(True)}, "threads"), ({"free_slip": 1}, "free_slip"), ({"free_slip": "no"}, "free_slip"),
    ({"free_slip": None}, "free_slip"), ({"clip_negative_pressure": 0}, "clip_negative_pressure"),
    ({"clip_negative_pressure": "False"}, "clip_negative_pressure"),
    # a number given as a text or a flag is a typo, not a number
    ({"spacing": "0.02"}, "spacing must be a real number"), ({"courant": "0.3"}, "courant must be a real number"),
    ({"c0": True}, "c0 must be a real number"), ({"viscosity": np.bool_(False)}, "viscosity must be a real number"),
    ({"gravity": (0.0, "-9.81")}, "gravity must be a real number"),
    # NumPy's complex scalars drop their imaginary part with only a warning; an array is not a scalar
    ({"courant": np.complex64(0.3)}, "courant must be a real number"),
    ({"spacing": np.array([0.02])}, "spacing must be a real number, got an array of shape"),
    # a derived sound speed that overflows: refused here, not by the core
    ({"c0": None, "velocity_scale": 1e308}, "overflows"),
    ({"c0": None, "velocity_scale": 10.0, "sound_speed_factor": 1e308}, "overflows"),
])
def test_bad_parameters_raise(kw, match) -> None:
    with pytest.raises(ParameterError, match=match):
        small_params(**kw)


def test_default_params_names_a_misspelt_override() -> None:
    from wcmps.defaults import default_params
    with pytest.raises(ParameterError, match="'courrant' is not a SolverParams field.*did you mean courant"):
        default_params(0.01, velocity_scale=1.0, courrant=0.1)
    with pytest.raises(ParameterError, match="'no_such_thing' is not a SolverParams field"):
        default_params(0.01, velocity_scale=1.0, no_such_thing=1)
    assert default_params(0.01, velocity_scale=1.0, courant=0.1).courant == 0.1


def test_numpy_integers_and_bools_are_taken_as_python_ones() -> None:
    p = small_params(threads=np.int64(1), free_slip=np.bool_(True), clip_negative_pressure=np.True_)
    assert type(p.threads) is int and p.threads == 1
    assert p.free_slip is True and p.clip_negative_pressure is True
    assert p == small_params(threads=1, free_slip=True)
    Simulation(tank(), p).run(0.001, max_steps=2)  # the core takes them


# ============================================================================ property-based
finite = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False, allow_infinity=False)
anyfloat = st.one_of(finite, st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.just(0.0),
                     st.floats(min_value=-1e30, max_value=1e30, allow_nan=False))


@st.composite
def vertex_arrays(draw):
    """Random polygons: mostly plausible, some degenerate, some with bad values or shapes."""
    kind = draw(st.sampled_from(["star", "star", "star", "random", "convex", "convex", "collinear", "badvalue",
                                 "badshape", "tiny"]))
    n = draw(st.integers(min_value=3, max_value=8))
    if kind == "convex":
        r = draw(st.floats(min_value=0.02, max_value=0.3))
        a0 = draw(st.floats(min_value=0, max_value=6.3))
        ang = a0 + np.linspace(0, 2 * np.pi, n, endpoint=False)
        return np.column_stack([r * np.cos(ang) + 0.5, r * np.sin(ang) + 0.5])
    if kind == "collinear":
        t = np.array(draw(st.lists(finite, min_size=n, max_size=n)))
        return np.column_stack([t, 2 * t + 0.1])
    if kind == "tiny":
        return np.array(draw(st.lists(st.tuples(finite, finite), min_size=n, max_size=n))) * 1e-9
    if kind == "badvalue":
        pts = draw(st.lists(st.tuples(anyfloat, anyfloat), min_size=n, max_size=n))
        return np.array(pts, dtype=float)
    if kind == "badshape":
        return draw(st.sampled_from([np.zeros((n, 3)), np.zeros(n), np.zeros((0, 2)), [["x", "y"]] * n,
                                     np.zeros((n, 2), dtype=complex), [[0.0, 1.0]] * n]))
    pts = np.array(draw(st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=n, max_size=n)))
    if kind == "star":  # a simple (star-shaped) polygon: vertices sorted by angle about the centroid
        c = pts.mean(axis=0)
        pts = pts[np.argsort(np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0]))]
    return pts


@FUZZ
@given(verts=vertex_arrays(), spacing=st.sampled_from([0.01, 0.02, 0.05, 0.1]), walls=st.booleans(),
       velocity=st.tuples(st.floats(-1, 1), st.floats(-1, 1)))
def test_fuzz_scene_construction(verts, spacing, walls, velocity) -> None:
    """Each random scene builds and runs a few steps sanely, or raises a named error."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", np.exceptions.ComplexWarning)
        try:
            scene = Scene(spacing=spacing)
            poly = Polygon(verts, velocity=velocity)
            scene.add_fluid(poly)
            if walls:
                v = poly.vertices
                x0, y0 = v.min(axis=0) - spacing
                x1, y1 = v.max(axis=0) + spacing
                scene.add_box(x0, y0, x1, y1 + 0.2)
            ps = scene.build(3.1)
        except (GeometryError, InputArrayError) as exc:
            event(f"raised {type(exc).__name__}")
            return
    assert len(ps) > 0 and ps.n_fluid > 0
    assert np.all(np.isfinite(ps.x)) and np.all(np.isfinite(ps.y))
    if len(ps) > 4000:
        event("built (too large to run)")
        return
    sim = Simulation(ps, SolverParams(spacing=spacing, c0=20.0, threads=1))
    event(run_few(sim))


valid_params = {
    "re_ratio": st.floats(2.0, 4.0),
    "c0": st.floats(5.0, 200.0),
    "courant": st.floats(0.01, 1.0),
    "beta": st.floats(0.8, 0.99),
    "gamma": st.floats(1.0, 7.0),
    "viscosity": st.floats(0, 1e-3),
    "smagorinsky_cs": st.floats(0, 0.3),
    "artificial_viscosity": st.floats(0, 1.0),
    "shifting": st.floats(0, 0.2),
    "gravity": st.tuples(st.floats(-20, 20), st.floats(-20, 20)),
    "gravity_ramp": st.floats(0, 1),
    "fixed_dt": st.one_of(st.just(0.0), st.floats(1e-6, 0.1)),
    "pressure_gradient": st.sampled_from(["standard", "min", "symmetric"]),
    "wall_pressure": st.sampled_from(["extrapolated", "dynamic", "eos"]),
    "wall_pressure_floor": st.one_of(st.just(0.0), st.floats(-1e4, 0.0)),
    "free_slip": st.booleans(),
    "clip_negative_pressure": st.booleans(),
    "velocity_bound": st.one_of(st.none(), st.floats(1e-3, 100)),
    "velocity_scale": st.floats(0.1, 10),
}
bad_params = {
    "re_ratio": st.sampled_from([0.5, 9.0, math.nan, "3"]),
    "c0": st.sampled_from([-1.0, 0.0, math.inf, math.nan, "fast"]),
    "courant": st.sampled_from([0.0, 1.5, math.nan, -0.1]),
    "beta": st.sampled_from([0.0, 1.0, 1.5, math.nan]),
    "gamma": st.sampled_from([0.0, -1.0, math.inf]),
    "viscosity": st.sampled_from([-1.0, math.nan]),
    "gravity": st.sampled_from([(0.0, math.nan), (1.0,), "down", 9.81]),
    "fixed_dt": st.sampled_from([-1.0, math.inf]),
    "pressure_gradient": st.sampled_from(["other", 3]),
    "threads": st.sampled_from([-1, 1.5, "2"]),
    "velocity_scale": st.sampled_from([0.0, -1.0, math.nan]),
    "wall_pressure_floor": st.sampled_from([1.0, math.nan, -math.inf, "low"]),
}


@st.composite
def parameter_sets(draw):
    kw = draw(st.fixed_dictionaries({}, optional=valid_params))
    if draw(st.integers(0, 3)) == 0:
        key = draw(st.sampled_from(sorted(bad_params)))
        kw[key] = draw(bad_params[key])
    return kw


@FUZZ
@given(kw=parameter_sets())
def test_fuzz_parameters(kw) -> None:
    """Random parameters either raise ParameterError or give a run that steps sanely or
    stops with SimulationDiverged."""
    kw.setdefault("c0", 10.0)
    kw.setdefault("threads", 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WcmpsWarning)
        try:
            params = SolverParams(spacing=0.02, **kw)
        except ParameterError:
            event("raised ParameterError")
            return
        sim = Simulation(tank(), params)
    event(run_few(sim, steps=8))


# ============================================================================ divergence
def test_water_thrown_out_of_the_box_names_the_box_not_the_time_step() -> None:
    """A splash leaving an open tank is not a blow-up: the error says how to make room."""
    s = Scene(spacing=0.02)
    s.add_box(0.0, 0.0, 0.2, 0.2)
    s.add_fluid(Rectangle(0.0, 0.0, 0.2, 0.1, velocity=(0.0, 2.5)))  # rises ~0.3 m: out of the box
    sim = Simulation(s, small_params())
    with pytest.raises(SimulationDiverged) as info:
        sim.run(1.0)
    e = info.value
    assert e.status == "left_domain"
    assert "splash or a jet" in str(e) and "Scene(domain=...)" in str(e) and "Outlet" in str(e)
    assert sim.time < 0.5 and np.all(np.isfinite(sim.view("y")))
    other = SimulationDiverged("velocity above the bound", step=3, time=0.1, particle_ids=[4], good_step=2,
                               good_time=0.05, status="velocity_bound")
    assert str(other).endswith("Lower the Courant number (or fixed_dt), raise c0 or refine the spacing.")
    assert "splash" not in str(other)
    empty = SimulationDiverged("the open-boundary store is empty", step=3, time=0.1, particle_ids=[], good_step=2,
                               good_time=0.05, status="store_empty")
    assert "larger store" in str(empty) and "Courant" not in str(empty)  # not a blow-up


def test_fixed_dt_far_above_cfl_diverges_with_saved_state(tmp_path: Path) -> None:
    scene = tank(l0=0.02, w=0.3, h=0.2)
    params = small_params(fixed_dt=2e-2)  # CFL limit ~ 0.2 * 0.02 / 10 = 4e-4: 50x above
    sim = Simulation(scene, params, on_divergence=tmp_path / "crash")
    with pytest.raises(SimulationDiverged) as info:
        sim.run(100.0)
    e = info.value
    assert e.step >= 1 and e.time == pytest.approx(e.step * 2e-2)
    assert e.status in ("non_finite", "velocity_bound", "left_domain", "neighbor_overflow", "density_collapse")
    assert e.particle_ids and all(isinstance(i, int) for i in e.particle_ids)
    msg = str(e)
    assert f"step {e.step}" in msg and "particle ids" in msg and "last good step" in msg and "saved to" in msg
    # the simulation holds the last good state, finite, before the trip
    assert sim.divergence is e and sim.step == e.good_step < e.step and sim.time == e.good_time
    assert_sane(sim)
    # and it was written: a loadable checkpoint, a VTU and the message
    h5, vtu = (Path(p) for p in e.saved)
    assert h5.exists() and vtu.exists() and (h5.with_suffix(".txt")).read_text().startswith("simulation diverged")
    fresh = Simulation(scene, params)
    io.load_checkpoint(fresh, h5)
    assert fresh.step == e.good_step
    for k in ("x", "y", "u", "v", "p"):
        assert np.array_equal(fresh.view(k), sim.view(k))
    import meshio

    assert len(meshio.read(vtu).points) == sim.n_active
    # the exception pickles (for process pools)
    import pickle

    e2 = pickle.loads(pickle.dumps(e))
    assert str(e2) == msg and e2.particle_ids == e.particle_ids


def test_c0_far_too_low_diverges_in_bounded_time() -> None:
    """c0 = 0.3 m/s for a dam break with sqrt(gH) ~ 1.4 m/s: the velocity bound 0.5 c0
    trips within a fraction of a second of simulated time."""
    scene = Scene(spacing=0.02)
    scene.add_box(0.0, 0.0, 0.8, 0.5)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.2, 0.2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WcmpsWarning)
        sim = Simulation(scene, small_params(c0=0.3, velocity_scale=1.4))
    import time

    t0 = time.perf_counter()
    with pytest.raises(SimulationDiverged, match="diverged at step") as info:
        sim.run(5.0)
    assert time.perf_counter() - t0 < 30
    assert info.value.status in ("velocity_bound", "non_finite", "left_domain", "neighbor_overflow",
                                 "density_collapse")
    assert info.value.time < 1.0
    assert_sane(sim)


def test_density_collapse_guard() -> None:
    """A bound just above n0 trips on the compressed bottom of a falling column; the state
    goes back to the start of the guard interval."""
    sim = Simulation(tank(l0=0.02, w=0.2, h=0.2), small_params(), density_bound=1.001)
    with pytest.raises(SimulationDiverged, match="number-density collapse") as info:
        sim.run(T_END, max_steps=5000)
    e = info.value
    assert e.status == "density_collapse" and e.particle_ids
    assert sim.step == e.good_step and e.good_step % 50 == 0 and e.step > e.good_step
    assert_sane(sim)
    # switched off, the same run goes on
    sim2 = Simulation(tank(l0=0.02, w=0.2, h=0.2), small_params(), density_bound=None)
    sim2.run(T_END, max_steps=e.step + 10)
    assert sim2.step == e.step + 10


def test_guard_chunking_is_bitwise_neutral() -> None:
    a = Simulation(tank(), small_params())
    b = Simulation(tank(), small_params(), density_bound=None)
    a.run(T_END, max_steps=173)
    b.run(T_END, max_steps=173)
    for k in ("x", "y", "u", "v", "p", "n", "id"):
        assert np.array_equal(a.view(k), b.view(k))


# ============================================================================ threads, memory
def _dam_break(threads: int = 1) -> Simulation:
    scene = Scene(spacing=0.01)
    scene.add_box(0.0, 0.0, 0.4, 0.3)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.1, 0.2))
    return Simulation(scene, SolverParams(spacing=0.01, c0=15.0, artificial_viscosity=0.05, threads=threads))


def test_two_simulations_in_two_threads_match_sequential() -> None:
    steps = 300
    seq = [_dam_break(), Simulation(tank(l0=0.01, w=0.3, h=0.15), small_params(spacing=0.01))]
    for s in seq:
        s.run(T_END, max_steps=steps)
    par = [_dam_break(), Simulation(tank(l0=0.01, w=0.3, h=0.15), small_params(spacing=0.01))]
    errors: list[BaseException] = []
    start = threading.Barrier(2)

    def work(s: Simulation) -> None:
        try:
            start.wait()
            for _ in range(3):  # several advance calls interleave between the threads
                s.run(T_END, max_steps=steps // 3)
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(s,)) for s in par]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors and not any(t.is_alive() for t in threads)
    for a, b in zip(seq, par):
        assert a.step == b.step == steps and a.time == b.time
        for k in ("x", "y", "u", "v", "p", "n", "id"):
            assert np.array_equal(a.view(k), b.view(k)), f"{k} differs when run from two threads"


def test_no_memory_growth_over_100_runs() -> None:
    psutil = pytest.importorskip("psutil")
    proc = psutil.Process()
    scene = tank(l0=0.02, w=0.2, h=0.1)
    params = small_params()

    def one() -> None:
        sim = Simulation(scene, params)
        sim.run(T_END, max_steps=20)
        sim.state()
        del sim

    for _ in range(10):  # warm up allocator pools and caches
        one()
    gc.collect()
    rss0 = proc.memory_info().rss
    for _ in range(100):
        one()
    gc.collect()
    growth = proc.memory_info().rss - rss0
    assert growth < 20 * 2**20, f"RSS grew by {growth / 2**20:.1f} MiB over 100 runs"


# ============================================================================ files
def test_restart_file_validation(tmp_path: Path) -> None:
    sim = Simulation(tank(), small_params())
    sim.run(T_END, max_steps=10)
    path = sim.save_checkpoint(tmp_path / "ck.h5")
    for bad in (tmp_path / "missing.h5", tmp_path):
        with pytest.raises(CheckpointError):
            io.load_checkpoint(Simulation(tank(), small_params()), bad)
    raw = path.read_bytes()
    (tmp_path / "half.h5").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CheckpointError, match="half.h5"):
        Simulation(tank(), small_params()).load_checkpoint(tmp_path / "half.h5")
    assert isinstance(CheckpointError("x"), WcmpsError)
    assert wcmps.SimulationDiverged.__mro__[1] is WcmpsError


# ============================================================================ wall contact
def _drop_one_particle(wall_contact: float) -> tuple[Simulation, float, str]:
    """A single particle thrown at 1 m/s onto a dry bed from 10 spacings up (spray)."""
    l0 = 0.01
    scene = wcmps.Scene(spacing=l0, domain=(-0.2, -0.2, 0.2, 0.3))
    scene.add_wall(np.array([[-0.1, 0.0], [0.1, 0.0]]))
    scene.add_fluid(wcmps.Rectangle(-0.0003, 0.1, 0.0097, 0.11, velocity=(0.0, -1.0)))
    from wcmps.defaults import default_params
    params = default_params(l0, velocity_scale=3.0, threads=1).replace(wall_contact=wall_contact)
    sim = Simulation(scene, params)
    assert sim.n_fluid == 1
    y_wall = float(sim.view("y")[sim.view("kind") == Kind.WALL].max())
    lowest, message = math.inf, ""
    try:
        for t in np.arange(0.005, 0.3, 0.005):
            sim.run(float(t), progress=False)
            lowest = min(lowest, float(sim.view("y")[sim.view("kind") == Kind.FLUID].min()) - y_wall)
    except SimulationDiverged as exc:
        message = str(exc)
    return sim, lowest / l0, message


def test_wall_contact_keeps_a_spray_particle_out_of_a_dry_wall() -> None:
    # A free-surface particle has p = 0 and gets no pressure force from a dry wall: without
    # the contact it falls into the wall layers and the EOS throws it out of the domain.
    sim, lowest, message = _drop_one_particle(0.6)
    assert message == ""
    assert lowest >= 0.6 - 1e-9  # rests at d_c from the wall particles
    assert sim.wall_contacts > 0
    off, lowest_off, message_off = _drop_one_particle(0.0)
    assert lowest_off < 0.0 and off.wall_contacts == 0
    assert "left the domain box" in message_off


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(min_value=0.5, max_value=5.0), st.floats(min_value=-1.2, max_value=1.2),
       st.floats(min_value=0.0, max_value=1.0))
def test_wall_contact_holds_for_any_impact_speed_and_angle(speed: float, angle: float, offset: float) -> None:
    # a lone particle thrown at the bed at up to 5 m/s (1/6 of c0), up to ~70 degrees off the
    # normal and anywhere along the wall-particle spacing, never passes the wall row: it stays
    # well above it (0.33 l0 is the height of a point at d_c = 0.6 l0 from two wall particles
    # l0 apart; the push-out from the nearest one can leave it a little closer to the next for
    # a step)
    l0 = 0.01
    scene = wcmps.Scene(spacing=l0, domain=(-0.3, -0.2, 0.3, 0.3))
    # the offset shifts the wall particles along the bed against the particle's lattice column
    scene.add_wall(np.array([[-0.25 + offset * l0, 0.0], [0.25 + offset * l0, 0.0]]))
    x0 = -0.0005
    scene.add_fluid(Rectangle(x0, 0.03, x0 + l0, 0.03 + l0,
                              velocity=(speed * math.sin(angle), -speed * math.cos(angle))))
    from wcmps.defaults import default_params
    sim = Simulation(scene, default_params(l0, velocity_scale=3.0, threads=1))
    y_wall = float(sim.view("y")[sim.view("kind") == Kind.WALL].max())
    lowest = math.inf
    for t in np.arange(0.002, 0.06, 0.002):
        sim.run(float(t), progress=False)
        lowest = min(lowest, float(sim.view("y")[sim.view("kind") == Kind.FLUID].min()) - y_wall)
    assert lowest >= 0.25 * l0


# ============================================================================ schedules never hang
@pytest.fixture
def no_hang():
    """Fail (instead of hanging the suite) when the test runs past 60 s."""
    import signal

    if not hasattr(signal, "SIGALRM"):
        yield
        return

    def boom(signum, frame):  # noqa: ARG001
        raise AssertionError("the run hung (60 s)")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(60)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def test_a_period_the_time_cannot_resolve_is_an_error_not_an_endless_loop(no_hang) -> None:
    sim = Simulation(tank(), small_params(fixed_dt=1e-4))
    sim.run(0.01)
    calls: list[float] = []
    sim.add_callback(Every(dt=1e-18), lambda s: calls.append(s.time))  # far below 2e-14 t at t = 0.01
    with pytest.raises(ParameterError, match=r"Every\(dt=1e-18\) is below what the simulated time resolves"):
        sim.run(0.02)
    assert calls == [pytest.approx(0.01)]  # it fired once, then the run stopped with the state kept
    assert sim.time == pytest.approx(0.01) and sim.step == 100
    assert_sane(sim)


def test_a_period_just_above_the_time_resolution_still_steps(no_hang) -> None:
    # a dt schedule of 1e-12 s at t = 1 s is coarse enough to resolve (2e-14 t = 2e-14 s):
    # every step is shortened to it, and the run makes progress
    sim = Simulation(tank(), small_params(fixed_dt=1e-4))
    sim.run(1.0)
    seen: list[float] = []
    sim.add_callback(Every(dt=1e-12), lambda s: seen.append(s.time))
    sim.run(1.0 + 5e-12)
    assert len(seen) >= 5 and all(b > a for a, b in zip(seen, seen[1:]))
    assert sim.time == pytest.approx(1.0 + 5e-12, abs=1e-15)


def test_a_schedule_many_periods_behind_jumps_to_the_next_time(tmp_path: Path, no_hang) -> None:
    # a dt schedule registered at t = 0 and a checkpoint loaded at t = 0.05 s: 5e10 periods
    # of 1e-12 s behind. The next time is found at once (no loop over the periods) on the
    # schedule's grid, and the run goes on landing on it
    sim = Simulation(tank(), small_params(fixed_dt=1e-4))
    sim.run(0.05)
    ck = sim.save_checkpoint(tmp_path / "late.h5")
    fresh = Simulation(tank(), small_params(fixed_dt=1e-4))
    seen: list[float] = []
    fresh.add_callback(Every(dt=1e-12), lambda s: seen.append(s.time))
    fresh.load_checkpoint(ck)
    fresh.run(0.05 + 3.5e-12)
    assert 3 <= len(seen) <= 4
    assert 0.05 - 1e-13 <= seen[0] <= 0.05 + 1e-12
    np.testing.assert_allclose(np.diff(seen), 1e-12, rtol=1e-3)


def test_scene_fingerprint_sees_every_wall_setting() -> None:
    def scene(**wall) -> Scene:
        s = Scene(spacing=0.02)
        s.add_wall(Polyline(np.array([[0.0, 0.2], [0.0, 0.0], [0.4, 0.0]]), **wall))
        return s.add_fluid(Rectangle(0.0, 0.0, 0.2, 0.1))

    prints = {scene().fingerprint(), scene(corner_angle=40.0).fingerprint(), scene(layers=5).fingerprint(),
              scene(fluid_side="right").fingerprint()}
    assert len(prints) == 4
    assert scene().fingerprint() == scene(corner_angle=25).fingerprint()


def test_a_scene_too_large_in_all_is_refused_before_it_fills_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    # each region alone under the per-region limit, together over the scene's (lowered here
    # so that the test builds little)
    import wcmps.scene as scene_mod

    monkeypatch.setattr(scene_mod, "MAX_SCENE_PARTICLES", 5000)
    s = Scene(spacing=0.01)
    for k in range(3):
        s.add_fluid(Rectangle(0.0, 0.3 * k, 0.25, 0.3 * k + 0.25))  # 625 particles each
    s.build(3.1)  # 1875: fine
    for k in range(3, 12):
        s.add_fluid(Rectangle(0.0, 0.3 * k, 0.25, 0.3 * k + 0.25))
    with pytest.raises(GeometryError, match="more than 5e\\+03 particles"):
        s.build(3.1)


def test_an_unknown_particle_field_names_the_fields() -> None:
    sim = Simulation(tank(), small_params())
    with pytest.raises(KeyError, match="the fields are x, y, u, v, p"):
        sim.view("pressure")
    with pytest.raises(KeyError, match="not allocated"):
        sim.view("nut")  # no turbulence model in this run


def test_the_core_refuses_a_state_whose_static_kinds_differ() -> None:
    """A ghost reads its wall particle's arrays: a state that turns a wall into a ghost (its
    wall_of is -1) would read out of bounds, so set_state refuses it and changes nothing."""
    sim = Simulation(tank(), small_params())
    c = sim.core
    names = ("x", "y", "u", "v", "p", "n", "xb", "yb", "kind", "surface", "id")
    st = {k: np.array(c.view(k), copy=True) for k in names}
    wall = int(np.nonzero(st["kind"] == Kind.WALL)[0][0])
    bad = dict(st, kind=st["kind"].copy())
    bad["kind"][wall] = Kind.GHOST
    with pytest.raises(ValueError, match="kinds do not match the scene"):
        c.set_state(0.0, sim.dt, 0, *(bad[k] for k in names))
    bad = dict(st, kind=st["kind"].copy())
    bad["kind"][-1] = Kind.WALL  # a fluid particle made static
    with pytest.raises(ValueError, match="kinds do not match the scene"):
        c.set_state(0.0, sim.dt, 0, *(bad[k] for k in names))
    assert np.array_equal(c.view("kind"), st["kind"])
    c.set_state(0.0, sim.dt, 0, *(st[k] for k in names))  # the scene's own kinds are taken
    sim.run(0.01)


def test_a_kernel_no_wider_than_the_spacing_and_absurd_thread_counts_are_refused() -> None:
    with pytest.raises(ParameterError, match="re_ratio"):
        small_params(re_ratio=1.0)  # no lattice neighbour inside the kernel: n0 = 0
    with pytest.raises(ParameterError, match="threads"):
        small_params(threads=100_000)
    assert small_params(re_ratio=1.01).re_ratio == 1.01


def test_a_team_far_beyond_the_processors_is_refused_before_the_core_is_built(monkeypatch, tmp_path) -> None:
    """threads=1024 passed the parameter check and, under a memory limit, ended the process
    in libgomp ("Thread creation failed", exit 1). Now more than MAX_THREADS_PER_CPU per
    available processor is a ParameterError, from the API and from a sweep task; up to that
    bound a team larger than the machine still runs (to reproduce another machine's result)."""
    from wcmps import simulation, sweep

    monkeypatch.setattr(simulation, "available_cpus", lambda: 1)
    limit = simulation.MAX_THREADS_PER_CPU
    with pytest.raises(ParameterError, match=f"threads={limit + 1} is more than {limit} per processor"):
        Simulation(tank(), small_params(threads=limit + 1))
    sim = Simulation(tank(), small_params(threads=limit))
    assert sim.threads == limit
    sim.run(0.005)
    case = tmp_path / "tiny_case.py"
    case.write_text("from wcmps import Rectangle, Scene, SolverParams, Simulation\n"
                    "def setup(**kw):\n"
                    "    s = Scene(spacing=0.02); s.add_box(0.0, 0.0, 0.2, 0.2); s.add_fluid(Rectangle(0.0, 0.0, 0.2, 0.1))\n"
                    "    return Simulation(s, SolverParams(spacing=0.02, c0=10.0, threads=1))\n")
    with pytest.raises(ParameterError, match="per processor"):
        sweep.make_simulation(str(case), {}, threads=limit + 1)
    assert simulation.available_cpus() == 1
    monkeypatch.undo()
    assert simulation.available_cpus() >= 1


def test_inlet_state_given_to_the_core_must_be_finite() -> None:
    sim = Simulation(tank(), small_params())
    c = sim.core
    row = np.array([0.01])
    with pytest.raises(ValueError, match="finite"):
        c.add_inlet(-0.05, 0.0, row, np.array([1.0]), np.array([np.nan]))  # would never enter a particle
    with pytest.raises(ValueError, match="finite"):
        c.add_inlet(-0.05, 0.0, np.array([np.inf]), np.array([1.0]), np.array([0.0]))
    with pytest.raises(ValueError, match="finite"):
        c.inlet_travel = [float("nan")]
    with pytest.raises(ValueError, match="next_id"):
        c.next_id = -1


def test_a_second_thread_cannot_change_a_running_simulation() -> None:
    """advance runs without the GIL: a call from another thread that would step or change the
    solver meanwhile is refused with a clear error, not raced."""
    s = Scene(spacing=0.005)
    s.add_box(0.0, 0.0, 0.4, 0.3)
    s.add_fluid(Rectangle(0.0, 0.0, 0.2, 0.2))
    sim = Simulation(s, small_params(spacing=0.005, threads=1))
    worker = threading.Thread(target=lambda: sim.core.advance(10.0, 4000))
    worker.start()
    refused = 0
    try:
        while worker.is_alive() and not refused:
            try:
                sim.core.threads = 1
            except RuntimeError as exc:
                assert "another thread" in str(exc)
                refused += 1
    finally:
        worker.join()
    assert refused == 1
    sim.core.threads = 1  # free again once the run returned


def test_a_callback_that_runs_the_simulation_is_refused_and_the_run_can_go_on() -> None:
    """sim.run() from inside one of its own callbacks used to recurse until RecursionError."""
    sim = Simulation(tank(), small_params(threads=1))
    ref = Simulation(tank(), small_params(threads=1))
    calls = []

    def nested(s: Simulation) -> None:
        calls.append(s.step)
        if len(calls) == 2:
            s.run(s.time + 0.01, progress=False)

    sim.add_callback(Every(steps=3), nested)
    ref.add_callback(Every(steps=3), lambda s: None)
    with pytest.raises(wcmps.WcmpsError, match="called while this simulation is running"):
        sim.run(0.05, progress=False)
    assert sim.step == 3  # the state the callback saw
    sim.run(0.05, progress=False)  # not stuck in "running": it goes on, the same steps as a run without the nesting
    ref.run(0.05, progress=False)
    assert sim.step == ref.step
    for k in ("x", "y", "u", "v", "p"):
        np.testing.assert_array_equal(sim.view(k), ref.view(k), err_msg=k)


def test_ctrl_c_stops_a_run_without_the_density_guard_within_seconds(tmp_path: Path) -> None:
    """With density_bound=None and no dt schedule the core was handed up to 1e6 steps per
    call, without the GIL: SIGINT was not seen for minutes. Calls now hold about 2e7
    particle-steps."""
    import signal
    import subprocess
    import sys
    import time

    child = (
        "import signal, sys\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)  # a background job inherits SIGINT ignored\n"
        "from wcmps import Rectangle, Scene, Simulation\n"
        "from wcmps.defaults import default_params\n"
        "scene = Scene(spacing=0.01); scene.add_box(0.0, 0.0, 0.4, 0.3)\n"
        "scene.add_fluid(Rectangle(0.0, 0.0, 0.4, 0.1))  # still water: it runs until stopped\n"
        "params = default_params(0.01, velocity_scale=1.0, threads=1)\n"
        "sim = Simulation(scene, params, density_bound=None)\n"
        "print('ready', flush=True)\n"
        "try:\n"
        "    sim.run(100.0)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted at step', sim.step, flush=True)\n"
        "    sys.exit(7)\n")
    with subprocess.Popen([sys.executable, "-c", child], cwd=str(tmp_path), stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True) as proc:
        try:
            assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
            time.sleep(2.0)
            proc.send_signal(signal.SIGINT)
            t0 = time.monotonic()
            _, err = proc.communicate(timeout=60)
            waited = time.monotonic() - t0
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    assert proc.returncode == 7, err
    assert waited < 20.0


def test_a_run_split_into_calls_is_bitwise_one_call(monkeypatch: pytest.MonkeyPatch) -> None:
    from wcmps import simulation as simmod

    def make() -> Simulation:
        scene = Scene(spacing=0.01)
        scene.add_box(0.0, 0.0, 0.4, 0.3)
        scene.add_fluid(Rectangle(0.0, 0.0, 0.1, 0.2))
        return Simulation(scene, SolverParams(spacing=0.01, c0=15.0, threads=1), density_bound=None)

    one = make()
    one.run(0.05)
    monkeypatch.setattr(simmod, "CHUNK_PARTICLE_STEPS", 7 * one.n_active)  # calls of 7 steps
    split = make()
    split.run(0.05)
    assert split.step == one.step
    for f in ("x", "y", "u", "v", "p"):
        assert np.array_equal(split.view(f), one.view(f))


def test_a_run_that_would_take_endless_steps_warns_before_it_steps() -> None:
    """viscosity=1e300 was accepted and gave dt ~ 5e-305 s: run(0.01) would never end, without
    a word. Above LONG_RUN_STEPS at the current dt, run() warns first (as an error here)."""
    from wcmps.simulation import LONG_RUN_STEPS

    sim = Simulation(tank(), small_params(viscosity=1e300))
    assert (0.01 - sim.time) / sim.dt > LONG_RUN_STEPS
    with warnings.catch_warnings():
        warnings.simplefilter("error", WcmpsWarning)
        with pytest.raises(WcmpsWarning, match="needs about .* steps .*viscous limit"):
            sim.run(0.01)
    assert sim.step == 0
    sim.run(0.01, max_steps=2)  # a bounded call does not warn (warnings are errors in this suite)
    assert sim.step == 2
    ok = Simulation(tank(), small_params())
    assert (T_END - ok.time) / ok.dt < LONG_RUN_STEPS  # the ordinary runs of this file stay below it


def test_a_callback_period_far_below_the_step_warns_as_a_long_run() -> None:
    """Every(dt=1e-9) shortens every step to 1e-9 s: run(1.0) meant 1e9 steps without a word."""
    sim = Simulation(tank(), small_params())
    sim.add_callback(Every(dt=1e-9), lambda s: None)
    with warnings.catch_warnings():
        warnings.simplefilter("error", WcmpsWarning)
        with pytest.raises(WcmpsWarning, match=r"needs about 1e\+09 steps a callback schedule Every\(dt=1e-09\)"):
            sim.run(1.0)
    assert sim.step == 0


def test_flags_given_as_text_are_refused() -> None:
    sim = Simulation(tank(), small_params())
    for bad in ("no", 1, "False"):
        with pytest.raises(ParameterError, match="progress must be True, False or None"):
            sim.run(0.001, progress=bad)  # type: ignore[arg-type]
        with pytest.raises(GeometryError, match="trim_fluid must be True or False"):
            tank().build(3.1, trim_fluid=bad)  # type: ignore[arg-type]
    assert sim.step == 0


def test_a_flag_a_complex_or_an_array_is_not_a_number_anywhere() -> None:
    # One check (params.real_number) for the scalars of geometry, run, probes and the open
    # boundaries; np.bool_ and NumPy complex scalars used to pass some of them (float() reads
    # np.True_ as 1 and drops a complex part with only a warning).
    from wcmps.open_boundary import Inlet
    from wcmps.probes import section, water_level

    for bad in (np.True_, np.complex64(0.1), np.array([0.1]), None):
        with pytest.raises(GeometryError, match="rectangle corner must be a real number"):
            Rectangle(0.0, 0.0, bad, 0.1)  # type: ignore[arg-type]
        with pytest.raises(ParameterError, match="Inlet.depth must be a real number"):
            Inlet(x=0.0, bed=0.0, depth=bad, velocity=0.3)  # type: ignore[arg-type]
    sim = Simulation(tank(), small_params())
    for bad in (np.True_, np.complex64(0.1), np.array([0.1]), "0.1"):
        with pytest.raises(ParameterError, match="t_end must be a real number"):
            sim.run(bad)  # type: ignore[arg-type]
        with pytest.raises(ParameterError, match="section x must be a real number"):
            section(sim, bad)  # type: ignore[arg-type]
        with pytest.raises(ParameterError, match="width must be a real number"):
            water_level(sim, 0.1, width=bad)  # type: ignore[arg-type]
    assert sim.step == 0
    # what is a number stays one: NumPy scalars and 0-d arrays
    r = Rectangle(0.0, 0.0, np.float32(0.5), np.array(0.25))
    assert (r.x1, r.y1) == (0.5, 0.25) and type(r.y1) is float
    assert Inlet(x=np.int64(0), bed=0.0, depth=np.array(0.05), velocity=np.float64(0.3)).depth == 0.05
    sim.run(np.float64(0.001), max_steps=2)
    assert np.isfinite(section(sim, np.array(0.1))["depth"])


def test_flags_and_counts_have_one_reading_everywhere() -> None:
    # One check each (params.flag, params.integer) for the keyword flags and the counts of
    # params, scene, geometry, probes, io and the open boundaries. scene.build read re_ratio
    # with float(), so a flag (True -> 1) or a text ("3.1") passed as a kernel radius.
    from wcmps.geometry import Polyline
    from wcmps.params import flag, integer
    from wcmps.probes import ProbeSet, pressure_at

    assert flag("f", np.True_) is True and flag("f", False) is False
    for bad in ("no", 1, 0.0, None, np.array([True])):
        with pytest.raises(ParameterError, match="f must be True or False"):
            flag("f", bad)
    with pytest.raises(GeometryError, match="f must be True or False"):
        flag("f", "yes", GeometryError)
    assert integer(np.int16(3)) == 3 and type(integer(np.int64(3))) is int and integer(0) == 0
    for bad in (True, np.False_, 2.0, "2", None, np.array(2)):
        assert integer(bad) is None
    s = tank()
    for bad in (True, np.True_, "3.1", 3.1 + 0j):
        with pytest.raises(GeometryError, match="re_ratio must be a real number"):
            s.build(bad)  # type: ignore[arg-type]
    assert s.build(np.float32(3.1)).layers == s.build(3.1).layers
    for bad in ("no", 1):
        with pytest.raises(GeometryError, match="closed_top must be True or False"):
            Scene(spacing=0.02).add_box(0.0, 0.0, 0.2, 0.2, closed_top=bad)  # type: ignore[arg-type]
        with pytest.raises(GeometryError, match="trim_fluid must be True or False"):
            s.build(3.1, trim_fluid=bad)  # type: ignore[arg-type]
        with pytest.raises(ParameterError, match="free_slip must be True or False"):
            small_params(free_slip=bad)
    for bad in (True, 2.0, -1):
        with pytest.raises(ParameterError, match="threads must be an integer"):
            small_params(threads=bad)
    for bad in (np.True_, 2.0, 0):
        with pytest.raises(GeometryError, match="layers must be an integer"):
            Polyline(np.array([[0.0, 0.0], [1.0, 0.0]]), layers=bad)  # type: ignore[arg-type]
    assert small_params(threads=np.int8(2)).threads == 2 and type(small_params(threads=np.int8(2)).threads) is int
    sim = Simulation(tank(), small_params())
    with pytest.raises(ParameterError, match="include_walls must be True or False"):
        pressure_at(sim, [(0.1, 0.05)], include_walls="no")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="min_neighbors must be an integer"):
        ProbeSet().front(min_neighbors=np.True_)  # type: ignore[arg-type]


def test_arguments_of_the_wrong_type_name_themselves() -> None:
    with pytest.raises(ParameterError, match="on_divergence must be a folder path or None"):
        Simulation(tank(), small_params(), on_divergence=5)  # type: ignore[arg-type]
    sim = Simulation(tank(), small_params())
    with pytest.raises(KeyError, match="named by a string"):
        sim.view(3)  # type: ignore[arg-type]


def test_an_arc_of_a_radius_near_the_float_limit_is_refused_by_its_piece_bound() -> None:
    from wcmps.builders import arc

    with pytest.raises(ValueError, match="more than"):  # was ZeroDivisionError: 2 r overflowed
        arc((0.0, 0.0), 1e308, 0.0, 1.0, max_segment=1.0)


def test_a_fluid_region_far_from_the_origin_has_its_area() -> None:
    """The shoelace sum cancelled at 1e8 m (coordinates up to 1e9 m are allowed): a 0.2 m
    square there read 'zero area'."""
    for x0 in (1e8, 9e8):
        Polygon(np.array([[x0, x0], [x0 + 0.2, x0], [x0 + 0.2, x0 + 0.2], [x0, x0 + 0.2]]))
    with pytest.raises(GeometryError, match="zero area"):
        Polygon(np.array([[1e8, 1e8], [1e8 + 0.1, 1e8], [1e8 + 0.2, 1e8]]))
