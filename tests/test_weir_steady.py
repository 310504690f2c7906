"""The weir rungs' steady-window statistics (benchmarks/weirs/steady.py): the window is the
last 40 % of a run, the drift the window's second half less its first half."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "weirs" / "steady.py"
_spec = importlib.util.spec_from_file_location("weir_steady", _PATH)
steady = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(steady)


def _mean(series: np.ndarray):
    return lambda sel: float(np.mean(series[sel])) if np.any(sel) else math.nan


def test_a_steady_series_has_no_drift_and_a_ramp_drifts_by_its_slope() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    win = steady.steady_window(t, 10.0)
    assert t[win].min() >= 6.0 and t[~win].max() < 6.0
    flat = np.full_like(t, 0.3)
    assert steady.window_drift(t, _mean(flat), win, 10.0) == 0.0
    ramp = 0.3 + 0.002 * t  # halves [6, 8) and [8, 10] s: centres about 2 s apart
    gap = np.mean(t[t >= 8.0]) - np.mean(t[win & (t < 8.0)])
    assert math.isclose(gap, 2.0, rel_tol=0.01)
    assert math.isclose(steady.window_drift(t, _mean(ramp), win, 10.0), 0.002 * gap, rel_tol=1e-9)


def test_drift_is_nan_when_half_the_window_has_no_samples() -> None:
    t = np.linspace(0.0, 10.0, 101)
    series = np.where(t < 8.0, np.nan, 1.0)
    ok = steady.steady_window(t, 10.0) & np.isfinite(series)
    assert math.isnan(steady.window_drift(t, _mean(series), ok, 10.0))
