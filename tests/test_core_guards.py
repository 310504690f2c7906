"""What a second review of the C++ core found (2026-12-24): raw views through which a
kind could be rewritten into an out-of-bounds read, a re/l0 that hung the lattice sums,
failures reported one step late or under the wrong cause, a step counter that could
overflow, and a time step too small to move the clock."""
from __future__ import annotations

import numpy as np
import pytest

import wcmps
from wcmps import Kind, ParticleSet, SimulationDiverged, SolverParams, _core
from wcmps.errors import ParameterError


def _cfg(**kw) -> _core.Config:
    c = _core.Config()
    c.l0 = 0.02
    c.c0 = 10.0
    c.xmin = c.ymin = -1.0
    c.xmax = c.ymax = 1.0
    for k, v in kw.items():
        setattr(c, k, v)
    return c


def _lattice() -> tuple[np.ndarray, np.ndarray]:
    X, Y = np.meshgrid(np.arange(5) * 0.02, np.arange(5) * 0.02)
    return X.ravel(), Y.ravel()


def _raw(cfg: _core.Config, kind: np.ndarray | None = None) -> _core.Solver:
    x, y = _lattice()
    n = len(x)
    k = np.zeros(n, np.int8) if kind is None else kind
    return _core.Solver(cfg, x, y, np.zeros(n), np.zeros(n), k, np.full(n, -1, np.int32), n, 1)


def _tank() -> wcmps.Simulation:
    scene = wcmps.Scene(spacing=0.02)
    scene.add_box(0.0, 0.0, 0.4, 0.3)
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.1, 0.1))
    return wcmps.Simulation(scene, SolverParams(spacing=0.02, c0=10.0, threads=1))


def test_the_raw_kind_and_id_views_are_read_only() -> None:
    """A wall particle rewritten as a ghost through the view read p[-1] (AddressSanitizer:
    heap-buffer-overflow in the pressure pass)."""
    sim = _tank()
    for name in ("kind", "id"):
        a = sim.core.view(name)
        assert not a.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 2
    assert sim.core.view("u").flags.writeable  # the float fields stay a hook for tests


@pytest.mark.parametrize("field, value", [("re_ratio", 1e9), ("re_ratio", float("nan")), ("re_ratio", 1.0),
                                          ("skin_ratio", -0.5), ("courant", 0.0), ("courant", -0.2),
                                          ("dt_max", 0.0), ("c0", float("inf")), ("fixed_dt", -1.0)])
def test_a_raw_config_out_of_range_is_refused(field: str, value: float) -> None:
    """re_ratio = 1e9 looped (2m+1)^2 times in the lattice sums holding the GIL; courant
    -0.2 ran time backwards; a negative skin lost pairs."""
    with pytest.raises(ValueError, match="Config"):
        _raw(_cfg(**{field: value}))
    with pytest.raises(ValueError, match="Config"):
        _core.memory_bytes(_cfg(**{field: value}), 10)


def test_the_lattice_sums_refuse_a_ratio_that_would_not_end() -> None:
    with pytest.raises(ValueError, match="lattice_constants"):
        _core.lattice_constants(1e6, 1.0)
    with pytest.raises(ValueError, match="lattice_constants"):
        _core.lattice_constants(1e300, 1e-300)
    assert _core.lattice_constants(3.1, 1.0)[0] > 0


@pytest.mark.parametrize("code", [7, -3, 44])
def test_an_unknown_kind_code_is_refused(code: int) -> None:
    x, _ = _lattice()
    kind = np.zeros(len(x), np.int8)
    kind[-1] = code
    with pytest.raises(ValueError, match="unknown particle kind"):
        _raw(_cfg(), kind)


def test_a_store_that_runs_empty_is_reported_at_the_step_it_failed() -> None:
    """The clock had moved before the open-boundary pass: a failure in step 1 read step 2."""
    s = _raw(_cfg(fixed_dt=1e-4))
    s.add_inlet(-0.3, -0.1, np.array([0.1]), np.array([1.0]), np.array([0.02 - 1e-5]))
    r = s.advance(1.0, 10)
    assert r.status == _core.Status.store_empty
    assert r.steps == 1 and r.bad_step == 1 and r.bad_time == pytest.approx(1e-4, rel=1e-12)


def test_a_velocity_bound_trip_names_its_cause_and_particle() -> None:
    """The wall contact took the offending velocity away before the diagnosis looked, so it
    read 'non_finite' with no particle ids."""
    l0 = 0.02
    xw = np.arange(-5, 6) * l0
    x = np.concatenate([xw, [0.0]])
    y = np.concatenate([np.zeros(len(xw)), [0.0115]])
    kind = np.concatenate([np.full(len(xw), Kind.WALL), [Kind.FLUID]]).astype(np.int8)
    v = np.concatenate([np.zeros(len(xw)), [-1.0]])
    ps = ParticleSet(x=x, y=y, u=np.zeros(len(x)), v=v, kind=kind, wall_of=np.full(len(x), -1), spacing=l0,
                     bounds=(-0.5, -0.5, 0.5, 0.5), layers=1)
    sim = wcmps.Simulation(ps, SolverParams(spacing=l0, c0=10.0, velocity_bound=0.5, gravity=(0.0, 0.0),
                                            wall_contact=0.6, threads=1))
    with pytest.raises(SimulationDiverged) as info:
        sim.run(0.01)
    assert info.value.status == "velocity_bound"
    assert info.value.particle_ids == [len(xw)]


def test_a_step_counter_near_overflow_is_refused() -> None:
    sim = _tank()
    st = sim.core
    args = [np.array(st.view(k)) for k in ("x", "y", "u", "v", "p", "n", "xb", "yb", "kind", "surface", "id")]
    with pytest.raises(ValueError, match="step out of range"):
        st.set_state(0.0, sim.dt, 2**63 - 1, *args)
    with pytest.raises(ValueError, match="step out of range"):
        st.set_state(0.0, sim.dt, -1, *args)


def test_a_time_step_that_no_longer_moves_the_clock_is_an_error_not_an_endless_run() -> None:
    sim = _tank()
    st = sim.core
    args = [np.array(st.view(k)) for k in ("x", "y", "u", "v", "p", "n", "xb", "yb", "kind", "surface", "id")]
    st.set_state(1e13, sim.dt, 0, *args)
    with pytest.raises(ParameterError, match="float resolution"):
        sim.run(1e13 + 1.0)
    assert sim.step == 0


def test_set_state_refuses_two_dimensional_arrays() -> None:
    sim = _tank()
    st = sim.core
    args = [np.array(st.view(k)) for k in ("x", "y", "u", "v", "p", "n", "xb", "yb", "kind", "surface", "id")]
    n = len(args[0])
    if n % 2 == 0:
        args = [a.reshape(2, n // 2) for a in args]
    else:
        args = [a.reshape(1, n) for a in args]
    with pytest.raises(ValueError, match="1-D"):
        st.set_state(0.0, sim.dt, 0, *args)


def test_the_memory_estimate_counts_the_grid_cells() -> None:
    """A wide domain box allocates its cells whatever the particle count."""
    small, wide = _cfg(), _cfg()
    wide.xmin, wide.xmax, wide.ymin, wide.ymax = -50.0, 50.0, -50.0, 50.0
    h = (small.re_ratio + small.skin_ratio) * small.l0
    cells = (np.ceil(100.0 / (h * (1 + 1e-9))) + 1) ** 2
    extra = _core.memory_bytes(wide, 10) - _core.memory_bytes(small, 10)
    assert extra == pytest.approx(4 * (cells + 1) - 4 * ((np.ceil(2.0 / (h * (1 + 1e-9))) + 1) ** 2 + 1))


def test_one_grid_cell_count_for_the_solver_the_estimate_and_the_python_check() -> None:
    """``grid_cells`` is the count the Solver's grid is built with: the memory estimate
    charges exactly its cells, the Solver accepts a box at ``max_grid_cells`` and refuses
    one just past it, and the Python check names the same count."""
    small, wide = _cfg(), _cfg()
    wide.xmin, wide.xmax, wide.ymin, wide.ymax = -50.0, 50.0, -50.0, 50.0
    extra = _core.memory_bytes(wide, 10) - _core.memory_bytes(small, 10)
    assert extra == 4 * (_core.grid_cells(wide) - _core.grid_cells(small))
    h = small.re_ratio * small.l0 + small.skin_ratio * small.l0
    per_row = 1 + np.ceil(2.0 / (h * (1 + 1e-9)))
    assert _core.grid_cells(small) == per_row ** 2
    # a strip of 2 rows of cells with exactly the limit's columns, then two columns more
    limit = _core.max_grid_cells()
    strip = _cfg(ymin=0.0, ymax=0.5 * h)
    cols = limit / 2
    strip.xmin, strip.xmax = 0.0, (cols - 1.5) * h * (1 + 1e-9)
    assert _core.grid_cells(strip) == limit
    strip.xmax = (cols + 0.5) * h * (1 + 1e-9)
    assert _core.grid_cells(strip) > limit
    with pytest.raises(ValueError, match="neighbour grid too large"):
        _raw(strip)
    assert np.isnan(_core.grid_cells(_cfg(xmax=float("nan"))))


def test_a_view_is_refused_while_another_thread_advances() -> None:
    import threading

    sim = _tank()
    core = sim.core
    errors: list[str] = []
    started = threading.Event()

    def step() -> None:
        started.set()
        core.advance(10.0, 20000)

    t = threading.Thread(target=step)
    t.start()
    started.wait()
    while t.is_alive():
        try:
            core.view("x")
        except RuntimeError as exc:
            errors.append(str(exc))
            break
    t.join()
    assert errors and "another thread" in errors[0]
