"""Kill-and-restart: a run killed with SIGKILL mid-run resumes from its last checkpoint
and continues bitwise like the uninterrupted run (same scene, parameters, threads)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wcmps import CheckpointError, Every, Rectangle, Scene, Simulation, SolverParams
from wcmps import io

FIELDS = ("x", "y", "u", "v", "p", "n", "xb", "yb", "kind", "surface", "id")
T_END = 10.0

# the scene and parameters, shared by this process and the child it kills
SETUP = textwrap.dedent("""
    from wcmps import Every, Rectangle, Scene, Simulation, SolverParams
    def make_sim():
        scene = Scene(spacing=0.01)
        scene.add_box(0.0, 0.0, 0.4, 0.3)
        scene.add_fluid(Rectangle(0.0, 0.0, 0.1, 0.2))
        params = SolverParams(spacing=0.01, c0=15.0, artificial_viscosity=0.05, shifting=0.01, threads=1)
        return Simulation(scene, params)
""")
_ns: dict = {}
exec(SETUP, _ns)
make_sim = _ns["make_sim"]


def internal(sim: Simulation) -> dict[str, np.ndarray]:
    return {k: np.array(sim.view(k)) for k in FIELDS}


def test_sigkill_mid_run_then_resume(tmp_path: Path) -> None:
    ck_dir = tmp_path / "run"
    child = SETUP + textwrap.dedent(f"""
        from wcmps import io
        sim = make_sim()
        ck = io.CheckpointEvery({str(ck_dir)!r} + "/", Every(steps=20), keep_previous=True).attach(sim)
        sim.run(1e9)   # runs until killed
    """)
    proc = subprocess.Popen([sys.executable, "-c", child], cwd=str(tmp_path),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    path = ck_dir / "checkpoint.h5"
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                pytest.fail(f"the child ended early: {proc.stderr.read().decode()[-2000:]}")
            if path.exists():
                try:
                    if io.read_snapshot(path, verify=False)["step"] >= 100:
                        break
                except CheckpointError:  # pragma: no cover - never: the file is replaced atomically
                    raise
            time.sleep(0.02)
        else:  # pragma: no cover
            pytest.fail("no checkpoint at step >= 100 within 120 s")
        os.kill(proc.pid, signal.SIGKILL)   # mid-run, possibly mid-write
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)
        proc.stdout.close()  # type: ignore[union-attr]
        proc.stderr.close()  # type: ignore[union-attr]
    assert proc.returncode == -signal.SIGKILL
    # resume in a "fresh process": same scene + params, the callbacks attached first
    sim = make_sim()
    ck = io.CheckpointEvery(ck_dir, Every(steps=20), keep_previous=True).attach(sim)
    snap = ck.resume(sim)
    k = sim.step
    assert k >= 100 and k % 20 == 0 and snap["step"] == k
    sim.run(T_END, max_steps=60)
    assert ck.written == 3 and io.read_snapshot(ck.path)["step"] == k + 60
    # the uninterrupted run
    ref = make_sim()
    ref.run(T_END, max_steps=k + 60)
    assert (ref.step, ref.time, ref.dt) == (sim.step, sim.time, sim.dt)
    got, want = internal(sim), internal(ref)
    for f in FIELDS:
        assert np.array_equal(got[f], want[f]), f"{f} differs after the SIGKILL restart"


def test_stop_at_n_continue_matches_2n_via_simulation_methods(tmp_path: Path) -> None:
    """Stop a dam break at step N, save, load into a new Simulation, run to 2N: bitwise."""
    n = 120
    ref = make_sim()
    ref.run(T_END, max_steps=n)
    ref.save_checkpoint(tmp_path / "ck.h5")
    ref.run(T_END, max_steps=n)
    sim = make_sim()
    sim.load_checkpoint(tmp_path / "ck.h5")
    assert sim.step == n
    sim.run(T_END, max_steps=n)
    assert sim.step == ref.step == 2 * n and sim.time == ref.time
    a, b = internal(sim), internal(ref)
    assert all(np.array_equal(a[f], b[f]) for f in FIELDS)
    # a snapshot restores the same state as a checkpoint
    io.write_snapshot(ref, tmp_path / "snap.h5")
    other = make_sim()
    other.load_checkpoint(tmp_path / "snap.h5")
    assert all(np.array_equal(internal(other)[f], b[f]) for f in FIELDS)


def test_legs_ended_at_aligned_end_time_are_bitwise_one_run(tmp_path: Path) -> None:
    """A schedule's grid is made by repeated addition (10 x 0.001 s = 0.010000000000000002):
    a leg run to exactly 0.01 s ends a hair early and its continuation differs in the last
    bits; a leg run to ``aligned_end_time(0.01)`` ends on the grid and continues bitwise."""
    def with_schedule() -> Simulation:
        sim = make_sim()
        sim.add_callback(Every(dt=0.001), lambda s: None)
        return sim

    ref = with_schedule()
    assert ref.aligned_end_time(0.01) == 0.010000000000000002
    assert ref.aligned_end_time(0.0105) == 0.0105  # not near a grid point: unchanged
    assert make_sim().aligned_end_time(0.01) == 0.01  # no dt schedule: unchanged
    ref.run(ref.aligned_end_time(0.02))  # one run, ended on the grid as the legs are
    leg = with_schedule()
    leg.run(leg.aligned_end_time(0.01))
    leg.save_checkpoint(tmp_path / "leg.h5")
    cont = with_schedule()
    cont.load_checkpoint(tmp_path / "leg.h5")
    cont.run(cont.aligned_end_time(0.02))
    assert cont.step == ref.step and cont.time == ref.time
    a, b = internal(cont), internal(ref)
    assert all(np.array_equal(a[f], b[f]) for f in FIELDS)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "soon"])
def test_aligned_end_time_refuses_a_non_finite_time(bad: object) -> None:
    from wcmps import ParameterError

    with pytest.raises(ParameterError):
        make_sim().aligned_end_time(bad)  # type: ignore[arg-type]


@given(start=st.floats(0.0, 10.0), every=st.floats(1e-4, 1.0), periods=st.integers(0, 3000),
       frac=st.floats(0.01, 0.99))
@settings(max_examples=200, deadline=None)
def test_the_schedule_grid_walk_is_the_runs_repeated_addition(start: float, every: float, periods: int,
                                                              frac: float) -> None:
    """The one walk that ``aligned_end_time`` and a restart's schedule catch-up share lands
    on the grid a run makes by repeated addition; past its addition budget it multiplies
    and lands on the same point within rounding, never a period late (a quotient rounded
    up had skipped one)."""
    from wcmps.simulation import _schedule_grid_point

    target = start + (periods + frac) * every  # between two grid points: rounding cannot decide it
    t = start
    while t < target:
        t += every
    assert _schedule_grid_point(start, every, target, 10_000) == t
    far = _schedule_grid_point(start, every, target, 3)
    assert far >= target and far == pytest.approx(t, rel=1e-12, abs=1e-12)


def test_the_schedule_grid_walk_does_not_skip_a_point_past_its_budget() -> None:
    """Past its addition budget the walk multiplies; 2336 additions of 0.01 s reach
    23.360000000000852, 8.5e-13 s above 2336 * 0.01, more than a restart's tolerance. A
    target a tolerance below the added point must give that point, not the next one (the
    rounded-up quotient of before gave 23.37)."""
    from wcmps.simulation import _schedule_grid_point

    t = 0.0
    for _ in range(2336):
        t += 0.01
    target = t - 2e-14 * t
    assert _schedule_grid_point(0.0, 0.01, target, 2336) == t        # within the budget: bitwise
    assert _schedule_grid_point(0.0, 0.01, target, 3) == pytest.approx(t, rel=1e-12)
