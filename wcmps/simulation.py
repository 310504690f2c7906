"""Simulation: a scene and parameters on the compiled core, run to a time with
callbacks on schedules."""

from __future__ import annotations

import copy
import math
import os
import sys
import time as _time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
import pandas as pd

from . import _core, reference
from .errors import GeometryError, InputArrayError, ParameterError, SimulationDiverged, WcmpsError
from .params import PressureGradient, SolverParams, WallPressure, WcmpsWarning, integer, real_number
from .scene import Kind, ParticleSet, Scene

__all__ = ["Simulation", "Every", "State", "RunStats", "DENSITY_BOUND"]

#: Default number-density collapse bound of the divergence guard (n/n0 of a fluid particle).
DENSITY_BOUND = 1.5

#: Most neighbour-grid cells the domain box may hold (the core allocates them).
MAX_GRID_CELLS = 50_000_000


def _check_particle_set(ps: ParticleSet, params: SolverParams) -> ParticleSet:
    """Validate a ParticleSet given directly (a Scene builds valid ones)."""
    def arr(name: str, dtype: type) -> np.ndarray:
        raw = getattr(ps, name)
        try:
            a = np.asarray(raw)
        except (TypeError, ValueError):
            raise InputArrayError(f"ParticleSet.{name} must be a 1-D numeric array") from None
        if a.ndim != 1:
            raise InputArrayError(f"ParticleSet.{name} must be 1-D, got shape {a.shape}")
        if a.dtype.kind not in "biuf":
            raise InputArrayError(f"ParticleSet.{name} must be numeric, got dtype {a.dtype}")
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise InputArrayError(f"ParticleSet.{name} contains NaN or inf")
        if np.dtype(dtype).kind == "i" and a.dtype.kind == "f":
            if not np.all(a == np.round(a)):
                raise InputArrayError(f"ParticleSet.{name} must hold integers")
        return a.astype(dtype)

    x, y, u, v = (arr(k, np.float64) for k in ("x", "y", "u", "v"))
    kind, wall_of = arr("kind", np.int64), arr("wall_of", np.int64)
    n = len(x)
    if n == 0:
        raise InputArrayError("the ParticleSet is empty: build one from a Scene with fluid")
    for name, a in (("y", y), ("u", u), ("v", v), ("kind", kind), ("wall_of", wall_of)):
        if len(a) != n:
            raise InputArrayError(f"ParticleSet.{name} has {len(a)} entries but x has {n}: give equal lengths")
    ok = np.isin(kind, (Kind.FLUID, Kind.WALL, Kind.GHOST, Kind.INFLOW))
    if not np.all(ok):
        raise InputArrayError(f"ParticleSet.kind holds codes {sorted(set(kind[~ok].tolist()))[:5]}: use the"
                              " Kind codes FLUID, WALL, GHOST (INFLOW)")
    static = (kind == Kind.WALL) | (kind == Kind.GHOST)
    ns = int(static.sum())
    if not np.all(static[:ns]):
        raise InputArrayError("ParticleSet: wall and ghost particles must come first, then fluid")
    moving = static & ((u != 0.0) | (v != 0.0))
    if np.any(moving):
        raise InputArrayError(f"ParticleSet: {int(moving.sum())} wall or ghost particles have a nonzero velocity"
                              f" (the first at index {int(np.argmax(moving))}): walls are held still (moving"
                              " walls are not supported), so give them u = v = 0")
    if not np.any(kind == Kind.FLUID):
        raise InputArrayError("the ParticleSet has no fluid particle")
    g = np.nonzero(kind == Kind.GHOST)[0]
    if len(g):
        w = wall_of[g]
        if np.any(w < 0) or np.any(w >= ns) or np.any(kind[np.clip(w, 0, n - 1)] != Kind.WALL):
            raise InputArrayError("ParticleSet.wall_of of a ghost particle must index a WALL particle")
    try:
        b = tuple(float(q) for q in ps.bounds)
    except (TypeError, ValueError):
        raise InputArrayError(f"ParticleSet.bounds must be (xmin, ymin, xmax, ymax), got {ps.bounds!r}") from None
    if len(b) != 4 or not all(math.isfinite(q) for q in b) or not (b[2] > b[0] and b[3] > b[1]):
        raise InputArrayError(f"ParticleSet.bounds must be finite (xmin, ymin, xmax, ymax) with xmax > xmin and"
                              f" ymax > ymin, got {ps.bounds!r}")
    if np.any((x < b[0]) | (x > b[2]) | (y < b[1]) | (y > b[3])):
        raise InputArrayError("ParticleSet: particles lie outside its bounds: enlarge bounds")
    if isinstance(ps.spacing, (bool, str, bytes)) or not isinstance(ps.spacing, (int, float, np.integer, np.floating)):
        raise InputArrayError(f"ParticleSet.spacing must be a number of metres, got {ps.spacing!r}")
    if abs(float(ps.spacing) - params.spacing) > 1e-12 * params.spacing:
        raise ParameterError(f"ParticleSet spacing {ps.spacing!r} differs from params.spacing"
                             f" {params.spacing:g}: use one value")
    layers = integer(ps.layers)
    if layers is None or layers < 0:
        raise InputArrayError(f"ParticleSet.layers must be an integer >= 0 (wall + ghost layers), got {ps.layers!r}")
    refinement = integer(getattr(ps, "wall_refinement", 1))
    if refinement != params.wall_refinement:
        raise ParameterError(f"ParticleSet.wall_refinement {getattr(ps, 'wall_refinement', 1)!r} differs from"
                             f" params.wall_refinement {params.wall_refinement}: build the walls with"
                             " Scene.build(..., wall_refinement=params.wall_refinement)")
    notes = ps.notes if isinstance(ps.notes, (list, tuple)) else []
    return ParticleSet(x=x, y=y, u=u, v=v, kind=kind.astype(np.int8), wall_of=wall_of.astype(np.int32),
                       spacing=float(ps.spacing), bounds=b, layers=layers,
                       notes=[str(t) for t in notes], wall_refinement=params.wall_refinement)


def _check_grid(cfg: "_core.Config") -> None:
    """The core allocates a neighbour grid over the domain box: bound its size (the core's
    own count of its cells, ``_core.grid_cells``)."""
    cells = _core.grid_cells(cfg)
    if not (math.isfinite(cells) and cells <= MAX_GRID_CELLS):
        h = cfg.re_ratio * cfg.l0 + cfg.skin_ratio * cfg.l0  # the cell side, re + skin
        box = (cfg.xmin, cfg.ymin, cfg.xmax, cfg.ymax)
        raise GeometryError(
            f"the domain box {box} holds {cells:.3g} neighbour cells of {h:.3g} m (limit"
            f" {MAX_GRID_CELLS:.0e}): shrink the domain or increase the spacing")


#: the most OpenMP threads a run may ask for per processor this process may use
MAX_THREADS_PER_CPU = 8

#: a run() whose end time needs more steps than this at the current dt warns first (the
#: longest run of the ladder takes about 1e6)
LONG_RUN_STEPS = 100_000_000


def available_cpus() -> int:
    """The processors this process may run on (its affinity mask where the system has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def check_thread_count(threads: int) -> None:
    """Refuse an OpenMP team far beyond the processors: more than
    :data:`MAX_THREADS_PER_CPU` threads per available processor only slows a run, and a
    team the system cannot create (under a memory or process limit) ends the whole process
    inside the OpenMP runtime, which no error handler can catch. 0 (all processors) and
    any count up to that bound pass, so a result made with more threads than this machine
    has can still be reproduced here (oversubscribed, slower)."""
    cpus = available_cpus()
    limit = MAX_THREADS_PER_CPU * cpus
    if threads > limit:
        raise ParameterError(
            f"threads={threads} is more than {MAX_THREADS_PER_CPU} per processor this process may use"
            f" ({cpus}, so at most {limit}): a larger OpenMP team only slows the run, and one"
            f" the system cannot create aborts the process")


def _schedule_grid_point(t: float, every: float, target: float, additions: int) -> float:
    """The first point at or after ``target`` of a ``dt`` schedule's grid ``t + k every``,
    made by repeated addition as a run makes it (so a leg or a restart lands bitwise on the
    uninterrupted run's points). Beyond ``additions`` periods, one multiplication instead:
    the repeated additions drift from ``t + k every`` by up to about k ulp, so there a point
    within that drift (1e-9 of the target, at most half a period) below the target counts
    as reached, not skipped for the next one."""
    for _ in range(additions):
        if t >= target:
            return t
        t += every
    if t < target:
        slack = min(0.5 * every, 1e-9 * abs(target))
        t += math.floor((target - t) / every) * every
        while t < target - slack:
            t += every
    return t


CHUNK_PARTICLE_STEPS = 20_000_000
"""The most particle-steps :meth:`Simulation.run` hands the core in one call (a few seconds):
the core steps without the GIL, so Ctrl-C and progress are seen between calls. How a run is
split into calls does not change its steps."""

MEMORY_FRACTION = 0.8
"""A Simulation whose arrays would take more than this fraction of the machine's physical
memory is refused (an allocation that large is killed by the operating system, not raised)."""


def _physical_memory() -> float | None:
    """The machine's physical memory [bytes], None where the platform does not say."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE")) * float(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


#: Where a Linux control group (v2, then v1) states the memory limit of the processes in it.
_CGROUP_LIMIT_FILES = ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes")


def _memory_limit() -> tuple[float, str] | None:
    """The memory this process may use [bytes] and what sets it: the least of the physical
    memory, the control group's limit (a container's or a batch job's, which kills the
    process at it) and the address-space limit (``ulimit -v``, at which allocations fail);
    None where none is known."""
    limits: list[tuple[float, str]] = []
    phys = _physical_memory()
    if phys is not None:
        limits.append((phys, "this machine's physical memory"))
    for f in _CGROUP_LIMIT_FILES:
        try:
            text = Path(f).read_text().strip()
        except OSError:
            continue
        if text.isdigit() and 0 < int(text) < 2**60:  # "max" or a huge number: no limit
            limits.append((float(text), f"the memory limit of this process's control group ({f})"))
        break
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY and soft > 0:
            limits.append((float(soft), "the address-space limit (ulimit -v)"))
    except (ImportError, OSError, ValueError):
        pass
    return min(limits) if limits else None


def _check_memory(cfg: "_core.Config", capacity: int) -> None:
    need = _core.memory_bytes(cfg, capacity)
    limit = _memory_limit()
    if limit is not None and need > MEMORY_FRACTION * limit[0]:
        have, what = limit
        raise ParameterError(
            f"{capacity} particles (with the store) need about {need / 2**30:.3g} GiB, more than"
            f" {MEMORY_FRACTION:.0%} of {what}, {have / 2**30:.3g} GiB: use fewer particles or a smaller"
            " store (a larger re_ratio also costs memory: every particle keeps a row of its neighbours)")


_GRADIENT = {
    PressureGradient.STANDARD: _core.PressureGradient.standard,
    PressureGradient.MIN: _core.PressureGradient.min,
    PressureGradient.SYMMETRIC: _core.PressureGradient.symmetric,
}


@dataclass(frozen=True)
class Every:
    """A callback schedule: every ``steps`` steps, or every ``dt`` seconds of simulated
    time.

    Give exactly one: ``steps`` an integer >= 1, or ``dt`` a positive finite number [s];
    anything else raises :class:`ParameterError`. Both count from the step or time at
    which the callback was registered. :meth:`Simulation.run` shortens the step that
    would pass a ``dt`` time so that it lands on it: a ``dt`` below the solver's time
    step makes every step that short, and adding a ``dt`` schedule changes the
    trajectory (slightly) compared with a run without it. A ``steps`` schedule leaves
    the steps alone.
    """

    steps: int | None = None
    dt: float | None = None

    def __post_init__(self) -> None:
        if (self.steps is None) == (self.dt is None):
            raise ParameterError("Every needs exactly one of steps= or dt=")
        if self.steps is not None and (not isinstance(self.steps, (int, np.integer)) or isinstance(self.steps, bool)
                                       or self.steps < 1):
            raise ParameterError(f"Every(steps=...) must be a positive integer, got {self.steps!r}")
        if self.dt is not None:
            if isinstance(self.dt, (bool, str, bytes, complex)):
                raise ParameterError(f"Every(dt=...) must be a positive number of seconds, got {self.dt!r}")
            try:
                dt = float(self.dt)
            except (TypeError, ValueError):
                raise ParameterError(f"Every(dt=...) must be a positive number of seconds, got {self.dt!r}") from None
            if not math.isfinite(dt) or dt <= 0:
                raise ParameterError(f"Every(dt=...) must be a positive finite number of seconds, got {self.dt!r}")
            object.__setattr__(self, "dt", dt)
        if self.steps is not None:
            object.__setattr__(self, "steps", int(self.steps))


@dataclass
class State:
    """A copy of the particle state sorted by particle id (safe to keep).

    Attributes: ``time`` [s], ``step``, ``id`` (int32), ``x``, ``y`` [m], ``u``, ``v``
    [m/s], ``p`` [Pa], ``n`` (number density [-]), ``kind`` (int8 :class:`Kind` codes:
    fluid, wall, ghost and, with open boundaries, inflow and outflow) and ``surface``
    (int8, 1 = free-surface particle), all of the active particles (the open-boundary
    store is not included). ``n`` and ``surface`` are what the last step's pressure pass
    found (at that step's predicted positions): before the first step they read 0, not the
    lattice's n0.
    """

    time: float
    step: int
    id: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    p: np.ndarray
    n: np.ndarray
    kind: np.ndarray
    surface: np.ndarray

    def fluid(self) -> np.ndarray:
        """Boolean mask of fluid particles."""
        return self.kind == Kind.FLUID


class Callback(Protocol):
    def __call__(self, sim: "Simulation") -> None: ...


@dataclass
class _Scheduled:
    every: Every
    func: Callable[["Simulation"], None]
    next_time: float = 0.0
    next_step: int = 0


@dataclass
class RunStats:
    """Cost counters of all ``run()`` calls of a simulation (not checkpointed).

    Attributes:
        steps: steps taken, including steps that a divergence rolled back.
        wall_s: wall-clock time spent in the compiled core's stepping [s] (callbacks
            excluded).
        particle_steps: sum over the steps of the number of *active* particles (wall,
            ghost, inflow/outflow and fluid).
    """

    steps: int = 0
    wall_s: float = 0.0
    particle_steps: float = 0.0

    @property
    def particle_steps_per_s(self) -> float:
        """``particle_steps / wall_s`` (NaN before the first step). All active particles
        count: the fluid particle-steps per second of ``wcmps bench`` and the performance
        rung count fluid particles only."""
        return self.particle_steps / self.wall_s if self.wall_s > 0 else float("nan")


class Simulation:
    """A WC-MPS simulation of a scene.

    Args:
        scene: the :class:`Scene` (or an already built :class:`ParticleSet`).
        params: the :class:`SolverParams`.
        capacity: particle capacity (default: the scene's particle count; open boundaries
            need more).
        on_divergence: a folder; when the divergence guard stops a run, the last good
            state is written there (``last_good_step<N>.h5`` checkpoint, ``.vtu`` and the
            error message as ``.txt``) before :class:`SimulationDiverged` is raised.
        density_bound: number-density collapse bound of the guard (> 1): a fluid particle
            with n > density_bound * n0 stops the run (checked after each stepping chunk,
            at most 50 steps apart and at every callback time; the state before the chunk
            is restored; None switches it off). The core checks NaN/inf, the
            velocity bound (``params.velocity_bound``, default 0.5 c0), the domain box and
            neighbour-list overflow at every step.

    After a divergence the simulation holds the last good state (``sim.step`` is the
    error's ``good_step``) and ``sim.divergence`` the error.

    Particle arrays are available as zero-copy numpy views in the core's internal order
    (``sim.view("x")``); a view stays valid until the next call that steps or restores
    the simulation (particles are reordered by cell while stepping). ``sim.state()``
    returns safe copies sorted by particle id.

    Raises:
        ParameterError: ``params`` not a SolverParams, scene spacing != params.spacing,
            ``scene`` neither a Scene nor a ParticleSet, ``density_bound`` not a number
            > 1 (or None), ``capacity`` not an integer or below the particle count.
        GeometryError: the scene cannot be built (see :meth:`Scene.build`) or its domain
            box needs more than 5e7 neighbour-grid cells.
        InputArrayError: a ParticleSet given directly is malformed (see
            :class:`ParticleSet`).
    """

    def __init__(self, scene: Scene | ParticleSet, params: SolverParams, *, capacity: int | None = None,
                 on_divergence: str | os.PathLike[str] | None = None,
                 density_bound: float | None = DENSITY_BOUND) -> None:
        if not isinstance(params, SolverParams):
            raise ParameterError(f"params must be a SolverParams, got {type(params).__name__}")
        if isinstance(scene, Scene):
            if abs(scene.spacing - params.spacing) > 1e-12 * params.spacing:
                raise ParameterError(
                    f"scene spacing {scene.spacing:g} differs from params.spacing {params.spacing:g}: use one value")
            particles = scene.build(params.re_ratio, wall_refinement=params.wall_refinement)
            # a copy: the scene that was built, whatever the caller does to theirs later (its
            # fingerprint goes into every checkpoint)
            self._scene: Scene | None = copy.deepcopy(scene)
        elif isinstance(scene, ParticleSet):
            particles = _check_particle_set(scene, params)
            self._scene = None
        else:
            raise ParameterError(f"scene must be a Scene or a ParticleSet, got {type(scene).__name__}")
        if density_bound is not None:
            db = real_number("density_bound", density_bound)
            if not (math.isfinite(db) and db > 1.0):
                raise ParameterError(f"density_bound must be > 1 (n/n0 of a collapse; 1.5 default) or None,"
                                     f" got {density_bound!r}")
            density_bound = db
        self.density_bound = density_bound
        if on_divergence is not None and not isinstance(on_divergence, (str, os.PathLike)):
            raise ParameterError(f"on_divergence must be a folder path or None, got {on_divergence!r}")
        self.on_divergence = None if on_divergence is None else Path(on_divergence)
        self.divergence: SimulationDiverged | None = None
        self._params = params
        self._particles = particles
        cfg = _core.Config()
        c0 = params.sound_speed
        cfg.l0 = params.spacing
        cfg.re_ratio = params.re_ratio
        cfg.rho = params.density
        cfg.c0 = c0
        cfg.gamma = params.gamma
        cfg.beta = params.beta
        cfg.courant = params.courant
        cfg.viscosity = params.viscosity
        cfg.smagorinsky_cs = params.smagorinsky_cs
        cfg.artificial_viscosity = params.artificial_viscosity
        cfg.bulk_viscosity = params.bulk_viscosity
        cfg.shifting = params.shifting
        m = params.wall_refinement
        # the contact keeps its standoff from the wall surface, (wall_contact - 1/2) l0: the
        # nearest wall particles lie l0 / (2 m) behind the surface (for m = 1 the arithmetic
        # gives wall_contact back exactly: wall_contact is in [0.5, 1), where - 0.5 + 0.5 is exact)
        cfg.wall_contact = params.wall_contact - 0.5 + 0.5 / m if params.wall_contact > 0.0 else 0.0
        cfg.wall_roughness = params.wall_roughness
        cfg.static_weight = 1.0 / (m * m)  # a wall particle stands for (l0 / m)^2
        cfg.gx, cfg.gy = params.gravity
        cfg.gravity_ramp = params.gravity_ramp
        cfg.fixed_dt = params.fixed_dt
        cfg.clip_negative_pressure = params.clip_negative_pressure
        cfg.free_slip = params.free_slip
        cfg.wall_pressure_extrapolated = params.wall_pressure in (WallPressure.EXTRAPOLATED, WallPressure.DYNAMIC)
        cfg.wall_pressure_dynamic = params.wall_pressure == WallPressure.DYNAMIC
        cfg.wall_pressure_floor = params.wall_pressure_floor
        cfg.gradient = _GRADIENT[params.pressure_gradient]
        cfg.velocity_bound = params.velocity_bound if params.velocity_bound is not None else 0.5 * c0
        xmin, ymin, xmax, ymax = particles.bounds
        cfg.xmin, cfg.ymin, cfg.xmax, cfg.ymax = xmin, ymin, xmax, ymax
        if capacity is None:
            cap = len(particles)
        elif isinstance(capacity, (int, np.integer)) and not isinstance(capacity, bool):
            cap = int(capacity)
        else:
            raise ParameterError(f"capacity must be an integer (particles), got {capacity!r}")
        if cap > 2**31 - 1:
            raise ParameterError(f"capacity {cap} exceeds the core's int32 particle ids: use fewer particles")
        if cap < len(particles):
            raise ParameterError(f"capacity {cap} is below the particle count {len(particles)}")
        _check_grid(cfg)
        _check_memory(cfg, cap)
        check_thread_count(params.threads)
        self._config = cfg
        try:
            self._core = _core.Solver(cfg, particles.x, particles.y, particles.u, particles.v, particles.kind,
                                      particles.wall_of, cap, params.threads)
        except MemoryError:
            raise ParameterError(
                f"the core could not allocate its arrays for {cap} particles (about"
                f" {_core.memory_bytes(cfg, cap) / 2**30:.3g} GiB): use fewer particles or a smaller store, or"
                " raise the process's memory limit") from None
        self._scheduled: list[_Scheduled] = []
        self._running = False  # inside run(): a callback that calls run() again is refused
        # checks of what a run to t_end needs, made before it steps (open_simulation adds one)
        self._pre_run_checks: list[Callable[[float], None]] = []
        self.stats = RunStats()
        self.energy_log: list[dict[str, float]] = []

    # ------------------------------------------------------------------ properties
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self._core.time)

    @property
    def step(self) -> int:
        """Steps taken since t = 0."""
        return int(self._core.step)

    @property
    def dt(self) -> float:
        """The time step the next step will use [s] (before it is shortened to land on a
        callback or end time)."""
        return float(self._core.dt)

    @property
    def wall_contacts(self) -> int:
        """How many wall contacts of free-surface particles were applied so far (see
        :attr:`SolverParams.wall_contact`); 0 in a run where the pressure kept every
        particle off the walls."""
        return int(self._core.wall_contacts)

    @property
    def n0(self) -> float:
        """Reference number density of the full lattice [-]."""
        return float(self._core.n0)

    @property
    def n_active(self) -> int:
        """Active particles: wall, ghost, inflow/outflow and fluid."""
        return int(self._core.n_active)

    @property
    def n_fluid(self) -> int:
        """Particles of kind FLUID only."""
        return int(np.count_nonzero(self.view("kind") == Kind.FLUID))

    @property
    def threads(self) -> int:
        """OpenMP threads of the core (``params.threads``, 0 resolved to the number of
        processors)."""
        return int(self._core.threads)

    def set_threads(self, threads: int) -> None:
        """Run on ``threads`` OpenMP threads from now on (0: one per processor); ``params``
        records the new count. Results are bitwise reproducible for a fixed thread count,
        so a run continued on another count differs in its last bits. Raises
        ParameterError for a count :class:`SolverParams` refuses or during :meth:`run`."""
        if self._running:
            raise ParameterError("set_threads() during run(): change the thread count between runs")
        params = self._params.replace(threads=threads)  # validates
        check_thread_count(params.threads)
        self._core.threads = params.threads
        self._params = params

    @property
    def params(self) -> SolverParams:
        """The parameters the simulation was built with (fixed: the compiled core was
        configured from them; build a new Simulation for others, :meth:`set_threads` for
        the thread count)."""
        return self._params

    @params.setter
    def params(self, value: object) -> None:
        raise ParameterError("Simulation.params is fixed at construction (the compiled core was configured from"
                             " it, and a new value would not reach it): build a new Simulation with"
                             " params.replace(...), or use set_threads() for the thread count")

    @property
    def particles(self) -> ParticleSet:
        """The particle set the simulation was built from (its initial state)."""
        return self._particles

    @property
    def scene(self) -> Scene | None:
        """A copy of the :class:`Scene` the simulation was built from, taken at construction
        (None when it was built from a ParticleSet). Changing the caller's scene afterwards
        does not change it."""
        return self._scene

    @property
    def core(self) -> "_core.Solver":
        """The compiled solver (advanced use, unchecked). Its ``view`` arrays are the
        solver's own memory: ``kind`` and ``id`` are read-only (the core indexes by them),
        and writing into the others bypasses every check (the core takes positions and
        velocities as they are); read the state with :meth:`view` or :meth:`state` instead.
        It is not thread-safe: while one thread advances it, another's ``view`` is refused."""
        return self._core

    def view(self, name: str) -> np.ndarray:
        """Read-only zero-copy view of an active particle array, in the core's internal
        order and of length ``n_active`` at the time of the call.

        Fields: x, y [m], u, v [m/s], p [Pa], n [-], kind (int8 :class:`Kind` codes),
        surface (int8 0/1), id (int32), xb, yb (positions at the last neighbour-list
        build [m]), nut (eddy viscosity [m2/s], only with ``smagorinsky_cs > 0``). The
        view goes stale at anything that steps or restores the simulation (run,
        load_checkpoint, a divergence). Raises KeyError for an unknown field or for
        ``nut`` when it is not allocated.
        """
        if not isinstance(name, str):
            raise KeyError(f"a particle field is named by a string (x, y, u, v, p, n, kind, surface, id, xb, yb,"
                           f" nut), got {name!r}")
        try:
            v = self._core.view(name)
        except KeyError:
            raise KeyError(f"unknown particle field {name!r}: the fields are x, y, u, v, p, n, kind, surface, id,"
                           " xb, yb and nut (with smagorinsky_cs > 0)") from None
        if v is None:
            raise KeyError(f"field {name!r} is not allocated in this simulation")
        v.flags.writeable = False
        return v

    def state(self) -> State:
        """A copy of the current state sorted by particle id."""
        order = np.argsort(self.view("id"), kind="stable")
        g = lambda k: np.array(self.view(k)[order])  # noqa: E731
        return State(time=self.time, step=self.step, id=g("id"), x=g("x"), y=g("y"), u=g("u"), v=g("v"),
                     p=g("p"), n=g("n"), kind=g("kind"), surface=g("surface"))

    # ------------------------------------------------------------------ schedules
    def add_callback(self, every: Every, func: Callable[["Simulation"], None]) -> None:
        """Call ``func(sim)`` on the schedule ``every`` (an :class:`Every`): the first
        time at the start of the next :meth:`run` (at the current time), then at each
        scheduled step or time. Raises ParameterError when ``every`` is not an
        :class:`Every` or ``func`` is not callable. A ``dt`` period too short for the
        simulated time to resolve (at most a billionth of the step, or below about 2e-14 t)
        raises ParameterError when the run reaches it, with the state kept."""
        if not isinstance(every, Every):
            raise ParameterError(f"the schedule must be an Every (Every(steps=...) or Every(dt=...)), got {every!r}")
        if not callable(func):
            raise ParameterError("callback must be callable")
        self._scheduled.append(_Scheduled(every, func, next_time=self.time, next_step=self.step))

    def log_energy(self, every: Every) -> None:
        """Record kinetic and potential energy of the fluid on a schedule (``energy()``)."""
        self.add_callback(every, lambda s: s.energy_log.append(s.energies()))

    def energies(self) -> dict[str, float]:
        """Energies of the FLUID particles per metre of width: a dict with ``"time"`` [s],
        ``"kinetic"`` [J/m], ``"potential"`` [J/m] (-m sum g.r, relative to the origin, with
        the full gravity vector even during gravity_ramp; particle mass rho l0^2) and
        ``"compression"`` [J/m], the energy the Tait equation of state stores in the
        compressed fluid at the particles' current pressures
        (:func:`wcmps.reference.tait_internal_energy` times l0^2 each; 0 for a particle
        at p = 0, such as a free-surface one). A weakly compressible fluid's mechanical
        energy is the sum of the three."""
        k = self.view("kind") == Kind.FLUID
        prm = self.params
        m = prm.density * prm.spacing ** 2
        u, v = self.view("u")[k], self.view("v")[k]
        gx, gy = prm.gravity
        ke = 0.5 * m * float(np.sum(u * u + v * v))
        pe = -m * float(np.sum(gx * self.view("x")[k] + gy * self.view("y")[k]))
        ce = prm.spacing ** 2 * float(np.sum(reference.tait_internal_energy(
            self.view("p")[k], prm.density, prm.sound_speed, prm.gamma)))
        return {"time": self.time, "kinetic": ke, "potential": pe, "compression": ce}

    def energy(self) -> pd.DataFrame:
        """The energies recorded by :meth:`log_energy` as a DataFrame with columns
        ``time_s`` [s], ``kinetic_J_per_m``, ``potential_J_per_m`` and
        ``compression_J_per_m`` [J per metre of width] (no rows without log_energy)."""
        df = pd.DataFrame(self.energy_log, columns=["time", "kinetic", "potential", "compression"])
        return df.rename(columns={"time": "time_s", "kinetic": "kinetic_J_per_m", "potential": "potential_J_per_m",
                                  "compression": "compression_J_per_m"})

    # ------------------------------------------------------------------ running
    def run(self, t_end: float, *, max_steps: int | None = None, progress: bool | None = None) -> RunStats:
        """Advance to simulated time ``t_end`` [s] (an absolute time, not a duration),
        firing the callbacks on their schedules; steps are shortened to land on every
        ``Every(dt=...)`` time and on ``t_end``.

        Args:
            t_end: end time [s]; at or below ``sim.time`` nothing is stepped (callbacks
                that are due still fire once).
            max_steps: at most this many steps in this call (None: no limit); stopping
                on it is not an error (``sim.time`` is then below ``t_end``).
            progress: show a tqdm progress bar (default: when stderr is a terminal).

        Returns:
            ``sim.stats``, the :class:`RunStats` accumulated over all ``run()`` calls.

        Raises:
            ParameterError: ``t_end`` not a finite number >= 0, ``max_steps`` not an integer
                >= 0, ``progress`` not a bool or None; a schedule the simulated time cannot step to (an ``Every(dt=...)``
                period of at most a billionth of the step or below about 2e-14 t), raised
                when reached, never an endless loop;
                a pre-run check that fails (an open-boundary store too small for the
                inflow up to ``t_end``); a step too short to move the simulated time (its
                float resolution: a state set at a huge time).
            SimulationDiverged: the divergence guard tripped; the simulation then holds
                the last good state (``sim.step == exc.good_step``) and
                ``sim.divergence`` the error.
            Exception: whatever a callback raises propagates (the state is the one the
                callback saw).
            WcmpsError: ``run()`` called from one of this simulation's callbacks (while it
                runs).

        Warns:
            WcmpsWarning: without ``max_steps``, when ``t_end`` needs more than
            :data:`LONG_RUN_STEPS` steps at the current dt, or at the period of an
            ``Every(dt=...)`` schedule shorter than it (a viscosity or sound speed far
            beyond the flow's, or a tiny sampling period, would otherwise make an
            effectively endless run without a word).
        """
        t_end = real_number("t_end", t_end)
        if not math.isfinite(t_end):
            raise ParameterError(f"t_end must be finite, got {t_end!r}")
        if t_end < 0.0:  # simulated time starts at 0 and only grows: never a time to run to
            raise ParameterError(f"t_end must be >= 0 (an absolute simulated time, not a duration), got {t_end!r}")
        if max_steps is not None:
            if not isinstance(max_steps, (int, np.integer)) or isinstance(max_steps, bool) or max_steps < 0:
                raise ParameterError(f"max_steps must be an integer >= 0 or None, got {max_steps!r}")
            max_steps = int(max_steps)
        if self._running:
            raise WcmpsError("sim.run() called while this simulation is running (from one of its callbacks?): a"
                             " callback may read, probe and write the simulation but not advance it; call run()"
                             " again after it returns")
        for check in self._pre_run_checks:
            check(t_end)
        if progress is not None and not isinstance(progress, (bool, np.bool_)):
            raise ParameterError(f"progress must be True, False or None (a bar on a terminal), got {progress!r}")
        if max_steps is None and t_end > self.time and self.dt > 0.0:
            # an Every(dt=...) schedule shorter than the solver's step makes every step that short
            # (one the simulated time cannot resolve is an error when reached, not a long run)
            floor = max(1e-9 * self.dt, 2e-14 * max(abs(self.time), abs(t_end)))
            periods = [s.every.dt for s in self._scheduled if s.every.dt is not None and s.every.dt > floor]
            shortest = min(periods, default=math.inf)
            need = (t_end - self.time) / min(self.dt, shortest)
            if need > LONG_RUN_STEPS:
                if shortest < self.dt:
                    why = (f"a callback schedule Every(dt={shortest:.3g}) shorter than the solver's dt = {self.dt:.3g} s"
                           " shortens every step to it: use a longer period, or Every(steps=...)")
                else:
                    prm = self.params
                    nu = prm.viscosity + prm.artificial_viscosity * prm.sound_speed * prm.spacing
                    visc = f"{0.125 * prm.spacing ** 2 / nu:.3g} s" if nu > 0.0 else "none"
                    why = (f"at the current dt = {self.dt:.3g} s (viscous limit 0.125 l0^2 / nu: {visc}; sound speed"
                           f" {prm.sound_speed:g} m/s): check the viscosity and the sound speed")
                warnings.warn(f"reaching t_end = {t_end:g} s from t = {self.time:g} s needs about {need:.2g} steps"
                              f" {why}, or pass max_steps", WcmpsWarning, stacklevel=2)
        if progress is None:
            progress = sys.stderr.isatty()
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=max(t_end - self.time, 0.0), unit="s", desc="wcmps", leave=False,
                       bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]")
        budget = max_steps if max_steps is not None else 2**62
        self._running = True
        try:
            self._fire()
            while self.time < t_end * (1 - 1e-14) and budget > 0:
                target = t_end
                step_target = budget
                for s in self._scheduled:
                    if s.every.dt is not None:
                        target = min(target, s.next_time)
                    else:
                        step_target = min(step_target, s.next_step - self.step)
                step_target = max(1, step_target)
                if self.density_bound is not None:
                    # chunks of the guard interval: the number-density check runs between
                    # them (stepping in chunks gives bitwise the same steps)
                    gi = self._guard_interval
                    step_target = min(step_target, gi - self.step % gi)  # ends on the core's backup steps
                t_before = self.time
                n_before = self.n_active
                w0 = _time.perf_counter()
                # at most about 2e7 particle-steps (seconds) per call: the core runs without the
                # GIL, and Ctrl-C and the progress bar are seen between calls (bitwise the same)
                chunk = max(1, CHUNK_PARTICLE_STEPS // max(self.n_active, 1))
                res = self._core.advance(target, int(min(step_target, chunk)))
                wall = _time.perf_counter() - w0
                self.stats.steps += res.steps
                self.stats.wall_s += wall
                self.stats.particle_steps += res.steps * 0.5 * (n_before + self.n_active)
                budget -= res.steps
                if res.status == _core.Status.time_stalled:
                    # dt below the float resolution of t (a state set at a huge time): running
                    # on would never end
                    raise ParameterError(
                        f"a step of dt = {self.dt:.3g} s no longer moves the simulated time t = {self.time:.9g} s"
                        " (below its float resolution): start the time nearer 0")
                if res.status not in (_core.Status.ok, _core.Status.max_steps):
                    self._diverged(SimulationDiverged(
                        res.message, step=int(res.bad_step), time=float(res.bad_time), particle_ids=list(res.ids),
                        good_step=self.step, good_time=self.time, status=res.status.name))
                if self.density_bound is not None:
                    self._check_density()
                if bar is not None:
                    bar.update(self.time - t_before)
                fired = self._fire()
                if res.steps == 0 and self.time == t_before and not fired:
                    # the core took the target as reached and no schedule moved on: a
                    # further pass would do the same (never a silent endless loop)
                    raise ParameterError(
                        f"no progress at t = {self.time:.9g} s towards t_end = {t_end:.9g} s: the next"
                        f" stop at {target:.9g} s lies within the time's resolution (a schedule"
                        " period too short for this time?)")
        finally:
            self._running = False
            if bar is not None:
                bar.close()
        return self.stats

    def aligned_end_time(self, t_end: float) -> float:
        """The time a run meant to end at ``t_end`` should end at so that it can be continued
        bitwise as one run: the first point of an ``Every(dt=...)`` schedule's grid within
        a billionth of a step of ``t_end``, where there is one, else ``t_end``.

        A schedule's grid is made by repeated addition, so 10 periods of 0.001 s end at
        0.010000000000000002, not 0.01. A longer run stops on that grid point; a leg run to
        exactly 0.01 stops 2e-18 s earlier, its last step a hair shorter, and a restart from
        its checkpoint then differs from the uninterrupted run in the last bits. Run each
        leg to ``sim.aligned_end_time(t)`` (``wcmps run`` does) to keep legs bitwise one run.
        Reads every schedule attached, callbacks' and outputs' alike."""
        t_end = real_number("t_end", t_end)
        if not math.isfinite(t_end):
            raise ParameterError(f"t_end must be finite, got {t_end!r}")
        eps = self._schedule_tolerance(t_end)
        ends = []
        for s in self._scheduled:
            if s.every.dt is None:
                continue
            # the same additions as the run's (1 ms callbacks over hours: fine)
            t = _schedule_grid_point(float(s.next_time), float(s.every.dt), t_end - eps, 10_000_000)
            if abs(t - t_end) <= eps:
                ends.append(t)
        return min(ends) if ends else t_end

    # ------------------------------------------------------------------ divergence guard
    @property
    def _guard_interval(self) -> int:
        return max(1, int(self._config.guard_interval))

    def _check_density(self) -> None:
        """Number-density collapse: a fluid particle with n > density_bound * n0
        (particles piled on one another; the weakly compressible scheme keeps n within a
        few per cent of n0). Restores the core's last good state: its backup, taken at the
        start of each guard interval (the chunks end on them), with the open boundaries'
        state and counters, as the core's own guard restores it (no copy per chunk)."""
        kind = self.view("kind")
        n = self.view("n")
        fl = kind == Kind.FLUID
        if not np.any(fl):
            return
        nf = n[fl]
        lim = self.density_bound * self.n0  # type: ignore[operator]
        worst = float(np.max(nf)) if len(nf) else 0.0
        if worst <= lim and np.all(np.isfinite(nf)):
            return
        ids = self.view("id")[fl][~(nf <= lim)]
        step, t = self.step, self.time
        if not self._core.restore_backup():  # advance saves one before any step: never expected
            raise WcmpsError("internal error: the density guard found no backup to restore")
        self._diverged(SimulationDiverged(
            f"number-density collapse: n/n0 = {worst / self.n0:.3g} above the bound {self.density_bound:g}"
            " (particles piled up)", step=step, time=t, particle_ids=[int(i) for i in ids[:16]],
            good_step=self.step, good_time=self.time, status="density_collapse"))

    def _diverged(self, exc: SimulationDiverged) -> None:
        """Record the divergence, write the last good state if asked, and raise."""
        self.divergence = exc
        if self.on_divergence is not None:
            from . import io

            d = self.on_divergence
            stem = f"last_good_step{self.step:08d}"
            try:
                d.mkdir(parents=True, exist_ok=True)
                ck = io.save_checkpoint(self, d / f"{stem}.h5")
                vtu = io.write_vtu(self, d / f"{stem}.vtu")
                exc.add_saved([str(ck), str(vtu)])
                (d / f"{stem}.txt").write_text(str(exc) + "\n", encoding="utf-8")
            except OSError as err:  # the divergence error stays the one raised
                exc.add_note(f"the last good state could not be written to {d}: {err}")
        raise exc

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self, path: str | os.PathLike[str], **kwargs: object) -> Path:
        """Write a restart file atomically (see :func:`wcmps.io.save_checkpoint`)."""
        from . import io

        return io.save_checkpoint(self, path, **kwargs)  # type: ignore[arg-type]

    def load_checkpoint(self, path: str | os.PathLike[str], **kwargs: object) -> dict:
        """Restore a restart file written for the same scene and parameters (see
        :func:`wcmps.io.load_checkpoint`); raises :class:`CheckpointError` otherwise."""
        from . import io

        return io.load_checkpoint(self, path, **kwargs)  # type: ignore[arg-type]

    def _fire(self) -> int:
        """Call the callbacks that are due; returns how many were called."""
        fired = 0
        for s in self._scheduled:
            if s.every.dt is not None:
                eps = self._schedule_tolerance(s.next_time)
                if self.time >= s.next_time - eps:
                    s.func(self)
                    fired += 1
                    s.next_time = self._next_time(s, eps)
            else:
                if self.step >= s.next_step:
                    s.func(self)
                    fired += 1
                    s.next_step = self.step + int(s.every.steps)  # type: ignore[arg-type]
        return fired

    def _schedule_tolerance(self, t: float) -> float:
        """How close to a schedule time ``t`` counts as on it [s]: a billionth of the step,
        and no less than the core's own relative 1e-14 (the time it takes as reached)."""
        return max(1e-9 * max(self.dt, 1e-300), 2e-14 * abs(t))

    def _catch_up_schedules(self) -> None:
        """Move the schedules on to the current time after a restore (``load_checkpoint``),
        as if the run had gone on uninterrupted: a ``dt`` schedule keeps its grid (origin
        + k dt, by the repeated additions of :meth:`_fire`, so a restarted run shortens
        its steps bitwise as the uninterrupted one; beyond a million periods behind, one
        multiplication instead, equal to rounding), so a callback does not fire at an
        off-grid restored time."""
        t, step = self.time, self.step
        for s in self._scheduled:
            if s.every.dt is not None:
                eps = self._schedule_tolerance(t)
                s.next_time = _schedule_grid_point(s.next_time, float(s.every.dt), t - eps, 1_000_000)
            elif s.next_step < step:
                k = -(-(step - s.next_step) // int(s.every.steps))  # type: ignore[arg-type]
                s.next_step += k * int(s.every.steps)  # type: ignore[arg-type]

    def _next_time(self, s: _Scheduled, eps: float) -> float:
        """The first time of the schedule ``s`` after the current time (the usual case, one
        period on, is plain addition). Raises ParameterError for a period the simulated
        time cannot resolve (stepping to it would make no progress)."""
        every, now = float(s.every.dt), self.time  # type: ignore[arg-type]
        if every <= max(eps, 2e-14 * abs(now)):
            raise ParameterError(
                f"Every(dt={every:g}) is below what the simulated time resolves at t = {now:.6g} s"
                f" (about {max(eps, 2e-14 * abs(now)):.2g} s): use a longer period or Every(steps=...)")
        t = s.next_time
        for _ in range(2):
            if t > now + eps:
                return t
            t += every
        if t <= now + eps:  # many periods behind (a checkpoint loaded at a later time): jump
            t += (math.floor((now + eps - t) / every) + 1) * every
        while t <= now + eps:  # rounding of the jump: at most a period or two
            t += every
        return t
