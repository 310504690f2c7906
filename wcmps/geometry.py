"""Geometry as small composable pieces: fluid regions and wall polylines.

Conventions (see ``docs/architecture.md``): SI units, particles on a square lattice of
spacing ``l0`` with centres at ``origin + (i + 1/2) l0``; a wall polyline lies on the
solid surface with the fluid on its left (walking first -> last vertex); wall particles
sit in the solid at ``(k + 1/2) l0`` behind the surface: layer 0 are WALL particles, the
deeper layers GHOST particles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from .errors import GeometryError, InputArrayError
from .params import integer, real_number

__all__ = [
    "Rectangle",
    "Polygon",
    "Polyline",
    "FluidShape",
    "as_points",
    "distance_to_polyline",
    "signed_distance_to_polyline",
]


def as_points(points: object, name: str = "points", min_points: int = 1) -> np.ndarray:
    """Validate an (M, 2) array of finite float coordinates and return it as float64."""
    try:
        raw = np.asarray(points)
    except (TypeError, ValueError):
        raise InputArrayError(f"{name} must be an (M, 2) array of numbers") from None
    if raw.dtype.kind in "bcSUV":  # flags, complex numbers (NumPy would drop the imaginary part), texts
        raise InputArrayError(f"{name} must be an (M, 2) array of real numbers, got dtype {raw.dtype}")
    try:
        a = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputArrayError(f"{name} must be an (M, 2) array of numbers") from None
    if a.ndim != 2 or a.shape[1] != 2:
        raise InputArrayError(f"{name} must have shape (M, 2), got {a.shape}")
    if a.shape[0] < min_points:
        raise InputArrayError(f"{name} needs at least {min_points} points, got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise InputArrayError(f"{name} contains NaN or inf")
    if a.size and float(np.max(np.abs(a))) > MAX_COORDINATE:
        raise InputArrayError(f"{name} has coordinates beyond {MAX_COORDINATE:g} m: give them in metres near the origin")
    return a


#: Largest coordinate magnitude accepted [m] (squares must not overflow).
MAX_COORDINATE = 1e9


def _real(value: object, name: str) -> float:
    return real_number(name, value, GeometryError)


def _velocity(value: object) -> tuple[float, float]:
    """Validate an initial velocity (u, v) [m/s]: a pair of finite numbers."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise GeometryError(f"velocity must be a pair (u, v) of numbers in m/s, got {value!r}") from None
    if a.shape != (2,):
        raise GeometryError(f"velocity must be a pair (u, v) in m/s, got {value!r}")
    if not np.all(np.isfinite(a)):
        raise GeometryError(f"velocity must be finite, got {value!r}")
    return (float(a[0]), float(a[1]))


def _points_in_polygon(px: np.ndarray, py: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule point-in-polygon test, vectorised over points."""
    inside = np.zeros(px.shape, dtype=bool)
    xv, yv = poly[:, 0], poly[:, 1]
    n = len(poly)
    j = n - 1
    for i in range(n):
        xi, yi, xj, yj = xv[i], yv[i], xv[j], yv[j]
        cond = (yi > py) != (yj > py)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            xcross = (xj - xi) * (py - yi) / (yj - yi) + xi
        inside ^= cond & (px < xcross)
        j = i
    return inside


def _lattice(bounds: tuple[float, float, float, float], l0: float,
             origin: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    x0, y0, x1, y1 = bounds
    ox, oy = origin
    # the count in floating point first: at a spacing so small that (x - ox) / l0 overflows
    # to inf, floor() below would raise OverflowError instead of the message
    # (Python floats: NumPy scalars would warn of the overflow)
    if not (float(x1 - x0) / l0 + 2) * (float(y1 - y0) / l0 + 2) <= 5e7:
        raise GeometryError("fluid region holds more than 5e7 lattice points: increase the spacing")
    i0 = math.floor((x0 - ox) / l0) - 1
    i1 = math.ceil((x1 - ox) / l0) + 1
    j0 = math.floor((y0 - oy) / l0) - 1
    j1 = math.ceil((y1 - oy) / l0) + 1
    if (i1 - i0) * (j1 - j0) > 5e7:
        raise GeometryError("fluid region holds more than 5e7 lattice points: increase the spacing")
    xs = ox + (np.arange(i0, i1) + 0.5) * l0
    ys = oy + (np.arange(j0, j1) + 0.5) * l0
    X, Y = np.meshgrid(xs, ys)
    return X.ravel(), Y.ravel()


@dataclass(frozen=True)
class Rectangle:
    """Axis-aligned fluid rectangle [x0, x1] x [y0, y1] [m] with an optional initial
    velocity (u, v) [m/s]. Raises GeometryError for corners that are not finite numbers,
    x1 <= x0 or y1 <= y0, or a velocity that is not a finite pair."""

    x0: float
    y0: float
    x1: float
    y1: float
    velocity: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        raw = (self.x0, self.y0, self.x1, self.y1)
        vals = tuple(_real(v, "rectangle corner") for v in raw)
        if not all(math.isfinite(v) for v in vals):
            raise GeometryError(f"rectangle corners must be finite, got {raw}")
        if not (vals[2] > vals[0] and vals[3] > vals[1]):
            raise GeometryError(f"rectangle needs x1 > x0 and y1 > y0, got {raw}: swap or fix the corners")
        for name, v in zip(("x0", "y0", "x1", "y1"), vals):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "velocity", _velocity(self.velocity))

    def polygon(self) -> np.ndarray:
        return np.array([[self.x0, self.y0], [self.x1, self.y0], [self.x1, self.y1], [self.x0, self.y1]])

    def fill(self, l0: float, origin: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        return Polygon(self.polygon(), velocity=self.velocity).fill(l0, origin)


@dataclass(frozen=True, eq=False)
class Polygon:
    """Fluid region bounded by a simple polygon: (M, 2) vertices [m] in boundary order
    (either orientation, closed implicitly; a repeated closing vertex is dropped), filled
    by the even-odd rule, with an optional initial velocity (u, v) [m/s].

    Raises InputArrayError (not an (M, 2) array of numbers, fewer than 3 points, NaN/inf,
    |coordinate| > 1e9 m) or GeometryError (fewer than 3 vertices without the closing
    one, zero area, two edges that cross, a bad velocity), at any vertex count.
    """

    vertices: np.ndarray
    velocity: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        v = as_points(self.vertices, "polygon vertices", min_points=3)
        scale = max(float(np.ptp(v[:, 0])), float(np.ptp(v[:, 1])), 1e-300)
        if float(np.hypot(*(v[0] - v[-1]))) <= 1e-12 * scale:  # closed explicitly
            v = v[:-1]
        if len(v) < 3:
            raise GeometryError("a polygon needs at least 3 distinct vertices")
        if _self_intersects(v):
            raise GeometryError("polygon is self-intersecting: give its vertices in boundary order")
        d = v - v[0]  # about the first vertex: far from the origin the shoelace sum cancels
        area = 0.5 * float(np.sum(d[:, 0] * np.roll(d[:, 1], -1) - np.roll(d[:, 0], -1) * d[:, 1]))
        if abs(area) <= 1e-14 * max(1.0, float(np.ptp(v[:, 0]) * np.ptp(v[:, 1]))):
            raise GeometryError("polygon has zero area (collinear or degenerate vertices): give at least"
                                " three vertices that enclose a region")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "velocity", _velocity(self.velocity))

    def polygon(self) -> np.ndarray:
        return self.vertices

    def fill(self, l0: float, origin: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        v = self.vertices
        bounds = (v[:, 0].min(), v[:, 1].min(), v[:, 0].max(), v[:, 1].max())
        X, Y = _lattice(bounds, l0, origin)
        keep = _points_in_polygon(X, Y, v)
        return np.column_stack([X[keep], Y[keep]])


FluidShape = Rectangle | Polygon

#: The most particle layers a wall may ask for (re/l0 <= 8 needs at most 8).
MAX_WALL_LAYERS = 16


def _crossing(a: np.ndarray, b: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Whether segment i (a[i] -> b[i]) and segment j properly cross (each meets the other
    strictly inside; parallel or merely touching segments do not count)."""
    p, r = a[i], b[i] - a[i]
    s = b[j] - a[j]
    rxs = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    qp = a[j] - p
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = (qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]) / rxs
        u = (qp[:, 0] * r[:, 1] - qp[:, 1] * r[:, 0]) / rxs
    return (np.abs(rxs) > 1e-15) & (t > 1e-12) & (t < 1 - 1e-12) & (u > 1e-12) & (u < 1 - 1e-12)


_PAIR_CHUNK = 1 << 20


def _self_intersects(v: np.ndarray) -> bool:
    """Whether two non-adjacent edges of the closed polygon ``v`` cross. Sweep and prune:
    the edges sorted by the lower end of their extent along one axis (the one that gives
    fewer candidate pairs), each tested only against the edges whose extent overlaps its
    own along both axes, so an outline of many vertices costs about its vertex count."""
    n = len(v)
    if n < 4:
        return False
    a = v
    b = np.roll(v, -1, axis=0)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    best = None
    for ax in (0, 1):
        order = np.argsort(lo[:, ax], kind="stable")
        ends = np.searchsorted(lo[order, ax], hi[order, ax], side="right")
        counts = np.maximum(ends - np.arange(n) - 1, 0)  # sorted edges k in (i, ends_i) overlap edge i
        total = int(counts.sum())
        if best is None or total < best[0]:
            best = (total, ax, order, counts)
    _, ax, order, counts = best  # type: ignore[misc]  # set by the loop, which runs for both axes
    other = 1 - ax
    cum = np.concatenate([[0], np.cumsum(counts)])
    first = 0
    while first < n:  # chunks of sorted edges with at most about _PAIR_CHUNK candidate pairs
        last = int(np.searchsorted(cum, cum[first] + _PAIR_CHUNK, side="right")) - 1
        last = min(max(last, first + 1), n)
        c = counts[first:last]
        rows = np.repeat(np.arange(first, last), c)
        if rows.size:
            offs = np.arange(rows.size) - np.repeat(cum[first:last] - cum[first], c)
            i, j = order[rows], order[rows + 1 + offs]
            keep = (lo[i, other] <= hi[j, other]) & (lo[j, other] <= hi[i, other])
            d = np.abs(i - j)
            keep &= (d != 1) & (d != n - 1)  # neighbouring edges share a vertex
            i, j = i[keep], j[keep]
            if i.size and np.any(_crossing(a, b, i, j)):
                return True
        first = last
    return False


def _is_loop(v: np.ndarray) -> bool:
    """A polyline whose last vertex is its first (at least three distinct vertices)."""
    return len(v) >= 4 and bool(np.array_equal(v[0], v[-1]))


def _wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles (radians) wrapped into (-pi, pi]."""
    return np.angle(np.exp(1j * a))


def _segment_angles(v: np.ndarray) -> np.ndarray:
    """Direction (radians) of each segment of a polyline's vertices (M, 2)."""
    seg = np.diff(v, axis=0)
    return np.arctan2(seg[:, 1], seg[:, 0])


def _vertex_turns(v: np.ndarray) -> np.ndarray:
    """Signed turn (radians, > 0 to the left) at each interior vertex of a polyline's
    vertices (M, 2): M - 2 values, the one at ``v[i + 1]`` from segment i to segment i + 1."""
    return _wrap_angle(np.diff(_segment_angles(v)))


def _segment_distances(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For points P (M,2) and segments A->B (S,2): distance (M,S), param t (M,S), cross (M,S)."""
    d = B - A
    L2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
    rx = P[:, None, 0] - A[None, :, 0]
    ry = P[:, None, 1] - A[None, :, 1]
    t = np.clip((rx * d[None, :, 0] + ry * d[None, :, 1]) / L2[None, :], 0.0, 1.0)
    qx = rx - t * d[None, :, 0]
    qy = ry - t * d[None, :, 1]
    dist = np.hypot(qx, qy)
    # cross > 0: point on the left (fluid) side of the segment direction
    cross = d[None, :, 0] * ry - d[None, :, 1] * rx
    return dist, t, cross


#: The most point-segment pairs one chunk of the distance functions holds (each pair takes
#: about eight float64 temporaries: 2**21 pairs are about 130 MB). A wall of many vertices
#: gets proportionally fewer points per chunk (each point's distance is its own, so the chunk
#: size does not change a result); before, 2048 points per chunk took 1.3 GB on a wall of
#: 9000 vertices and would have taken 14 GB on one of 1e5.
_MAX_CHUNK_PAIRS = 1 << 21


def _chunk_rows(chunk: int, segments: int) -> int:
    """Points per chunk: at most ``chunk``, and at most _MAX_CHUNK_PAIRS pairs."""
    return max(1, min(chunk, _MAX_CHUNK_PAIRS // max(segments, 1)))


def distance_to_polyline(points: np.ndarray, poly: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Unsigned distance from each point to a polyline."""
    out = np.empty(len(points))
    A, B = poly[:-1], poly[1:]
    chunk = _chunk_rows(chunk, len(A))
    for s in range(0, len(points), chunk):
        dist, _, _ = _segment_distances(points[s:s + chunk], A, B)
        out[s:s + chunk] = dist.min(axis=1)
    return out


def signed_distance_to_polyline(points: np.ndarray, poly: np.ndarray, chunk: int = 2048, *,
                                with_ends: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Distance to a polyline, positive on the solid (right) side, negative on the fluid side.

    Points whose nearest polyline point is a vertex take the side from the pseudo-normal
    (the sum of the adjacent segments' unit normals). Beyond the ends the sign follows the
    end segment; a closed polyline (last vertex the first) has no ends, its first and last
    segments meet at that vertex. With ``with_ends``, also whether each point's nearest
    polyline point is an end of an open polyline (where its side is a guess).
    """
    A, B = poly[:-1], poly[1:]
    d = B - A
    L = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)
    nr = np.column_stack([d[:, 1] / L, -d[:, 0] / L])  # right (solid) normals of segments
    closed = _is_loop(poly)
    out = np.empty(len(points))
    end = np.zeros(len(points), dtype=bool)
    chunk = _chunk_rows(chunk, len(A))
    for s in range(0, len(points), chunk):
        P = points[s:s + chunk]
        dist, t, _ = _segment_distances(P, A, B)
        k = np.argmin(dist, axis=1)
        dmin = dist[np.arange(len(P)), k]
        tk = t[np.arange(len(P)), k]
        n = nr[k].copy()
        at_start = (tk <= 1e-12) & (k > 0)
        at_end = (tk >= 1 - 1e-12) & (k < len(A) - 1)
        n[at_start] += nr[k[at_start] - 1]
        n[at_end] += nr[k[at_end] + 1]
        if closed:
            n[(tk <= 1e-12) & (k == 0)] += nr[-1]
            n[(tk >= 1 - 1e-12) & (k == len(A) - 1)] += nr[0]
        foot = A[k] + tk[:, None] * d[k]
        side = np.sum((P - foot) * n, axis=1)
        sign = np.where(side >= 0, 1.0, -1.0)
        out[s:s + chunk] = sign * dmin
        if not closed:
            end[s:s + chunk] = ((tk <= 1e-12) & (k == 0)) | ((tk >= 1 - 1e-12) & (k == len(A) - 1))
    return (out, end) if with_ends else out


@dataclass(frozen=True, eq=False)
class Polyline:
    """A wall on the solid surface, fluid on the left (``fluid_side="left"``) or right.

    ``layers`` of solid particles are generated behind it (None: enough for the kernel,
    chosen by the scene from re/l0). ``corner_angle`` (degrees) is the turn above which a
    vertex is treated as a sharp corner (offset layers are not blended across it).

    Consecutive duplicate vertices are dropped. With ``fluid_side="right"`` the vertices
    are stored reversed (``vertices`` and ``oriented`` both have the fluid on the left).
    Raises InputArrayError (bad vertex array) or GeometryError (fewer than 2 distinct
    vertices, bad fluid_side, layers not an integer in 1..16 or None, corner_angle not in
    (0, 120]).
    """

    vertices: np.ndarray
    fluid_side: Literal["left", "right"] = "left"
    layers: int | None = None
    corner_angle: float = 25.0

    def __post_init__(self) -> None:
        v = as_points(self.vertices, "polyline vertices", min_points=2)
        keep = np.ones(len(v), dtype=bool)
        keep[1:] = np.hypot(*(np.diff(v, axis=0).T)) > 1e-12
        v = v[keep]
        if len(v) < 2:
            raise GeometryError("a wall polyline needs at least two distinct vertices")
        if self.fluid_side not in ("left", "right"):
            raise GeometryError(f"fluid_side must be 'left' or 'right', got {self.fluid_side!r}")
        if self.fluid_side == "right":
            v = v[::-1].copy()
        extent = float(np.max(np.ptp(v, axis=0)))
        if len(v) >= 4 and float(np.hypot(*(v[-1] - v[0]))) <= 1e-9 * extent:
            v[-1] = v[0]  # a loop: its ends are one vertex
        if len(v) >= 3:
            turn = np.abs(_vertex_turns(v))
            if np.any(turn > math.pi - 1e-6):
                i = int(np.argmax(turn > math.pi - 1e-6)) + 1
                raise GeometryError(
                    f"the wall polyline turns back on itself at ({v[i, 0]:.6g}, {v[i, 1]:.6g}) (its next segment"
                    " runs back along the previous one): remove the back-and-forth vertices; a plate of zero"
                    " thickness has no solid behind either face, draw its two faces at least one spacing apart")
        if self.layers is not None and ((n := integer(self.layers)) is None or not 1 <= n <= MAX_WALL_LAYERS):
            raise GeometryError(
                f"layers must be an integer in 1..{MAX_WALL_LAYERS} or None (enough for the kernel),"
                f" got {self.layers!r}")
        if self.layers is not None:
            object.__setattr__(self, "layers", int(self.layers))
        ca = _real(self.corner_angle, "corner_angle")
        if not (0.0 < ca <= 120.0):
            # above 120 degrees the limited miter would pull a blended vertex's offsets in front
            # of the l0/2 depth the wall layers keep, and the first layer would be dropped
            raise GeometryError(f"corner_angle must be in (0, 120] degrees (25 usual; a sharper turn is always"
                                f" a corner), got {self.corner_angle!r}")
        object.__setattr__(self, "corner_angle", ca)
        object.__setattr__(self, "vertices", v)

    @property
    def oriented(self) -> np.ndarray:
        """Vertices ordered with the fluid on the left."""
        return self.vertices

    @property
    def closed(self) -> bool:
        """Whether the last vertex is the first: a loop, whose closing vertex gets its
        corner like any other (``Scene.add_box(closed_top=True)``)."""
        return _is_loop(self.vertices)

    def solid_particles(self, l0: float, layers: int) -> tuple[np.ndarray, np.ndarray]:
        """Solid particle positions behind the surface and their layer index (0 = wall)."""
        v = self.vertices
        length = float(np.sum(np.hypot(*(np.diff(v, axis=0).T))))
        if length / l0 * layers > 5e7:
            raise GeometryError(
                f"a wall of length {length:.6g} m at spacing {l0:g} m needs more than 5e7 particles:"
                " increase the spacing or shorten the wall")
        pieces: list[np.ndarray] = []
        lay: list[np.ndarray] = []
        closed = self.closed
        seg = np.diff(v, axis=0)
        ang = _segment_angles(v)
        smooth_loop = False
        if closed:
            # the joint where the loop closes is a vertex like the others: start the loop at a
            # sharp vertex (its last turn, back to the first segment, is then that vertex's),
            # or, with none, offset it as one smooth run whose ends blend into each other
            turns = _wrap_angle(np.roll(ang, -1) - ang)  # at v[i+1], seg i -> seg i+1 (mod n)
            sharp_at = np.nonzero(np.abs(turns) > math.radians(self.corner_angle))[0]
            if len(sharp_at):
                j = int(sharp_at[-1]) + 1  # that vertex's index
                v = np.concatenate([v[j:-1], v[:j], v[j:j + 1]]) if j < len(v) - 1 else v
                seg = np.diff(v, axis=0)
                ang = _segment_angles(v)
            else:
                smooth_loop = True
        turn = _wrap_angle(np.diff(ang))  # >0 left turn (solid convex corner)
        sharp = np.abs(turn) > math.radians(self.corner_angle)
        corners = [(i, turn[i], seg[i], seg[i + 1], v[i + 1]) for i in np.nonzero(sharp & (turn > 0))[0]]
        if closed and not smooth_loop:
            close_turn = float(_wrap_angle(ang[0] - ang[-1]))
            if close_turn > 0:
                corners.append((-1, close_turn, seg[-1], seg[0], v[0]))  # type: ignore[arg-type]  # -1: the closing vertex, an index like the others
        # split into smooth runs at sharp vertices
        breaks = [0] + [i + 1 for i in np.nonzero(sharp)[0]] + [len(v) - 1]
        for a, b in zip(breaks[:-1], breaks[1:]):
            run = v[a:b + 1]
            for k in range(layers):
                pts = _offset_and_sample(run, (k + 0.5) * l0, l0, closed=smooth_loop)
                pieces.append(pts)
                lay.append(np.full(len(pts), k))
        # fill the wedges at sharp left turns (the solid corner is convex there)
        for _, tk, s1, s2, V in corners:
            t1 = s1 / np.hypot(*s1)
            t2 = s2 / np.hypot(*s2)
            pts, kk = _corner_wedge(V, t1, t2, tk, l0, layers)
            pieces.append(pts)
            lay.append(kk)
        P = np.concatenate(pieces) if pieces else np.zeros((0, 2))
        K = np.concatenate(lay) if lay else np.zeros(0, dtype=int)
        return P, K


def _miter(n1: np.ndarray, n2: np.ndarray) -> np.ndarray:
    """Offset directions at vertices between unit normals n1 and n2 (rows): the miter, limited."""
    m = n1 + n2
    m /= np.maximum(np.hypot(m[:, 0], m[:, 1]), 1e-300)[:, None]
    cos_half = np.sum(m * n2, axis=1)
    return m / np.maximum(cos_half, 0.5)[:, None]


def _offset_and_sample(run: np.ndarray, d: float, l0: float, closed: bool = False) -> np.ndarray:
    """Offset a smooth run of a polyline by d to its right and sample it every ~l0 (a
    closed run, its last vertex its first, blends its ends into each other)."""
    seg = np.diff(run, axis=0)
    L = np.hypot(seg[:, 0], seg[:, 1])
    nr = np.column_stack([seg[:, 1] / L, -seg[:, 0] / L])
    vn = np.zeros_like(run)
    vn[0] = nr[0]
    vn[-1] = nr[-1]
    if len(run) > 2:
        vn[1:-1] = _miter(nr[:-1], nr[1:])
    if closed:
        vn[0] = vn[-1] = _miter(nr[-1:], nr[:1])[0]
    off = run + d * vn
    oseg = np.diff(off, axis=0)
    oL = np.hypot(oseg[:, 0], oseg[:, 1])
    # a segment whose offset reversed (curvature radius < d on the solid side) is dropped
    good = np.sum(oseg * seg, axis=1) > 0
    oL = np.where(good, oL, 0.0)
    s = np.concatenate([[0.0], np.cumsum(oL)])
    total = s[-1]
    if total <= 1e-12:
        return off[:1]
    n = max(1, int(round(total / l0)))
    st = (np.arange(n) + 0.5) * total / n
    x = np.interp(st, s, off[:, 0])
    y = np.interp(st, s, off[:, 1])
    return np.column_stack([x, y])


def _corner_wedge(V: np.ndarray, t1: np.ndarray, t2: np.ndarray, turn: float, l0: float,
                  layers: int) -> tuple[np.ndarray, np.ndarray]:
    n1 = np.array([t1[1], -t1[0]])
    n2 = np.array([t2[1], -t2[0]])
    if abs(turn - math.pi / 2) < 1e-6:
        # right-angle corner: the square block of the lattice, n1 = -t2 direction etc.
        pts, kk = [], []
        for i in range(layers):
            for j in range(layers):
                pts.append(V + (i + 0.5) * l0 * n1 + (j + 0.5) * l0 * n2 - 0.0)
                kk.append(max(i, j))
        # for a 90 degree left turn n1 = t2 reversed... map the block into the wedge
        P = np.array(pts)
        # keep only points in the wedge (behind neither segment's layers): both
        # projections along the outgoing/incoming tangents point away from the segments
        keep = (np.dot(P - V, t1) > 0) & (np.dot(P - V, -t2) > 0)
        return P[keep], np.array(kk)[keep]
    pts, kk = [], []
    a1 = math.atan2(n1[1], n1[0])
    for k in range(layers):
        r = (k + 0.5) * l0
        m = int(round(r * turn / l0))
        for q in range(m):
            a = a1 + (q + 0.5) * turn / m
            pts.append(V + r * np.array([math.cos(a), math.sin(a)]))
            kk.append(k)
    if not pts:
        return np.zeros((0, 2)), np.zeros(0, dtype=int)
    return np.array(pts), np.array(kk)
