"""Small composable geometry builders that return wall polylines.

Conventions (see ``docs/architecture.md``): a polyline is a ``numpy.ndarray`` of
shape ``(M, 2)``, float64, vertices in metres, x to the right and y up. Vertices are
ordered so that the *fluid lies on the left* when walking from the first vertex to
the last: a bed drawn upstream to downstream (+x) has its fluid above.

This module imports only NumPy and the standard library, so it can be loaded by
path (``importlib.util.spec_from_file_location``) before the compiled extension
``wcmps._core`` exists. For the same reason invalid arguments raise ``ValueError``
(not the wcmps error types). The x arguments of :func:`wes_downstream_profile` and
:func:`wes_crest_elevation` must be finite (NaN is not checked), and
:func:`offset_polyline` needs ``miter_limit >= 1``.

Contents
--------
Primitives
    :func:`line`, :func:`arc`, :func:`function_graph`, :func:`concat`,
    :func:`resample`, :func:`polyline_from_segments`, :func:`offset_polyline`.
Measurements
    :func:`polyline_length`, :func:`segment_lengths`, :func:`tangent_angles`,
    :func:`turning_angles`, :func:`left_normals`.
Structures
    :func:`wes_ogee_crest` (with :func:`wes_ogee_key_points`,
    :func:`wes_downstream_profile`, :func:`wes_crest_elevation`) and
    :func:`broad_crested_weir`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence

import numpy as np

__all__ = [
    "WES_EXPONENT",
    "WES_K",
    "WES_UPSTREAM_RADII",
    "WES_UPSTREAM_X",
    "WES_UPSTREAM_FACE_X",
    "WES_UPSTREAM_FACE_DEPTH",
    "line",
    "arc",
    "function_graph",
    "concat",
    "resample",
    "polyline_from_segments",
    "offset_polyline",
    "polyline_length",
    "segment_lengths",
    "tangent_angles",
    "turning_angles",
    "left_normals",
    "wes_downstream_profile",
    "wes_crest_elevation",
    "wes_ogee_key_points",
    "wes_ogee_crest",
    "broad_crested_weir",
]

# ---------------------------------------------------------------------------
# WES standard spillway crest constants (all lengths in units of the design head Hd)
# ---------------------------------------------------------------------------
#: Exponent n of the downstream profile x^n = K Hd^(n-1) y (USACE HDC 111-1, vertical
#: upstream face: n = 1.85, K = 2.0; USBR Design of Small Dams 1987, ch. 9).
WES_EXPONENT = 1.85
#: Coefficient K of the downstream profile (vertical upstream face).
WES_K = 2.0
#: Radii R1, R2, R3 of the three-radius upstream quadrant for a vertical upstream
#: face, R/Hd (USACE HDC 111-2/1 revised, after Murphy 1973, WES Misc. Paper H-73-5;
#: also EM 1110-2-1603, 1990).
WES_UPSTREAM_RADII = (0.50, 0.20, 0.04)
#: x-distances upstream of the apex at which the R1, R2, R3 arcs end, x/Hd (same
#: source): 0.175, 0.276 and 0.2818 (the last one is where R3 meets the vertical face).
WES_UPSTREAM_X = (0.175, 0.276, 0.2818)
#: x-distance of the vertical upstream face from the apex, x/Hd (= WES_UPSTREAM_X[2];
#: it also follows exactly from the radii and the first two x-extents).
WES_UPSTREAM_FACE_X = 0.2818
#: Depth below the apex at which the quadrant meets the vertical face, y/Hd (literature
#: value 0.136; the tangent construction gives 0.1359945).
WES_UPSTREAM_FACE_DEPTH = 0.136

_FloatPair = Sequence[float] | np.ndarray


# ---------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------
def _finite(value, name: str) -> float:
    # text and booleans are refused: float("2") and float(True) would read them as numbers
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _positive(value, name: str) -> float:
    v = _finite(value, name)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def _non_negative(value, name: str) -> float:
    v = _finite(value, name)
    if v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def _point(p, name: str) -> np.ndarray:
    a = np.asarray(p, dtype=float)
    if a.shape != (2,):
        raise ValueError(f"{name} must be a 2D point (x, y), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a!r}")
    return a


def _as_polyline(poly, name: str = "poly", min_points: int = 2) -> np.ndarray:
    a = np.asarray(poly, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"{name} must have shape (M, 2), got {a.shape}")
    if a.shape[0] < min_points:
        raise ValueError(f"{name} needs at least {min_points} vertices, got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite coordinates")
    return a


def _slope_ratio(slope, name: str) -> float:
    """Return H/V for a slope given as ``(H, V)`` or as the number ``m`` of ``m H : 1 V``."""
    if isinstance(slope, np.ndarray) and slope.ndim == 0:
        slope = slope.item()  # a NumPy scalar array is its number
    if isinstance(slope, (tuple, list, np.ndarray)):
        if len(slope) != 2:
            raise ValueError(f"{name} must be (H, V) or a number m (m H : 1 V), got {slope!r}")
        h = _finite(slope[0], f"{name} H")
        v = _finite(slope[1], f"{name} V")
        if h <= 0.0 or v <= 0.0:
            raise ValueError(f"{name} must have H > 0 and V > 0 (H:V), got {slope!r}")
        return h / v
    m = _finite(slope, name)
    if m <= 0.0:
        raise ValueError(f"{name} (m H : 1 V) must be > 0, got {slope!r}")
    return m


MAX_PIECES = 5_000_000
"""The most segments one primitive (a line, an arc, a function graph, one resampled segment)
makes: far more than a wall at any spacing a 2D run can afford, and it keeps an extreme
argument (a slope of 1e6 H : 1 V) from filling memory. A builder that joins several
primitives (the WES crest) can return a few times this many."""


def _count(value, name: str, minimum: int) -> int:
    """An integer count >= ``minimum`` (an integral float is accepted)."""
    ok = isinstance(value, (int, np.integer, float, np.floating)) and not isinstance(value, (bool, np.bool_))
    if not ok or not float(value).is_integer() or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_pieces(pieces: int, what: str) -> int:
    if pieces > MAX_PIECES:
        raise ValueError(f"{what} would need {pieces:.3g} segments (more than {MAX_PIECES:.0e}): increase"
                         " max_segment or check the lengths and slopes given")
    return pieces


def _n_pieces(length: float, max_segment: float | None, n_min: int = 1) -> int:
    n = max(int(n_min), 1)
    if max_segment is not None and length > 0.0:
        need = length / max_segment * (1.0 - 1e-12)
        if not need <= MAX_PIECES:
            _check_pieces(int(min(need, 1e300)) + 1, f"a segment {length:.6g} m long at max_segment {max_segment:.6g} m")
        n = max(n, int(math.ceil(need)))
    return _check_pieces(n, "the polyline")


# ---------------------------------------------------------------------------
# primitives
# ---------------------------------------------------------------------------
def line(p0: _FloatPair, p1: _FloatPair, n: int | None = None, *,
         max_segment: float | None = None) -> np.ndarray:
    """Straight segment from ``p0`` to ``p1`` as ``n`` equally spaced vertices.

    ``n`` counts vertices (both ends included, ``n >= 2``); with ``max_segment`` the
    number is raised until consecutive vertices are at most ``max_segment`` apart.
    Default: the two end points only.
    """
    a = _point(p0, "p0")
    b = _point(p1, "p1")
    if n is not None:
        n = _count(n, "n", 2)
    if max_segment is not None:
        max_segment = _positive(max_segment, "max_segment")
    pieces = _n_pieces(float(np.hypot(*(b - a))), max_segment, (n - 1) if n else 1)
    t = np.linspace(0.0, 1.0, pieces + 1)[:, None]
    out = a[None, :] + t * (b - a)[None, :]  # exact on axis-parallel segments
    out[0], out[-1] = a, b
    return out


def arc(center: _FloatPair, radius: float, theta0: float, theta1: float,
        max_segment: float | None = None, *, n: int | None = None) -> np.ndarray:
    """Circular arc ``center + radius (cos t, sin t)`` for t from ``theta0`` to ``theta1``.

    Angles in radians; the arc runs counter-clockwise when ``theta1 > theta0`` and
    clockwise otherwise. Both end points are included; consecutive vertices are at most
    ``max_segment`` apart (chord length ``2 R sin(dt/2)``) and there are at least ``n``
    segments (default 1). Without ``max_segment`` and ``n`` the arc is a single chord
    (its two end points; refused for a sweep of pi or more): give ``max_segment`` (e.g. the
    particle spacing) for a curve.
    """
    c = _point(center, "center")
    r = _positive(radius, "radius")
    t0 = _finite(theta0, "theta0")
    t1 = _finite(theta1, "theta1")
    if max_segment is not None:
        max_segment = _positive(max_segment, "max_segment")
    if n is not None:
        n = _count(n, "n", 1)
    sweep = abs(t1 - t0)
    if max_segment is None and n is None and sweep >= math.pi:
        # a single chord of a half circle or more is no curve (of a full circle, one point)
        raise ValueError(f"an arc sweeping {sweep:.4g} rad (at least pi) needs max_segment or n: its single"
                         " chord would not be a curve")
    pieces = _check_pieces(max(n or 1, 1), "the arc")
    if max_segment is not None and sweep > 0.0:
        if max_segment >= 2.0 * r:
            need = sweep / math.pi
        else:
            dt = 2.0 * math.asin(max_segment / r / 2.0)  # not / (2 r): 2 r overflows for r near 1e308
            need = sweep / dt * (1.0 - 1e-12) if dt > 0.0 else math.inf
        if not need <= MAX_PIECES:
            _check_pieces(int(min(need, 1e300)) + 1, f"an arc of radius {r:.6g} m sweeping {sweep:.6g} rad")
        pieces = max(pieces, int(math.ceil(need)))
    t = np.linspace(t0, t1, pieces + 1)
    return np.column_stack([c[0] + r * np.cos(t), c[1] + r * np.sin(t)])


def function_graph(f: Callable[[np.ndarray], np.ndarray], x0: float, x1: float,
                   max_segment: float, *, n: int = 1, oversample: int = 4000) -> np.ndarray:
    """Vertices ``(x, f(x))`` of a graph from ``x0`` to ``x1``, near-uniform in arc length.

    Every vertex lies exactly on the curve (y is evaluated from the sampled x); the
    chord between consecutive vertices is at most ``max_segment``; at least ``n``
    segments. ``f`` must be vectorised (accept and return arrays). ``x1 < x0`` walks
    the graph in the -x direction.
    """
    a = _finite(x0, "x0")
    b = _finite(x1, "x1")
    if a == b:
        raise ValueError("x0 and x1 must differ")
    ms = _positive(max_segment, "max_segment")
    n = _count(n, "n", 1)
    oversample = _count(oversample, "oversample", 1)
    xs = np.linspace(a, b, max(oversample, 16) + 1)
    ys = np.asarray(f(xs), dtype=float)
    if ys.shape != xs.shape or not np.all(np.isfinite(ys)):
        raise ValueError("f must be vectorised and finite on [x0, x1]")
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(xs), np.diff(ys)))])
    pieces = _n_pieces(float(s[-1]), ms, n)
    for _ in range(64):
        xk = np.interp(np.linspace(0.0, s[-1], pieces + 1), s, xs)
        xk[0], xk[-1] = a, b
        pts = np.column_stack([xk, np.asarray(f(xk), dtype=float)])
        if np.max(np.hypot(*np.diff(pts, axis=0).T)) <= ms:
            return pts
        pieces = _check_pieces(int(math.ceil(pieces * 1.05)) + 1, "the function graph")
    # the arc length measured on the oversampled grid missed how fast f varies (a cusp, or
    # oscillations finer than the grid): the chords stay longer than max_segment
    raise ValueError(f"function_graph: f varies faster than its {oversample}-point sampling of [x0, x1] can"
                     " measure (a cusp or fine oscillations): raise oversample, or split the graph there")


def concat(*pieces, tol: float | None = None) -> np.ndarray:
    """Join polylines end to start, dropping consecutive duplicate vertices.

    Two consecutive vertices closer than ``tol`` (default ``1e-9`` times the size of
    the bounding box, at least ``1e-12``) are merged, keeping the first. Pieces whose
    ends do not meet are joined by a straight segment. Accepts arrays or sequences of
    points; a single ``(2,)`` point is allowed as a piece.
    """
    arrays = []
    for i, p in enumerate(pieces):
        a = np.asarray(p, dtype=float)
        if a.ndim == 1:
            a = a.reshape(1, -1)
        if a.ndim != 2 or a.shape[1] != 2:
            raise ValueError(f"piece {i} must have shape (M, 2), got {a.shape}")
        if a.shape[0] and not np.all(np.isfinite(a)):
            raise ValueError(f"piece {i} contains non-finite coordinates")
        if a.shape[0]:
            arrays.append(a)
    if not arrays:
        return np.empty((0, 2))
    allp = np.vstack(arrays)
    if tol is None:
        span = float(np.max(np.ptp(allp, axis=0))) if len(allp) > 1 else 0.0
        tol = max(1e-9 * span, 1e-12)
    else:
        tol = _non_negative(tol, "tol")
    keep = [allp[0]]
    for p in allp[1:]:
        if math.hypot(p[0] - keep[-1][0], p[1] - keep[-1][1]) > tol:
            keep.append(p)
    return np.array(keep, dtype=float)


def resample(poly, max_segment: float) -> np.ndarray:
    """Subdivide every segment into equal parts at most ``max_segment`` long.

    All original vertices (and so all corners) are kept.
    """
    p = _as_polyline(poly)
    ms = _positive(max_segment, "max_segment")
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:]):
        k = _n_pieces(float(math.hypot(*(b - a))), ms)
        t = np.linspace(0.0, 1.0, k + 1)[1:, None]
        seg = a[None, :] + t * (b - a)[None, :]
        seg[-1] = b
        out.append(seg)
    return np.vstack(out)


def polyline_from_segments(start: _FloatPair, segments: Iterable[Sequence], *,
                           heading: float = 0.0,
                           max_segment: float | None = None) -> np.ndarray:
    """Build a polyline "turtle"-style from a start point and a list of segments.

    ``heading`` is the initial direction of travel in radians (0 = +x). Segments:

    - ``("to", (x, y))``: straight line to an absolute point;
    - ``("by", (dx, dy))``: straight line by an offset;
    - ``("line", length)``: straight line of that length along the current heading;
    - ``("arc", radius, sweep)``: circular arc tangent to the current heading, turning
      by ``sweep`` radians (positive = to the left / counter-clockwise);
    - ``("points", array)``: explicit vertices appended as they are (joined to the
      current point by a straight segment if they do not start there).

    After each segment the heading is the direction at its end, so consecutive arcs and
    lines are tangent (C1) unless a ``to``/``by``/``points`` segment changes direction.
    Straight pieces and arcs are sampled at most ``max_segment`` apart when given;
    without it every arc is replaced by its chord (one segment), so pass ``max_segment``
    whenever the segments contain arcs.

    Example: a 3H:2V chute ending in a 7 m bucket that turns back up by 60 degrees::

        polyline_from_segments((0, 10), [("by", (3, -2)), ("arc", 7.0, np.radians(60))],
                               heading=0.0, max_segment=0.1)
    """
    cur = _point(start, "start")
    h = _finite(heading, "heading")
    if max_segment is not None:
        max_segment = _positive(max_segment, "max_segment")
    if isinstance(segments, (str, bytes)) or not isinstance(segments, Iterable):
        raise ValueError(f"segments must be a list of tuples like ('to', (x, y)), got {segments!r:.60}")
    pieces: list[np.ndarray] = [cur[None, :]]
    for k, seg in enumerate(segments):
        if not isinstance(seg, (tuple, list)) or not seg:
            raise ValueError(f"segment {k} must be a tuple like ('to', (x, y)), got {seg!r}")
        kind = seg[0]
        if kind in ("to", "by"):
            if len(seg) != 2:
                raise ValueError(f"segment {k} ({kind}) needs one point argument")
            q = _point(seg[1], f"segment {k} point")
            end = q if kind == "to" else cur + q
            d = end - cur
            if math.hypot(*d) == 0.0:
                raise ValueError(f"segment {k} ({kind}) has zero length")
            pieces.append(line(cur, end, max_segment=max_segment))
            h = math.atan2(d[1], d[0])
            cur = end
        elif kind == "line":
            if len(seg) != 2:
                raise ValueError(f"segment {k} (line) needs a length")
            length = _positive(seg[1], f"segment {k} length")
            end = cur + length * np.array([math.cos(h), math.sin(h)])
            pieces.append(line(cur, end, max_segment=max_segment))
            cur = end
        elif kind == "arc":
            if len(seg) != 3:
                raise ValueError(f"segment {k} (arc) needs (radius, sweep)")
            r = _positive(seg[1], f"segment {k} radius")
            sweep = _finite(seg[2], f"segment {k} sweep")
            if sweep == 0.0:
                raise ValueError(f"segment {k} (arc) has zero sweep")
            side = 1.0 if sweep > 0.0 else -1.0  # centre on the left for a left turn
            c = cur + side * r * np.array([-math.sin(h), math.cos(h)])
            t0 = math.atan2(cur[1] - c[1], cur[0] - c[0])
            pts = arc(c, r, t0, t0 + sweep, max_segment)
            pts[0] = cur
            pieces.append(pts)
            h += sweep
            cur = pts[-1].copy()
        elif kind == "points":
            if len(seg) != 2:
                raise ValueError(f"segment {k} (points) needs an array")
            pts = _as_polyline(seg[1], f"segment {k} points", min_points=1)
            pieces.append(pts)
            full = concat(cur[None, :], pts)
            if len(full) >= 2:
                d = full[-1] - full[-2]
                h = math.atan2(d[1], d[0])
            cur = pts[-1].copy()
        else:
            raise ValueError(f"segment {k}: unknown kind {kind!r} "
                             "(use 'to', 'by', 'line', 'arc' or 'points')")
    return concat(*pieces)


def offset_polyline(poly, distance: float, *, miter_limit: float = 4.0) -> np.ndarray:
    """Offset a polyline by ``distance`` along its left normal (positive = fluid side).

    Vertices move along the bisector of the adjacent segment normals by
    ``distance / cos(half turning angle)`` (a miter join), the miter factor capped at
    ``miter_limit`` (a finite number >= 1, else ValueError). Valid while ``|distance|`` is smaller than the radius of
    curvature of the curve and the segment lengths; self-intersections are not removed.
    """
    p = _as_polyline(poly)
    d = _finite(distance, "distance")
    ml = _finite(miter_limit, "miter_limit")
    if ml < 1.0:
        raise ValueError(f"miter_limit must be >= 1 (the largest miter factor), got {miter_limit!r}")
    n = left_normals(p)
    vn = np.empty_like(p)
    vn[0], vn[-1] = n[0], n[-1]
    if len(p) > 2:
        s = n[:-1] + n[1:]
        norm = np.hypot(s[:, 0], s[:, 1])
        cosh = np.clip(norm / 2.0, 1.0 / ml, 1.0)
        safe = np.where(norm > 0.0, norm, 1.0)[:, None]
        bis = np.where(norm[:, None] > 0.0, s / safe, n[:-1])
        vn[1:-1] = bis / cosh[:, None]
    return p + d * vn


# ---------------------------------------------------------------------------
# measurements
# ---------------------------------------------------------------------------
def segment_lengths(poly) -> np.ndarray:
    """Lengths of the ``M - 1`` segments."""
    p = _as_polyline(poly)
    d = np.diff(p, axis=0)
    return np.hypot(d[:, 0], d[:, 1])


def polyline_length(poly) -> float:
    """Total length of the polyline."""
    return float(np.sum(segment_lengths(poly)))


def tangent_angles(poly) -> np.ndarray:
    """Direction ``atan2(dy, dx)`` of each of the ``M - 1`` segments, radians in (-pi, pi]."""
    p = _as_polyline(poly)
    d = np.diff(p, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


def turning_angles(poly) -> np.ndarray:
    """Signed turn at each interior vertex (``M - 2`` values), radians in (-pi, pi].

    Positive = turning left (counter-clockwise). With the fluid on the left, a positive
    turn is a concave corner of the fluid domain (e.g. bed meeting an upstream face).
    """
    a = tangent_angles(poly)
    return (np.diff(a) + np.pi) % (2.0 * np.pi) - np.pi


def left_normals(poly) -> np.ndarray:
    """Unit normal pointing to the left of each segment (into the fluid), ``(M - 1, 2)``."""
    p = _as_polyline(poly)
    d = np.diff(p, axis=0)
    L = np.hypot(d[:, 0], d[:, 1])
    if np.any(L == 0.0):
        raise ValueError("polyline has zero-length segments")
    return np.column_stack([-d[:, 1], d[:, 0]]) / L[:, None]


# ---------------------------------------------------------------------------
# WES standard ogee crest
# ---------------------------------------------------------------------------
def _wes_upstream_arcs():
    """Dimensionless (Hd = 1, apex at the origin, y up) three-radius quadrant.

    Returns a list of (centre, radius, angle_at_downstream_end, angle_at_upstream_end)
    for R1, R2, R3, the angles measured counter-clockwise from +x about each centre.
    Arc i+1 is internally tangent to arc i at the end of arc i (its centre lies on the
    radius of arc i through that point, at distance R_i - R_{i+1} from c_i), so the
    quadrant is C1 by construction; R1 is tangent to the horizontal at the apex and R3
    ends where its tangent is vertical (the face).
    """
    r1, r2, r3 = WES_UPSTREAM_RADII
    x1, x2, _ = WES_UPSTREAM_X
    c1 = np.array([0.0, -r1])
    phi1 = math.pi / 2.0 + math.asin(x1 / r1)
    u1 = np.array([math.cos(phi1), math.sin(phi1)])
    c2 = c1 + (r1 - r2) * u1
    phi2 = math.pi / 2.0 + math.asin((x2 + c2[0]) / r2)
    u2 = np.array([math.cos(phi2), math.sin(phi2)])
    c3 = c2 + (r2 - r3) * u2
    phi3 = math.pi
    return [(c1, r1, math.pi / 2.0, phi1), (c2, r2, phi1, phi2), (c3, r3, phi2, phi3)]


def wes_downstream_profile(x, design_head: float) -> np.ndarray:
    """Depth below the apex of the WES downstream profile: ``y = x^1.85 / (2 Hd^0.85)``.

    ``x >= 0`` is the distance downstream of the apex (USACE HDC 111-1; USBR Design of
    Small Dams 1987, ch. 9; vertical upstream face: K = 2.0, n = 1.85).
    """
    hd = _positive(design_head, "design_head")
    xa = np.asarray(x, dtype=float)
    if np.any(xa < 0.0):
        raise ValueError("x must be >= 0 (downstream of the apex)")
    return hd * (xa / hd) ** WES_EXPONENT / WES_K


def wes_crest_elevation(x, design_head: float) -> np.ndarray:
    """Crest surface elevation relative to the apex (y up, so <= 0) for ``x >= -0.2818 Hd``.

    Upstream of the apex the three-radius compound circles, downstream the power law
    (extended indefinitely; the tangent to the downstream face is not applied here).
    Raises ValueError for a design head that is not a positive finite number, an ``x``
    that is NaN or infinite, or one upstream of the vertical face.
    """
    hd = _positive(design_head, "design_head")
    xa = np.asarray(x, dtype=float) / hd
    if not np.all(np.isfinite(xa)):
        raise ValueError("x must be finite (NaN or inf given)")
    if np.any(xa < -WES_UPSTREAM_FACE_X * (1.0 + 1e-12)):
        raise ValueError(f"x must be >= -{WES_UPSTREAM_FACE_X} Hd (the vertical face)")
    out = np.empty_like(xa)
    down = xa >= 0.0
    out[down] = -(xa[down] ** WES_EXPONENT) / WES_K
    bounds = [0.0, -WES_UPSTREAM_X[0], -WES_UPSTREAM_X[1], -math.inf]
    for (c, r, _, _), hi, lo in zip(_wes_upstream_arcs(), bounds[:-1], bounds[1:]):
        m = (xa < hi) & (xa >= lo)
        dx = np.minimum(np.abs(xa[m] - c[0]), r)
        out[m] = c[1] + np.sqrt(r * r - dx * dx)
    return hd * out


#: the downstream face slopes H/V the WES crest builder accepts
WES_SLOPE_RANGE = (1e-6, 1e6)


def _wes_dimensionless(p_over_hd: float, slope_hv: float, up_over_hd: float,
                       apron_over_hd: float):
    """Key points of the WES crest for Hd = 1, apex at (0, 0)."""
    arcs = _wes_upstream_arcs()
    c3, r3 = arcs[2][0], arcs[2][1]
    face_x = c3[0] - r3
    face_top = np.array([face_x, c3[1]])
    if p_over_hd <= -face_top[1]:
        raise ValueError(
            f"approach_height must exceed the depth of the upstream quadrant, "
            f"{-face_top[1]:.4f} Hd (got P/Hd = {p_over_hd:.4g})")
    if up_over_hd <= -face_x:
        raise ValueError(
            f"upstream_length (measured from the crest apex) must exceed the distance "
            f"of the vertical face, {-face_x:.4f} Hd (got {up_over_hd:.4g} Hd)")
    if not WES_SLOPE_RANGE[0] <= slope_hv <= WES_SLOPE_RANGE[1]:
        # beyond it the tangent point's power overflows (or underflows to the apex)
        raise ValueError(f"downstream_slope H/V = {slope_hv:.3g} is outside [{WES_SLOPE_RANGE[0]:g},"
                         f" {WES_SLOPE_RANGE[1]:g}]: a spillway face between near-vertical and near-flat")
    s = 1.0 / slope_hv  # dy/dx of the face (V/H)
    # dy/dx of y = x^n / K is (n/K) x^(n-1) = s  ->  tangent point
    xt = (s * WES_K / WES_EXPONENT) ** (1.0 / (WES_EXPONENT - 1.0))
    yt = xt ** WES_EXPONENT / WES_K
    if yt < p_over_hd:
        tangent = np.array([xt, -yt])
        toe = np.array([xt + (p_over_hd - yt) * slope_hv, -p_over_hd])
        truncated = False
    else:  # low weir: the power law reaches the floor before the tangent point
        xe = (WES_K * p_over_hd) ** (1.0 / WES_EXPONENT)
        tangent = None
        toe = np.array([xe, -p_over_hd])
        truncated = True
    return {
        "arcs": arcs,
        "face_top": face_top,
        "heel": np.array([face_x, -p_over_hd]),
        "start": np.array([-up_over_hd, -p_over_hd]),
        "tangent_point": tangent,
        "toe": toe,
        "end": toe + np.array([apron_over_hd, 0.0]),
        "truncated": truncated,
    }


def _check_ogee_inputs(design_head, approach_height, downstream_slope, upstream_length,
                       downstream_length, crest_x, crest_y):
    hd = _positive(design_head, "design_head (Hd)")
    p = _positive(approach_height, "approach_height (P)")
    m = _slope_ratio(downstream_slope, "downstream_slope")
    up = 4.0 * hd if upstream_length is None else _positive(upstream_length, "upstream_length")
    dn = _non_negative(downstream_length, "downstream_length")
    cx = _finite(crest_x, "crest_x")
    cy = p if crest_y is None else _finite(crest_y, "crest_y")
    return hd, p, m, up, dn, cx, cy


def wes_ogee_key_points(design_head: float, *, approach_height: float,
                        downstream_slope=(0.7, 1.0), crest_x: float = 0.0,
                        crest_y: float | None = None, upstream_length: float | None = None,
                        downstream_length: float = 0.0) -> dict:
    """Key points (metres) of the profile built by :func:`wes_ogee_crest`, same arguments.

    Keys: ``apex``, ``start`` (upstream end of the floor), ``heel`` (foot of the vertical
    face), ``face_top`` (top of the vertical face = start of R3), ``arc_centers`` (3, 2)
    and ``arc_radii`` (3,) for R1, R2, R3, ``arc_joints`` (the R1/R2 and R2/R3 tangent
    points), ``tangent_point`` (power law / downstream face; ``None`` when the weir is
    too low to reach it), ``toe``, ``end`` (downstream end of the apron), ``floor_y``,
    ``truncated`` (bool).
    """
    hd, p, m, up, dn, cx, cy = _check_ogee_inputs(
        design_head, approach_height, downstream_slope, upstream_length,
        downstream_length, crest_x, crest_y)
    k = _wes_dimensionless(p / hd, m, up / hd, dn / hd)
    o = np.array([cx, cy])

    def tr(v):
        return None if v is None else o + hd * v

    arcs = k["arcs"]
    joints = [c + r * np.array([math.cos(b), math.sin(b)]) for c, r, _, b in arcs[:2]]
    return {
        "apex": o.copy(),
        "start": tr(k["start"]),
        "heel": tr(k["heel"]),
        "face_top": tr(k["face_top"]),
        "arc_centers": np.array([tr(a[0]) for a in arcs]),
        "arc_radii": np.array([hd * a[1] for a in arcs]),
        "arc_joints": np.array([tr(j) for j in joints]),
        "tangent_point": tr(k["tangent_point"]),
        "toe": tr(k["toe"]),
        "end": tr(k["end"]),
        "floor_y": cy - p,
        "truncated": k["truncated"],
    }


def wes_ogee_crest(design_head: float, *, approach_height: float,
                   downstream_slope=(0.7, 1.0), crest_x: float = 0.0,
                   crest_y: float | None = None, upstream_length: float | None = None,
                   downstream_length: float = 0.0, max_segment: float | None = None,
                   n: int = 8) -> np.ndarray:
    """WES standard ogee crest with a vertical upstream face, as a wall polyline.

    Geometry (``Hd`` = design head, ``P`` = approach height of the apex above the
    approach floor, x downstream from the apex, y measured *down* from the apex):

    - downstream profile ``x^1.85 = 2 Hd^0.85 y`` (USACE HDC 111-1; USBR, Design of
      Small Dams, 3rd ed. 1987, ch. 9), followed to the tangent point with the
      downstream face of slope ``H:V`` (``dy/dx = 1.85 x^0.85 / (2 Hd^0.85) = V/H``, i.e.
      ``x_t = Hd (2 V / (1.85 H))^(1/0.85)``; for 0.7:1, ``x_t = 1.6676 Hd``,
      ``y_t = 1.2876 Hd``), then the straight face down to the toe on the floor level;
    - upstream quadrant: the three-radius compound curve for a vertical face (USACE
      HDC 111-2/1 revised, after Murphy 1973; EM 1110-2-1603, 1990): ``R1 = 0.50 Hd``
      from the apex to ``x = -0.175 Hd``, ``R2 = 0.20 Hd`` to ``x = -0.276 Hd``,
      ``R3 = 0.04 Hd`` to the vertical face at ``x = -0.2818 Hd``, which it meets
      ``0.136 Hd`` below the apex. Each circle is tangent to the next (C1); the
      construction reproduces 0.2818 Hd and 0.1360 Hd from the radii and the first two
      x-extents. (The older two-radius form of HDC 111-1, R1 = 0.5 Hd to 0.175 Hd and
      R2 = 0.2 Hd to 0.282 Hd, is not tangent to the face and is not offered.);
    - the vertical face from the floor up to the quadrant, and the approach floor from
      ``x = crest_x - upstream_length`` to the face; after the toe an optional
      horizontal apron ``downstream_length`` long.

    If ``P`` is below the tangent depth ``y_t`` (a low weir) the power law is followed
    down to the floor and there is no straight face (``wes_ogee_key_points(...)
    ["truncated"]`` is True).

    Parameters
    ----------
    design_head : Hd > 0 [m].
    approach_height : P > 0.136 Hd [m], apex height above the approach floor.
    downstream_slope : ``(H, V)`` or a number ``m`` meaning ``m H : 1 V``; default 0.7:1.
    crest_x, crest_y : apex position; ``crest_y`` defaults to ``P`` (floor at y = 0).
    upstream_length : distance from the apex back to the start of the floor
        (> 0.2818 Hd); default ``4 Hd``.
    downstream_length : apron length after the toe (>= 0; 0 = no apron).
    max_segment : largest distance between consecutive vertices, on curves and
        straight parts alike; default ``Hd / 50``.
    n : minimum number of segments on each curved piece (the three arcs and the power
        law).

    Returns
    -------
    (M, 2) float64 array, upstream to downstream, fluid on the left (above/upstream).
    The profile is computed for Hd = 1 and scaled, so it scales exactly with Hd when
    all lengths (and ``max_segment``) scale with it.
    """
    hd, p, m, up, dn, cx, cy = _check_ogee_inputs(
        design_head, approach_height, downstream_slope, upstream_length,
        downstream_length, crest_x, crest_y)
    ms = hd / 50.0 if max_segment is None else _positive(max_segment, "max_segment")
    n = _count(n, "n", 1)
    k = _wes_dimensionless(p / hd, m, up / hd, dn / hd)
    s = ms / hd  # dimensionless spacing

    pieces = [line(k["start"], k["heel"], max_segment=s),
              line(k["heel"], k["face_top"], max_segment=s)]
    for c, r, a_down, a_up in reversed(k["arcs"]):  # R3, R2, R1: walk clockwise
        pieces.append(arc(c, r, a_up, a_down, s, n=n))
    pieces[-3][0] = k["face_top"]

    x_end = k["tangent_point"][0] if k["tangent_point"] is not None else k["toe"][0]
    law = function_graph(lambda x: -(x ** WES_EXPONENT) / WES_K, 0.0, x_end, s, n=n)
    law[0] = 0.0
    if k["truncated"]:
        law[-1] = k["toe"]
    pieces.append(law)
    if not k["truncated"]:
        pieces.append(line(k["tangent_point"], k["toe"], max_segment=s))
    if dn > 0.0:
        pieces.append(line(k["toe"], k["end"], max_segment=s))
    poly = concat(*pieces, tol=1e-12)
    return np.array([cx, cy]) + hd * poly


# ---------------------------------------------------------------------------
# broad-crested weir
# ---------------------------------------------------------------------------
def broad_crested_weir(crest_length: float, weir_height: float, *, upstream_length: float,
                       downstream_length: float, upstream_face_slope=None,
                       downstream_face_slope=None, x0: float = 0.0, floor_y: float = 0.0,
                       max_segment: float | None = None) -> np.ndarray:
    """Rectangular-profile (or trapezoidal) broad-crested weir on a horizontal floor.

    Bos (1989, ILRI Publ. 20, ch. 4): a horizontal crest of length ``L`` in the flow
    direction, ``P`` above the approach floor; discharge
    ``Q = C Cv (2/3) sqrt(2/3 g) b h^1.5`` (see ``benchmarks/weirs/reference.py``).

    Vertices (fluid on the left, upstream to downstream): floor start
    ``(x_u - upstream_length, floor_y)``, upstream toe ``(x_u, floor_y)``, upstream crest
    edge ``(x0, floor_y + P)``, downstream crest edge ``(x0 + L, floor_y + P)``,
    downstream toe ``(x_d, floor_y)``, floor end ``(x_d + downstream_length, floor_y)``,
    with ``x_u = x0 - m_u P`` and ``x_d = x0 + L + m_d P`` for face slopes ``m H : 1 V``
    (``None`` = vertical face, ``m = 0``). Slopes may be given as ``(H, V)`` or ``m``.

    ``upstream_length`` and ``downstream_length`` are the floor lengths beyond the toes
    (> 0). With ``max_segment`` every segment is subdivided (corners kept).
    """
    L = _positive(crest_length, "crest_length")
    P = _positive(weir_height, "weir_height")
    up = _positive(upstream_length, "upstream_length")
    dn = _positive(downstream_length, "downstream_length")
    mu = 0.0 if upstream_face_slope is None else _slope_ratio(upstream_face_slope,
                                                              "upstream_face_slope")
    md = 0.0 if downstream_face_slope is None else _slope_ratio(downstream_face_slope,
                                                                "downstream_face_slope")
    x0 = _finite(x0, "x0")
    fy = _finite(floor_y, "floor_y")
    xu = x0 - mu * P
    xd = x0 + L + md * P
    poly = np.array([
        [xu - up, fy],
        [xu, fy],
        [x0, fy + P],
        [x0 + L, fy + P],
        [xd, fy],
        [xd + dn, fy],
    ])
    if max_segment is not None:
        poly = resample(poly, max_segment)
    return poly
