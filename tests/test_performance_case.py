"""The performance rung's bookkeeping that needs no timing: an impossible speedup is n/a."""

from __future__ import annotations

import math

from wcmps.benchmarks.performance import case as perf


def test_a_speedup_above_the_thread_count_is_not_a_measurement() -> None:
    assert perf.SUPERLINEAR_LIMIT == 1.1
    assert perf._speedup_cell({"speedup_2_threads": 1.86}) == "1.86"
    assert perf._speedup_cell({"speedup_2_threads": None}) == ""
    cell = perf._speedup_cell({"speedup_2_threads": math.nan, "speedup_2_threads_raw": 2.6})
    assert cell.startswith("n/a (raw 2.60")


class _FakeSim:
    """Stands in for a Simulation: the timing loop only reads these."""

    n_active, n_fluid = 10, 8

    class params:  # noqa: N801 - mimics the attribute
        spacing = 0.01

    def run(self, t_end: float, max_steps: int) -> None:
        pass


def test_the_variants_of_a_size_are_timed_in_turn(monkeypatch) -> None:
    """1- and 2-thread repeats alternate (a slow stretch of the machine falls on both), each
    variant keeps its best timing, and the spread of its repeats is recorded."""
    order: list[int] = []
    walls = iter([1.0, 2.0, 1.25, 1.0, 1.0, 1.0])  # wall per timing, in the order taken

    def fake_setup(*, fluid_particles: int, re_ratio: float, threads: int, **overrides):
        order.append(threads)
        return _FakeSim()

    monkeypatch.setattr(perf, "setup", fake_setup)
    monkeypatch.setattr(perf, "_time_steps", lambda sim, steps: (next(walls), {}))
    out = perf.measure_interleaved(100, 2.1, {"1": (1, {}), "2": (2, {})}, steps=5, repeats=3)
    assert order == [1, 2, 1, 2, 1, 2]
    one, two = out["1"][0], out["2"][0]
    assert one["repeats"] == two["repeats"] == 3
    assert one["wall_s"] == 1.0 and two["wall_s"] == 1.0           # best of each
    assert one["repeat_spread"] == 0.25 and two["repeat_spread"] == 1.0
    assert one["fluid_particle_steps_per_s"] == 8 * 5 / 1.0
