"""Open boundaries: inlets and outlets by particle recycling.

An :class:`Inlet` is a vertical section at ``x`` with a bed elevation, a depth and a
velocity profile (or a discharge per metre, from which a uniform velocity follows: the
depth rounded to whole lattice rows, so the discharge delivered is the one asked at any
spacing).
Upstream of the section, a buffer of INFLOW particles a little longer than the kernel
radius moves with the prescribed velocity; particles become fluid when they cross the
section, and a new particle enters each lattice row each time the row has moved one
spacing, so the discharge that enters is the prescribed one (``sum_k u_k l0``). Over refined
walls (``SolverParams.wall_refinement`` > 1) the rows are lifted a few hundredths of a
spacing, to the heights where every row has the lattice's number density n0
(:func:`wcmps.lattice.settled_row_offsets`): the buffer's particles are held on their rows
and cannot settle there as the fluid does.

An :class:`Outlet` removes fluid particles downstream of ``x`` (free outflow) or below
``y_min`` (a jet falling out of the domain); they go back to the store. With a ``level``
(an imposed downstream water level, for subcritical flow), fluid crossing ``x`` enters an
outflow buffer instead: there it keeps the horizontal velocity it had, carries the hydrostatic
pressure ``rho g (level - y)`` (0 above the level), so the fluid upstream sees the
imposed depth, and it returns to the store at the buffer's end. Fluid that is past ``x``
without moving downstream (put there at rest by particle shifting or a wall contact)
stays fluid until it does: a buffer particle that cannot move on would stay forever.
The store is allocated up front (:func:`open_simulation`'s ``store``); running out
of it stops the run with :class:`~wcmps.errors.SimulationDiverged` naming the cause,
never a silent stop of the inflow. Flow enters in +x; gravity acts along -y (other
gravity is refused). Several inlets stand at one section, stacked one above the other.

Example::

    scene = wcmps.Scene(spacing=0.01)
    scene.add_wall(np.array([[-0.2, 0.0], [2.0, 0.0]]))         # bed
    params = default_params(0.01, velocity_scale=2.0)
    sim = open_simulation(scene, params,
                          inlets=[Inlet.from_discharge(x=0.0, bed=0.0, depth=0.1, discharge=0.2)],
                          outlets=[Outlet(x=1.8, y_min=-0.3)])
"""

from __future__ import annotations

import math
import warnings
from collections import abc
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .errors import GeometryError, ParameterError
from .params import SolverParams, WcmpsWarning, flag, integer, real_number
from .scene import Kind, ParticleSet, Scene, behind_nearest_wall, join_walls
from .simulation import Simulation

__all__ = ["Inlet", "Outlet", "open_simulation"]

VelocityProfile = Callable[[np.ndarray], np.ndarray]


def _finite(name: str, v: object, *, positive: bool = False) -> float:
    f = real_number(name, v)  # a 0-d array (np.array(0.08)) is a number
    if not math.isfinite(f):
        raise ParameterError(f"{name} must be finite, got {v!r}")
    if positive and f <= 0:
        raise ParameterError(f"{name} must be positive, got {v!r}")
    return f


def _set(obj: object, name: str, value: float) -> None:
    object.__setattr__(obj, name, value)  # a frozen dataclass's field, in __post_init__


@dataclass(frozen=True)
class Inlet:
    """An inflow section.

    Attributes:
        x: the inlet section [m]; the INFLOW buffer lies upstream of it (smaller x).
        bed: bed elevation at the section [m] (the bottom of the lowest row).
        depth: flow depth [m] (rounded to whole lattice rows; a depth of half a spacing or
            less, which rounds to no row, is refused when the inlet is laid out).
        velocity: u [m/s] (> 0, flow in +x): a number, or a function of the height above
            the bed (array in, array out) for a profile.
        buffer_length: buffer length [m], rounded up to whole spacings and at least
            2 l0; default: the kernel radius plus one spacing.
        q: a discharge per metre [m2/s] to deliver exactly (set by :meth:`from_discharge`):
            the uniform velocity is then q over the depth rounded to whole rows at the
            spacing of the run, and ``velocity`` (q / depth) is only nominal. None: the
            velocity is the given one.

    Raises ParameterError for a value that is not a finite number, a depth, constant
    velocity, buffer_length or q <= 0, or q together with a velocity profile. A profile
    is checked (right shape, positive and finite on every row) only when the inlet is
    laid out, by :meth:`rows` (so by :func:`open_simulation`).
    """

    x: float
    bed: float
    depth: float
    velocity: float | VelocityProfile
    buffer_length: float | None = None
    q: float | None = None

    def __post_init__(self) -> None:
        # stored as floats (a NumPy scalar or 0-d array is taken as its number)
        _set(self, "x", _finite("Inlet.x", self.x))
        _set(self, "bed", _finite("Inlet.bed", self.bed))
        _set(self, "depth", _finite("Inlet.depth", self.depth, positive=True))
        if not callable(self.velocity):
            _set(self, "velocity", _finite("Inlet.velocity", self.velocity, positive=True))
        if self.buffer_length is not None:
            _set(self, "buffer_length", _finite("Inlet.buffer_length", self.buffer_length, positive=True))
        if self.q is not None:
            _set(self, "q", _finite("Inlet.q", self.q, positive=True))
            if callable(self.velocity):
                raise ParameterError("Inlet.q delivers a uniform velocity: give a velocity profile or q, not both")

    @classmethod
    def from_discharge(cls, *, x: float, bed: float, depth: float, discharge: float,
                       buffer_length: float | None = None) -> "Inlet":
        """An inlet with a uniform velocity for a discharge per metre q [m2/s].

        The velocity is q over the depth rounded to whole lattice rows (at the run's
        spacing), so the inlet delivers q exactly: ``discharge(l0) == q`` at any l0.
        """
        q = _finite("Inlet discharge", discharge, positive=True)
        h = _finite("Inlet.depth", depth, positive=True)
        return cls(x=x, bed=bed, depth=h, velocity=q / h, buffer_length=buffer_length, q=q)

    def row_count(self, l0: float) -> int:
        """The number of lattice rows at spacing l0 (the depth rounded to whole spacings).
        Raises ParameterError for a depth of half a spacing or less (no row)."""
        nrow = int(round(self.depth / l0))
        if nrow < 1:
            raise ParameterError(f"Inlet depth {self.depth:g} m is at most half the spacing l0 = {l0:g} m: it rounds"
                                 " to no lattice row; give a depth of at least one spacing or refine the spacing")
        return nrow

    def top(self, l0: float) -> float:
        """The top of the inflow rows at spacing l0 [m]: half a spacing above the highest
        row of :meth:`rows` (computed from the row count alone, as rows() places it)."""
        return self.bed + ((self.row_count(l0) - 1) + 0.5) * l0 + 0.5 * l0

    def rows(self, l0: float) -> tuple[np.ndarray, np.ndarray]:
        """Lattice rows (y_k) and their velocities u_k at spacing l0 (over refined walls
        :func:`open_simulation` lifts the rows, see the module's docstring). Raises
        ParameterError for a depth of half a spacing or less (no row) or a bad velocity profile."""
        nrow = self.row_count(l0)
        eta = (np.arange(nrow) + 0.5) * l0
        if self.q is not None:
            u = np.full(nrow, self.q / (nrow * l0))
        elif callable(self.velocity):
            raw = np.asarray(self.velocity(eta))
            if raw.dtype.kind not in "iuf":  # text, booleans, complex numbers or objects
                raise ParameterError(f"Inlet velocity profile must return real numbers, got dtype {raw.dtype}")
            u = raw.astype(float)
            if u.shape != eta.shape:
                raise ParameterError(f"Inlet velocity profile returned shape {u.shape}, expected {eta.shape}")
        else:
            u = np.full(nrow, float(self.velocity))
        if not np.all(np.isfinite(u)) or np.any(u <= 0):
            raise ParameterError("Inlet velocity must be finite and positive (flow enters in +x) on every row")
        return self.bed + eta, u

    def buffer_start(self, params: SolverParams) -> float:
        """The upstream end of the inflow buffer [m]: ``x`` less the buffer length rounded
        up to whole spacings (at least 2)."""
        l0 = params.spacing
        length = self.buffer_length if self.buffer_length is not None else params.re + l0
        return float(self.x - max(2, int(math.ceil(length / l0))) * l0)

    def discharge(self, l0: float) -> float:
        """The discharge per metre the inlet delivers at spacing l0: sum_k u_k l0 [m2/s]."""
        _, u = self.rows(l0)
        return float(np.sum(u) * l0)


@dataclass(frozen=True)
class Outlet:
    """An outflow section.

    Free outflow (``level`` None): fluid with x > ``x`` is removed to the store.
    Imposed level: fluid with x > ``x`` that moves downstream enters a buffer of length
    ``buffer_length`` (default: the kernel radius plus one spacing) in which it moves with
    the horizontal velocity it had (its vertical one dropped) and carries the hydrostatic
    pressure under ``level``; it is removed at the end of the buffer. The bed must continue
    under the buffer, at least half a spacing below the level. The outlet only takes water
    out: over nearly still water the level drains below ``level``. Either way, fluid below ``y_min``
    downstream of ``y_min_from_x`` (default: everywhere) is removed too, e.g. a nappe
    falling beyond a crest.

    Attributes:
        x: the outlet section [m].
        y_min: removal elevation [m] (None: none).
        y_min_from_x: ``y_min`` applies downstream of this x [m] (None: everywhere).
        level: imposed free-surface elevation at the outlet [m] (None: free outflow).
        buffer_length: length of the imposed-level buffer [m].

    ``y_min`` removes water below it at every x beyond ``y_min_from_x`` (upstream of
    ``x`` too). Raises ParameterError for a value that is not a finite number,
    y_min_from_x without y_min, or buffer_length without level (or <= 0).
    """

    x: float
    y_min: float | None = None
    y_min_from_x: float | None = None
    level: float | None = None
    buffer_length: float | None = None

    def __post_init__(self) -> None:
        _set(self, "x", _finite("Outlet.x", self.x))
        if self.y_min is not None:
            _set(self, "y_min", _finite("Outlet.y_min", self.y_min))
        if self.y_min_from_x is not None:
            _set(self, "y_min_from_x", _finite("Outlet.y_min_from_x", self.y_min_from_x))
            if self.y_min is None:
                raise ParameterError("Outlet.y_min_from_x needs y_min")
        if self.level is not None:
            _set(self, "level", _finite("Outlet.level", self.level))
        if self.buffer_length is not None:
            _set(self, "buffer_length", _finite("Outlet.buffer_length", self.buffer_length, positive=True))
            if self.level is None:
                raise ParameterError("Outlet.buffer_length applies to an imposed-level outlet: give level too")

    @property
    def removal_x_from(self) -> float:
        """Where ``y_min`` starts to apply: ``y_min_from_x``, or -inf (everywhere) [m]."""
        return -math.inf if self.y_min_from_x is None else float(self.y_min_from_x)

    def buffer_end(self, params: SolverParams) -> float:
        """The downstream end of the outlet: ``x`` for a free outflow, the end of the
        buffer for an imposed level [m]."""
        if self.level is None:
            return float(self.x)
        length = self.buffer_length if self.buffer_length is not None else params.re + params.spacing
        return float(self.x + length)


def _store_check(sim: Simulation, row_speeds: list[np.ndarray], l0: float) -> Callable[[float], None]:
    """The check, before each run, that the store can feed inlets with no outlet (nothing
    returns to the store) up to the run's end time: each lattice row takes a particle
    each time it moves one spacing, so a row of speed u needs u (t_end - t) / l0 of them
    (one more at most, for the row's travel since its last entry)."""
    def check(t_end: float) -> None:
        span = t_end - sim.time
        if span <= 0.0:
            return
        need = int(sum(np.sum(np.floor(u * span / l0) + 1.0) for u in row_speeds))
        free = int(sim.core.capacity) - int(sim.core.n_active)
        if need > free:
            q = sum(float(np.sum(u)) * l0 for u in row_speeds)
            raise ParameterError(
                f"the open-boundary store holds {free} spare particle(s), but the inlets (q = {q:.4g} m2/s,"
                f" no outlet to return particles) need up to {need} to run from t = {sim.time:.6g} s to"
                f" t_end = {t_end:.6g} s: pass open_simulation(..., store={need}) or more, or add an outlet")
    return check


def _settled_lift(ry: np.ndarray, section_bed: float, params: SolverParams) -> np.ndarray:
    """How far (in units of l0) to lift inlet rows at heights ``ry`` above a refined wall
    (``wall_refinement`` > 1) so that each has the lattice's number density n0: the rows are
    counted from ``section_bed`` (the lowest inlet's bed at the section) and lifted as
    :func:`wcmps.lattice.settled_row_offsets` gives over a flat wall there. The buffer's
    particles are held on their rows, so rows left on the lattice over a refined wall stay
    compressed (1.5 % more than n0 in the first row at re = 3.1 l0, m = 2) and the inlet
    pumps that pressure into the flow. Zero with walls at the fluid's spacing."""
    if params.wall_refinement == 1:
        return np.zeros(len(ry))
    from .lattice import settled_row_offsets

    k = np.rint((ry - section_bed) / params.spacing - 0.5).astype(int)
    k = np.maximum(k, 0)
    return settled_row_offsets(int(k.max()) + 1, params.re_ratio, params.wall_refinement)[k]


class _Solids:
    """The built scene's wall and ghost particles and its walls, for the placement checks
    of inlets and outlets: the particles' k-d tree and the joined walls are made once, on
    first use, not once per inlet and outlet."""

    def __init__(self, scene: Scene, ps: ParticleSet, l0: float) -> None:
        solid = (ps.kind == Kind.WALL) | (ps.kind == Kind.GHOST)
        self._points = np.column_stack([ps.x[solid], ps.y[solid]])
        self._walls = join_walls(scene.walls, l0) if scene.walls else []
        self._l0 = l0
        self._tree: object | None = None

    @property
    def any(self) -> bool:
        """Whether the scene has any wall or ghost particle."""
        return len(self._points) > 0

    def distance(self, pts: np.ndarray) -> np.ndarray:
        """Distance from each point (M, 2) to the nearest wall or ghost particle."""
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self._points)
        d, _ = self._tree.query(pts)  # type: ignore[union-attr]  # a cKDTree once built (the line above)
        return np.asarray(d)

    def behind(self, pts: np.ndarray) -> np.ndarray:
        """For each point, whether it lies inside a solid: on the solid side of the wall
        surface nearest to it (:func:`wcmps.scene.behind_nearest_wall`)."""
        return behind_nearest_wall(self._walls, pts, self._l0, joined=True)


def _wall_surface(y_wall: np.ndarray, l0: float, refinement: int) -> np.ndarray:
    """The wall surface above each wall particle of a first row at ``y_wall``: such a
    particle lies half a wall spacing, l0 / (2 m), behind the surface."""
    return y_wall + 0.5 * l0 / refinement


#: how far the bed under an inlet buffer may lie from the inlet's bed before it is warned of [l0]
BED_LEVEL_TOLERANCE = 0.05


def _warn_bed_not_level(ps: ParticleSet, inlet: Inlet, x_start: float, l0: float) -> None:
    """A WcmpsWarning when the wall surface under an inlet's buffer is not level with its
    ``bed`` (within :data:`BED_LEVEL_TOLERANCE` l0), e.g. a sloped bed running on under the
    buffer. The buffer's rows are horizontal and held there: where the bed rises under them
    they are compressed against it (a 2 % slope under a buffer 5 l0 long rises 0.1 l0, and the
    open-channel rung's inlet noise was 0.98 of the mean pressure against 0.70 over a level
    bed), where it falls they stand off it. Only a bed within a spacing of ``bed`` counts: an
    inlet above the bed (a jet) is left alone."""
    m = ps.wall_refinement
    wall = (ps.kind == Kind.WALL) & (ps.x >= x_start) & (ps.x <= inlet.x) & (ps.y < inlet.bed + 0.5 * l0)
    wall &= ps.y > inlet.bed - 1.5 * l0
    if not np.any(wall):
        return
    surface = _wall_surface(ps.y[wall], l0, m)
    cols = np.floor((ps.x[wall] - x_start) / l0).astype(int)
    tops = np.array([float(np.max(surface[cols == c])) for c in np.unique(cols)])
    off = float(np.max(np.abs(tops - inlet.bed)))
    if off > BED_LEVEL_TOLERANCE * l0:
        warnings.warn(f"the bed under the inlet buffer at x in [{x_start:g}, {inlet.x:g}] lies up to {off:.3g} m"
                      f" ({off / l0:.2f} l0) from the inlet's bed y = {inlet.bed:g} (its surface from"
                      f" {float(np.min(tops)):.6g} to {float(np.max(tops)):.6g} m): the buffer's rows are horizontal"
                      " and held, so a bed rising under them compresses them and the inlet pumps pressure noise"
                      " into the flow; make the bed level under the buffer (a slope can start at the section)",
                      WcmpsWarning, stacklevel=3)


def _warn_water_in_removal_zones(ps: ParticleSet, outlets: Sequence[Outlet], params: SolverParams) -> None:
    """A WcmpsWarning for starting water that an outlet removes at the first step: beyond
    its end (the section of a free outflow, the end of an imposed-level buffer) or below
    its ``y_min`` downstream of ``y_min_from_x``. Legal (the outlet trims the scene), but
    often a wrong ``y_min`` that empties a reservoir's lower layers without a word."""
    fluid = ps.kind == Kind.FLUID
    n_fluid = int(np.count_nonzero(fluid))
    for o in outlets:
        end = o.buffer_end(params)
        beyond = fluid & (ps.x > end)
        below = np.zeros_like(fluid)
        if o.y_min is not None:
            below = fluid & (ps.x > o.removal_x_from) & (ps.y < o.y_min)
        n_beyond, n_below = int(np.count_nonzero(beyond)), int(np.count_nonzero(below & ~beyond))
        if n_beyond or n_below:
            parts = []
            if n_beyond:
                parts.append(f"{n_beyond} beyond x = {end:g} m")
            if n_below:
                where = "" if o.y_min_from_x is None else f" downstream of x = {o.y_min_from_x:g} m"
                parts.append(f"{n_below} below its y_min = {o.y_min:g} m{where}")
            warnings.warn(f"{n_beyond + n_below} of the scene's {n_fluid} fluid particles lie where the outlet at"
                          f" x = {o.x:g} m removes water ({', '.join(parts)}): they are removed at the first step;"
                          " end the starting water before the outlet, or check y_min / y_min_from_x",
                          WcmpsWarning, stacklevel=3)


def open_simulation(scene: Scene, params: SolverParams, *, inlets: Sequence[Inlet] = (),
                    outlets: Sequence[Outlet] = (), store: int | None = None, trim_fluid: bool = False,
                    **kwargs: object) -> Simulation:
    """A :class:`Simulation` of ``scene`` with inlets and outlets.

    ``store`` is the number of spare particles allocated for the inlets (default: twice
    the fluid and buffer particles, at least 2000); removed particles return to it. With
    inlets and no outlet nothing returns, so :meth:`Simulation.run` checks before it steps
    that the store can feed the inlets up to its ``t_end`` (ParameterError naming the
    store needed otherwise); with an outlet the returns are not known in advance, and a
    store that runs out stops the run with SimulationDiverged naming the cause.
    ``trim_fluid`` drops fluid that lies behind a wall surface instead of refusing it, as
    :meth:`Scene.build` does with it. Other keyword arguments go to :class:`Simulation`, except ``capacity`` (it is the
    scene's particles plus the buffers plus ``store``). The domain box is enlarged to
    hold 2 re upstream of, below and above every inlet buffer. With refined walls the inlet
    rows are lifted to where they have n0 over a flat bed at the lowest inlet's ``bed``
    (:func:`wcmps.lattice.settled_row_offsets`; 0.015-0.030 l0 at re = 3.1 l0 and m = 2; none
    with walls at the fluid's spacing). The returned Simulation
    has ``sim.inlets`` / ``sim.outlets`` (tuples) and ``sim.core.entered`` /
    ``removed`` counters.

    Raises:
        ParameterError: scene / params of the wrong type, inlets / outlets not lists (or
            tuples) of Inlet / Outlet objects, an inlet shallower than l0/2, store not a
            non-negative integer, a ``capacity`` keyword, scene spacing != params.spacing, a bad inlet velocity
            profile.
        GeometryError: fluid inside an inlet buffer, two inlet buffers that overlap, an inlet buffer crossing a wall or
            outside the domain box, an outlet upstream of an inlet or outside the box, an
            outlet level / y_min / buffer end outside the box, no bed under an
            imposed-level buffer; and whatever :meth:`Scene.build` raises.

    Warns (:class:`~wcmps.WcmpsWarning`) when starting water lies where an outlet removes
    it at the first step (beyond the outlet, or below its ``y_min``), with the count.
    """
    if "capacity" in kwargs:
        raise ParameterError("open_simulation sets the capacity itself (the scene's particles, the inlet buffers and"
                             " the store): pass store= (spare particles) instead of capacity=")
    if not isinstance(scene, Scene):
        raise ParameterError(f"scene must be a Scene, got {type(scene).__name__}")
    if not isinstance(params, SolverParams):
        raise ParameterError(f"params must be a SolverParams, got {type(params).__name__}")
    for name, given, cls in (("inlets", inlets, Inlet), ("outlets", outlets, Outlet)):
        if isinstance(given, (Inlet, Outlet, str)) or not isinstance(given, abc.Sequence):
            raise ParameterError(f"{name} must be a list (or tuple) of {cls.__name__} objects, got"
                                 f" {type(given).__name__}: wrap a single one in [...]")
    for i in inlets:
        if not isinstance(i, Inlet):
            raise ParameterError(f"inlets must hold Inlet objects, got {type(i).__name__}")
    for o in outlets:
        if not isinstance(o, Outlet):
            raise ParameterError(f"outlets must hold Outlet objects, got {type(o).__name__}")
    l0 = params.spacing
    if abs(scene.spacing - l0) > 1e-12 * l0:  # first: every inlet and outlet check below is made at l0
        raise ParameterError(
            f"scene spacing {scene.spacing:g} differs from params.spacing {l0:g}: use one value")
    if params.gravity[0] != 0.0 or not params.gravity[1] < 0.0:
        # gy >= 0 would make an imposed-level outlet's hydrostatic pressure 0 everywhere: the
        # level would silently impose nothing
        raise ParameterError(f"open boundaries need gravity along -y (gx = 0, gy < 0), got gravity ="
                             f" {params.gravity}: the outlet's hydrostatic pressure and the inlet's rows assume"
                             " it; tilt the geometry instead of gravity")
    ps = scene.build(params.re_ratio, trim_fluid=flag("trim_fluid", trim_fluid), wall_refinement=params.wall_refinement)
    xmin, ymin, xmax, ymax = box = ps.bounds
    solids = _Solids(scene, ps, l0)
    bx, by, bu, specs = [], [], [], []
    fluid = ps.kind == Kind.FLUID
    laid: list[tuple[float, float, float, float]] = []  # the buffers so far: x_start, x, bed, top
    c0 = params.sound_speed
    section_bed = min((float(i.bed) for i in inlets), default=0.0)  # the lowest inlet's bed
    for inl in inlets:
        x_start = inl.buffer_start(params)
        ncol = int(round((inl.x - x_start) / l0))
        # the domain box first, from the row count alone: a buffer length or depth far beyond
        # the box would otherwise build (and test against the walls) its whole lattice before
        # the error (gigabytes for a length of 1e6 m)
        top = inl.top(l0)
        if not (xmin < x_start and inl.x < xmax):
            raise GeometryError(f"inlet at x = {inl.x:g} (buffer from {x_start:g}) lies outside the scene's domain")
        if not (box[1] < inl.bed and top < box[3]):
            raise GeometryError(f"inlet section y in [{inl.bed:g}, {top:g}] lies outside the scene's domain box"
                                f" y in ({box[1]:g}, {box[3]:g}): check its bed elevation and depth")
        ry, ru = inl.rows(l0)
        ry = ry + l0 * _settled_lift(ry, section_bed, params)
        tol = 1e-6 * l0
        u_in = float(np.max(ru))
        if not u_in < c0:
            raise ParameterError(f"the inlet at x = {inl.x:g} enters at up to {u_in:.4g} m/s, not below the sound speed"
                                 f" c0 = {c0:.4g} m/s: the weakly compressible scheme needs the flow far below c0"
                                 f" (raise velocity_scale to the inlet velocity, {u_in:.4g} m/s or more, or check"
                                 " the discharge and depth)")
        if u_in > 0.1 * c0:
            warnings.warn(f"the inlet at x = {inl.x:g} enters at up to {u_in:.4g} m/s, above c0 / 10 ="
                          f" {0.1 * c0:.4g} m/s: density errors will exceed about 1 %; raise velocity_scale to the"
                          " inlet velocity or more", WcmpsWarning, stacklevel=2)
        for xa, xb, ya, yb in laid:
            if x_start < xb - tol and xa < inl.x - tol and inl.bed < yb - tol and ya < top - tol:
                raise GeometryError(f"the inlet buffers x in [{xa:g}, {xb:g}], y in [{ya:g}, {yb:g}] and x in"
                                    f" [{x_start:g}, {inl.x:g}], y in [{inl.bed:g}, {top:g}] overlap: stack the"
                                    " inlets one above the other at their section (or use one inlet with a velocity"
                                    " profile)")
            if abs(xb - inl.x) > tol:
                # The core turns an inflow particle into fluid past any inlet's section, and
                # meets fluid that reaches an inlet's buffer from upstream, above its bed, as a
                # wall (mirrored downstream of the section): inlets in series would throw one
                # another's water across their buffers.
                raise GeometryError(f"the inlets at x = {xb:g} and x = {inl.x:g} stand at different sections: all"
                                    " inlets must share one section (stacked at the same x, or one inlet with a"
                                    " velocity profile); an inlet's section is a wall above its bed for water"
                                    " arriving from upstream")
        laid.append((x_start, float(inl.x), float(inl.bed), top))
        clash = fluid & (ps.x < inl.x) & (ps.x > x_start - 0.5 * l0) & (ps.y > inl.bed) & (ps.y < top)
        if np.any(clash):
            raise GeometryError(f"fluid particles lie in the inlet buffer x in [{x_start:g}, {inl.x:g}]: start the"
                                " scene's fluid at the inlet section or move the inlet upstream")
        # Match the buffer's column phase to the fluid's lattice at the section: the first
        # fluid column then sits one spacing downstream of the last buffer column (a
        # smaller gap compresses the pair and the EOS throws the top particles up at
        # start-up). The phase lives in the rows' travel (distance since the last entry).
        near = fluid & (ps.x >= inl.x) & (ps.x < inl.x + l0) & (ps.y > inl.bed) & (ps.y < top)
        phase = 0.0
        if np.any(near):
            d = float(np.min(ps.x[near])) - inl.x - 0.5 * l0
            phase = (d + 0.5 * l0) % l0 - 0.5 * l0
        cx = x_start + (np.arange(ncol) + 0.5) * l0 + phase
        X, Y = np.meshgrid(cx, ry)
        if solids.any:
            d = solids.distance(np.column_stack([X.ravel(), Y.ravel()]))  # type: ignore[assignment]  # d is reused: the distances of the buffer points
            if np.any(d < 0.5 * l0 * (1 - 1e-6)):
                raise GeometryError(f"the inlet buffer at x in [{x_start:g}, {inl.x:g}], y in [{inl.bed:g}, {top:g}]"
                                    " crosses a wall: move the inlet or its bed elevation")
        inside = solids.behind(np.column_stack([X.ravel(), Y.ravel()]))
        if np.any(inside):
            i = int(np.nonzero(inside)[0][0])  # type: ignore[assignment]  # i is reused: an index here
            raise GeometryError(f"the inlet buffer at x in [{x_start:g}, {inl.x:g}], y in [{inl.bed:g}, {top:g}]"
                                f" lies inside a solid ({int(inside.sum())} of its {inside.size} particles behind the"
                                f" nearest wall surface, e.g. at x = {X.ravel()[i]:.6g}, y = {Y.ravel()[i]:.6g}):"
                                " move the inlet or its bed elevation onto the water's side of the walls")
        if solids.any:
            # the column the water enters just downstream of the section must be water too: a
            # wall face at (or half a spacing before) the section threw the inflow up and the
            # run diverged within 0.03-0.3 s, its error pointing at the Courant number
            first = np.column_stack([np.full(len(ry), cx[-1] + l0), ry])
            blocked = (solids.distance(first) < 0.75 * l0) | solids.behind(first)
            if np.any(blocked):
                y_b = float(ry[int(np.argmax(blocked))])
                raise GeometryError(f"a wall stands at the inlet section x = {inl.x:g} (the row at y = {y_b:.6g}"
                                    " enters it): the water must enter open channel; move the inlet upstream of"
                                    " the wall's face, or its bed onto the wall's top")
        # a bed set above the real one: the wall just downstream of the section lies more than
        # a spacing below the inlet's bed (its surface is l0 / (2 m) above its first row)
        below = (ps.kind == Kind.WALL) & (ps.x >= inl.x) & (ps.x < inl.x + l0) & (ps.y < inl.bed)
        # only the lowest inlet at the section: the ones above it stand on its inflow
        lowest = not any(o is not inl and abs(o.x - inl.x) <= tol and o.bed < inl.bed for o in inlets)
        if np.any(below) and lowest:
            surface = float(np.max(_wall_surface(ps.y[below], l0, ps.wall_refinement)))
            if inl.bed - surface > l0 * (1 + 1e-6):
                warnings.warn(f"the inlet at x = {inl.x:g} has its bed at y = {inl.bed:g}, {inl.bed - surface:.4g} m above"
                              f" the wall surface under its section (y = {surface:.6g}): the inflow enters as a jet"
                              " above the bed; set bed to the bed's elevation unless that is meant",
                              WcmpsWarning, stacklevel=2)
        if lowest:
            _warn_bed_not_level(ps, inl, x_start, l0)
        U = np.broadcast_to(ru[:, None], X.shape)
        bx.append(X.ravel())
        by.append(Y.ravel())
        bu.append(U.ravel())
        specs.append((x_start, inl.x, ry, ru, np.full(len(ry), 0.5 * l0 + phase)))
        xmin, ymin = min(xmin, x_start - 2 * params.re), min(ymin, inl.bed - 2 * params.re)
        ymax = max(ymax, top + 2 * params.re)
    for o in outlets:
        for inl in inlets:
            if o.x <= inl.x:
                raise GeometryError(f"outlet x = {o.x:g} is upstream of the inlet at x = {inl.x:g}: flow enters in +x,"
                                    " put the outlet downstream")
        if not (xmin < o.x < xmax):
            raise GeometryError(f"outlet x = {o.x:g} must lie inside the domain box x in ({xmin:g}, {xmax:g})")
        if o.y_min is not None and not (ymin < o.y_min < ymax):
            raise GeometryError(f"outlet y_min = {o.y_min:g} must lie inside the domain box y in ({ymin:g}, {ymax:g})")
        if o.y_min is not None:
            # y_min removes fluid below it wherever x > y_min_from_x: applied at an inlet, it
            # takes the inflow's lower rows out as soon as they leave the buffer
            for inl in inlets:
                low = float(inl.rows(l0)[0][0])  # the lowest inflow row's centre
                if o.removal_x_from <= inl.x and low < o.y_min:
                    where = "everywhere" if o.y_min_from_x is None else f"downstream of x = {o.y_min_from_x:g}"
                    raise GeometryError(f"outlet y_min = {o.y_min:g} applies {where}, so it would remove the inflow of"
                                        f" the inlet at x = {inl.x:g} (rows from y = {low:g}) as soon as it enters:"
                                        " set y_min_from_x downstream of the channel, or lower y_min")
        if o.level is not None:
            end = o.buffer_end(params)
            if not end < xmax:
                raise GeometryError(f"the outlet buffer x in [{o.x:g}, {end:g}] must end inside the domain box"
                                    f" (x < {xmax:g}): extend the bed beyond it or shorten buffer_length")
            if not (ymin < o.level < ymax):
                raise GeometryError(f"outlet level = {o.level:g} must lie inside the domain box y in"
                                    f" ({ymin:g}, {ymax:g})")
            # every column of the buffer needs a wall below the level (a bed, not the face of
            # a drop that happens to reach below it)
            wall = ps.kind == Kind.WALL
            wx, wy = ps.x[wall], ps.y[wall]
            cols = np.arange(o.x + 0.5 * l0, end, l0)
            under = [(np.abs(wx - c) <= 0.75 * l0) & (wy < o.level) for c in cols]  # the walls below each column
            bare = [c for c, m in zip(cols, under) if not np.any(m)]
            if cols.size == 0 or bare:
                at = f" (none at x = {bare[0]:g})" if bare else ""
                raise GeometryError(f"no wall lies under the outlet buffer x in [{o.x:g}, {end:g}] below its level"
                                    f" {o.level:g}{at}: the bed must continue under the whole buffer, below the level")
            beds = [float(np.max(_wall_surface(wy[m], l0, ps.wall_refinement))) for m in under]
            bed = max(beds)
            mid = np.column_stack([cols, np.full(cols.size, 0.5 * (bed + o.level))])
            inside = solids.behind(mid)
            if np.any(inside):
                i = int(np.nonzero(inside)[0][0])  # type: ignore[assignment]  # i is reused: an index here
                raise GeometryError(f"the outlet buffer x in [{o.x:g}, {end:g}] lies inside a solid (at x = {cols[i]:.6g},"  # type: ignore[call-overload]  # i is an int index here
                                    f" half way from the bed to the level, it is behind the nearest wall surface):"
                                    " move the outlet onto the water's side of the walls")
            # the buffer holds water from the lowest bed under it up to the level: no wall in it
            # (a step or block face inside an imposed-level buffer let OUTFLOW particles run
            # through the solid)
            gy = np.arange(min(beds) + 0.5 * l0, o.level, l0)
            if gy.size:
                G = np.column_stack([np.repeat(cols, gy.size), np.tile(gy, cols.size)])
                inside_g = solids.behind(G)
                if solids.any:
                    inside_g |= solids.distance(G) < 0.75 * l0
                if np.any(inside_g):
                    k = int(np.argmax(inside_g))
                    raise GeometryError(f"a wall stands inside the outlet buffer x in [{o.x:g}, {end:g}] below its"
                                        f" level {o.level:g} (at x = {G[k, 0]:.6g}, y = {G[k, 1]:.6g}): the bed must"
                                        " run flat or sloping under the whole buffer with no step or solid in it;"
                                        " move the outlet or shorten buffer_length")
            # the bed surface lies l0/2 above its first wall layer: a level within half a
            # spacing of it holds no row of water (an Inlet refuses such a depth too)
            if o.level < bed + 0.5 * l0 * (1 - 1e-9):
                raise GeometryError(f"outlet level = {o.level:g} is less than half a spacing above the bed under its"
                                    f" buffer (y = {bed:.6g}): the level holds no row of water; raise it")
    _warn_water_in_removal_zones(ps, outlets, params)
    if bx:
        ax = np.concatenate(bx)
        ps = ParticleSet(
            x=np.concatenate([ps.x, ax]), y=np.concatenate([ps.y, np.concatenate(by)]),
            u=np.concatenate([ps.u, np.concatenate(bu)]), v=np.concatenate([ps.v, np.zeros(ax.size)]),
            kind=np.concatenate([ps.kind, np.full(ax.size, Kind.INFLOW, dtype=ps.kind.dtype)]),
            wall_of=np.concatenate([ps.wall_of, np.full(ax.size, -1, dtype=ps.wall_of.dtype)]),
            spacing=ps.spacing, bounds=(xmin, ymin, xmax, ymax), layers=ps.layers,
            notes=list(ps.notes) + [f"{ax.size} inflow buffer particles"], wall_refinement=ps.wall_refinement)
    n_dyn = int(np.count_nonzero((ps.kind == Kind.FLUID) | (ps.kind == Kind.INFLOW)))
    if store is None:
        store = max(2000, 2 * n_dyn)
    n_store = integer(store)
    if n_store is None or n_store < 0:
        raise ParameterError(f"store must be a non-negative integer particle count, got {store!r}")
    sim = Simulation(ps, params, capacity=len(ps) + n_store, **kwargs)  # type: ignore[arg-type]
    for x_start, x_end, ry, ru, travel in specs:
        sim.core.add_inlet(x_start, x_end, ry, ru, travel)
    for o in outlets:
        level = math.nan if o.level is None else float(o.level)
        length = 0.0 if o.level is None else o.buffer_end(params) - o.x
        sim.core.add_outlet(o.x, -1e300 if o.y_min is None else o.y_min, o.removal_x_from, level, length)
    if specs and not outlets:
        sim._pre_run_checks.append(_store_check(sim, [ru for _, _, _, ru, _ in specs], l0))
    sim.inlets = tuple(inlets)  # type: ignore[attr-defined]
    sim.outlets = tuple(outlets)  # type: ignore[attr-defined]
    return sim
