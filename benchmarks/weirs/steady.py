"""Steady-window statistics shared by the weir rungs (broad-crested and ogee).

A run is averaged over its last 40 % (``t >= 0.6 t_end``); its drift is a statistic over
the second half of that window less the same statistic over the first half, so a head
still rising or falling at the end of a run shows in the table instead of hiding in the mean.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

WINDOW_START = 0.6
"""Start of the averaging window, as a fraction of the run's end time."""

_WINDOW_MID = 0.5 * (WINDOW_START + 1.0)


def steady_window(t: np.ndarray, t_end: float) -> np.ndarray:
    """Mask of the samples in the averaging window ``t >= WINDOW_START * t_end``."""
    return np.asarray(t) >= WINDOW_START * t_end


def window_drift(t: np.ndarray, stat: Callable[[np.ndarray], float], sel: np.ndarray, t_end: float) -> float:
    """``stat`` over the window's second half less over its first half, within ``sel``.

    Args:
        t: sample times, one per row of the series ``stat`` reads.
        stat: a statistic of a boolean row mask (NaN for an empty mask).
        sel: rows to use (the window and finite samples).
    """
    late = np.asarray(t) >= _WINDOW_MID * t_end
    return stat(sel & late) - stat(sel & ~late)
