"""wcmps: a fast, validated 2D weakly compressible MPS solver for free-surface hydraulics."""

from __future__ import annotations

import os as _os

# Idle OpenMP threads spin only briefly (libgomp: 10 000 iterations) before they sleep.
# Long spinning (the libgomp default) slowed 2-thread runs 10-50x on an oversubscribed
# machine; never spinning (OMP_WAIT_POLICY=PASSIVE) made small 2-thread runs 3.4x slower
# than 1 thread on an idle one (hydrostatic tank, 1000 particles: 7.35 s vs 2.17 s; with
# this setting 1.62 s). Set GOMP_SPINCOUNT or OMP_WAIT_POLICY before importing wcmps to
# change it.
_os.environ.setdefault("GOMP_SPINCOUNT", "10000")

try:
    from . import _core  # noqa: F401
except ImportError as exc:  # pragma: no cover - source tree without the compiled core
    raise ImportError(
        "wcmps._core (the compiled core) is missing: install the package with `pip install .`"
        " and do not import wcmps from the source tree (run pytest, not python -m pytest)"
    ) from exc

from .errors import (CheckpointError, GeometryError, InputArrayError, ParameterError, SimulationDiverged,
                     WcmpsError)
from .geometry import Polygon, Polyline, Rectangle
from .params import PressureGradient, SolverParams, WallPressure, WcmpsWarning, roughness_from_manning
from .scene import Kind, ParticleSet, Scene
from .simulation import Every, RunStats, Simulation, State

__version__ = "0.1.0"

__all__ = [
    "CheckpointError", "Every", "GeometryError", "InputArrayError", "Kind", "ParameterError", "ParticleSet",
    "Polygon", "Polyline", "PressureGradient", "Rectangle", "RunStats", "Scene", "SimulationDiverged",
    "Simulation", "SolverParams", "State", "WallPressure", "WcmpsError", "WcmpsWarning", "__version__",
    "roughness_from_manning",
]
