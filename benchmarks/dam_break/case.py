"""Dam break: a water column a x 2a collapsing in a tank 4a wide (SPEC 3.2, issue 3).

Physics
    A column of water a = 0.146 m wide and 2a high stands at the left of a tank 4a wide
    and is released at t = 0 (no gate). The surge front runs along the bed and hits the
    right wall at about T = t sqrt(2g/a) = 3.2 in the experiment of Martin & Moyce (1952,
    n^2 = 2), the column at the left wall falls (H = h/(2a) against tau = t sqrt(g/a)),
    and the water runs up the right wall.

Set-up
    Tank: walls x = 0, x = 4a, bed y = 0, side walls 8a high (open top; with 4a, spray
    thrown up the right wall after the impact reached 5.7a and flew over the left wall at
    T = 5.1 in the a/l0 = 40 run of 2026-12-15, which the domain guard stopped) with one wall
    layer and ghost layers covering the kernel (``Scene.add_box``), no-slip
    (``FREE_SLIP``, see the note there). Fluid: a/l0 x 2a/l0
    particles on the lattice, at rest, p = 0, gravity on at once. Solver defaults
    (``wcmps.defaults.default_params``) with velocity scale U = sqrt(2 g (2a)) = 2.39 m/s
    (free fall from the column top; the measured front speed is 1.4 sqrt(2ga) = 2.4 m/s),
    so c0 = 15 U = 35.9 m/s (the ladder default). The stability map varies Courant, c0/U (``sound_speed_factor``)
    and re/l0.

Measurements (time series, every 0.05 in T; wall probe every 5 steps)
    front   x_front: right edge (centre + l0/2) of the right-most fluid particle within 2 l0
            of the bed that has >= 3 fluid neighbours within re (a lone splash particle
            does not count). Z = x_front / a, T = t sqrt(2g/a). Z(0) = 1 exactly.
    height  h: top edge (centre + l0/2) of the highest fluid particle whose centre lies
            within one spacing of the left wall and that has >= 3 fluid neighbours.
            H = h / (2a), tau = t sqrt(g/a) (Table 6's time scale differs from Table 2's).
    energy  fluid kinetic + potential energy (y from the bed) over its initial value.
    probe   pressure at the right-wall point (4a, 0.2a), Shepard-interpolated from fluid
            and wall particles within re (the rule of ``wcmps.probes.pressure_at``; NaN
            when dry). Its noise is the RMS of p minus its moving average over
            0.1 sqrt(a/g) (12.2 ms), after the probe first gets wet.

Errors (no time shift)
    front_error_mm   mean |Z_sim - Z_ref| / Z_ref over the Martin & Moyce Table 2 points
                     with Z_ref < 4 (before the front reaches the right wall), a fraction.
                     ``mm`` means Martin & Moyce, not millimetres.
    front_abs_dev_mm the same comparison as a mean absolute distance, in millimetres.
    height_error_mm  mean |H_sim - H_ref| / H_ref over the Table 6 points within the run.
    front_error_ko   as front_error_mm against the Koshizuka & Oka (1996) curve (PySPH's
                     digitisation; Z < 4; its T = 0, Z = 1 point, the initial state, is left
                     out, as in every comparison: see ``compare``).
    front_error_mm_shifted  labelled extra: front_error_mm with the sim time shifted by
                     the best shift ``front_shift_T`` in [-0.5, 1.0] (experiments lag).
    front_error_rise, height_error_rise  the run's error minus the smallest error of the
                     coarser runs (negative: it fell; NaN for the coarsest): the issue's
                     "errors fall (or stay within noise) as resolution increases", with half a
                     percentage point as the noise allowance.

Runtime (2 cores)
    quick: a/l0 = 10, 20 to T = 5 + a 7-run map at a/l0 = 10, well under a minute.
    default: a/l0 = 20, 40, 80 to T = 6, reduced stability map at a/l0 = 20 (21 runs),
    stabiliser comparison at a/l0 = 40, about 17 minutes on one thread of the AMD EPYC VM
    (64 min on the 2.0 GHz Xeon VM of 2026-12-19). full: a/l0 = 20 .. 160 and
    the full 60-run stability map at a/l0 = 40 (hours).
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from wcmps import Every, Rectangle, Scene, Simulation
from wcmps.defaults import DEFAULTS, default_params
from wcmps.errors import SimulationDiverged
from wcmps.params import PressureGradient
from wcmps.scene import Kind
from wcmps.validation import Level

# ----------------------------------------------------------------------------- case
NAME = "dam_break"
TITLE = "Dam break (Martin & Moyce 1952; Koshizuka & Oka 1996)"
DESCRIPTION = (
    "Water column a x 2a (a = 0.146 m) at the left of a tank 4a wide (side walls 8a high, "
    "wall + ghost layers), released at t = 0 without a gate. Solver defaults with velocity "
    "scale U = sqrt(2 g 2a) = 2.39 m/s, so c0 = 15 U = 35.9 m/s (the ladder default; the stability map below shows its margin); no-slip walls (the "
    "default; the numerical viscosity acts between fluid particles only).\n\n"
    "- Front: Z = x_front/a against T = t sqrt(2g/a); x_front is the right edge of the "
    "right-most fluid particle within 2 l0 of the bed having at least 3 fluid neighbours "
    "(no lone splash particle).\n"
    "- Height: H = h/(2a) against tau = t sqrt(g/a) (the time scale of Martin & Moyce's "
    "Table 6); h is the top edge of the highest fluid particle (with neighbours) within one "
    "spacing of the left wall.\n"
    "- front_error_mm, height_error_mm, front_error_ko: mean absolute relative deviation "
    "(a fraction, 0.05 = 5 %; 'mm' = Martin & Moyce, not millimetres) of Z against Table 2 "
    "(points with Z < 4, before the front reaches the right wall), of H against Table 6 and of "
    "Z against the Koshizuka & Oka (1996) curve (reference points at T = 0, the initial "
    "state, left out), all WITHOUT any time shift. "
    "front_abs_dev_mm / height_abs_dev_mm / front_abs_dev_ko_mm: the same comparisons as a "
    "mean absolute distance in millimetres. front_error_mm_shifted is a labelled extra: the "
    "front error after the best time shift front_shift_T (experiments lag early on because "
    "of the gate removal). front_error_rise / height_error_rise: the run's error minus the "
    "smallest error of the coarser runs (negative: it fell; blank for the coarsest).\n"
    "- energy_growth: max over the run of E/E0 - 1 (fluid kinetic + potential energy), 0 when E "
    "never exceeds E0; energy_rise: the largest rise of E above its lowest value so far, max over t "
    "of (E(t) - min over s <= t of E(s)) / E0, which sees a rise below E0 too (at the wall impact: "
    "work done by the min-pressure gradient and the extrapolated wall pressure, measured by "
    "scripts/dam_break_energy_budget.py; not the compression energy, which peaks at 0.1 % of E0); "
    "energy_end_ratio: E/E0 at the end.\n"
    "- Wall probe at (4a, 0.2a) on the right wall: wall_p_peak_rel = peak p/(rho g 2a); "
    "wall_p_hf_rms_rel = RMS of p minus its 12 ms moving average after first wetting, "
    "over rho g 2a (the pressure noise).\n\n"
    "Stability map (written to dam_break_stability.json): Courant x c0/U x re/l0 run to T = 6 "
    "(through the wall impact). The full issue grid (Courant 0.1-0.5 x c0/U 10, 15, 20, 30 x "
    "re/l0 2.1, 3.1, 4.0 at a/l0 = 40, 60 runs) is run at the full level only; the default "
    "level runs a REDUCED map at a/l0 = 20 (Courant 0.1-0.5 x re/l0 2.1, 3.1, 4.0 at "
    "c0/U = 10, plus c0/U 15, 20, 30 at Courant 0.2 and 0.5, re/l0 3.1), the quick level a "
    "7-run map at a/l0 = 10. The stabiliser comparison (the default particle shifting 0.01 + bulk "
    "viscosity alpha_b = 0.05, each switched off, the former default artificial viscosity alpha = 0.01 "
    "without the bulk term, alpha = 0.05, alpha = 0.01 with it, and the defaults with free-slip walls) runs at "
    "one resolution (a/l0 = 40 by default, 10 at the quick level)."
)
TARGETS = [
    # the resolution (the default level's finest; the quick level has no such run,
    # so `pytest benchmarks` checks only the quick bound below there)
    {"metric": "front_error_mm", "op": "<=", "value": 0.05, "where": "a/l0=80",
     "label": "front error vs Martin & Moyce Table 2 (no time shift)"},
    {"metric": "height_error_mm", "op": "<=", "value": 0.05, "where": "a/l0=80",
     "label": "height error vs Martin & Moyce Table 6 (no time shift)"},
    # "errors fall (or stay within noise) as resolution increases": the finest run's error minus
    # the smallest error of the coarser runs, at most half a percentage point
    {"metric": "front_error_rise", "op": "<=", "value": 0.005, "where": "a/l0=80",
     "label": "front error falls with resolution (a/l0=80 minus the best coarser, <= 0.5 points)"},
    {"metric": "height_error_rise", "op": "<=", "value": 0.005, "where": "a/l0=80",
     "label": "height error falls with resolution (a/l0=80 minus the best coarser, <= 0.5 points)"},
    {"metric": "front_error_mm", "op": "<=", "value": 0.10, "where": "all",
     "label": "front error at every resolution (quick CI bound)"},
    {"metric": "stable", "op": "==", "value": 1, "where": "all", "label": "no blow-up"},
    # max E/E0 - 1 (energy_growth, still reported) is 0 whenever E stays below E0, so it could not
    # fail; the rise above the running minimum can (an engineer's review of the report)
    {"metric": "energy_rise", "op": "<=", "value": 0.01, "where": "all", "levels": ["default", "full"],
     "label": "fluid energy never rises by more than 1 % of E0 (above its lowest value so far)"},
]
#: wall time per level on one thread of the 2-core VM (full: a/l0 = 160 and the 60-run map at a/l0 = 40)
RUNTIME = {"quick": "~1 min", "default": "~10 min", "full": "~3 h"}

G = 9.81
RHO = 1000.0
A = 0.146                         # column width [m]
TANK_W = 4.0 * A
TANK_H = 8.0 * A                  # tall enough that the spray after the impact stays in
PROBE = (TANK_W, 0.2 * A)         # right-wall pressure probe [m]
U_SCALE = math.sqrt(2.0 * G * 2.0 * A)
T_SCALE = math.sqrt(2.0 * G / A)  # T = t * T_SCALE
TAU_SCALE = math.sqrt(G / A)      # tau = t * TAU_SCALE
P_SCALE = RHO * G * 2.0 * A       # rho g (2a) [Pa]
Z_WALL = TANK_W / A
OBS_DT_T = 0.05                   # observation interval in T
PROBE_STEPS = 5                   # wall probe every this many steps
HF_WINDOW_S = 0.1 * math.sqrt(A / G)
SNAP_T = (1.0, 2.0, 3.0, 5.0)
#: Wall condition: no-slip (the SolverParams default). Before the core applied the
#: numerical viscosity nu_art = alpha c0 l0 between fluid particles only, no-slip walls
#: grew a boundary layer several spacings thick that held the column at the left wall
#: (a/l0 = 20: height error 86 %, impact at T = 4.9 instead of 3.2) and this case ran
#: free-slip; with the current core no-slip and free-slip agree at a/l0 = 20 (front 3.42 /
#: 3.43 %, height 1.48 / 1.84 %). The stabiliser comparison keeps a free-slip run.
FREE_SLIP = False

DATA_DIR = Path(__file__).parent / "data"
REFERENCES = {
    "mm_front": ("martin_moyce1952_front_n2_2_table2_ocellaris.csv", "Martin & Moyce Table 2"),
    "mm_front_lethe": ("martin_moyce1952_front_n2_2_lethe.csv", "Martin & Moyce (Lethe transcription)"),
    "mm_height": ("martin_moyce1952_height_n2_2_table6_ocellaris.csv", "Martin & Moyce Table 6"),
    "ko_front": ("koshizuka_oka1996_front_pysph.csv", "Koshizuka & Oka 1996"),
}


def load_reference(key: str) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) columns of a reference CSV (``#`` header lines skipped)."""
    import pandas as pd

    df = pd.read_csv(DATA_DIR / REFERENCES[key][0], comment="#")
    return df.iloc[:, 0].to_numpy(float), df.iloc[:, 1].to_numpy(float)


def setup(*, resolution: int = 20, threads: int = 0, **overrides: Any) -> Simulation:
    """The dam break at a/l0 = ``resolution``; ``overrides`` change the solver defaults."""
    l0 = A / resolution
    m = 0.1 * A + 6 * l0
    scene = Scene(spacing=l0, domain=(-m, -m, TANK_W + m, 12.0 * A))
    scene.add_box(0.0, 0.0, TANK_W, TANK_H)
    scene.add_fluid(Rectangle(0.0, 0.0, A, 2.0 * A))
    overrides.setdefault("free_slip", FREE_SLIP)
    params = default_params(l0, velocity_scale=U_SCALE, threads=threads, **overrides)
    return Simulation(scene, params)


# ----------------------------------------------------------------------------- levels
def _levels(level: Level) -> list[tuple[int, float]]:
    """(a/l0, T_end) per resolution run."""
    if level == Level.QUICK:
        return [(10, 5.0), (20, 5.0)]
    if level == Level.DEFAULT:
        return [(20, 6.0), (40, 6.0), (80, 6.0)]
    return [(20, 6.0), (40, 6.0), (80, 6.0), (160, 6.0)]


def _map_grid(level: Level) -> dict[str, Any]:
    """The stability map: resolution, T_end, list of (courant, c0/U, re/l0), reduced flag."""
    if level == Level.FULL:
        pts = [(c, f, r) for c in (0.1, 0.2, 0.3, 0.4, 0.5) for f in (10.0, 15.0, 20.0, 30.0)
               for r in (2.1, 3.1, 4.0)]
        return {"resolution": 40, "T_end": 6.0, "points": pts, "reduced": False}
    if level == Level.DEFAULT:
        pts = [(c, 10.0, r) for c in (0.1, 0.2, 0.3, 0.4, 0.5) for r in (2.1, 3.1, 4.0)]
        pts += [(c, f, 3.1) for c in (0.2, 0.5) for f in (15.0, 20.0, 30.0)]
        return {"resolution": 20, "T_end": 6.0, "points": pts, "reduced": True}
    pts = [(c, 10.0, r) for c in (0.2, 0.5) for r in (2.1, 3.1, 4.0)] + [(0.2, 20.0, 3.1)]
    return {"resolution": 10, "T_end": 5.0, "points": pts, "reduced": True}


def _stabilisers(level: Level) -> dict[str, Any]:
    res, t_end = (10, 5.0) if level == Level.QUICK else (40, 6.0)
    # (shifting, artificial viscosity alpha, bulk viscosity alpha_b, free slip, gradient form):
    # the default (0.01, 0, 0.05, no-slip, the default form), each stabiliser off in turn, the
    # former default (alpha = 0.01 without the bulk term), a stronger alpha, both together, the
    # default with free-slip walls, and the default with each other pressure-gradient form
    d = DEFAULTS
    g = _default_gradient()
    cfgs = [(d["shifting"], d["artificial_viscosity"], d["bulk_viscosity"], FREE_SLIP, g),
            (0.01, 0.0, 0.0, FREE_SLIP, g), (0.0, 0.0, 0.05, FREE_SLIP, g), (0.0, 0.0, 0.0, FREE_SLIP, g),
            (0.01, 0.01, 0.0, FREE_SLIP, g), (0.01, 0.05, 0.0, FREE_SLIP, g), (0.01, 0.01, 0.05, FREE_SLIP, g),
            (d["shifting"], d["artificial_viscosity"], d["bulk_viscosity"], not FREE_SLIP, g)]
    cfgs += [(d["shifting"], d["artificial_viscosity"], d["bulk_viscosity"], FREE_SLIP, other)
             for other in (f.value for f in PressureGradient) if other != g]
    return {"resolution": res, "T_end": t_end, "configs": cfgs}


def inputs(level: Level) -> dict[str, Any]:
    return {"levels": _levels(level), "map": _map_grid(level), "stabilisers": _stabilisers(level),
            "a": A, "tank": [TANK_W, TANK_H], "probe": list(PROBE), "velocity_scale": U_SCALE,
            "obs_dt_T": OBS_DT_T, "probe_steps": PROBE_STEPS, "hf_window_s": HF_WINDOW_S,
            "params": setup(resolution=10).params.to_dict() | {"spacing": None}}


# ----------------------------------------------------------------------------- metrics
def _neighbour_count(x: np.ndarray, y: np.ndarray, i: int, re: float) -> int:
    d2 = (x - x[i]) ** 2 + (y - y[i]) ** 2
    return int(np.count_nonzero(d2 < re * re)) - 1


def front_position(x: np.ndarray, y: np.ndarray, l0: float, re: float, *, bed_y: float = 0.0,
                   band: float | None = None, min_neighbors: int = 3) -> float:
    """Right edge (centre + l0/2) [m] of the leading fluid particle in contact with the bed:
    the right-most particle with its centre within ``band`` (default 2 l0) of ``bed_y`` that
    has at least ``min_neighbors`` other fluid particles within ``re``; NaN if none."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    b = 2.0 * l0 if band is None else band
    cand = np.nonzero(y <= bed_y + b)[0]
    if cand.size == 0:
        return math.nan
    cand = cand[np.argsort(-x[cand], kind="stable")]
    for i in cand[:400]:
        if _neighbour_count(x, y, int(i), re) >= min_neighbors:
            return float(x[i] + 0.5 * l0)
    return math.nan


def column_height(x: np.ndarray, y: np.ndarray, l0: float, re: float, *, wall_x: float = 0.0,
                  min_neighbors: int = 3) -> float:
    """Top edge (centre + l0/2) [m] of the highest fluid particle whose centre lies within
    one spacing of the wall face ``wall_x`` and that has at least ``min_neighbors`` fluid
    neighbours within ``re``; NaN if none."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    cand = np.nonzero(np.abs(x - wall_x) <= l0)[0]
    if cand.size == 0:
        return math.nan
    cand = cand[np.argsort(-y[cand], kind="stable")]
    for i in cand[:400]:
        if _neighbour_count(x, y, int(i), re) >= min_neighbors:
            return float(y[i] + 0.5 * l0)
    return math.nan


def compare(t_sim: np.ndarray, v_sim: np.ndarray, t_ref: np.ndarray, v_ref: np.ndarray, *,
            v_max: float | None = None, shift: float = 0.0) -> dict[str, float]:
    """Deviation of a simulated series from reference points, sim linearly interpolated at
    the reference times (sim time + ``shift``). Reference points outside the simulated time
    range, or with ``v_ref >= v_max``, are left out, and so are those at or before the
    release (``t_ref <= 0``): a reference gives the initial state there (the Koshizuka & Oka
    curve and the Lethe transcription start with T = 0, Z = 1), which every run matches by
    construction, so it would add a zero deviation that measures nothing.

    Returns ``mard`` (mean |v_sim - v_ref| / |v_ref|), ``mad`` (mean |v_sim - v_ref|), ``n``.
    """
    ts = np.asarray(t_sim, float) + shift
    vs = np.asarray(v_sim, float)
    ok = np.isfinite(ts) & np.isfinite(vs)
    ts, vs = ts[ok], vs[ok]
    tr = np.asarray(t_ref, float)
    vr = np.asarray(v_ref, float)
    if ts.size < 2:
        return {"mard": math.nan, "mad": math.nan, "n": 0}
    sel = (tr > 0.0) & (tr >= ts[0] - 1e-12) & (tr <= ts[-1] + 1e-12) & (vr != 0)
    if v_max is not None:
        sel &= vr < v_max
    if not np.any(sel):
        return {"mard": math.nan, "mad": math.nan, "n": 0}
    d = np.abs(np.interp(tr[sel], ts, vs) - vr[sel])
    return {"mard": float(np.mean(d / np.abs(vr[sel]))), "mad": float(np.mean(d)), "n": int(sel.sum())}


def best_shift(t_sim: np.ndarray, v_sim: np.ndarray, t_ref: np.ndarray, v_ref: np.ndarray, *,
               v_max: float | None = None, shifts: np.ndarray | None = None) -> tuple[float, float]:
    """(shift, mard) minimising the relative deviation over sim-time shifts (labelled extra)."""
    shifts = np.round(np.arange(-0.5, 1.0001, 0.01), 4) if shifts is None else shifts
    best = (0.0, math.inf)
    n0 = compare(t_sim, v_sim, t_ref, v_ref, v_max=v_max)["n"]
    for s in shifts:
        c = compare(t_sim, v_sim, t_ref, v_ref, v_max=v_max, shift=float(s))
        # only shifts that keep every point of the unshifted comparison count
        if c["n"] >= n0 and c["mard"] < best[1]:
            best = (float(s), c["mard"])
    return best if math.isfinite(best[1]) else (math.nan, math.nan)


def probe_pressure(x: np.ndarray, y: np.ndarray, p: np.ndarray, kind: np.ndarray, point: tuple[float, float],
                   re: float, n0: float, *, min_support: float = 0.2) -> float:
    """Shepard pressure [Pa] at a point from fluid and wall particles within re, weight
    (1 - r/re)^3, NaN when the fluid weight is below ``min_support * n0`` (the rule of
    ``wcmps.probes.pressure_at``, without the k-d tree so that it is cheap every few steps)."""
    px, py = point
    near = (np.abs(x - px) < re) & (np.abs(y - py) < re) & ((kind == Kind.FLUID) | (kind == Kind.WALL))
    idx = np.nonzero(near)[0]
    if idx.size == 0:
        return math.nan
    r = np.hypot(x[idx] - px, y[idx] - py)
    w = np.where(r < re, (1.0 - r / re) ** 3, 0.0)
    wf = w[kind[idx] == Kind.FLUID].sum()
    if wf < min_support * n0 or w.sum() <= 0:
        return math.nan
    return float(np.sum(w * p[idx]) / w.sum())


def pressure_noise(t: np.ndarray, p: np.ndarray, *, window: float = HF_WINDOW_S) -> dict[str, float]:
    """Wall-probe statistics after the probe first gets wet: ``wet_t`` [s], ``peak`` [Pa]
    (raw), ``peak_smooth`` [Pa] (moving average over ``window``), ``hf_rms`` [Pa] (RMS of p
    minus its moving average, over samples whose window lies inside the wet record)."""
    t = np.asarray(t, float)
    p = np.asarray(p, float)
    out = {"wet_t": math.nan, "peak": math.nan, "peak_smooth": math.nan, "hf_rms": math.nan}
    wet = np.nonzero(np.isfinite(p) & (p > 0))[0]
    if wet.size == 0:
        return out
    i0 = wet[0]
    t, p = t[i0:], np.nan_to_num(p[i0:], nan=0.0)
    out["wet_t"] = float(t[0])
    out["peak"] = float(p.max())
    if t.size < 8:
        return out
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        return out
    tu = np.arange(t[0], t[-1], dt)
    pu = np.interp(tu, t, p)
    nw = max(3, int(round(window / dt)) | 1)
    if pu.size < 2 * nw:
        return out
    smooth = np.convolve(pu, np.ones(nw) / nw, mode="valid")
    h = nw // 2
    hf = pu[h:h + smooth.size] - smooth
    out["peak_smooth"] = float(smooth.max())
    out["hf_rms"] = float(np.sqrt(np.mean(hf * hf)))
    return out


def _nan_if_none(v: Any) -> float:
    return math.nan if v is None else float(v)


# ----------------------------------------------------------------------------- one run
def energy_rise(e: np.ndarray) -> float:
    """The largest rise of a series above its lowest value so far, ``max_t (e(t) - min_{s<=t}
    e(s))``: for E/E0, energy the flow gains even while E stays below E0 (in the dam break, at
    the wall impact: work done by the min-pressure gradient and the extrapolated wall pressure,
    measured by ``scripts/dam_break_energy_budget.py``). NaN for an empty or non-finite series."""
    e = np.asarray(e, dtype=float)
    if e.size == 0 or not np.all(np.isfinite(e)):
        return math.nan
    return float(np.max(e - np.minimum.accumulate(e)))


def front_errors(T: np.ndarray, Z: np.ndarray) -> dict[str, float]:
    """The surge front Z(T) against the three front references (no time shift, points with
    Z < 4), plus the labelled best-shift extra: the ``front_*`` fields of a run record."""
    err: dict[str, float] = {}
    tr, zr = load_reference("mm_front")
    c = compare(T, Z, tr, zr, v_max=Z_WALL)
    err["front_error_mm"], err["front_abs_dev_mm"] = c["mard"], c["mad"] * A * 1e3
    err["front_points_mm"] = c["n"]
    shift, mard = best_shift(T, Z, tr, zr, v_max=Z_WALL)
    err["front_error_mm_shifted"], err["front_shift_T"] = mard, shift
    c = compare(T, Z, *load_reference("mm_front_lethe"), v_max=Z_WALL)
    err["front_error_lethe"] = c["mard"]
    c = compare(T, Z, *load_reference("ko_front"), v_max=Z_WALL)
    err["front_error_ko"], err["front_abs_dev_ko_mm"] = c["mard"], c["mad"] * A * 1e3
    return err


# The comparisons that changed on 2026-12-25, when ``compare`` stopped counting a reference
# point at the release (T = 0, the initial state): only the Koshizuka & Oka curve and the
# Lethe transcription have one. The resolution runs store their whole front curve, so these
# are recomputed from it; the stability-map and stabiliser-comparison records store no
# series and no longer carry them (their front error is the Martin & Moyce one).
RELEASE_POINT_FIELDS = ("front_error_lethe", "front_error_ko", "front_abs_dev_ko_mm")


def _stored_curves(result: dict[str, Any], plot_id: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """A stored figure's curves by label, as float arrays (a stored null is NaN)."""
    def arr(v: list[Any]) -> np.ndarray:
        return np.array([math.nan if y is None else y for y in v], dtype=float)
    return {c["label"]: (arr(c.get("x", [])), arr(c["y"])) for p in result.get("plots", []) if p.get("id") == plot_id
            for c in p.get("curves", [])}


def rederive(result: dict[str, Any]) -> dict[str, Any]:
    """A stored result of older code brought to the current definitions from what it
    stores, so that it can be carried over without a rerun (``scripts/carry_over_equivalent.py
    --rederive`` checks on the quick level that this gives what a rerun gives, bitwise):

    - ``energy_rise`` (added 2026-12-24) from each run's energy curve (``plots`` id ``energy``:
      the whole E/E0 series at every observation, the very series :func:`run` computes it from);
      a run that has it keeps it;
    - :data:`RELEASE_POINT_FIELDS` (2026-12-25) from each run's front curve (``plots`` id
      ``front``, every observation: the T and Z :func:`run_one` compares), and dropped from the
      stabiliser-comparison records and its table, which store no series.

    Changes ``result`` in place and returns it."""
    energy = _stored_curves(result, "energy")
    front = _stored_curves(result, "front")
    for r in result.get("runs", []):
        label = r.get("label")
        if "energy_rise" not in r:
            if label not in energy:
                raise ValueError(f"run {label!r}: no stored energy curve to derive energy_rise from")
            r["energy_rise"] = energy_rise(energy[label][1])
        if label not in front:
            raise ValueError(f"run {label!r}: no stored front curve to derive {', '.join(RELEASE_POINT_FIELDS)} from")
        err = front_errors(*front[label])
        r.update({k: err[k] for k in RELEASE_POINT_FIELDS})
    stab = result.get("stabiliser_comparison")
    if isinstance(stab, dict):
        for row in stab.get("runs", []):
            for k in RELEASE_POINT_FIELDS:
                row.pop(k, None)
        tables = result.get("tables", [])
        for i, t in enumerate(tables):
            if str(t.get("title", "")).startswith(_STABILISER_TITLE):
                tables[i] = _stabiliser_table(stab)
    return result


def run_one(resolution: int, t_end_T: float, *, threads: int = 0, progress: bool | None = None,
            snapshots: bool = False, max_steps: int | None = None, **overrides: Any) -> dict[str, Any]:
    """One dam break to T = ``t_end_T``; returns the run record (private ``_`` keys hold the
    series and snapshots for the plots)."""
    sim = setup(resolution=resolution, threads=threads, **overrides)
    l0, re = sim.params.spacing, sim.params.re
    n0 = sim.n0
    obs: list[tuple[float, float, float, float, float]] = []
    probe: list[tuple[float, float]] = []
    snaps: dict[float, tuple[np.ndarray, ...]] = {}
    pending = list(SNAP_T) if snapshots else []

    def observe(s: Simulation) -> None:
        f = s.view("kind") == Kind.FLUID
        x, y = s.view("x")[f], s.view("y")[f]
        e = s.energies()
        obs.append((s.time, front_position(x, y, l0, re), column_height(x, y, l0, re), e["kinetic"], e["potential"]))
        T = s.time * T_SCALE
        while pending and T >= pending[0] - 0.01:
            st = s.view("kind") != Kind.FLUID
            snaps[pending.pop(0)] = (x.astype(np.float32), y.astype(np.float32),  # type: ignore[assignment]  # float32 arrays and a float (T): the snapshot tuple
                                     s.view("p")[f].astype(np.float32), s.view("x")[st].astype(np.float32),
                                     s.view("y")[st].astype(np.float32), np.float32(T))

    def wall_probe(s: Simulation) -> None:
        probe.append((s.time, probe_pressure(s.view("x"), s.view("y"), s.view("p"), s.view("kind"), PROBE, re, n0)))

    sim.add_callback(Every(dt=OBS_DT_T / T_SCALE), observe)
    sim.add_callback(Every(steps=PROBE_STEPS), wall_probe)
    stable, reason = 1, ""
    w0 = time.perf_counter()
    try:
        sim.run(t_end_T / T_SCALE, progress=progress, max_steps=max_steps)
    except SimulationDiverged as exc:
        stable, reason = 0, str(exc.reason)
    wall = time.perf_counter() - w0
    o = np.array(obs, dtype=float).reshape(-1, 5)
    pr = np.array(probe, dtype=float).reshape(-1, 2)
    t = o[:, 0]
    T, tau = t * T_SCALE, t * TAU_SCALE
    Z, H = o[:, 1] / A, o[:, 2] / (2.0 * A)
    E = o[:, 3] + o[:, 4]
    E0 = E[0] if E.size and E[0] > 0 else math.nan
    err: dict[str, float] = front_errors(T, Z)
    c = compare(tau, H, *load_reference("mm_height"))
    err["height_error_mm"], err["height_abs_dev_mm"] = c["mard"], c["mad"] * 2.0 * A * 1e3
    err["height_points_mm"] = c["n"]
    hit = np.nonzero(np.nan_to_num(o[:, 1]) >= TANK_W - l0)[0]
    noise = pressure_noise(pr[:, 0], pr[:, 1])
    return {
        "label": f"a/l0={resolution}", "resolution": resolution, "spacing": l0, "particles": sim.n_active, "wall_contacts": sim.wall_contacts,
        "fluid_particles": sim.n_fluid, "steps": sim.step, "wall_s": wall, "threads": sim.threads,
        "particle_steps_per_s": sim.stats.particle_steps_per_s, "T_end": t_end_T,
        "simulated_T": sim.time * T_SCALE, "stable": stable,
        "diverged_T": math.nan if stable else sim.time * T_SCALE, "diverged_reason": reason,
        **err,
        "impact_T": float(T[hit[0]]) if hit.size else math.nan,
        "energy_growth": float(np.nanmax(E / E0) - 1.0) if E.size else math.nan,
        "energy_end_ratio": float(E[-1] / E0) if E.size else math.nan,
        "wall_p_wet_T": noise["wet_t"] * T_SCALE,
        "wall_p_peak_rel": noise["peak"] / P_SCALE,
        "wall_p_peak_smooth_rel": noise["peak_smooth"] / P_SCALE,
        "wall_p_hf_rms_rel": noise["hf_rms"] / P_SCALE,
        "wall_p_hf_rms_Pa": noise["hf_rms"],
        "_series": {"T": T, "Z": Z, "tau": tau, "H": H, "E": E / E0, "pT": pr[:, 0] * T_SCALE,
                    "p": pr[:, 1] / P_SCALE},
        "_snaps": snaps,
    }


def _public(r: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in r.items() if not k.startswith("_")}


def _decimate(x: np.ndarray, y: np.ndarray, n: int = 2500) -> tuple[list[float], list[float]]:
    """At most about 2 n points of a long series for a figure: from each of n buckets the
    samples with its lowest and its highest y, in time order, so the peaks survive (every
    k-th sample had drawn the wall-pressure peaks 2-6 % low)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    k = max(1, int(math.ceil(len(x) / n)))
    if k == 1:
        return x.tolist(), y.tolist()
    keep = []
    for start in range(0, len(x), k):
        seg = y[start:start + k]
        if not np.any(np.isfinite(seg)):
            keep.append(start)
            continue
        keep.extend(sorted({start + int(np.nanargmin(seg)), start + int(np.nanargmax(seg))}))
    return x[keep].tolist(), y[keep].tolist()


def _write_json_atomic(path: Path, data: Any) -> None:
    def clean(o: Any) -> Any:
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if isinstance(o, (float, np.floating)):
            return float(o) if math.isfinite(float(o)) else None
        if isinstance(o, np.integer):
            return int(o)
        return o
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(clean(data), indent=1))
    os.replace(tmp, path)


# ----------------------------------------------------------------------------- studies
# what a stability-map or stabiliser-comparison record keeps of its run (no series: the
# front error is the Martin & Moyce one; see RELEASE_POINT_FIELDS)
_MAP_KEYS = ("stable", "diverged_T", "diverged_reason", "front_error_mm", "height_error_mm",
             "wall_p_hf_rms_rel", "wall_p_peak_rel", "energy_growth", "steps", "wall_s", "particles")


def stability_map(level: Level, *, threads: int = 0, progress: bool | None = None,
                  reuse: dict[tuple[float, float, float, int, float], dict[str, Any]] | None = None,
                  log: Callable[[str], None] | None = None) -> dict[str, Any]:
    grid = _map_grid(level)
    res, t_end = grid["resolution"], grid["T_end"]
    rows = []
    for courant, factor, rer in grid["points"]:
        key = (courant, factor, rer, res, t_end)
        r = (reuse or {}).get(key)
        if r is None:
            r = run_one(res, t_end, threads=threads, progress=progress, courant=courant,
                        sound_speed_factor=factor, re_ratio=rer)
        row = {"courant": courant, "c0_over_U": factor, "re_over_l0": rer,
               "default": bool(courant == DEFAULTS["courant"] and factor == DEFAULTS["sound_speed_factor"]
                               and rer == DEFAULTS["re_ratio"])}
        row.update({k: r[k] for k in _MAP_KEYS})
        rows.append(row)
        if log:
            log(f"map C={courant} c0/U={factor} re/l0={rer}: stable={r['stable']} "
                f"front_err={r['front_error_mm']:.3f} hf={r['wall_p_hf_rms_rel']:.3g} {r['wall_s']:.1f}s")
    # no "schema" key: the report reads every *.json in results/ with one as a rung file
    return {"stability_map_version": 1, "case": NAME, "level": level.value, "resolution": res,
            "T_end": t_end, "reduced": grid["reduced"], "velocity_scale": U_SCALE,
            "note": ("REDUCED map (a subset of the issue grid at a coarser resolution, for cost); the full "
                     "60-run grid at a/l0 = 40 runs at the full level") if grid["reduced"] else
                    "full issue grid", "runs": rows}


def _default_gradient() -> str:
    """The ladder default's pressure-gradient form, by its ``PressureGradient`` value ("min", ...)."""
    return default_params(1.0, velocity_scale=1.0).pressure_gradient.value


def stabiliser_comparison(level: Level, *, threads: int = 0, progress: bool | None = None,
                          reuse: dict[tuple[float, float, float, bool, str, int, float], dict[str, Any]] | None = None,
                          log: Callable[[str], None] | None = None) -> dict[str, Any]:
    cfg = _stabilisers(level)
    res, t_end = cfg["resolution"], cfg["T_end"]
    rows = []
    for sh, av, bv, fs, gr in cfg["configs"]:
        r = (reuse or {}).get((sh, av, bv, fs, gr, res, t_end))
        if r is None:
            r = run_one(res, t_end, threads=threads, progress=progress, shifting=sh, artificial_viscosity=av,
                        bulk_viscosity=bv, free_slip=fs, pressure_gradient=gr)
        row = {"shifting": sh, "artificial_viscosity": av, "bulk_viscosity": bv, "walls": "free-slip" if fs else "no-slip",
               "pressure_gradient": gr}
        row.update({k: r[k] for k in _MAP_KEYS + ("front_error_mm_shifted", "front_shift_T", "impact_T")})
        rows.append(row)
        if log:
            log(f"stabiliser shifting={sh} av={av} bv={bv} free_slip={fs} gradient={gr}: stable={r['stable']} front_err={r['front_error_mm']:.3f} "
                f"hf={r['wall_p_hf_rms_rel']:.3g}")
    return {"resolution": res, "T_end": t_end, "runs": rows}


def _fmt(v: Any, nd: int = 3) -> Any:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return None
    return round(float(v), nd) if isinstance(v, float) else v



def _verdict(m: dict[str, Any]) -> str:
    return "stable" if m["stable"] else f"diverged at T={m['diverged_T']:.2f}"


_STABILISER_TITLE = "Stabiliser comparison"


def _stabiliser_table(stab: dict[str, Any]) -> dict[str, Any]:
    """The report table of :func:`stabiliser_comparison`'s records."""
    return {"title": f"{_STABILISER_TITLE}, a/l0 = {stab['resolution']}, to T = {stab['T_end']:g}",
            "columns": ["shifting", "artificial viscosity", "bulk viscosity", "walls", "gradient", "result",
                        "front error M&M", "height error M&M", "wall p noise / rho g 2a", "peak p / rho g 2a", "wall s"],
            "rows": [[m["shifting"], m["artificial_viscosity"], m["bulk_viscosity"], m["walls"], m["pressure_gradient"],
                      _verdict(m), _fmt(m["front_error_mm"], 4), _fmt(m["height_error_mm"], 4),
                      _fmt(m["wall_p_hf_rms_rel"], 4), _fmt(m["wall_p_peak_rel"], 3), _fmt(m["wall_s"], 1)]
                     for m in stab["runs"]],
            "note": "Errors without time shift (against Martin & Moyce); a diverged run's errors cover the part it "
                    "simulated."}


# ----------------------------------------------------------------------------- the rung
def run(level: Level, *, results_dir: Path, threads: int = 0, progress: bool | None = None,
        log: Callable[[str], None] | None = None) -> dict[str, Any]:
    results_dir = Path(results_dir)
    (results_dir / "snapshots").mkdir(parents=True, exist_ok=True)
    levels = _levels(level)
    finest = max(r for r, _ in levels)
    full_runs = []
    for res, t_end in levels:
        r = run_one(res, t_end, threads=threads, progress=progress, snapshots=(res == finest))
        r["energy_rise"] = energy_rise(r["_series"]["E"])
        full_runs.append(r)
        if log:
            log(f"{r['label']}: stable={r['stable']} front={r['front_error_mm']:.4f} "
                f"height={r['height_error_mm']:.4f} ko={r['front_error_ko']:.4f} {r['wall_s']:.1f}s")
    d = DEFAULTS
    reuse_map = {(d["courant"], d["sound_speed_factor"], d["re_ratio"], r["resolution"], r["T_end"]): r
                 for r in full_runs}
    reuse_stab = {(d["shifting"], d["artificial_viscosity"], d["bulk_viscosity"], FREE_SLIP,
                   _default_gradient(), r["resolution"], r["T_end"]): r for r in full_runs}
    smap = stability_map(level, threads=threads, progress=progress, reuse=reuse_map, log=log)
    _write_json_atomic(results_dir / "dam_break_stability.json", smap)
    stab = stabiliser_comparison(level, threads=threads, progress=progress, reuse=reuse_stab, log=log)

    # ---------------------------------------------------------------- plots
    ref = {k: load_reference(k) for k in REFERENCES}
    front_curves, height_curves, energy_curves, p_curves = [], [], [], []
    for r in full_runs:
        s = r["_series"]
        front_curves.append({"label": r["label"], "x": s["T"].tolist(), "y": s["Z"].tolist(), "style": "line"})
        height_curves.append({"label": r["label"], "x": s["tau"].tolist(), "y": s["H"].tolist(), "style": "line"})
        energy_curves.append({"label": r["label"], "x": s["T"].tolist(), "y": s["E"].tolist(), "style": "line"})
        px, py = _decimate(s["pT"], s["p"])
        p_curves.append({"label": r["label"], "x": px, "y": py, "style": "line"})
    for key in ("mm_front", "mm_front_lethe"):
        front_curves.append({"label": REFERENCES[key][1], "x": ref[key][0].tolist(), "y": ref[key][1].tolist(),
                             "style": "markers"})
    front_curves.append({"label": REFERENCES["ko_front"][1] + " (as digitised by PySPH)", "x": ref["ko_front"][0].tolist(),
                         "y": ref["ko_front"][1].tolist(), "style": "dashed"})
    height_curves.append({"label": REFERENCES["mm_height"][1], "x": ref["mm_height"][0].tolist(),
                          "y": ref["mm_height"][1].tolist(), "style": "markers"})
    t_max = max(t for _, t in levels)
    plots: list[dict[str, Any]] = [
        {"id": "front", "kind": "line", "title": "Surge front (no time shift)", "xlabel": "T = t sqrt(2g/a) [-]",
         "ylabel": "Z = x_front / a [-]", "curves": front_curves, "xlim": [0, t_max], "ylim": [0.9, 4.3],
         "hlines": [{"y": Z_WALL, "label": "right wall"}]},
        {"id": "height", "kind": "line", "title": "Residual column height at the left wall (no time shift)",
         "xlabel": "tau = t sqrt(g/a) [-]", "ylabel": "H = h / (2a) [-]", "curves": height_curves,
         "xlim": [0, t_max / math.sqrt(2.0)], "ylim": [0, 1.05]},
        {"id": "energy", "kind": "line", "title": "Total fluid energy", "xlabel": "T = t sqrt(2g/a) [-]",
         "ylabel": "E / E0 [-]", "curves": energy_curves, "hlines": [{"y": 1.0, "label": "E0"}]},
        {"id": "wall_pressure", "kind": "line", "title": f"Right-wall pressure at y = {PROBE[1] / A:.1f} a",
         "xlabel": "T = t sqrt(2g/a) [-]", "ylabel": "p / (rho g 2a) [-]", "curves": p_curves,
         "xlim": [2.5, t_max]},
    ]
    fr = next(r for r in full_runs if r["resolution"] == finest)
    for ts, snap in sorted(fr["_snaps"].items()):
        x, y, p, wx, wy, Tact = snap
        rel = f"snapshots/dam_break_T{ts:g}.npz"
        np.savez_compressed(results_dir / rel, x=x, y=y, c=p, wall_x=wx, wall_y=wy)
        what = " (after the wall impact)" if ts > 3.5 else ""
        plots.append({"id": f"snap_T{ts:g}", "kind": "scatter", "title": f"Pressure at T = {float(Tact):.2f}"
                      f"{what}, {fr['label']}", "xlabel": "x [m]", "ylabel": "y [m]", "clabel": "p [Pa]",
                      "npz": rel})
    # stability-map figures: front error and wall-pressure noise against Courant, one curve
    # per (re/l0, c0/U); diverged runs are gaps (None); and against c0/U per (Courant, re/l0)
    mrows = smap["runs"]
    for metric, ylab, pid in (("front_error_mm", "front error vs M&M [-]", "stability_front"),
                              ("wall_p_hf_rms_rel", "wall p noise RMS / (rho g 2a) [-]", "stability_noise")):
        curves = []
        for rer in sorted({m["re_over_l0"] for m in mrows}):
            for f in sorted({m["c0_over_U"] for m in mrows}):
                pts = sorted((m["courant"], m[metric] if m["stable"] else None) for m in mrows
                             if m["re_over_l0"] == rer and m["c0_over_U"] == f)
                if len(pts) >= 2:
                    curves.append({"label": f"re/l0={rer:g}, c0/U={f:g}", "x": [p_[0] for p_ in pts],
                                   "y": [_fmt(p_[1], 6) for p_ in pts], "style": "line+markers"})
        if curves:
            plots.append({"id": pid, "kind": "line", "xlabel": "Courant number [-]", "ylabel": ylab,
                          "title": f"Stability map at a/l0 = {smap['resolution']}"
                                   f"{' (reduced)' if smap['reduced'] else ''}: gaps = diverged",
                          "curves": curves})
    curves = []
    for rer in sorted({m["re_over_l0"] for m in mrows}):
        for c in sorted({m["courant"] for m in mrows}):
            pts = sorted((m["c0_over_U"], m["front_error_mm"] if m["stable"] else None) for m in mrows
                         if m["re_over_l0"] == rer and m["courant"] == c)
            if len(pts) >= 2:
                curves.append({"label": f"re/l0={rer:g}, C={c:g}", "x": [p_[0] for p_ in pts],
                               "y": [_fmt(p_[1], 6) for p_ in pts], "style": "line+markers"})
    if curves:
        plots.append({"id": "stability_c0", "kind": "line", "xlabel": "c0 / U [-]", "ylabel": "front error vs M&M [-]",
                      "title": f"Stability map at a/l0 = {smap['resolution']}: front error against c0 (gaps = diverged)",
                      "curves": curves})

    # ---------------------------------------------------------------- tables
    nst = sum(1 for m in mrows if m["stable"])
    tables = [
        {"title": f"Stability map, a/l0 = {smap['resolution']}, to T = {smap['T_end']:g}"
                  f"{' (REDUCED grid)' if smap['reduced'] else ''}",
         "columns": ["Courant", "c0/U", "re/l0", "result", "front error M&M", "wall p noise / rho g 2a",
                     "peak p / rho g 2a", "steps", "wall s"],
         "rows": [[m["courant"], m["c0_over_U"], m["re_over_l0"], _verdict(m) + (" (default)" if m["default"] else ""),
                   _fmt(m["front_error_mm"], 4), _fmt(m["wall_p_hf_rms_rel"], 4), _fmt(m["wall_p_peak_rel"], 3),
                   m["steps"], _fmt(m["wall_s"], 1)] for m in mrows],
         "note": f"{nst} of {len(mrows)} runs stable. " + smap["note"] + ". Also in dam_break_stability.json."},
        _stabiliser_table(stab),
    ]
    runs = []
    by_res = sorted(full_runs, key=lambda r_: r_["resolution"])
    for i, r in enumerate(by_res):
        pr = _public(r)
        pr["message"] = pr.pop("diverged_reason")    # the solver's reason a stopped run gives (the report shows it)
        # the error minus the best coarser run's (negative: it fell); NaN for the coarsest
        for m, rise in (("front_error_mm", "front_error_rise"), ("height_error_mm", "height_error_rise")):
            prev = [c[m] for c in by_res[:i] if math.isfinite(c[m])]
            pr[rise] = r[m] - min(prev) if prev and math.isfinite(r[m]) else math.nan
        runs.append(pr)
    return {"runs": runs, "tables": tables, "plots": plots, "stabiliser_comparison": stab,
            "stability_map": {"file": "dam_break_stability.json", "resolution": smap["resolution"],
                              "reduced": smap["reduced"], "stable": nst, "total": len(mrows)},
            "pareto": {"error_metric": "front_error_mm", "cost_metric": "wall_s"}}
