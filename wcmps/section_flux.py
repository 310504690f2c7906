"""Discharge through a section from particle crossings.

A strip probe (:func:`wcmps.probes.section`: the sum of u over the particles near a
section) is biased when it is sampled in step with the particles: a flow that moves a
whole number of spacings between samples shows the strip the same particle pattern every
time (measured in an earlier version of the open-channel rung: -1 % on a 2 m/s channel
sampled every 0.01 s at l0 = 0.01 m, where the particles cross at exactly the inflow rate;
the open-channel rung reports the strip value beside the crossing count for every case,
where they differ by at most 1 % in its three steady cases). :class:`SectionFlux` counts instead the water
particles (FLUID and OUTFLOW) that cross the vertical section between consecutive samples,
by id, forward minus backward. Each particle carries l0^2 per metre of width (the inlet's
measure), so the discharge over a window is l0^2 times the slope of the running count.

Example::

    flux = SectionFlux(x=0.75)
    sim.add_callback(Every(dt=0.01), flux)
    sim.run(2.0)
    q = flux.discharge(t_start=1.0)        # m2/s over t in [1, 2] s

Place sections away from an inlet buffer: inflow particles turn into fluid at the inlet
section and are not counted as crossing it. The counter keeps no state in checkpoints: a
restarted run needs a new one (its count starts at 0).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from .errors import InputArrayError, ParameterError
from .open_boundary import _finite
from .scene import Kind

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import Simulation

__all__ = ["SectionFlux"]


def _real(name: str, v: object) -> float | None:
    """None, or a finite number (the open-boundary module's check)."""
    return None if v is None else _finite(name, v)


class SectionFlux:
    """Net number of water particles crossing the vertical section at ``x`` in +x (only
    those with ``y_min <= y <= y_max`` when given), sampled each time it is called with a
    :class:`~wcmps.Simulation` (use it as a callback).

    Args: ``x``, ``y_min``, ``y_max`` [m], finite numbers with y_max > y_min. Raises
    ParameterError for invalid arguments and for samples not in time order.

    Only particles present (as water, inside the y band) in two consecutive samples are
    counted, so the crossing of a particle that enters or leaves the y band, turns from
    inflow into fluid or is removed by an outlet between them is missed: keep the
    section further than one sample interval of travel (u * dt_sample) from an inlet
    section and from an outlet's removal line (a free outlet's x, the end of an
    imposed-level buffer, y_min). A y band that the flow crosses (the opening under a gate,
    with the jet rising into it) misses the particles that enter it between samples: under
    a gate whose lip is above the section, count the whole section instead (the sluice
    case of a user audit read 10 % low with ``y_max`` at the opening).
    """

    def __init__(self, x: float, *, y_min: float | None = None, y_max: float | None = None) -> None:
        self.x = _finite("SectionFlux x", x)
        self.y_min = _real("SectionFlux y_min", y_min)
        self.y_max = _real("SectionFlux y_max", y_max)
        if self.y_min is not None and self.y_max is not None and not self.y_max > self.y_min:
            raise ParameterError(f"SectionFlux needs y_max > y_min, got {self.y_min} and {self.y_max}")
        self._ids = np.empty(0, dtype=np.int64)
        self._side = np.empty(0, dtype=bool)
        self._net = 0
        self._t: list[float] = []
        self._n: list[int] = []
        self.spacing: float | None = None

    def __call__(self, sim: "Simulation") -> None:
        from .simulation import Simulation

        if not isinstance(sim, Simulation):
            raise ParameterError(f"SectionFlux samples a wcmps.Simulation, got {type(sim).__name__}")
        if not self._t:  # a section outside the domain box would read 0 forever (a typo, most likely)
            x0, _, x1, _ = sim.particles.bounds
            if not x0 <= self.x <= x1:
                raise ParameterError(f"SectionFlux x = {self.x:g} lies outside the simulation's domain box x in"
                                     f" [{x0:g}, {x1:g}]: no water can cross it")
        self.update(sim.time, sim.view("id"), sim.view("x"), sim.view("y"), sim.view("kind"), sim.params.spacing)

    def update(self, t: float, ids: np.ndarray, x: np.ndarray, y: np.ndarray, kind: np.ndarray,
               spacing: float) -> int:
        """Add a sample from raw particle arrays (1-D, one entry per particle: integer ids,
        each water particle's unique; x, y [m]; integer kind codes) at time t [s], with the
        spacing l0 [m]; returns the running net count. Raises InputArrayError for arrays
        of other shapes or types, ParameterError for a bad t or spacing or a sample out of
        time order."""
        t = _finite("SectionFlux t", t)
        spacing = _finite("SectionFlux spacing", spacing, positive=True)
        if self._t and not t >= self._t[-1]:
            raise ParameterError(f"SectionFlux samples must come in time order (got t = {t} after {self._t[-1]})")
        if self._t and self.spacing is not None and spacing != self.spacing:
            # discharge() weighs every crossing with one particle area, l0^2
            raise ParameterError(f"SectionFlux spacing changed from {self.spacing:g} to {spacing:g} m within one"
                                 " series: count each simulation with its own SectionFlux")
        ids_a, x_a, y_a, kind_a = (np.asarray(a) for a in (ids, x, y, kind))
        if any(a.ndim != 1 for a in (ids_a, x_a, y_a, kind_a)) or not len(ids_a) == len(x_a) == len(y_a) == len(kind_a):
            raise InputArrayError("SectionFlux.update needs 1-D ids, x, y and kind of one length, got shapes"
                                  f" {ids_a.shape}, {x_a.shape}, {y_a.shape}, {kind_a.shape}")
        for name, a, kinds, what in (("ids", ids_a, "iu", "integers"), ("kind", kind_a, "iu", "integers"),
                                     ("x", x_a, "iuf", "real numbers"), ("y", y_a, "iuf", "real numbers")):
            if a.dtype.kind not in kinds:  # bool ("b"), complex ("c") and text fall outside
                raise InputArrayError(f"SectionFlux.update: {name} must be an array of {what}, got dtype {a.dtype}")
        if not (np.all(np.isfinite(x_a)) and np.all(np.isfinite(y_a))):
            raise InputArrayError("SectionFlux.update: x and y must be finite (a NaN position would count as"
                                  " upstream of every section)")
        w = (kind_a == Kind.FLUID) | (kind_a == Kind.OUTFLOW)
        if self.y_min is not None:
            w &= y_a >= self.y_min
        if self.y_max is not None:
            w &= y_a <= self.y_max
        i = ids_a[w].astype(np.int64)
        order = np.argsort(i, kind="stable")
        i = i[order]
        if len(i) > 1 and np.any(i[1:] == i[:-1]):
            raise InputArrayError("SectionFlux.update: two water particles share an id")
        side = x_a[w][order] >= self.x
        _, ia, ib = np.intersect1d(self._ids, i, assume_unique=True, return_indices=True)
        self._net += int(np.count_nonzero(~self._side[ia] & side[ib])) - int(np.count_nonzero(self._side[ia] & ~side[ib]))
        self._ids, self._side = i, side
        self._t.append(float(t))
        self._n.append(self._net)
        self.spacing = spacing
        return self._net

    @property
    def times(self) -> np.ndarray:
        """Sample times [s]."""
        return np.array(self._t)

    @property
    def counts(self) -> np.ndarray:
        """Net particles crossed since the first sample, at each sample."""
        return np.array(self._n, dtype=np.int64)

    def dataframe(self) -> pd.DataFrame:
        """The samples: time [s], net count [-] and the cumulative volume per metre [m2]."""
        l2 = (self.spacing or math.nan) ** 2
        return pd.DataFrame({"time_s": self.times, "net_crossings": self.counts,
                             "volume_m2_per_m": self.counts * l2})

    def discharge(self, t_start: float | None = None, t_end: float | None = None) -> float:
        """Discharge per metre [m2/s] over the samples with t_start <= t <= t_end: l0^2
        times the slope of a straight line fitted to the running count (every sample
        counts, so the count's granularity of one particle per row averages out). NaN
        with fewer than three samples in the window."""
        t0 = _real("t_start", t_start)
        t1 = _real("t_end", t_end)
        t, n = self.times, self.counts.astype(float)
        m = np.ones(t.size, dtype=bool)
        if t0 is not None:
            m &= t >= t0
        if t1 is not None:
            m &= t <= t1
        if np.count_nonzero(m) < 3 or self.spacing is None or not np.ptp(t[m]) > 0:
            return math.nan
        return float(np.polyfit(t[m], n[m], 1)[0] * self.spacing**2)
