"""Probes: point pressure, water level, section discharge/depth, front position, fields
on a grid, and :class:`ProbeSet`, a recorder of probe time series as a DataFrame.

All probes return NaN where there is no water (never 0 or a stale value). Every probe
validates its input and raises :class:`~wcmps.errors.InputArrayError` (bad points,
NaN/inf) or :class:`~wcmps.errors.ParameterError` (bad options) with what to change.

Example::

    probes = ProbeSet()
    probes.pressure("bottom", (0.5, 0.01)).level("gauge", 0.8).section("weir", 1.2).front()
    probes.attach(sim, Every(dt=0.01))
    sim.run(2.0)
    df = probes.dataframe()   # columns time_s, step, bottom_p_Pa, gauge_level_m, weir_q_m2_per_s, ...
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, NamedTuple

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from .errors import InputArrayError, ParameterError
from .geometry import MAX_COORDINATE
from .params import flag, integer, real_number
from .scene import Kind

if TYPE_CHECKING:
    from .simulation import Every, Simulation

__all__ = ["pressure_at", "water_level", "section", "front_position", "fluid_arrays", "grid_field", "ProbeSet"]

#: Most grid points grid_field evaluates at once.
MAX_GRID_POINTS = 4_000_000


def _kernel(r: np.ndarray, re: float) -> np.ndarray:
    return np.where(r < re, (1.0 - r / re) ** 3, 0.0)


def _check_sim(sim: object) -> "Simulation":
    from .simulation import Simulation

    if not isinstance(sim, Simulation):
        raise ParameterError(f"probes need a wcmps.Simulation, got {type(sim).__name__}")
    return sim


def _number(name: str, value: object, *, positive: bool = False, allow_none: bool = False,
            lo: float | None = None, hi: float | None = None) -> float | None:
    if value is None and allow_none:
        return None
    v = real_number(name, value)
    if not math.isfinite(v):
        raise InputArrayError(f"{name} must be finite, got {value!r}")
    if positive and v <= 0:
        raise ParameterError(f"{name} must be > 0, got {value!r}")
    if lo is not None and v < lo:
        raise ParameterError(f"{name} must be >= {lo:g}, got {value!r}")
    if hi is not None and v > hi:
        raise ParameterError(f"{name} must be <= {hi:g}, got {value!r}")
    return v


def _min_support(value: object) -> float:
    v = _number("min_support", value, lo=0.0, hi=1.0)
    if v <= 0:  # type: ignore[operator]
        raise ParameterError("min_support must be in (0, 1] (fraction of n0; 0.2 default)")
    return v  # type: ignore[return-value]


def _min_neighbors(value: object) -> None:
    n = integer(value)
    if n is None or n < 0:
        raise ParameterError(f"min_neighbors must be an integer >= 0, got {value!r}")


def _real_array(values: object, name: str) -> np.ndarray:
    """``values`` as a float64 array; text, booleans and other objects are refused (NumPy
    would read the string "0.1" as a number)."""
    try:
        raw = np.asarray(values)
    except (TypeError, ValueError):
        raise InputArrayError(f"{name} must be numbers, got {values!r:.60}") from None
    if raw.dtype.kind not in "iuf":
        raise InputArrayError(f"{name} must be numbers, got {values!r:.60}")
    return raw.astype(np.float64, copy=False)


def _coords(values: object, name: str) -> np.ndarray:
    """A 1-D array of finite coordinates."""
    a = np.atleast_1d(_real_array(values, name))
    if a.ndim != 1:
        raise InputArrayError(f"{name} must be a number or a 1-D array, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputArrayError(f"{name} contains NaN or inf")
    _check_coordinate_bound(a, name)
    return a


def _check_coordinate_bound(a: np.ndarray, name: str) -> None:
    """InputArrayError for coordinates beyond the bound every scene keeps to (1e9 m): far
    outside any domain, and large enough to overflow the distance arithmetic (SciPy's
    k-d tree raises a bare overflow error from about 1e154 m)."""
    if a.size and float(np.max(np.abs(a))) > MAX_COORDINATE:
        raise InputArrayError(f"{name} holds a coordinate beyond {MAX_COORDINATE:g} m, the bound on coordinates")


def fluid_arrays(sim: "Simulation") -> dict[str, np.ndarray]:
    """Copies of the fluid particles' x, y, u, v, p, n, surface, id."""
    sim = _check_sim(sim)
    k = sim.view("kind") == Kind.FLUID
    return {name: np.array(sim.view(name)[k]) for name in ("x", "y", "u", "v", "p", "n", "surface", "id")}


def _points(points: object) -> np.ndarray:
    a = _real_array(points, "probe points (shape (M, 2) or (2,))")
    if a.shape in ((0,), (0, 0), (0, 2)):  # [] or an empty (0, 2) array: no points
        return np.empty((0, 2))
    a = np.atleast_2d(a)
    if a.ndim != 2 or a.shape[1] != 2:
        raise InputArrayError(f"probe points must have shape (M, 2) or (2,), got {np.shape(points)}")  # type: ignore[call-overload]  # the caller's object, for the message
    if not np.all(np.isfinite(a)):
        raise InputArrayError("probe points contain NaN or inf")
    _check_coordinate_bound(a, "probe points")
    return a


def pressure_at(sim: "Simulation", points: object, *, min_support: float = 0.2,
                include_walls: bool = True) -> np.ndarray:
    """Kernel-interpolated (Shepard) pressure [Pa] at points (M, 2) (or one point (2,)).

    Fluid particles (and wall particles, which carry pressure, when ``include_walls``)
    within re contribute with weight W(r). Points whose *fluid* weight sum is below
    ``min_support * n0`` (no fluid support: dry) get NaN.

    Returns an array of shape (M,). Ghost, inflow and outflow (buffer) particles are not
    used. Raises InputArrayError for points that are not finite (M, 2) / (2,) numbers and
    ParameterError for min_support outside (0, 1] or include_walls not True or False.
    """
    sim = _check_sim(sim)
    P = _points(points)
    min_support = _min_support(min_support)
    flag("include_walls", include_walls)
    kind = sim.view("kind")
    sel = (kind == Kind.FLUID) | ((kind == Kind.WALL) if include_walls else False)
    x, y, p = sim.view("x")[sel], sim.view("y")[sel], sim.view("p")[sel]
    fluid = kind[sel] == Kind.FLUID
    re = sim.params.re
    out = np.full(len(P), np.nan)
    if len(x) == 0:
        return out
    tree = cKDTree(np.column_stack([x, y]))
    for m, nb in enumerate(tree.query_ball_point(P, re)):
        if not nb:
            continue
        nb = np.asarray(nb)
        w = _kernel(np.hypot(x[nb] - P[m, 0], y[nb] - P[m, 1]), re)
        wf = w[fluid[nb]].sum()
        if wf < min_support * sim.n0 or w.sum() <= 0:
            continue
        out[m] = float(np.sum(w * p[nb]) / w.sum())
    return out


def _half_width(sim: "Simulation", width: float | None) -> float:
    """A probe strip's half-width: ``width``, or l0 when None. ParameterError below l0/2:
    a strip narrower than one spacing can fall between two particle columns (NaN under
    water) and its discharge jumps by whole columns."""
    l0 = sim.params.spacing
    half = _number("width", width, positive=True, allow_none=True) or l0
    if half < 0.5 * l0 * (1 - 1e-9):
        raise ParameterError(f"width = {half:g} m (a half-width) is below l0/2 = {0.5 * l0:g} m: the strip can miss"
                             " every particle column; use l0 (the default) or more")
    return float(half)


def water_level(sim: "Simulation", x: object, *, width: float | None = None) -> np.ndarray:
    """Free-surface elevation [m] at abscissae x (a number or 1-D array; returns an array
    of the same length): the top of the highest FLUID particle with |x_i - x| <= width
    (a half-width; default l0, at least l0/2), plus l0/2, spray included. NaN where there
    is none."""
    sim = _check_sim(sim)
    xs = _coords(x, "water_level x")
    half = _half_width(sim, width)
    f = fluid_arrays(sim)
    out = np.full(len(xs), np.nan)
    for m, xv in enumerate(xs):
        sel = np.abs(f["x"] - xv) <= half
        if np.any(sel):
            out[m] = float(f["y"][sel].max() + 0.5 * sim.params.spacing)
    return out


def _section_clear_of_boundaries(sim: "Simulation", x: float, half: float) -> None:
    """ParameterError when the strip |x_i - x| <= half reaches into an inlet buffer or
    past an outlet section (where the fluid particles it counts are missing)."""
    tol = 1e-9 * sim.params.spacing
    for inl in getattr(sim, "inlets", ()):
        start = inl.buffer_start(sim.params)
        if x - half < inl.x - tol and x + half > start + tol:
            raise ParameterError(f"section x = {x:g} m (strip +-{half:g} m) reaches into the inlet buffer x in"
                                 f" [{start:g}, {inl.x:g}] m, whose particles it does not count (it would read part"
                                 f" of the discharge): put it at x >= {inl.x + half:g} m")
    for out in getattr(sim, "outlets", ()):
        if x + half > out.x + tol:
            raise ParameterError(f"section x = {x:g} m (strip +-{half:g} m) reaches past the outlet at x = {out.x:g} m,"
                                 " beyond which fluid is removed or in the outflow buffer (it would read part of the"
                                 f" discharge): put it at x <= {out.x - half:g} m")


def section(sim: "Simulation", x: float, *, bed: float | None = None, width: float | None = None) -> dict[str, float]:
    """Discharge per metre, depth and mean velocity through the vertical section at x, as
    a dict ``{"q": [m2/s], "depth": [m], "velocity": [m/s]}``, from the FLUID particles
    with |x_i - x| <= width (a half-width; default l0, at least l0/2).

    q = sum(u_i) l0^2 / (2 width); depth from ``bed`` (default: the lowest of those
    particles minus l0/2) to the top one plus l0/2; velocity = q / depth. All NaN when
    no fluid particle is in the strip; depth and velocity NaN when depth <= 0. Inflow
    and outflow (buffer) particles are not counted, so a strip that reaches into an inlet
    buffer (x - width < the inlet's x and x + width > its buffer start) or past an outlet
    section (x + width > the outlet's x: fluid there is removed or in the outflow buffer)
    would read part of the discharge: it raises ParameterError naming the boundary
    (put the section at least ``width`` downstream of the inlet, upstream of the outlet).
    Raises ParameterError / InputArrayError for a bad x, bed or width (below l0/2 too).

    A sample of q sees the particle lattice at one phase: when the flow moves a whole
    number of spacings between samples (fast flow, fixed sample interval) every sample
    sees the same phase and the mean is biased (about -1 % measured on a channel at
    2 l0 per sample). For a time-averaged discharge count the particles crossing the
    section instead: :class:`wcmps.section_flux.SectionFlux`.
    """
    sim = _check_sim(sim)
    xv = _number("section x", x)
    b_in = _number("bed", bed, allow_none=True)
    l0 = sim.params.spacing
    half = _half_width(sim, width)
    _section_clear_of_boundaries(sim, xv, half)  # type: ignore[arg-type]  # xv is a number (allow_none is not set)
    f = fluid_arrays(sim)
    sel = np.abs(f["x"] - xv) <= half
    if not np.any(sel):
        return {"q": math.nan, "depth": math.nan, "velocity": math.nan}
    q = float(np.sum(f["u"][sel]) * l0 * l0 / (2 * half))
    top = float(f["y"][sel].max() + 0.5 * l0)
    b = float(f["y"][sel].min() - 0.5 * l0) if b_in is None else b_in
    h = top - b
    if not h > 0:
        return {"q": q, "depth": math.nan, "velocity": math.nan}
    return {"q": q, "depth": h, "velocity": q / h}


def front_position(sim: "Simulation", *, bed_y: float = 0.0, band: float | None = None,
                   min_neighbors: int = 3) -> float:
    """Largest x [m] of a FLUID particle within ``band`` of the bed elevation (bed_y - band
    <= y <= bed_y + band; default band 2 l0) that has at least ``min_neighbors`` fluid
    particles within re (not a lone splash particle); the flow is taken to advance in +x.
    NaN if no particle qualifies (no water on that bed: water on a lower floor does not
    count)."""
    sim = _check_sim(sim)
    bed_y = _number("bed_y", bed_y)  # type: ignore[assignment]
    _min_neighbors(min_neighbors)
    f = fluid_arrays(sim)
    l0 = sim.params.spacing
    b = _number("band", band, positive=True, allow_none=True) or 2.0 * l0
    sel = (f["y"] <= bed_y + b) & (f["y"] >= bed_y - b)
    if not np.any(sel):
        return math.nan
    pts = np.column_stack([f["x"], f["y"]])
    tree = cKDTree(pts)
    cand = np.nonzero(sel)[0]
    cand = cand[np.argsort(-f["x"][cand])]
    for lo in range(0, cand.size, 256):  # the leading candidates first: the front is usually among them
        part = cand[lo:lo + 256]
        counts = tree.query_ball_point(pts[part], sim.params.re, return_length=True) - 1
        ok = np.nonzero(counts >= min_neighbors)[0]
        if ok.size:
            return float(f["x"][part[ok[0]]])
    return math.nan


def grid_field(sim: "Simulation", name: str, xs: np.ndarray, ys: np.ndarray, *, min_support: float = 0.2) -> np.ndarray:
    """Shepard (kernel) interpolation of a FLUID field ``name`` ("p" [Pa], "u" or "v"
    [m/s]) onto the grid xs x ys; returns an array (len(ys), len(xs)), NaN where the
    fluid weight is below ``min_support * n0``. Raises ParameterError (another name,
    min_support outside (0, 1], more than 4e6 points) or InputArrayError (xs / ys not
    finite numbers or 1-D arrays)."""
    sim = _check_sim(sim)
    if name not in ("p", "u", "v"):
        raise ParameterError(f"grid_field supports p, u, v; got {name!r}")
    gx, gy = _coords(xs, "grid_field xs"), _coords(ys, "grid_field ys")
    if gx.size * gy.size > MAX_GRID_POINTS:
        raise ParameterError(f"grid_field: {gx.size} x {gy.size} points exceed {MAX_GRID_POINTS:.0e}: use a coarser grid")
    min_support = _min_support(min_support)
    f = fluid_arrays(sim)
    X, Y = np.meshgrid(gx, gy)
    out = np.full(X.size, np.nan)
    if len(f["x"]) == 0 or X.size == 0:
        return out.reshape(X.shape)
    P = np.column_stack([X.ravel(), Y.ravel()])
    re = sim.params.re
    tree = cKDTree(np.column_stack([f["x"], f["y"]]))
    for m, nb in enumerate(tree.query_ball_point(P, re)):
        if not nb:
            continue
        nb = np.asarray(nb)
        w = _kernel(np.hypot(f["x"][nb] - P[m, 0], f["y"][nb] - P[m, 1]), re)
        if w.sum() >= min_support * sim.n0:
            out[m] = float(np.sum(w * f[name][nb]) / w.sum())
    return out.reshape(X.shape)


# ============================================================================ recorder
_UNITS = {"p_Pa": "Pa", "level_m": "m", "q_m2_per_s": "m2/s", "depth_m": "m", "velocity_m_per_s": "m/s",
          "x_m": "m", "time_s": "s", "step": "-"}


class _Probe(NamedTuple):
    """One probe of a :class:`ProbeSet`."""

    name: str
    spec: dict[str, Any]  #: its description, in the table's ``attrs["probes"]``
    func: Callable[["Simulation"], dict[str, float]]  #: one sample: column -> value
    sim_check: Callable[["Simulation"], object] | None  #: a check that needs the simulation (at attach)


class ProbeSet:
    """Named probes sampled together on a schedule, as a pandas DataFrame.

    Columns carry their units in the name: ``time_s``, ``step``, ``<name>_p_Pa``
    (:meth:`pressure`), ``<name>_level_m`` (:meth:`level`), ``<name>_q_m2_per_s``,
    ``<name>_depth_m``, ``<name>_velocity_m_per_s`` (:meth:`section`) and ``<name>_x_m``
    (:meth:`front`); ``DataFrame.attrs["units"]`` maps each column to its unit and
    ``attrs["probes"]`` describes the probes. Dry samples are NaN.

    A ProbeSet is a callback: ``probes.attach(sim, Every(dt=0.01))`` (or
    ``sim.add_callback(Every(dt=0.01), probes)``); ``probes.sample(sim)`` records one row.
    Its rows are not part of a checkpoint. Every option is checked when the probe is
    added (ParameterError), not at the first sample, except what needs the simulation:
    that a probe lies inside its domain box, that a strip's half-width is at least l0/2
    and that a section's strip stays clear of the inlet buffers and outlets are checked
    when the ProbeSet is attached and again at the first sample.
    """

    def __init__(self) -> None:
        self._probes: list[_Probe] = []
        self._columns: list[str] = []
        self.rows: list[dict[str, float]] = []

    def _add(self, name: str, spec: dict[str, Any], columns: list[str],
             func: Callable[["Simulation"], dict[str, float]],
             sim_check: Callable[["Simulation"], object] | None = None) -> "ProbeSet":
        if not isinstance(name, str) or not name or not name.replace("_", "").replace("-", "").isalnum():
            raise ParameterError(f"probe name must be a non-empty identifier (letters, digits, _ or -), got {name!r}")
        if any(name == p.name for p in self._probes):
            raise ParameterError(f"probe name {name!r} is already used by another probe: pick another name (the"
                                 " table's attrs['probes'] is keyed by name)")
        taken = set(self._columns) | {"time_s", "step"}
        clash = [c for c in columns if c in taken]
        if clash:
            raise ParameterError(f"probe name {name!r} is already used (column {clash[0]}): pick another name")
        if self.rows:
            raise ParameterError("add probes before the first sample (the table has fixed columns)")
        self._probes.append(_Probe(name, spec, func, sim_check))
        self._columns.extend(columns)
        return self

    def pressure(self, name: str, point: object, *, min_support: float = 0.2,
                 include_walls: bool = True) -> "ProbeSet":
        """Pressure [Pa] at a point (x, y), see :func:`pressure_at`."""
        P = _points(point)
        if P.shape != (1, 2):
            raise InputArrayError(f"a pressure probe takes one point (x, y), got shape {np.shape(point)}")  # type: ignore[call-overload]  # as above
        _min_support(min_support)
        flag("include_walls", include_walls)
        pt = (float(P[0, 0]), float(P[0, 1]))
        col = f"{name}_p_Pa"
        return self._add(name, {"kind": "pressure", "point": pt}, [col],
                         lambda s: {col: float(pressure_at(s, [pt], min_support=min_support,
                                                           include_walls=include_walls)[0])})

    def level(self, name: str, x: float, *, width: float | None = None) -> "ProbeSet":
        """Water level [m] at abscissa x, see :func:`water_level`."""
        xv = _number("level x", x)
        _number("width", width, positive=True, allow_none=True)
        col = f"{name}_level_m"
        return self._add(name, {"kind": "level", "x": xv}, [col],
                         lambda s: {col: float(water_level(s, xv, width=width)[0])},
                         lambda s: _half_width(s, width))

    def section(self, name: str, x: float, *, bed: float | None = None, width: float | None = None) -> "ProbeSet":
        """Discharge [m2/s], depth [m] and mean velocity [m/s] at x, see :func:`section`."""
        xv = _number("section x", x)
        _number("bed", bed, allow_none=True)
        _number("width", width, positive=True, allow_none=True)
        cols = [f"{name}_q_m2_per_s", f"{name}_depth_m", f"{name}_velocity_m_per_s"]

        def f(s: "Simulation") -> dict[str, float]:
            r = section(s, xv, bed=bed, width=width)  # type: ignore[arg-type]  # xv is a number (allow_none is not set)
            return dict(zip(cols, (r["q"], r["depth"], r["velocity"])))

        def check(s: "Simulation") -> None:
            _section_clear_of_boundaries(s, xv, _half_width(s, width))  # type: ignore[arg-type]  # as above

        return self._add(name, {"kind": "section", "x": xv}, cols, f, check)

    def front(self, name: str = "front", *, bed_y: float = 0.0, band: float | None = None,
              min_neighbors: int = 3) -> "ProbeSet":
        """Front position [m], see :func:`front_position`."""
        _number("bed_y", bed_y)
        _number("band", band, positive=True, allow_none=True)
        _min_neighbors(min_neighbors)
        col = f"{name}_x_m"
        return self._add(name, {"kind": "front", "bed_y": float(bed_y)}, [col],
                         lambda s: {col: front_position(s, bed_y=bed_y, band=band, min_neighbors=min_neighbors)})

    @property
    def columns(self) -> list[str]:
        """The column names of :meth:`dataframe`, in order."""
        return ["time_s", "step", *self._columns]

    def _check_on(self, sim: "Simulation") -> None:
        """ParameterError for a probe outside the simulation's domain box (it would read NaN
        forever: a typo, most likely; the box is known only once there is a simulation), and
        for a strip too narrow for its spacing or reaching into an inlet buffer or past an
        outlet (the checks of :func:`water_level` and :func:`section`)."""
        x0, y0, x1, y1 = sim.particles.bounds
        for name, spec, _, _ in self._probes:
            x = spec.get("x", spec.get("point", (None,))[0])
            y = spec.get("point", (None, None))[1]
            if y is None:
                y = spec.get("bed_y")  # a front's bed elevation
            if (x is not None and not x0 <= x <= x1) or (y is not None and not y0 <= y <= y1):
                where = (f"x = {x:g}" if y is None else f"bed_y = {y:g}" if x is None else f"({x:g}, {y:g})")
                raise ParameterError(f"probe {name!r} at {where} lies outside the simulation's domain box"
                                     f" ({x0:g}, {y0:g}, {x1:g}, {y1:g}): it would read NaN at every sample")
        for probe in self._probes:
            if probe.sim_check is None:
                continue
            try:
                probe.sim_check(sim)
            except ParameterError as e:
                raise ParameterError(f"probe {probe.name!r}: {e}") from None

    def sample(self, sim: "Simulation") -> dict[str, float]:
        """Evaluate every probe now and append a row (the first checks that every probe lies
        in the simulation's domain box, ParameterError otherwise)."""
        sim = _check_sim(sim)
        if not self.rows:
            self._check_on(sim)
        row: dict[str, float] = {"time_s": sim.time, "step": sim.step}
        for probe in self._probes:
            row.update(probe.func(sim))
        self.rows.append(row)
        return row

    __call__ = sample

    def attach(self, sim: "Simulation", every: "Every") -> "ProbeSet":
        """Sample ``sim`` on the schedule ``every``: the first row is recorded at the
        start of the next ``sim.run()``, then one row per scheduled step or time.
        Returns the ProbeSet."""
        sim = _check_sim(sim)
        self._check_on(sim)
        sim.add_callback(every, self)  # type: ignore[arg-type]  # a row-returning callback: add_callback ignores the return value
        return self

    def dataframe(self) -> pd.DataFrame:
        """The samples so far (one row per sample, units in the column names)."""
        df = pd.DataFrame(self.rows, columns=self.columns)
        df["step"] = df["step"].astype("int64")
        units = {}
        for c in df.columns:
            units[c] = next((u for suffix, u in _UNITS.items() if c == suffix or c.endswith("_" + suffix)), "")
        df.attrs["units"] = units
        df.attrs["probes"] = {p.name: p.spec for p in self._probes}
        return df
