"""Dahan Ghaleh (Dehn Qala) dam spillway: broad-crested weir, chute and flip bucket in 2D.

Physics
    The reconstructed longitudinal profile of ``geometry.py`` (reservoir reach, 60 m wide
    broad-crested weir, 2.0 m drop, transfer channel, parabola y = 0.03 x^2, 3H:2V chute,
    7 m bucket with its invert at 1020 m, 2V:3H reverse slope to the lip at 1022 m, plunge-pool
    floor at 1018 m), built through the public API exactly as a user would: the bed polyline
    as a wall, still water in the reservoir up to the 1D reservoir level, an inlet 0.4 m from
    the upstream end with the discharge per metre q = Q / 60, and an outlet at the end of the
    pool floor. Prototype (``scale = 1``) and Froude model (``scale = 100``, the paper's
    1:100) use the same dimensionless set-up: every length / scale, times and velocities /
    sqrt(scale); results are converted back to prototype units.

Solver parameters and start-up
    The ladder defaults (no artificial viscosity, bulk viscosity alpha_b = 0.05; the rung ran
    with alpha = 0.01 until the ladder's damping changed, when at 0.4 m the toe came out
    1.61 m deep at 6.29 m/s, against 1.28 m at 7.81 m/s now), with two rung-level modelling
    choices, stated here and in the report:
    - gravity is ramped in over the first ``START_RAMP`` = 3 s (prototype; cosine ramp,
      ``SolverParams.gravity_ramp``): the still reservoir water over the crest then pours
      off the 2.0 m drop onto the dry channel gradually instead of as a dam break;
    - the jet is taken out of the domain ``SINK_HEIGHT`` = 1.6 m above the 1018 m pool
      floor beyond the lip (``Outlet(y_min=..., y_min_from_x=...)``), instead of striking
      the dry floor at about 20 m/s. The jet length comes from the parabola fitted to the
      lower nappe above floor + 3 l0 and intersected with the floor, as before.
    Why, measured at 600 m3/s: with alpha = 0.01 and neither measure a run stopped with a
    particle out of the box in the start-up surge (0.3 m spacing, t = 2.0 s); with the ramp
    alone, as the jet began to land on the dry floor (0.4 m, t = 15.2 s; the sink cures it).
    This rung therefore ran with alpha = 0.05 before, and that viscosity (nu = alpha c0 l0
    = 3.2 m2/s at 0.2 m, with c0 = 318 m/s set by the 23 m fall to the pool floor) made the
    flow along the horizontal transfer channel nearly critical (toe 2.1-2.3 m deep at
    4.2-4.9 m/s, design 1.10 m at 9.10 m/s) and the reservoir 14 % too high over the crest.
    The upstream end wall stands ``UPSTREAM_WALL`` = 25 m above the water, so the inlet's
    start-up spray falls back into the reservoir (with 2 m a particle fell past it and out
    of the box: 0.2 m, t = 7.0 s).

Measurements (prototype units, time-averaged over the last third of the run, with spread)
    toe_depth, toe_velocity        vertical section on the transfer channel, Rand's (1955)
                                   free-overfall pool length 4.30 D^0.27 h downstream of the
                                   2.0 m drop (where the nappe has landed; the design report's
                                   1.10 m is the lossless balance at the toe)
    bucket_depth, bucket_velocity  vertical section at the bucket invert (bed horizontal)
    bucket_froude                  V / sqrt(g d) there
    jet_length, jet_height         lower nappe of the airborne jet (lowest fluid per 0.5 m
                                   bin beyond the lip), fitted by a parabola and intersected
                                   with the pool floor (1018 m); height of its apex above the
                                   lip. Upper nappe and centreline are stored too.
    jet_takeoff_angle, _velocity   the ballistic take-off the fitted lower-nappe parabola
                                   implies (tan theta = slope at the lip, V cos theta from
                                   its curvature) [deg, m/s]; with lip_velocity_1d (the 1D
                                   lip state) they explain the jet length (a table)
    min_bed_pressure               lowest time-averaged wall-particle pressure from the crest
                                   to the lip (weir, channel, chute, bucket) [Pa]; NOTE the
                                   solver clips negative pressure to 0 (the default), so this
                                   cannot be negative: the check is on the value, not the sign
    min_cavitation_index           sigma = (p_atm + p - p_v) / (rho V^2 / 2) along the bed, p the
                                   wall pressure, V the mean speed of the fluid within 2 l0 of
                                   the wall particle (where V > 1 m/s), p_v = 2330 Pa, p_atm =
                                   89.44 kPa (ISA at the site elevation 1040 m, an assumption)

Reference
    Design report values and the paper's WC-MPS values at 600 m3/s (SPEC 3.4, paper Table 2,
    rows 1-6: ``hydraulics1d.design_report_values``), and the independent 1D check of
    ``hydraulics1d.one_d_check`` on the same profile. Issue 5 target: rows 1-6 within 5 % of
    the design report at 600 m3/s at a spacing no coarser than the paper's 0.1 m.

Runtime (2 cores)
    quick: 600 m3/s at 0.5 m spacing to 20 s, about a minute (qualitative: the flow reaches
    the lip, the jet lands, sigma is computed). default: 600 m3/s at 0.4, 0.3 and 0.2 m, the
    model-scale twin at 0.3 m, 461 and 904 m3/s at 0.3 m, to 60 s: about an hour on one
    thread. full: the default's runs plus 600 m3/s at the paper's 0.1 m, to 60 s: about 2.5-3 h
    on 2 cores (the 0.1 m run alone 5853-7079 s on AMD EPYC VMs: 3.1x the particles and 2x the
    steps of 0.2 m). The other discharges and the model twin at 0.1 m are in no level (each another ~2 h on
    2 cores; ``run_one(461, 0.1, 60)`` makes one). Every finished run is kept in
    ``results/runs/`` (``wcmps.validation.RunCache``), so the same command, repeated in the
    same checkout, resumes where it stopped. Why 60 s (measured at 600 m3/s, 0.3 m, in an earlier
    version of this rung): the toe section is steady from about 25 s, but the 78 m channel is
    still filling then; the discharge through the bucket section was 7.5 / 8.0 / 8.4 / 9.3 /
    9.6 m2/s of the 10 entering at 20 / 25 / 30 / 40 / 55 s, so the averaging window (the
    last third) is 40-60 s; ``q_bucket`` (its mean over that window, against q) says how
    close to steady each run is.
"""

from __future__ import annotations

import math
import re
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from wcmps import Every, Polygon, Scene, Simulation
from wcmps import probes
from wcmps.defaults import default_params
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.scene import Kind
from wcmps.validation import Level, RunCache

from . import geometry as geo
from . import hydraulics1d as h1d

NAME = "dahan_ghaleh"
TITLE = "Dahan Ghaleh spillway (weir, chute, flip bucket)"
DESCRIPTION = (
    "The reconstructed Dahan Ghaleh spillway profile (benchmarks/dahan_ghaleh/geometry.py, every "
    "assumption in its table) fed through an inlet with q = Q / 60 m for Q = 461, 600 and 904 m3/s; "
    "depth and velocity at the weir toe and the bucket floor, the bucket Froude number, the jet "
    "trajectory and length to the 1018 m pool floor, bed pressure and cavitation index, against the "
    "design report (rows 1-6 of the paper's Table 2), the paper's WC-MPS and the 1D energy/GVF check "
    "on the same profile. Model scale (1:100) and prototype share one dimensionless set-up."
)
_ROWS = ("toe_depth", "toe_velocity", "bucket_depth", "bucket_velocity", "bucket_froude", "jet_length")
TARGETS: list[dict[str, Any]] = [
    *({"metric": f"{k}_error", "op": "<=", "value": 0.05, "where": "Q=600 dx=0.1",
       "label": f"{k} within 5 % of the design report (600 m3/s, 0.1 m)", "levels": ["full"]} for k in _ROWS),
    *({"metric": f"{k}_error", "op": "<=", "value": 0.05, "where": "Q=600 dx=0.2",
       "label": f"{k} within 5 % of the design report (600 m3/s, 0.2 m; coarser than the paper)",
       "levels": ["default"]} for k in _ROWS),
    {"metric": "scale_agreement", "op": "<=", "value": 0.02, "where": "Q=600 dx=0.3 1:100",
     "label": "model scale 1:100 vs prototype, worst of rows 1-6", "levels": ["default", "full"]},
    {"metric": "reaches_lip", "op": "==", "value": 1, "where": "all", "label": "flow reaches the lip"},
    {"metric": "jet_lands", "op": "==", "value": 1, "where": "all",
     "label": "jet lands on the pool floor (the fitted lower nappe, the jet leaving the domain 1.6 m above it)"},
    {"metric": "jet_grows_with_discharge", "op": "==", "value": 1, "where": "Q=904 dx=0.3",
     "label": "jet length and height grow with discharge (461 / 600 / 904 m3/s at 0.3 m)",
     "levels": ["default", "full"]},
    {"metric": "sigma_computed", "op": "==", "value": 1, "where": "all", "label": "cavitation index computed"},
    {"metric": "stable", "op": "==", "value": 1, "where": "all", "label": "no blow-up"},
]
RUNTIME = {"quick": "~1 min", "default": "~1 h", "full": "~2.5 h on 2 cores"}

G = h1d.G
RHO = h1d.RHO
WIDTH = h1d.WIDTH
SPRAY_HEADROOM = 200.0                 #: domain margin for spray above and beside the profile [m, prototype]
START_RAMP = 3.0                       #: gravity ramp at the start [s, prototype] (see the module docstring)
SINK_HEIGHT = 1.6                      #: jet taken out this far above the pool floor [m, prototype]
UPSTREAM_WALL = 25.0                   #: height of the upstream end wall above the water [m, prototype]
SNAP_T = (1.0, 5.0, 10.0, 15.0, 30.0)  #: output times [s, prototype]
JET_BIN = 0.5                          #: horizontal bin of the jet nappes [m, prototype]


def q_per_metre(discharge: float) -> float:
    """Prototype discharge per metre q = Q / 60 [m2/s]."""
    return float(discharge) / WIDTH


def rand_pool_length(q: float, drop: float) -> float:
    """Rand (1955) free-overfall pool length 4.30 D^0.27 h, D = q^2 / (g h^3) [m]."""
    D = q * q / (G * drop**3)
    return 4.30 * D**0.27 * drop


def _geometry(scale: float) -> geo.SpillwayGeometry:
    return geo.DEFAULT if scale == 1.0 else geo.scaled(geo.DEFAULT, scale)


def setup(*, discharge: float = 600.0, spacing: float = 0.1, scale: float = 1.0, threads: int = 0,
          **overrides: Any) -> Simulation:
    """The spillway at Q = ``discharge`` m3/s (prototype) with particle spacing ``spacing``
    (prototype metres) at length scale 1:``scale``; ``overrides`` change SolverParams fields."""
    if not (math.isfinite(scale) and scale >= 1.0):
        raise ValueError(f"scale must be >= 1 (1 = prototype, 100 = the paper's model), got {scale!r}")
    g = _geometry(scale)
    l0 = spacing / scale
    qp = q_per_metre(discharge)
    q = qp / scale**1.5
    level = h1d.reservoir_level(qp) / scale
    st = geo.stations(g)
    overrides.setdefault("gravity_ramp", START_RAMP / math.sqrt(scale))
    params = default_params(l0, velocity_scale=math.sqrt(2 * G * (level - g.pool_floor_elevation)),
                            threads=threads, **overrides)
    ncol = int(math.ceil((params.re + l0) / l0))
    x_in = ncol * l0
    z_res = g.reservoir_bed_elevation
    # the upstream end wall stands UPSTREAM_WALL above the water: the inlet's start-up spray
    # (single particles thrown up and back, 10 m high at 0.2 m spacing) falls back into the
    # reservoir instead of past the wall and out of the box (measured: the 0.2 m run stopped
    # at t = 7.0 s that way with a wall 2 m above the water)
    bed = geo.profile(g, spacing=l0, upstream_wall=level - z_res + UPSTREAM_WALL / scale)
    # Headroom for spray: where the jet strikes the dry pool floor at ~20 m/s, the impact
    # squeezes a few particles and throws them up (seen at up to 60 m/s at 0.4 m spacing); with
    # the scene's default box (20 m margin) one such particle stopped the run. They fly and
    # fall back; the box only has to hold their flight.
    pad = SPRAY_HEADROOM / scale
    scene = Scene(spacing=l0, domain=(-pad, g.pool_floor_elevation - 10.0 / scale,
                                      st["pool_end"] + pad, level + pad))
    scene.add_wall(bed)
    water = geo.reservoir_polygon(g, level, spacing=l0).copy()
    water[:, 0] = np.maximum(water[:, 0], x_in + 0.5 * l0)
    scene.add_fluid(Polygon(_dedupe(water)))
    inlet = Inlet.from_discharge(x=x_in, bed=z_res, depth=level - z_res, discharge=q)
    outlet = Outlet(x=st["pool_end"] - 2 * l0, y_min=g.pool_floor_elevation + SINK_HEIGHT / scale,
                    y_min_from_x=st["lip"] + 0.5 / scale)
    n_fluid_max = int(1.5 * _wetted_area(g, qp, scale) / (l0 * l0)) + 4000
    return open_simulation(scene, params, inlets=[inlet], outlets=[outlet], store=n_fluid_max)


def _dedupe(poly: np.ndarray) -> np.ndarray:
    keep = np.ones(len(poly), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(poly, axis=0)) > 1e-12, axis=1)
    if np.all(np.abs(poly[-1] - poly[0]) <= 1e-12):
        keep[-1] = False
    return poly[keep]


def _wetted_area(g: geo.SpillwayGeometry, qp: float, scale: float) -> float:
    """A generous estimate of the water area at steady state (model units): the reservoir
    and crest water plus q / V_min along the rest of the profile."""
    st = geo.stations(g)
    level = h1d.reservoir_level(qp) / scale
    res = (level - g.reservoir_bed_elevation) * st["crest_end"]
    rest = (st["pool_end"] - st["crest_end"]) * 1.2 * (qp / 8.0) / scale
    return res + rest


def _levels(level: Level) -> dict[str, Any]:
    if level == Level.QUICK:
        return {"runs": [(600.0, 0.5, 1.0)], "t_end": 20.0}
    if level == Level.DEFAULT:
        return {"runs": [(600.0, 0.4, 1.0), (600.0, 0.3, 1.0), (600.0, 0.2, 1.0), (600.0, 0.3, 100.0),
                         (461.0, 0.3, 1.0), (904.0, 0.3, 1.0)], "t_end": 60.0}
    return {"runs": [(600.0, 0.4, 1.0), (600.0, 0.3, 1.0), (600.0, 0.2, 1.0), (600.0, 0.1, 1.0),
                     (600.0, 0.3, 100.0), (461.0, 0.3, 1.0), (904.0, 0.3, 1.0)], "t_end": 60.0}


def inputs(level: Level) -> dict[str, Any]:
    return {"levels": _levels(level),
            "params": setup(spacing=1.0).params.to_dict() | {"spacing": None, "sound_speed": None}}


def _label(discharge: float, spacing: float, scale: float) -> str:
    s = f"Q={discharge:g} dx={spacing:g}"
    return s if scale == 1.0 else f"{s} 1:{scale:g}"


# ----------------------------------------------------------------------------- measurement
def _nappe_parabola(xc: np.ndarray, yc: np.ndarray, x_lip: float, floor: float,
                    l0: float) -> tuple[float, float, float] | None:
    """Coefficients (c2, c1, c0) of y = c0 + c1 (x - x_lip) + c2 (x - x_lip)^2 fitted to the
    airborne points of a binned nappe, or None (fewer than 4 points, or not falling)."""
    ok = np.isfinite(yc) & (yc > floor + 3 * l0)
    if np.count_nonzero(ok) < 4:
        return None
    c2, c1, c0 = (float(c) for c in np.polyfit(xc[ok] - x_lip, yc[ok], 2))
    return (c2, c1, c0) if c2 < 0 else None


def jet_takeoff(xc: np.ndarray, yc: np.ndarray, x_lip: float, floor: float, l0: float,
                g: float = G) -> tuple[float, float]:
    """Take-off angle [rad] and speed of the ballistic flight that a nappe's fitted parabola
    is: tan(theta) = c1 and V cos(theta) = sqrt(-g / (2 c2)) (same length unit as the points,
    speed in that unit per second). NaN, NaN where no parabola fits."""
    fit = _nappe_parabola(xc, yc, x_lip, floor, l0)
    if fit is None:
        return math.nan, math.nan
    c2, c1, _ = fit
    theta = math.atan(c1)
    return theta, math.sqrt(-g / (2.0 * c2)) / math.cos(theta)


def _fit_nappe(xc: np.ndarray, yc: np.ndarray, x_lip: float, z_lip: float, floor: float,
               l0: float) -> tuple[float, float]:
    """Jet length (from the lip) and apex height (above the lip) of a nappe given by binned
    points (xc, yc): a parabola through the airborne points, intersected with the floor."""
    fit = _nappe_parabola(xc, yc, x_lip, floor, l0)
    if fit is None:
        return math.nan, math.nan
    c2, c1, c0 = fit
    roots = np.roots([c2, c1, c0 - floor])
    roots = roots[np.isreal(roots)].real
    roots = roots[roots > 0]
    if roots.size == 0:
        return math.nan, math.nan
    xa = -c1 / (2 * c2)
    apex = c0 - c1 * c1 / (4 * c2) if xa > 0 else c0
    return float(roots.max()), float(apex - z_lip)


def run_one(discharge: float, spacing: float, t_end: float, *, scale: float = 1.0, threads: int = 0,
            progress: bool | None = None, snapshots: bool = False, results_dir: Path | None = None,
            **overrides: Any) -> dict[str, Any]:
    """One spillway run to ``t_end`` prototype seconds; the record is in prototype units."""
    sim = setup(discharge=discharge, spacing=spacing, scale=scale, threads=threads, **overrides)
    g = _geometry(scale)
    st = geo.stations(g)
    l0 = sim.params.spacing
    qp = q_per_metre(discharge)
    q_in = sim.inlets[0].discharge(l0)  # type: ignore[attr-defined]
    ts = math.sqrt(scale)               # prototype time / model time (and velocity ratio)
    L = scale                           # prototype length / model length
    drop = g.drop_height
    x_toe = st["weir_toe"] + rand_pool_length(q_in, drop)  # D is dimensionless: model units work
    x_bucket = st["bucket_floor"]
    x_lip, z_lip = st["lip"], g.lip_elevation
    floor = g.pool_floor_elevation
    x_res = 0.5 * st["weir_upstream_face"]
    kind = sim.view("kind")
    wall = np.nonzero((kind == Kind.WALL) & (sim.view("x") >= st["crest_start"]) & (sim.view("x") <= x_lip))[0]
    xw, yw = np.array(sim.view("x")[wall]), np.array(sim.view("y")[wall])
    bins = np.arange(x_lip, st["pool_end"], JET_BIN / L)
    xc = 0.5 * (bins[:-1] + bins[1:])
    x_surf = np.arange(0.0, st["pool_end"], 0.5 / L)
    t_avg = (2.0 / 3.0) * t_end / ts
    rec: list[tuple[float, ...]] = []
    p_samples: list[np.ndarray] = []
    v_samples: list[np.ndarray] = []
    lo_s: list[np.ndarray] = []
    up_s: list[np.ndarray] = []
    surfaces: dict[float, np.ndarray] = {}
    snaps: dict[float, dict[str, np.ndarray]] = {}
    pending = [t for t in SNAP_T if t <= t_end + 1e-9]
    front = [0.0]

    def observe(s: Simulation) -> None:
        f = s.view("kind") == Kind.FLUID
        x, y, u, v = s.view("x")[f], s.view("y")[f], s.view("u")[f], s.view("v")[f]
        if x.size:
            front[0] = max(front[0], float(x.max()))
        toe = probes.section(s, x_toe, bed=g.toe_elevation, width=1.5 * l0)
        bk = probes.section(s, x_bucket, bed=g.bucket_invert_elevation, width=1.5 * l0)
        lev = float(probes.water_level(s, [x_res], width=1.5 * l0)[0])
        rec.append((s.time, toe["depth"], toe["velocity"], bk["depth"], bk["velocity"], bk["q"], lev))
        while pending and s.time * ts >= pending[0] - 1e-9:
            t = pending.pop(0)
            surfaces[t] = probes.water_level(s, x_surf, width=0.5 / L)
            if snapshots:
                keep = np.arange(x.size)[:: max(1, x.size // 6000)]
                snaps[t] = {"x": (x[keep] * L).astype(np.float32), "y": (y[keep] * L).astype(np.float32),
                            "c": (s.view("p")[f][keep] * L).astype(np.float32)}
        if s.time >= t_avg:
            p_samples.append(np.array(s.view("p")[wall]))
            tree = cKDTree(np.column_stack([x, y])) if x.size else None
            sp = np.full(len(wall), np.nan)
            if tree is not None:
                nb = tree.query_ball_point(np.column_stack([xw, yw]), 2.0 * l0)
                speed = np.hypot(u, v)
                sp = np.array([speed[j].mean() if j else np.nan for j in nb])
            v_samples.append(sp)
            air = (x > x_lip) & (y > floor + 1.5 * l0)
            k = np.digitize(x[air], bins) - 1
            lo = np.full(xc.size, np.nan)
            up = np.full(xc.size, np.nan)
            if np.any(air):
                ya = y[air]
                good = (k >= 0) & (k < xc.size)
                for kk in np.unique(k[good]):
                    sel = k == kk
                    lo[kk] = ya[sel].min() - 0.5 * l0
                    up[kk] = ya[sel].max() + 0.5 * l0
            lo_s.append(lo)
            up_s.append(up)

    sim.add_callback(Every(dt=0.1 / ts), observe)
    stable, message = 1, ""
    w0 = time.perf_counter()
    try:
        sim.run(t_end / ts, progress=progress)
    except Exception as exc:  # SimulationDiverged (or the store running out): recorded
        stable, message = 0, str(exc)
    wall_s = time.perf_counter() - w0
    arr = np.array(rec, dtype=float).reshape(-1, 7)
    late = arr[:, 0] >= t_avg

    def avg(col: int, unit: float) -> tuple[float, float]:
        v = arr[late, col]
        v = v[np.isfinite(v)]
        return (float(np.mean(v) * unit), float(np.std(v) * unit)) if v.size else (math.nan, math.nan)

    toe_d, toe_d_sd = avg(1, L)
    toe_v, toe_v_sd = avg(2, ts)
    bk_d, bk_d_sd = avg(3, L)
    bk_v, bk_v_sd = avg(4, ts)
    bk_q, _ = avg(5, L * ts)
    lev, _ = avg(6, L)
    fr = bk_v / math.sqrt(G * bk_d) if bk_d > 0 else math.nan
    # jet
    with warnings.catch_warnings():  # all-NaN bins (no jet there): NaN, no warning
        warnings.simplefilter("ignore", RuntimeWarning)
        lo_m = np.nanmean(np.array(lo_s), axis=0) if lo_s else np.full(xc.size, np.nan)
        up_m = np.nanmean(np.array(up_s), axis=0) if up_s else np.full(xc.size, np.nan)
        frac = np.mean(np.isfinite(np.array(lo_s)), axis=0) if lo_s else np.zeros(xc.size)
    lo_m = np.where(frac >= 0.5, lo_m, np.nan)
    up_m = np.where(frac >= 0.5, up_m, np.nan)
    jl, jh = (v * L for v in _fit_nappe(xc, lo_m, x_lip, z_lip, floor, l0))   # prototype metres
    jlc, jhc = (v * L for v in _fit_nappe(xc, 0.5 * (lo_m + up_m), x_lip, z_lip, floor, l0))
    th_j, v_j = jet_takeoff(xc, lo_m, x_lip, floor, l0)
    v_j *= math.sqrt(L)                                                         # prototype m/s
    # bed pressure and sigma (prototype units)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pb = np.nanmean(np.array(p_samples), axis=0) * L if p_samples else np.full(len(wall), np.nan)
        vb = np.nanmean(np.array(v_samples), axis=0) * ts if v_samples else np.full(len(wall), np.nan)
    ch = geo.chainage(g, xw) * L
    order = np.argsort(ch)
    ch, pb, vb, xwo = ch[order], pb[order], vb[order], xw[order] * L
    wet = np.isfinite(pb) & np.isfinite(vb) & (vb > 1.0)
    sigma = np.full(ch.size, np.nan)
    sigma[wet] = (h1d.P_ATM_SITE + pb[wet] - h1d.P_VAPOUR) / (0.5 * RHO * vb[wet] ** 2)
    i_sig = int(np.nanargmin(sigma)) if np.any(np.isfinite(sigma)) else -1
    reaches = int(front[0] >= x_lip)
    lands = int(math.isfinite(jl))
    one_d = h1d.one_d_check(qp)
    meas = {"toe_depth": toe_d, "toe_velocity": toe_v, "bucket_depth": bk_d, "bucket_velocity": bk_v,
            "bucket_froude": fr, "jet_length": jl}
    out: dict[str, Any] = {
        "label": _label(discharge, spacing, scale), "discharge": discharge, "spacing": spacing, "scale": scale,
        "resolution": 1.0 / spacing if scale == 1.0 else 1.0 / spacing - 1e-3,
        "particles": sim.n_active, "wall_contacts": sim.wall_contacts, "steps": sim.step, "wall_s": wall_s, "threads": sim.threads,
        "particle_steps_per_s": sim.stats.particle_steps_per_s, "stable": stable, "message": message,
        "t_end": t_end, "simulated_s": sim.time * ts, "q": qp, "q_inlet": q_in * L * ts,
        "q_bucket": bk_q, "reservoir_level": lev,
        **meas,
        "toe_depth_std": toe_d_sd, "toe_velocity_std": toe_v_sd, "bucket_depth_std": bk_d_sd,
        "bucket_velocity_std": bk_v_sd, "toe_station_x": x_toe * L,
        "jet_height": jh, "jet_length_centreline": jlc, "jet_height_centreline": jhc,
        "jet_takeoff_angle": math.degrees(th_j), "jet_takeoff_velocity": v_j,
        "lip_velocity_1d": float(one_d["lip_velocity"]),
        "min_bed_pressure": float(np.nanmin(pb)) if np.any(np.isfinite(pb)) else math.nan,
        "min_cavitation_index": float(sigma[i_sig]) if i_sig >= 0 else math.nan,
        "min_cavitation_chainage": float(ch[i_sig]) if i_sig >= 0 else math.nan,
        "reaches_lip": reaches, "jet_lands": lands, "sigma_computed": int(i_sig >= 0),
    }
    for k in _ROWS:
        out[f"{k}_1d"] = float(one_d[k])
    if discharge == 600.0:
        for row in h1d.design_report_values():
            k = row["key"]
            out[f"{k}_design"] = row["design_report"]
            out[f"{k}_paper"] = row["paper_wcmps"]
            out[f"{k}_error"] = abs(meas[k] / row["design_report"] - 1.0) if math.isfinite(meas[k]) else math.nan
    out["_jet"] = ((xc - x_lip) * L, lo_m * L, up_m * L)
    out["_bed"] = (ch, pb, sigma)
    out["_surfaces"] = {t: (x_surf * L, s * L) for t, s in surfaces.items()}
    out["_snaps"] = snaps
    out["_wall"] = (sim.view("x")[sim.view("kind") == Kind.WALL] * L, sim.view("y")[sim.view("kind") == Kind.WALL] * L)
    return out


def _f(v: Any, nd: int = 3) -> str:
    return f"{v:.{nd}f}" if isinstance(v, float) and math.isfinite(v) else "n/a"


def _jet_table(runs: list[dict[str, Any]], ref: dict[str, Any] | None) -> dict[str, Any]:
    """Where the jet length comes from: the measured lower nappe is a ballistic flight (its
    fitted parabola); its take-off speed and angle against the 1D lip state and the lip angle,
    and the ballistic lengths with each of the two swapped in (prototype units)."""
    th_lip = geo.DEFAULT.lip_angle
    drop = geo.DEFAULT.lip_elevation - geo.DEFAULT.pool_floor_elevation

    def bal(V: float, th: float) -> float:
        return h1d.jet_ballistic(V, th, drop)["length"] if math.isfinite(V) and math.isfinite(th) else math.nan

    rows = []
    for r in runs:
        v1, vm, thm = r["lip_velocity_1d"], r["jet_takeoff_velocity"], math.radians(r["jet_takeoff_angle"])
        rows.append([r["label"], _f(r["jet_takeoff_angle"], 1), _f(vm, 2), _f(v1, 2), _f(r["jet_length"], 2),
                     _f(bal(v1, th_lip), 2), _f(bal(vm, th_lip), 2), _f(bal(v1, thm), 2), _f(bal(vm, thm), 2),
                     _f(r["jet_length_1d"], 2), _f(r.get("jet_length_design", math.nan), 1)])
    note = ""
    if ref is not None and math.isfinite(ref["jet_takeoff_velocity"]):
        v1, vm, thm = ref["lip_velocity_1d"], ref["jet_takeoff_velocity"], math.radians(ref["jet_takeoff_angle"])
        note = (f"Measured at {ref['label']}: the lower nappe leaves the lip at {ref['jet_takeoff_angle']:.1f} deg "
                f"(the reverse slope's lip angle is {math.degrees(th_lip):.1f} deg) and {vm:.2f} m/s "
                f"({100 * (vm / v1 - 1):+.1f} % on the 1D lip state's {v1:.2f} m/s). The design report's "
                f"{ref.get('jet_length_design', math.nan):.1f} m is the USBR formula (K = {h1d.USBR_K:g}) from "
                f"its lip state; on this profile's 1D state the USBR jet is {ref['jet_length_1d']:.2f} m and the "
                f"lossless ballistic one {bal(v1, th_lip):.2f} m. From there the measured take-off speed alone "
                f"gives {bal(vm, th_lip):.2f} m, the measured take-off angle alone {bal(v1, thm):.2f} m, both "
                f"{bal(vm, thm):.2f} m from the lip point (measured {ref['jet_length']:.2f} m; the fitted "
                "nappe need not pass exactly through the lip point). So the difference from the design "
                "report splits into the trajectory formula (K < 1 against lossless flight), the take-off "
                "speed and the take-off angle, in the amounts above.")
    return {"title": "Jet take-off: the fitted lower nappe as a ballistic flight, and the lengths it implies",
            "columns": ["run", "take-off angle [deg]", "take-off V [m/s]", "1D lip V [m/s]", "jet length [m]",
                        "ballistic 1D V, lip angle [m]", "ballistic take-off V, lip angle [m]",
                        "ballistic 1D V, take-off angle [m]", "ballistic take-off V and angle [m]",
                        "USBR K=0.9, 1D lip state [m]", "design report [m]"],
            "rows": rows, "note": note}


JET_TITLE_ALL = "Jet nappes from the lip (time-averaged)"
"""The title of the one jet figure of every run, before :func:`split_jet_plot`."""

_JET_LABEL = re.compile(r"^Q=(?P<q>[0-9.]+) dx=(?P<dx>[0-9.]+)(?P<model> 1:[0-9.]+)? (?P<nappe>lower|upper|centreline)$")
_JET_REF = re.compile(r"^Q=(?P<q>[0-9.]+) (USBR|ballistic lower) \(1D lip state\)$")


def split_jet_plot(plots: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The jet figure of every run (lower, upper nappe and centreline of each, the USBR and
    ballistic curves of each discharge: 27 curves at the full level) in two:

    - ``jet``: the resolution study at 600 m3/s, the centreline of every 600 m3/s run (the
      1:100 twin's in prototype units), both nappes of the finest prototype run, and the
      600 m3/s USBR and ballistic curves;
    - ``jet_discharge`` (with more than one discharge): both nappes of each discharge at the
      finest spacing every discharge was run at, with each discharge's USBR and ballistic
      curves.

    The curves are the figure's own, regrouped: no number changes. A list without the one
    jet figure (already split) is returned as it is."""
    i = next((k for k, p in enumerate(plots) if p.get("id") == "jet" and p.get("title") == JET_TITLE_ALL), None)
    if i is None:
        return plots
    old = plots[i]
    runs: dict[str, dict[str, Any]] = {}  # run label -> {"q", "dx", "model", nappe -> curve}
    refs: dict[float, list[dict[str, Any]]] = {}
    for c in old["curves"]:
        m = _JET_LABEL.match(c["label"])
        if m:
            key = c["label"].rsplit(" ", 1)[0]
            runs.setdefault(key, {"q": float(m["q"]), "dx": float(m["dx"]), "model": bool(m["model"])})[m["nappe"]] = c
            continue
        m = _JET_REF.match(c["label"])
        if not m:
            raise ValueError(f"jet figure: unexpected curve {c['label']!r}")
        refs.setdefault(float(m["q"]), []).append(c)
    base = {k: v for k, v in old.items() if k not in ("id", "title", "curves")}
    at600 = [r for r in runs.values() if r["q"] == 600.0]
    proto600 = [r for r in at600 if not r["model"]]
    curves = [r["centreline"] for r in at600]
    if proto600:
        finest = min(proto600, key=lambda r: r["dx"])
        curves += [finest["lower"], finest["upper"]]
    out = [{"id": "jet", "title": "Jet nappes from the lip at 600 m3/s: centrelines at every spacing, both nappes "
                                  "at the finest (time-averaged)", **base, "curves": curves + refs.get(600.0, [])}]
    discharges = sorted({r["q"] for r in runs.values()})
    shared = set.intersection(*({r["dx"] for r in runs.values() if r["q"] == q and not r["model"]}
                                for q in discharges)) if discharges else set()
    if len(discharges) > 1 and shared:
        dx = min(shared)
        curves = []
        for q in discharges:
            r = next(r for r in runs.values() if r["q"] == q and r["dx"] == dx and not r["model"])
            curves += [r["lower"], r["upper"]] + refs.get(q, [])
        out.append({"id": "jet_discharge", "title": f"Jet nappes from the lip by discharge, spacing {dx:g} m "
                                                    "(time-averaged)", **base, "curves": curves})
    return plots[:i] + out + plots[i + 1:]


def rederive(result: dict[str, Any]) -> dict[str, Any]:
    """A stored result of the code before the jet figure was split, with it split
    (:func:`split_jet_plot`: its curves regrouped, no number changed), so that the result
    can be carried over without a rerun (``scripts/carry_over_equivalent.py --rederive``
    checks on the quick level that this gives what a rerun gives, bitwise). Changes
    ``result`` in place and returns it."""
    result["plots"] = split_jet_plot(result.get("plots", []))
    return result


def run(level: Level, *, results_dir: Path, threads: int = 0, progress: bool | None = None,
        cache: RunCache | None = None) -> dict[str, Any]:
    """The rung at a level. With a ``cache`` (``wcmps validate`` gives one), each finished run
    is kept, so the full level (hours) can be made over several invocations."""
    lv = _levels(level)
    t_end = lv["t_end"]
    runs: list[dict[str, Any]] = []
    for Q, dx, s in lv["runs"]:
        spec = {"discharge": Q, "spacing": dx, "scale": s, "t_end": t_end, "snapshots": Q == 600.0 and s == 1.0}

        def one(Q: float = Q, dx: float = dx, s: float = s, snaps: bool = spec["snapshots"]) -> dict[str, Any]:
            return run_one(Q, dx, t_end, scale=s, threads=threads, progress=progress, snapshots=snaps)

        runs.append(cache.run(spec, one) if cache is not None else one())
    # model vs prototype at equal spacing
    for r in runs:
        if r["scale"] != 1.0:
            twin = next((p for p in runs if p["scale"] == 1.0 and p["discharge"] == r["discharge"]
                         and p["spacing"] == r["spacing"]), None)
            if twin is not None:
                d = [abs(r[k] / twin[k] - 1.0) for k in _ROWS if math.isfinite(r[k]) and math.isfinite(twin[k])
                     and twin[k] != 0]
                r["scale_agreement"] = max(d) if d else math.nan
    # worst of rows 1-6 (the Pareto error), and does the jet grow with the discharge?
    for r in runs:
        errs = [r[f"{k}_error"] for k in _ROWS if math.isfinite(r.get(f"{k}_error", math.nan))]
        r["rows_worst_error"] = max(errs) if errs else math.nan
    for dx in sorted({r["spacing"] for r in runs}):
        same = sorted((r for r in runs if r["scale"] == 1.0 and r["spacing"] == dx), key=lambda r: r["discharge"])
        if len({r["discharge"] for r in same}) >= 3:
            grows = all(b[k] > a[k] for a, b in zip(same, same[1:]) for k in ("jet_length", "jet_height"))
            same[-1]["jet_grows_with_discharge"] = int(grows)
    plots: list[dict[str, Any]] = []
    snaps_dir = results_dir / "snapshots"
    proto = [r for r in runs if r["scale"] == 1.0]
    finest600 = max((r for r in proto if r["discharge"] == 600.0), key=lambda r: r["resolution"], default=None)
    # the snapshots' walls: from the run they show
    wx, wy = finest600["_wall"] if finest600 else (np.zeros(0), np.zeros(0))
    sel = np.arange(len(wx))[:: max(1, len(wx) // 4000)]
    profile = geo.profile(geo.DEFAULT)
    for r in ([finest600] if finest600 else []):
        for t, sn in sorted(r["_snaps"].items()):
            snaps_dir.mkdir(parents=True, exist_ok=True)
            rel = f"snapshots/dahan_ghaleh_t{t:g}.npz"
            np.savez_compressed(results_dir / rel, x=sn["x"], y=sn["y"], c=sn["c"],
                                wall_x=np.asarray(wx[sel], np.float32), wall_y=np.asarray(wy[sel], np.float32))
            plots.append({"id": f"snap_t{t:g}", "kind": "scatter", "title": f"Pressure at t = {t:g} s, {r['label']}",
                          "xlabel": "x [m]", "ylabel": "elevation [m]", "clabel": "p [Pa]", "npz": rel})
    for r in proto:
        curves = [{"label": "bed", "x": profile[:, 0].tolist(), "y": profile[:, 1].tolist(), "style": "line"}]
        for t, (xs, zs) in sorted(r["_surfaces"].items()):
            ok = np.isfinite(zs)
            curves.append({"label": f"t = {t:g} s", "x": xs[ok].tolist(), "y": zs[ok].tolist(), "style": "line"})
        plots.append({"id": f"surface_{r['label']}".replace(" ", "_").replace("=", "").replace(":", "_"),
                      "kind": "line", "title": f"Free surface at the output times, Q = {r['discharge']:g} m3/s, "
                               f"spacing {r['spacing']:g} m",
                      "xlabel": "x [m]", "ylabel": "elevation [m]", "curves": curves})
    bed_curves, sig_curves, jet_curves = [], [], []
    for r in runs:
        ch, pb, sg = r.pop("_bed")
        ok = np.isfinite(pb)
        bed_curves.append({"label": r["label"], "x": ch[ok].tolist(), "y": (pb[ok] / 1e3).tolist(), "style": "line"})
        ok = np.isfinite(sg)
        sig_curves.append({"label": r["label"], "x": ch[ok].tolist(), "y": sg[ok].tolist(), "style": "markers"})
        xj, lo, up = r.pop("_jet")
        ok = np.isfinite(lo) & np.isfinite(up)
        jet_curves.append({"label": f"{r['label']} lower", "x": xj[ok].tolist(),
                           "y": (lo[ok] - geo.DEFAULT.lip_elevation).tolist(), "style": "line"})
        jet_curves.append({"label": f"{r['label']} upper", "x": xj[ok].tolist(),
                           "y": (up[ok] - geo.DEFAULT.lip_elevation).tolist(), "style": "line"})
        jet_curves.append({"label": f"{r['label']} centreline", "x": xj[ok].tolist(),
                           "y": (0.5 * (lo[ok] + up[ok]) - geo.DEFAULT.lip_elevation).tolist(), "style": "dashed"})
        for k in ("_surfaces", "_snaps", "_wall"):
            r.pop(k, None)
    for Q in sorted({r["discharge"] for r in runs}):
        od = h1d.one_d_check(q_per_metre(Q))
        jets = od["jets"]
        for name, key in (("USBR", "usbr_path"), ("ballistic lower", "ballistic_lower_path")):
            pth = jets[key]
            jet_curves.append({"label": f"Q={Q:g} {name} (1D lip state)", "x": (pth[:, 0] - jets["lip_x"]).tolist(),
                               "y": (pth[:, 1] - geo.DEFAULT.lip_elevation).tolist(), "style": "line"})
    plots += [
        {"id": "bed_pressure", "kind": "line",
         "title": "Bed pressure along the chainage, crest start to lip (time-averaged)",
         "xlabel": "chainage [m]", "ylabel": "p [kPa]", "curves": bed_curves, "hlines": [{"y": 0.0, "label": "0"}]},
        {"id": "sigma", "kind": "line", "title": "Cavitation index along the chainage", "xlabel": "chainage [m]",
         "ylabel": "sigma [-]", "curves": sig_curves, "hlines": [{"y": 1.8, "label": "sigma = 1.8"}]},
        {"id": "jet", "kind": "line", "title": JET_TITLE_ALL,
         "xlabel": "x - x_lip [m]", "ylabel": "elevation - lip [m]", "curves": jet_curves,
         "hlines": [{"y": geo.DEFAULT.pool_floor_elevation - geo.DEFAULT.lip_elevation, "label": "pool floor"}]},
    ]
    tables: list[dict[str, Any]] = []
    rows = []
    ref_run = finest600
    for row in h1d.design_report_values():
        k = row["key"]
        v = ref_run[k] if ref_run else math.nan
        rows.append([str(row["row"]), row["quantity"], row["unit"], _f(row["design_report"], 3),
                     _f(row["paper_wcmps"], 3), _f(v), _f(ref_run[f"{k}_1d"]) if ref_run else "n/a",
                     _f(100 * ref_run[f"{k}_error"], 1) if ref_run else "n/a", _f(row["paper_error_percent"], 1)])
    tables.append({"title": f"Rows 1-6 at 600 m3/s ({ref_run['label'] if ref_run else 'not run'})",
                   "columns": ["row", "quantity", "unit", "design report", "paper WC-MPS", "wcmps", "1D check",
                               "wcmps error [%]", "paper error [%]"], "rows": rows,
                   "note": "Rows 3-5 are a consistency check, not a prediction: the paper does not give the crest "
                           "elevation and the reconstruction derives it from the design report's bucket-floor state "
                           "(geometry.ASSUMPTIONS). Rows 1-2: the design report's toe state is the lossless energy "
                           "balance at the foot of the 2 m drop; the simulated toe tends with refinement to the "
                           "free-overfall state, impact loss included (Rand 1955), where the paper's WC-MPS also lies. "
                           "Row 6: the design's length is the USBR formula with K = 0.9; the simulated jet leaves the "
                           "lip faster than the 1D lip state (take-off table below), why is not resolved; the jet is "
                           "taken out 1.6 m above the pool floor and its length is the fitted lower nappe carried "
                           "down to 1018 m."})
    tables.append({"title": "All runs (prototype units)",
                   "columns": ["run", "toe d [m]", "toe V [m/s]", "bucket d [m]", "bucket V [m/s]", "Fr",
                               "jet length [m]", "jet height [m]", "min p_bed [kPa]", "min sigma",
                               "at chainage [m]", "wall [s]"],
                   "rows": [[r["label"], _f(r["toe_depth"]), _f(r["toe_velocity"], 2), _f(r["bucket_depth"]),
                             _f(r["bucket_velocity"], 2), _f(r["bucket_froude"], 2), _f(r["jet_length"], 2),
                             _f(r["jet_height"], 2), _f(r["min_bed_pressure"] / 1e3, 2),
                             _f(r["min_cavitation_index"], 2), _f(r["min_cavitation_chainage"], 1),
                             _f(r["wall_s"], 0)] for r in runs]})
    tables.append(_jet_table(runs, finest600))
    tables.append({"title": "Reconstruction assumptions (geometry.ASSUMPTIONS)",
                   "columns": ["name", "value", "unit", "source or reasoning"],
                   "rows": [[a.name, f"{a.value:.6g}" if isinstance(a.value, float) else str(a.value), a.unit,
                             a.source_or_reasoning] for a in geo.ASSUMPTIONS]})
    return {"runs": runs, "plots": split_jet_plot(plots), "tables": tables,
            "pareto": {"error_metric": "rows_worst_error", "cost_metric": "wall_s"}}
