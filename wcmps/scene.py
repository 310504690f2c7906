"""Scenes: fluid regions and walls turned into particles for the solver."""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.spatial import cKDTree

from .errors import GeometryError
from .geometry import (MAX_COORDINATE, FluidShape, Polygon, Polyline, Rectangle, _points_in_polygon, as_points,
                       signed_distance_to_polyline, _vertex_turns)
from .params import MAX_WALL_REFINEMENT, WcmpsWarning, flag, integer, real_number

__all__ = ["Kind", "Scene", "ParticleSet"]


class Kind:
    """Particle kind codes shared with the compiled core: FLUID 0; WALL 1 (first wall
    layer, carries pressure); GHOST 2 (deeper wall layers); INFLOW 3 (an inlet's buffer,
    moving at the prescribed velocity); STORED 4 (the open-boundary store, never active,
    never in views); OUTFLOW 5 (an imposed-level outlet's buffer)."""

    FLUID = 0
    WALL = 1
    GHOST = 2
    INFLOW = 3
    STORED = 4
    OUTFLOW = 5


@dataclass
class ParticleSet:
    """Particles of a built scene, static (wall, ghost) first, then fluid.

    Attributes: ``x``, ``y`` [m], ``u``, ``v`` [m/s] (1-D float arrays of equal length),
    ``kind`` (int8 :class:`Kind` codes), ``wall_of`` (int32; for a ghost the index of its
    WALL particle, else -1), ``spacing`` l0 [m], ``bounds`` (xmin, ymin, xmax, ymax) the
    domain box [m], ``layers`` (the wall layers the kernel needs; a wall may have more),
    ``notes`` (messages from the build), ``wall_refinement`` (wall and ghost particles at
    spacing / wall_refinement; it must equal ``SolverParams.wall_refinement``).
    :attr:`n_fluid` / :attr:`n_static` count FLUID / WALL and GHOST particles.

    A ParticleSet passed to :class:`~wcmps.Simulation` directly must have: at least one
    particle, equal lengths, finite values, integer kind and wall_of, only FLUID, WALL,
    GHOST or INFLOW codes, all static particles first, at least one fluid particle, a
    ghost's wall_of indexing a WALL particle, finite bounds (max > min) holding every
    particle, and spacing equal to ``params.spacing``; otherwise InputArrayError
    (ParameterError for the spacing). INFLOW particles need the inlets of
    :func:`~wcmps.open_boundary.open_simulation`: without them they keep their velocity.
    """

    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    kind: np.ndarray
    wall_of: np.ndarray
    spacing: float
    bounds: tuple[float, float, float, float]
    layers: int
    notes: list[str] = field(default_factory=list)
    wall_refinement: int = 1  #: wall and ghost particles at spacing / wall_refinement (SolverParams.wall_refinement)

    @property
    def n_fluid(self) -> int:
        """Particles of kind FLUID."""
        return int(np.count_nonzero(self.kind == Kind.FLUID))

    @property
    def n_static(self) -> int:
        """Particles of kind WALL or GHOST."""
        return int(np.count_nonzero((self.kind == Kind.WALL) | (self.kind == Kind.GHOST)))

    def __len__(self) -> int:
        return len(self.x)


class Scene:
    """A 2D scene: fluid regions and walls at one particle spacing.

    Example::

        scene = Scene(spacing=0.01)
        scene.add_box(0.0, 0.0, 1.0, 0.8)             # tank walls (open top)
        scene.add_fluid(Rectangle(0.0, 0.0, 0.4, 0.6))
        particles = scene.build(re_ratio=3.1)

    Args:
        spacing: particle spacing l0 [m].
        origin: lattice origin [m]; fluid particle centres sit at
            ``origin + (i + 1/2) l0``.
        domain: optional (xmin, ymin, xmax, ymax) box [m]; a particle leaving it stops the
            run (SimulationDiverged, status ``left_domain``), and :meth:`build` raises
            GeometryError when any wall, ghost or fluid particle lies outside it.
            Default: the box of all particles plus a margin of 10 % of its larger side
            plus 4 l0. :func:`~wcmps.open_boundary.open_simulation` enlarges the box to
            hold 2 re around each inlet buffer.

    Raises:
        GeometryError: spacing not a positive finite number (at most 1e9 m, the bound on
            coordinates), or a bad domain.
        InputArrayError: origin not a pair of finite numbers.
    """

    def __init__(self, spacing: float, origin: tuple[float, float] = (0.0, 0.0),
                 domain: tuple[float, float, float, float] | None = None) -> None:
        l0 = real_number("spacing", spacing, GeometryError)  # a flag or a text is not a spacing
        if not math.isfinite(l0) or l0 <= 0.0:
            raise GeometryError(f"spacing must be a positive finite number, got {spacing!r}")
        if l0 > MAX_COORDINATE:
            raise GeometryError(f"spacing must be at most {MAX_COORDINATE:g} m, the bound on coordinates, got {spacing!r}")
        self.spacing = l0
        o = as_points([origin], "origin")[0]
        self.origin = (float(o[0]), float(o[1]))
        self.domain = None if domain is None else self._check_domain(domain)
        self.fluids: list[FluidShape] = []
        self.walls: list[Polyline] = []

    @staticmethod
    def _check_domain(domain: Sequence[float]) -> tuple[float, float, float, float]:
        try:
            d = tuple(float(v) for v in domain)
        except (TypeError, ValueError):
            raise GeometryError(f"domain must be (xmin, ymin, xmax, ymax) numbers, got {domain!r}") from None
        if len(d) != 4 or not all(math.isfinite(v) for v in d) or not (d[2] > d[0] and d[3] > d[1]):
            raise GeometryError(f"domain must be (xmin, ymin, xmax, ymax) with max > min, got {domain!r}")
        return d

    # ---------------------------------------------------------------- building blocks
    def add_fluid(self, shape: FluidShape | np.ndarray) -> "Scene":
        """Add a fluid region (a Rectangle, a Polygon, or an (M, 2) vertex array, made a
        Polygon) and return the scene. Raises InputArrayError / GeometryError for an
        invalid array (see :class:`Polygon`)."""
        if not isinstance(shape, (Rectangle, Polygon)):
            shape = Polygon(shape)  # validates (InputArrayError/GeometryError)
        self.fluids.append(shape)
        return self

    def add_wall(self, wall: Polyline | np.ndarray, fluid_side: str | None = None,
                 layers: int | None = None) -> "Scene":
        """Add a wall on the solid surface given by a polyline and return the scene.

        ``wall`` is a :class:`Polyline` or an (M, 2) vertex array; ``fluid_side``
        (default ``"left"``) and ``layers`` apply only to an array: a Polyline keeps its
        own, and passing either with one raises GeometryError. Walls added as pieces
        that join end to start (the last vertex of one the first of the next, within
        1e-6 l0) are built as one polyline, their joints' corners filled like any other
        vertex's. Raises InputArrayError / GeometryError for invalid vertices, side or
        layers.
        """
        if isinstance(wall, Polyline):
            if fluid_side is not None or layers is not None:
                raise GeometryError("add_wall(Polyline, fluid_side=..., layers=...): a Polyline keeps its own"
                                    " fluid_side and layers; give them to Polyline(...) instead")
        else:
            wall = Polyline(wall, fluid_side="left" if fluid_side is None else fluid_side,  # type: ignore[arg-type]
                            layers=layers)
        self.walls.append(wall)
        return self

    def add_box(self, x0: float, y0: float, x1: float, y1: float, closed_top: bool = False) -> "Scene":
        """Add the walls of a rectangular tank (one polyline, fluid inside) with inner
        faces x0, x1 (sides) and y0 (floor); the side walls end at y1, which is also the
        lid when ``closed_top``. Returns the scene; raises GeometryError unless the
        values are finite with x1 > x0 and y1 > y0."""
        Rectangle(x0, y0, x1, y1)  # validates
        if flag("closed_top", closed_top, GeometryError):
            pts = [[x0, y1], [x0, y0], [x1, y0], [x1, y1], [x0, y1]]
        else:
            pts = [[x0, y1], [x0, y0], [x1, y0], [x1, y1]]
        return self.add_wall(Polyline(np.array(pts, dtype=float)))

    # ---------------------------------------------------------------- build
    def build(self, re_ratio: float, *, trim_fluid: bool = False, wall_refinement: int = 1) -> ParticleSet:
        """Generate particles.

        Walls get ``ceil(re/l0)`` layers (at least 2) unless a wall asks for more; a wall
        asking for fewer than the kernel needs raises :class:`GeometryError`. Walls that
        join end to start are built as one polyline (:func:`join_walls`); two open ends
        closer than 2 l0 that do not meet get a WcmpsWarning (their corner is not filled and
        water leaks there). Fluid
        particles within ``l0/2`` in front of a wall surface are removed (the solid
        starts at the surface); fluid behind a wall surface (within a wall's layers, or
        deeper inside a solid: behind the surface nearest to it) or within ``l0/2`` of a
        wall or ghost particle is an overlap error unless ``trim_fluid`` is set, which
        removes it (``notes`` count each). With ``wall_refinement`` m > 1 the wall and
        ghost particles lie at ``l0 / m``, in m times as many rows over the same band (the
        first m rows, the first l0 behind the surface, are WALL; the deeper ones GHOST), for
        :attr:`SolverParams.wall_refinement` (an integer in [1, 4]).

        Returns a :class:`ParticleSet` (wall, ghost, then fluid particles). Overlapping
        fluid regions are merged; a shared particle takes the velocity of the region
        added first.

        Raises GeometryError: re_ratio not in [1, 8]; trim_fluid not a bool; no fluid region, or no fluid
        particle at this spacing (or none left after trimming); a wall with fewer layers
        than needed; a wall face with no particle behind it (a solid thinner than about
        one spacing); fluid behind a wall or within l0/2 of a wall or ghost particle
        (without trim_fluid); a particle outside ``Scene(domain=...)``; a fluid region or
        wall too large (more than 5e7 lattice points or particles), or a scene of more
        than 5e7 particles in all (:data:`MAX_SCENE_PARTICLES`).
        """
        l0 = self.spacing
        rr = real_number("re_ratio", re_ratio, GeometryError)
        if not (math.isfinite(rr) and 1.0 <= rr <= 8.0):
            raise GeometryError(f"re_ratio must be in [1, 8] (re/l0, 2.1 to 4.0 usual), got {re_ratio!r}")
        flag("trim_fluid", trim_fluid, GeometryError)
        refine = integer(wall_refinement)
        if refine is None or not (1 <= refine <= MAX_WALL_REFINEMENT):
            raise GeometryError(f"wall_refinement must be an integer in [1, {MAX_WALL_REFINEMENT}], got {wall_refinement!r}")
        ls = l0 / refine  # the wall lattice's spacing
        need = max(2, math.ceil(rr - 1e-9))
        if not self.fluids:
            raise GeometryError("the scene has no fluid: add a fluid region with add_fluid()")
        notes: list[str] = []
        walls = join_walls(self.walls, l0)
        _warn_reversed_pieces(self.walls, l0)
        _warn_unjoined_ends(walls, l0)
        solid_pts, solid_layer = [], []
        built = 0  # wall and ghost particles generated so far, against MAX_SCENE_PARTICLES
        for w in walls:
            layers = need if w.layers is None else w.layers
            if layers < need:
                raise GeometryError(
                    f"a wall asks for {layers} particle layers but re/l0 = {re_ratio:g} needs {need}:"
                    f" set layers >= {need} (or None)")
            P, K = w.solid_particles(ls, layers * refine)
            solid_pts.append(P)
            solid_layer.append(K // refine)  # the layer of the fluid's spacing each row lies in (0 = wall)
            built += len(P)
            _check_total(built, l0)
        S = np.concatenate(solid_pts) if solid_pts else np.zeros((0, 2))
        SK = np.concatenate(solid_layer) if solid_layer else np.zeros(0, dtype=int)
        # keep a solid point unless it lies in the water: in front of (less than l0/2 behind)
        # every wall whose layer band reaches it. The layers of one face of a thin plate (one
        # polyline) that stick out in front of its other face go; the bed's layers under a
        # gate hung a few spacings above it stay (they lie behind the bed), and so do a
        # floor's layers under a block sunk into it (behind the floor, although the block's
        # buried bottom face is nearer). With one wall this is the band rule of that wall.
        if len(S):
            sd = np.stack([signed_distance_to_polyline(S, w.oriented) for w in walls])
            band = np.array([(w.layers or need) * l0 + 1e-9 for w in walls])[:, None]
            inband = np.abs(sd) < band
            front = inband & (sd < 0.5 * ls * (1 - 1e-6))
            keep = ~(np.any(inband, axis=0) & ~np.any(inband & ~front, axis=0))
            S, SK = S[keep], SK[keep]
            S, SK = _dedupe(S, SK, 0.5 * ls)
        _check_walls_have_particles(walls, S, l0)
        # fluid
        F, FV = [], []
        fluid_built = 0
        for shape in self.fluids:
            pts = shape.fill(l0, self.origin)
            F.append(pts)
            fluid_built += len(pts)
            _check_total(len(S) + fluid_built, l0)
            FV.append(np.tile(np.asarray(shape.velocity, dtype=float), (len(pts), 1)))
        Fp = np.concatenate(F)
        Fv = np.concatenate(FV)
        Fp, idx = np.unique(np.round(Fp / (1e-6 * l0)).astype(np.int64), axis=0, return_index=True)
        idx = np.sort(idx)
        Fp = np.concatenate(F)[idx]
        Fv = Fv[idx]
        if len(Fp) == 0:
            raise GeometryError("the fluid regions hold no particle at this spacing: refine the spacing")
        keep = np.ones(len(Fp), dtype=bool)
        behind = np.zeros(len(Fp), dtype=bool)
        sds, ends = [], []
        for w in walls:
            sd, end = signed_distance_to_polyline(Fp, w.oriented, with_ends=True)
            sds.append(sd)
            ends.append(end)
            band = (w.layers or need) * l0  # type: ignore[assignment]  # a band width in m (the name is reused)
            inband = np.abs(sd) < band
            # beyond an open polyline's end the side is a guess: never "behind" there, and
            # removed only within l0/2 of the end itself
            behind |= inband & (sd > 1e-6 * l0) & ~end
            keep &= ~(inband & ~end & (sd > -0.5 * l0 * (1 - 1e-6)))
            keep &= ~(end & (np.abs(sd) < 0.5 * l0 * (1 - 1e-6)))
            if w.closed:  # a loop bounds its solid exactly, however deep (a block on a floor)
                inside = _in_loop_solid(Fp, w.oriented) & ~behind
                behind |= inside
                keep &= ~inside
        if sds:
            # deeper inside a solid than its particle layers reach: behind the nearest surface
            # (not where that is an open polyline's end: beyond it the side is a guess)
            deep = _behind_nearest(np.stack(sds), l0, np.stack(ends)) & ~behind
            behind |= deep
            keep &= ~deep
        if np.any(behind) and not trim_fluid:
            i = int(np.nonzero(behind)[0][0])
            raise GeometryError(
                f"{int(behind.sum())} fluid particles lie inside a wall (e.g. at x = {Fp[i, 0]:.6g},"
                f" y = {Fp[i, 1]:.6g}): move the fluid region off the wall; if the fluid is where you meant it,"
                " the wall may face the wrong way (a Polyline has the fluid on the left of its vertex order:"
                " reverse the vertices or pass fluid_side='right'); or drop the overlap with"
                " Scene.build(re_ratio, trim_fluid=True) or open_simulation(..., trim_fluid=True)")
        n_behind = int(behind.sum())
        n_front = int((~keep & ~behind).sum())
        if n_behind:
            notes.append(f"{n_behind} fluid particles behind a wall surface (inside a solid) were removed (trim_fluid)")
        if n_front:
            notes.append(f"{n_front} fluid particles less than l0/2 in front of a wall surface were removed")
        Fp, Fv = Fp[keep], Fv[keep]
        if len(Fp) == 0:
            raise GeometryError("no fluid particle is left after removing those overlapping walls")
        if len(S):
            d, _ = cKDTree(S).query(Fp, k=1)
            close = d < 0.5 * l0 * (1 - 1e-6)
            if np.any(close) and trim_fluid:
                notes.append(f"{int(close.sum())} fluid particles closer than l0/2 to a wall particle were removed"
                             " (trim_fluid)")
                Fp, Fv = Fp[~close], Fv[~close]
                if len(Fp) == 0:
                    raise GeometryError("no fluid particle is left after removing those overlapping walls")
            elif np.any(close):
                i = int(np.argmin(d))
                raise GeometryError(
                    f"fluid particle at ({Fp[i, 0]:.6g}, {Fp[i, 1]:.6g}) is {d[i]:.3g} m from a wall particle"
                    f" (< l0/2): the fluid overlaps a wall; drop the overlap with"
                    " Scene.build(re_ratio, trim_fluid=True)")
        # order: walls, ghosts, fluid; ghosts point to their nearest wall particle
        is_wall = SK == 0
        W = S[is_wall]
        G = S[~is_wall]
        wall_of_g = np.zeros(len(G), dtype=np.int32)
        if len(G):
            if len(W) == 0:
                raise GeometryError("ghost particles without wall particles")
            _, wi = cKDTree(W).query(G, k=1)
            wall_of_g = wi.astype(np.int32)
        x = np.concatenate([W[:, 0], G[:, 0], Fp[:, 0]])
        y = np.concatenate([W[:, 1], G[:, 1], Fp[:, 1]])
        u = np.concatenate([np.zeros(len(S)), Fv[:, 0]])
        v = np.concatenate([np.zeros(len(S)), Fv[:, 1]])
        kind = np.concatenate([np.full(len(W), Kind.WALL), np.full(len(G), Kind.GHOST),
                               np.full(len(Fp), Kind.FLUID)]).astype(np.int8)
        wall_of = np.concatenate([np.full(len(W), -1), wall_of_g, np.full(len(Fp), -1)]).astype(np.int32)
        if self.domain is not None:
            bounds = self.domain
            out = (x < bounds[0]) | (x > bounds[2]) | (y < bounds[1]) | (y > bounds[3])
            if np.any(out):
                i = int(np.nonzero(out)[0][0])
                raise GeometryError(
                    f"{int(out.sum())} particles lie outside the domain {bounds} (e.g. at x = {x[i]:.6g},"
                    f" y = {y[i]:.6g}): enlarge the domain to hold every fluid and wall particle")
        else:
            xmin, xmax, ymin, ymax = x.min(), x.max(), y.min(), y.max()
            m = 0.1 * max(xmax - xmin, ymax - ymin) + 4 * l0
            bounds = (xmin - m, ymin - m, xmax + m, ymax + m)
        return ParticleSet(x=x, y=y, u=u, v=v, kind=kind, wall_of=wall_of, spacing=l0,
                           bounds=bounds, layers=need, notes=notes, wall_refinement=refine)

    def fingerprint(self) -> str:
        """A hash of the scene definition (for results provenance)."""
        h = hashlib.sha256()
        h.update(json.dumps({"spacing": self.spacing, "origin": self.origin, "domain": self.domain}).encode())
        for f in self.fluids:
            h.update(np.ascontiguousarray(f.polygon(), dtype=np.float64).tobytes())
            h.update(np.asarray(f.velocity, dtype=np.float64).tobytes())
        for w in self.walls:
            h.update(np.ascontiguousarray(w.oriented).tobytes())
            h.update(str(w.layers).encode())
            h.update(repr(float(w.corner_angle)).encode())  # it decides where wall layers blend
        return h.hexdigest()


MAX_SCENE_PARTICLES = 50_000_000
"""The most particles a scene may build (walls, ghosts and fluid together): far beyond what
a 2D run on one machine advances in reasonable time, and each one costs memory."""


def _check_total(n: int, l0: float) -> None:
    if n > MAX_SCENE_PARTICLES:
        raise GeometryError(f"the scene needs more than {MAX_SCENE_PARTICLES:.0e} particles at spacing {l0:g} m"
                            " (walls and fluid together): increase the spacing or shrink the regions")


def _dedupe(P: np.ndarray, K: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Remove points closer than tol to an earlier point, preferring lower layers."""
    if len(P) == 0:
        return P, K
    order = np.argsort(K, kind="stable")
    P, K = P[order], K[order]
    tree = cKDTree(P)
    pairs = tree.query_pairs(tol * (1 - 1e-9), output_type="ndarray")
    drop = np.zeros(len(P), dtype=bool)
    if len(pairs):
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        for i, j in pairs:
            if not drop[i]:
                drop[j] = True
    return P[~drop], K[~drop]


def _joint_tolerance(l0: float) -> float:
    """How close two wall vertices must be to count as one joint: 1e-6 l0."""
    return 1e-6 * l0


def _points_meet(p: np.ndarray, q: np.ndarray, tol: float) -> bool:
    """Whether two points lie within ``tol`` of each other."""
    return float(np.hypot(*(p - q))) <= tol


def _nearly_closed(v: np.ndarray, tol: float) -> bool:
    """Whether a polyline's vertices (M, 2) close a loop, its last vertex within ``tol`` of
    its first (a loop needs at least three sides)."""
    return len(v) >= 4 and _points_meet(v[-1], v[0], tol)


def join_walls(walls: Sequence[Polyline], l0: float) -> list[Polyline]:
    """The walls with pieces that join end to start (the last vertex of one within 1e-6 l0
    of the first of another, the same ``layers`` and ``corner_angle``) joined into one
    polyline, a loop where a chain closes, so that the corner at each joint is filled like
    a vertex's of one polyline (separate pieces leave a hole there that water leaks
    through). Pieces that meet but differ in layers or corner angle stay apart, with a
    WcmpsWarning."""

    tol = _joint_tolerance(l0)

    def meet(p: np.ndarray, q: np.ndarray) -> bool:
        return _points_meet(p, q, tol)

    def loop(w: Polyline) -> bool:  # closed, or closed within the joint tolerance: never chained
        return _nearly_closed(w.vertices, tol)

    rest = list(walls)
    out: list[Polyline] = []
    apart: list[np.ndarray] = []  # joints left unfilled (warned once each)
    while rest:
        chain = [rest.pop(0)]
        while not loop(chain[0]) and not meet(chain[-1].vertices[-1], chain[0].vertices[0]):
            found = None
            for i, w in enumerate(rest):
                if loop(w):
                    continue
                for at_end in (True, False):
                    p = chain[-1].vertices[-1] if at_end else chain[0].vertices[0]
                    if not meet(p, w.vertices[0] if at_end else w.vertices[-1]):
                        continue
                    if w.layers == chain[0].layers and w.corner_angle == chain[0].corner_angle:
                        found = (i, at_end)
                        break
                    if not any(meet(p, q) for q in apart):
                        apart.append(p)
                        warnings.warn(
                            f"two walls meet at ({p[0]:.6g}, {p[1]:.6g}) with different layers or corner_angle:"
                            " they are built apart and the corner between them is not filled (water can leak"
                            " there); give them the same layers and corner_angle, or draw one polyline",
                            WcmpsWarning, stacklevel=4)
                if found:
                    break
            if found is None:
                break
            w = rest.pop(found[0])
            if found[1]:
                chain.append(w)
            else:
                chain.insert(0, w)
        if len(chain) == 1:
            w = chain[0]
            v = w.vertices
            if not w.closed and _nearly_closed(v, tol):
                v = v.copy()
                v[-1] = v[0]
                w = Polyline(v, layers=w.layers, corner_angle=w.corner_angle)
            out.append(w)
            continue
        v = np.concatenate([chain[0].vertices] + [c.vertices[1:] for c in chain[1:]])
        if meet(v[-1], v[0]):
            v[-1] = v[0]
        out.append(Polyline(v, layers=chain[0].layers, corner_angle=chain[0].corner_angle))
    return out


#: Open wall ends closer than this many spacings that do not meet get a warning (see
#: :func:`_warn_unjoined_ends`); an opening narrower than that is not resolved anyway.
NEAR_MISS_SPACINGS = 2.0


def _warn_unjoined_ends(walls: Sequence[Polyline], l0: float) -> None:
    """A WcmpsWarning for two ends of open walls (of two pieces, or the two ends of one
    piece of three or more sides) that come within ``NEAR_MISS_SPACINGS`` l0 of each other
    but do not meet (1e-6 l0, the joint tolerance of :func:`join_walls`): a piece drawn to
    a point a little off the other's end. Their corner is not filled, and water leaks into
    the solid there (a 0.1 mm miss at l0 = 15 mm let water into a stepped spillway's steps
    until it left the domain box). ``walls`` are the joined walls."""

    tol = _joint_tolerance(l0)
    owner, pts = [], []
    for i, w in enumerate(walls):
        if w.closed or _nearly_closed(w.vertices, tol):
            continue
        for v in (w.vertices[0], w.vertices[-1]):
            owner.append(i)
            pts.append(v)
    if len(pts) < 2:
        return
    P = np.asarray(pts)
    for a, b in sorted(cKDTree(P).query_pairs(NEAR_MISS_SPACINGS * l0)):
        if owner[a] == owner[b] and len(walls[owner[a]].vertices) < 4:
            continue  # the two ends of one segment or of one bend: no loop meant
        d = float(np.hypot(*(P[a] - P[b])))
        if d <= tol:
            continue  # they meet: joined, or warned of by join_walls / _warn_reversed_pieces
        warnings.warn(
            f"two wall ends at ({P[a][0]:.6g}, {P[a][1]:.6g}) and ({P[b][0]:.6g}, {P[b][1]:.6g}) are {d:.3g} m"
            f" ({d / l0:.3g} l0) apart and do not meet: the corner between them is not filled and water leaks"
            " into the solid there; give both the same point (within 1e-6 l0) to join them, or leave a gap of"
            f" at least {NEAR_MISS_SPACINGS:g} l0 if an opening is meant",
            WcmpsWarning, stacklevel=3)
        return


def _warn_reversed_pieces(walls: Sequence[Polyline], l0: float) -> None:
    """A WcmpsWarning for two open walls that meet end to end or start to start: one of them
    is drawn the other way round (its fluid side is the other's solid side), so they are
    not joined and the solid between them is not what was meant."""

    tol = _joint_tolerance(l0)
    ends = [(w.vertices[0], w.vertices[-1]) for w in walls if not _nearly_closed(w.vertices, tol)]
    for i in range(len(ends)):
        for j in range(i + 1, len(ends)):
            for a, b in ((ends[i][0], ends[j][0]), (ends[i][1], ends[j][1])):
                if _points_meet(a, b, tol):
                    warnings.warn(
                        f"two walls meet at ({a[0]:.6g}, {a[1]:.6g}) both starting or both ending there: one of them"
                        " runs the other way (a wall has the fluid on its left), so they are not joined and the"
                        " solid between them is not the one drawn; reverse one (or pass fluid_side='right')",
                        WcmpsWarning, stacklevel=3)
                    return


def _behind_nearest(sd: np.ndarray, l0: float, end: np.ndarray | None = None) -> np.ndarray:
    """For signed distances ``sd`` (walls x points; > 0 behind a surface), whether each
    point lies more than 1e-6 l0 behind the wall surface nearest to it. The nearest
    surface decides, so a point deep inside a solid, farther than its particle layers
    from the surface, counts; a point that a far-away open polyline's extension would put
    "behind" does not. ``end`` (same shape): where the nearest point is an open
    polyline's end; such a point never counts."""
    k = np.argmin(np.abs(sd), axis=0)
    cols = np.arange(sd.shape[1])
    out = sd[k, cols] > 1e-6 * l0
    if end is not None:
        out &= ~end[k, cols]
    return out


def behind_nearest_wall(walls: Sequence[Polyline], pts: np.ndarray, l0: float, *,
                        joined: bool = False) -> np.ndarray:
    """For each point (M, 2), whether it lies inside a solid as :meth:`Scene.build` judges
    fluid: behind the nearest surface of ``walls`` (joined as the build joins them), not
    where that nearest point is an open polyline's end, or inside a closed polyline's solid.
    ``joined``: the walls are already the output of :func:`join_walls` (a caller testing
    many point sets joins them once)."""
    if not walls or len(pts) == 0:
        return np.zeros(len(pts), dtype=bool)
    joined_walls = list(walls) if joined else join_walls(walls, l0)
    pairs = [signed_distance_to_polyline(pts, w.oriented, with_ends=True) for w in joined_walls]
    out = _behind_nearest(np.stack([p[0] for p in pairs]), l0, np.stack([p[1] for p in pairs]))
    for w in joined_walls:
        if w.closed:
            out |= _in_loop_solid(pts, w.oriented)
    return out


def _in_loop_solid(pts: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """Whether each point lies in the solid a closed polyline (fluid on its left) bounds:
    inside it when it runs clockwise (a pier, a block), outside it when anticlockwise (a
    closed tank)."""
    v = loop[:-1]
    area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
    inside = _points_in_polygon(pts[:, 0], pts[:, 1], v)
    return inside if area2 < 0 else ~inside


def _check_walls_have_particles(walls: Sequence[Polyline], S: np.ndarray, l0: float) -> None:
    """Every wall face must keep solid particles behind it: where a solid is thinner than
    about one spacing, the layers of each face lie in front of the other face and are all
    dropped, and water then runs through the solid without a word. Each polyline is sampled
    every l0/2 of its length (not within l0 of its open ends and sharp vertices) at its
    first layer's depth, l0/2 behind it; a sample with no kept solid particle within 1.5 l0
    (gaps of about 1.3 l0 occur at tight curves) raises GeometryError."""
    tree = cKDTree(S) if len(S) else None
    for w in walls:
        v = w.oriented
        seg = np.diff(v, axis=0)
        L = np.hypot(seg[:, 0], seg[:, 1])
        s = np.concatenate([[0.0], np.cumsum(L)])
        total = float(s[-1])
        turn = np.abs(_vertex_turns(v))
        avoid = list(s[1:-1][turn > math.radians(w.corner_angle)])
        if w.closed:
            avoid.append(0.0)
            avoid.append(total)
            lo, hi = 0.0, total
        else:
            lo, hi = l0, total - l0
        if hi <= lo:
            continue
        t = np.arange(lo, hi + 1e-12 * max(total, 1.0), 0.5 * l0)
        if avoid:
            t = t[np.min(np.abs(t[:, None] - np.array(avoid)[None, :]), axis=1) >= l0]
        if len(t) == 0:
            continue
        k = np.clip(np.searchsorted(s, t, side="right") - 1, 0, len(seg) - 1)
        frac = (t - s[k]) / np.maximum(L[k], 1e-300)
        nr = np.column_stack([seg[k, 1], -seg[k, 0]]) / np.maximum(L[k], 1e-300)[:, None]
        foot = v[k] + frac[:, None] * seg[k]
        q = foot + 0.5 * l0 * nr
        dist = np.full(len(q), np.inf) if tree is None else tree.query(q, k=1)[0]
        bad = dist > 1.5 * l0
        if np.any(bad):
            i = int(np.argmax(bad))
            a, b = v[k[i]], v[k[i] + 1]
            p = foot[i]
            raise GeometryError(
                f"the wall face from ({a[0]:.6g}, {a[1]:.6g}) to ({b[0]:.6g}, {b[1]:.6g}) has no wall particles"
                f" behind it near ({p[0]:.6g}, {p[1]:.6g}): the solid there is thinner than about one spacing"
                f" ({l0:g} m), so each face's particle layers lie in front of the other face and are dropped;"
                " draw the solid at least one spacing thick (a few, for the kernel's full support), or refine"
                " the spacing")
