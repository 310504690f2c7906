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
