"""Broad-crested weir: discharge coefficient against Bos (1989).

Physics
    A rectangular broad-crested weir, crest length L = 0.3 m, height P = 0.3 m above the
    approach floor, fed by an inlet upstream with the discharge per metre q that Bos
    (1989) gives for a head h (``broad_crested_discharge``, energy-head form), for
    h/L = 0.2, 0.35 and 0.5 (h/(h + P) <= 0.33, inside Bos' limit 0.35), and h/L = 0.1 on a
    crest twice as long (L = 0.6 m, h = 0.06 m: the head of the h/L = 0.2 case, so it has the
    same resolution h/l0; on the 0.3 m crest h/L = 0.1 would need half the head, so half the
    spacing, eight times the cost). Downstream the
    nappe falls onto a floor and leaves through an outlet. The upstream reach starts with
    still water at the Bos level P + h.

Measurements (time-averaged over the last 40 % of the run)
    head           water level at 2 h_max upstream of the crest, minus P [m]
    head_drift     head over the second half of that window less over the first half [m]
                   (how steady it is; the runs last 6 s because the head still rises at
                   3.5 s, measured at h/L = 0.2, l0 = 10 mm: 0.0611 / 0.0634 / 0.0656 m over
                   the first three seconds, 0.0662-0.0678 m over every second from 3 s to
                   10 s)
    C              the coefficient implied by (q, head): C Cv = q / ((2/3) sqrt(2/3 g) h^1.5)
                   with Cv from Bos' approach-velocity curve (C A*/A = C h/(h + P))
    C_error        |C / C_bos - 1|, C_bos = Bos' C at the measured H1/L
    H1_over_L      that measured total head over the crest length (H1 = h Cv^(2/3)): the
                   x of the C plot, where Bos' curve is drawn against H1/L
    alpha_study    default/full levels: C at h = 0.105 m, l0 = 10 mm for artificial viscosity
                   alpha = 0 (the default), 0.0025, 0.01 (the former default), each with the
                   default bulk viscosity (the measurement behind the default alpha)

Reference
    Bos, M.G. (1989) Discharge measurement structures, ILRI Publ. 20, 3rd ed., ch. 4:
    C ~ 0.85 for 0.1 <= H1/L <= 0.5 (``benchmarks/weirs/data``). Target (issue 4): 3 %.

Resolution
    Every head has at least MIN_HEAD_CELLS = 12 spacings over it at the default and full
    levels (``case_spacing``): at the default level the two 0.06 m heads run at 5 mm
    (h/l0 = 12) and the two higher heads at the level's 7.5 mm (h/l0 = 14 and 20). Until
    2026-12-23 all four ran at 7.5 mm, the two low heads at h/l0 = 8, and those two missed
    the 3 % (3.2 and 3.5 %, AMD EPYC, 2026-12-22); the crest-length study
    (benchmarks/weirs/README.md) had them at 2.1 and 1.8 % at h/l0 = 12. The rule is the
    resolution that study found enough, applied to every head, not a parameter set per case.

Runtime (2 cores)
    quick: h/L = 0.5 at h/l0 = 6, about a minute. default: the four cases to 6 s (the two
    5-mm runs about 3.4 times the cost of a 7.5-mm one) and the viscosity study: about
    40 min on the AMD EPYC VM (the 7.5-mm default of 2026-12-22 took 1272 s there).
    full: every case at 5 mm.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, Rectangle, Scene, Simulation
from wcmps import probes
from wcmps.builders import broad_crested_weir
from wcmps.defaults import DEFAULTS, default_params
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.validation import Level

from . import reference as ref
from .steady import steady_window, window_drift

NAME = "broad_crested"
TITLE = "Broad-crested weir (Bos 1989)"
DESCRIPTION = (
    "A broad-crested weir (crest length L = 0.3 m, 0.6 m for h/L = 0.1; height P = 0.3 m) fed by an inlet "
    "with the "
    "discharge Bos (1989) gives for a head h; the measured upstream head gives the discharge "
    "coefficient C (approach-velocity coefficient Cv from Bos' curve), compared with Bos' C at "
    "the same H1/L. Upstream reach initially still at the Bos level; head time-averaged over "
    "the last 40 % of the run, 2 h_max upstream of the crest. The falling nappe is removed 0.1 m below "
    "the crest level (the outlet). Reference curves: Bos (1989) "
    "ILRI Publ. 20, digitised (benchmarks/weirs/data)."
)
TARGETS = [
    {"metric": "C_error", "op": "<=", "value": 0.03, "where": "all", "label": "C vs Bos (1989)",
     "levels": ["default", "full"]},
    {"metric": "C_error", "op": "<=", "value": 0.30, "where": "all", "levels": ["quick"],
     "label": "C vs Bos (1989), coarse CI bound (h/l0 = 6)"},
    {"metric": "stable", "op": "==", "value": 1, "where": "all", "label": "no blow-up"},
]
RUNTIME = {"quick": "~1 min", "default": "~40 min", "full": "hours"}

G = 9.81
L_CREST = 0.3
P_WEIR = 0.3
UPSTREAM = 0.6
DOWNSTREAM = 0.35
MIN_HEAD_CELLS = 12
"""The default and full levels resolve every head by at least this many spacings (see the
module docstring: at 7.5 mm the two 0.06 m heads had 8 and missed 3 %)."""


def bos_q(h: float, crest_length: float = L_CREST) -> float:
    """Bos' discharge per metre for head h on this weir [m2/s]."""
    return float(ref.broad_crested_discharge(h, crest_length, P=P_WEIR))


def setup(*, head: float = 0.15, spacing: float = 0.0075, crest_length: float = L_CREST, threads: int = 0,
          **overrides: Any) -> Simulation:
    """The weir (crest ``crest_length``) fed with Bos' discharge for ``head``; ``overrides``
    change SolverParams fields."""
    l0 = spacing
    q = bos_q(head, crest_length)
    depth = P_WEIR + head
    params = default_params(l0, velocity_scale=math.sqrt(2 * G * depth), threads=threads)
    if overrides:
        params = params.replace(**overrides)
    ncol = int(math.ceil((params.re + l0) / l0))
    xs = -UPSTREAM - ncol * l0  # upstream end wall
    weir = broad_crested_weir(crest_length, P_WEIR, upstream_length=-xs, downstream_length=DOWNSTREAM)
    top = depth + 0.15
    end = weir[-1]
    wall = np.vstack([[xs, top], weir, [end[0], end[1] - 0.15]])
    scene = Scene(spacing=l0)
    scene.add_wall(wall)
    x_in = xs + ncol * l0
    scene.add_fluid(Rectangle(x_in, 0.0, 0.0, depth))
    inlet = Inlet.from_discharge(x=x_in, bed=0.0, depth=depth, discharge=q)
    # the nappe is taken out once it falls 0.1 m below the crest (no impact on the floor)
    outlet = Outlet(x=crest_length + DOWNSTREAM - 0.05, y_min=P_WEIR - 0.1, y_min_from_x=crest_length)
    return open_simulation(scene, params, inlets=[inlet], outlets=[outlet])


BATCHES = 6
"""Contiguous blocks of the averaging window for the standard error of the mean head."""


def batch_mean_se(values: np.ndarray, batches: int = BATCHES) -> float:
    """Standard error of the mean of a time series by batch means: the window cut into
    ``batches`` contiguous blocks, the standard deviation of the block means over
    sqrt(batches). It allows for the samples being correlated over times shorter than a block
    (0.4 s of the 2.4-s window here), not for slower swings. NaN with fewer than two samples
    a block."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if batches < 2 or v.size < 2 * batches:
        return math.nan
    means = np.array([blk.mean() for blk in np.array_split(v, batches)])
    return float(np.std(means, ddof=1) / math.sqrt(batches))


def _levels(level: Level) -> dict[str, Any]:
    if level == Level.QUICK:
        return {"cases": [[0.15, L_CREST]], "spacing": 0.025, "t_end": 1.5, "alpha_study": None}
    study = {"head": 0.105, "spacing": 0.01, "t_end": 2.5, "alphas": [0.0, 0.0025, 0.01]}
    cases = [[0.06, 2 * L_CREST], [0.06, L_CREST], [0.105, L_CREST], [0.15, L_CREST]]  # [head, crest length]
    if level == Level.DEFAULT:
        return {"cases": cases, "spacing": 0.0075, "min_head_cells": MIN_HEAD_CELLS, "t_end": 6.0,
                "alpha_study": study}
    return {"cases": cases, "spacing": 0.005, "min_head_cells": MIN_HEAD_CELLS, "t_end": 6.0, "alpha_study": study}


def case_spacing(head: float, spacing: float, min_head_cells: float | None) -> float:
    """The spacing of a case: the level's ``spacing``, made finer where the head would have
    fewer than ``min_head_cells`` spacings over it (None: the level's spacing for every case)."""
    if min_head_cells is None:
        return spacing
    return min(spacing, head / min_head_cells)


def inputs(level: Level) -> dict[str, Any]:
    return {"levels": _levels(level), "L": L_CREST, "P": P_WEIR,
            "params": setup(spacing=0.05).params.to_dict() | {"spacing": None}}


def run_one(head: float, spacing: float, t_end: float, *, crest_length: float = L_CREST, threads: int = 0,
            progress: bool | None = None, **overrides: Any) -> dict[str, Any]:
    L = crest_length
    sim = setup(head=head, spacing=spacing, crest_length=L, threads=threads, **overrides)
    l0 = sim.params.spacing
    q_in = sim.inlets[0].discharge(l0)  # type: ignore[attr-defined]
    x_probe = -2 * 0.15
    rec: list[tuple[float, float, float]] = []

    def observe(s: Simulation) -> None:
        lev = float(probes.water_level(s, [x_probe], width=1.5 * l0)[0])
        sec = probes.section(s, 0.5 * L, bed=P_WEIR)
        rec.append((s.time, lev, sec["q"]))

    sim.add_callback(Every(dt=0.02), observe)
    stable, message = 1, ""
    w0 = time.perf_counter()
    try:
        sim.run(t_end, progress=progress)
    except Exception as exc:  # SimulationDiverged: recorded
        stable, message = 0, str(exc)
    wall = time.perf_counter() - w0
    arr = np.array(rec) if rec else np.full((1, 3), np.nan)
    late = steady_window(arr[:, 0], t_end)
    ok = late & np.isfinite(arr[:, 1])

    def mean_level(sel: np.ndarray) -> float:
        return float(np.mean(arr[sel, 1])) if np.any(sel) else math.nan

    h_meas = mean_level(ok) - P_WEIR
    drift = window_drift(arr[:, 0], mean_level, ok, t_end)
    qc = arr[late, 2]
    qc = qc[np.isfinite(qc)]
    out: dict[str, Any] = {
        "label": f"h/L={head / L:.2f}", "resolution": round(head / l0, 2), "head_bos": head,
        "h_over_L": head / L, "crest_length": L, "spacing": l0, "particles": sim.n_active, "wall_contacts": sim.wall_contacts, "steps": sim.step, "wall_s": wall,
        "threads": sim.threads, "particle_steps_per_s": sim.stats.particle_steps_per_s, "stable": stable,
        "message": message, "q_in": q_in, "head": h_meas, "head_drift": drift,
        "head_std": float(np.std(arr[ok, 1])) if np.any(ok) else math.nan,
        "head_se": batch_mean_se(arr[ok, 1]),
        "q_crest": float(np.mean(qc)) if qc.size else math.nan, "t_end": t_end,
    }
    C, C_bos, C_err, h1_L, C_err_se = math.nan, math.nan, math.nan, math.nan, math.nan
    if h_meas > 0:
        try:
            C, info = ref.broad_crested_C_from_measurement(q_in, h_meas, L, P_WEIR, full_output=True)
            C_bos = info["C_bos"] if info["C_bos"] is not None else math.nan
            C_err = abs(C / C_bos - 1.0) if math.isfinite(C_bos) else math.nan
            h1_L = float(info["H1_over_L"])
            se = out["head_se"]
            if math.isfinite(se) and 0 < se < h_meas and math.isfinite(C_bos):
                c_lo = ref.broad_crested_C_from_measurement(q_in, h_meas + se, L, P_WEIR)
                c_hi = ref.broad_crested_C_from_measurement(q_in, h_meas - se, L, P_WEIR)
                C_err_se = 0.5 * abs(c_hi - c_lo) / C_bos
        except ValueError:
            pass
    out.update({"C": C, "C_bos": C_bos, "C_error": C_err, "C_error_se": C_err_se, "H1_over_L": h1_L,
                "_series": arr})
    return out


def run(level: Level, *, results_dir: Path, threads: int = 0, progress: bool | None = None) -> dict[str, Any]:
    lv = _levels(level)
    runs = [run_one(h, case_spacing(h, lv["spacing"], lv.get("min_head_cells")), lv["t_end"], crest_length=L,
                    threads=threads, progress=progress)
            for h, L in lv["cases"]]
    curves = []
    for r in runs:
        s = r.pop("_series")
        curves.append({"label": r["label"], "x": s[:, 0].tolist(), "y": ((s[:, 1] - P_WEIR) / r["head_bos"]).tolist(),
                       "style": "line"})
    tab = ref.bos_C_table()
    plots = [
        {"id": "head", "kind": "line", "title": "Upstream head / Bos head", "xlabel": "t [s]",
         "ylabel": "h / h_Bos [-]", "curves": curves, "hlines": [{"y": 1.0, "label": "Bos"}]},
        {"id": "C", "kind": "line", "title": "Discharge coefficient", "xlabel": "H1/L [-]", "ylabel": "C [-]",
         "curves": [{"label": "Bos (1989)", "x": tab.iloc[:, 0].tolist(), "y": tab.iloc[:, 1].tolist(),
                     "style": "line"},
                    {"label": "wcmps", "x": [r["H1_over_L"] for r in runs], "y": [r["C"] for r in runs],
                     "style": "markers"}]},
    ]
    rows = [[r["label"], f"{r['crest_length']:g}", f"{1e3 * r['spacing']:g}", f"{r['resolution']:g}",
             f"{r['q_in']:.4f}", f"{r['head_bos']:.4f}", f"{r['head']:.4f}", f"{1e3 * r['head_drift']:+.1f}",
             f"{r['C']:.3f}", f"{r['C_bos']:.3f}", f"{100 * r['C_error']:.1f}", f"{100 * r['C_error_se']:.1f}"]
            for r in runs]
    tables = [{"title": "Broad-crested weir", "columns": ["case", "L [m]", "l0 [mm]", "h/l0", "q [m2/s]", "h Bos [m]",
                                                         "h measured [m]", "head drift [mm]", "C", "C Bos", "error [%]",
                                                         "+/- [%]"], "rows": rows,
               "note": f"Time averages over the last 40 % of {lv['t_end']:g} s; drift: the second half of that "
                       "window less the first half; +/-: the standard error of C from that of the mean head "
                       f"(batch means, {BATCHES} blocks of the window), in points of the error."
                       + (f" Each head has at least {lv['min_head_cells']:g} spacings over it (h/l0), the level's "
                          f"{1e3 * lv['spacing']:g} mm made finer where needed." if lv.get("min_head_cells") else "")}]
    study: list[dict[str, Any]] = []
    st = lv["alpha_study"]
    if st:
        # Sensitivity of C to the numerical viscosity nu_art = alpha c0 l0 (one head, coarser spacing):
        # the measurement behind the ladder's default alpha (wcmps.defaults).
        for a in st["alphas"]:
            r = run_one(st["head"], st["spacing"], st["t_end"], threads=threads, progress=progress,
                        artificial_viscosity=a)
            r.pop("_series")
            study.append({"artificial_viscosity": a, **{k: r[k] for k in (
                "head_bos", "head", "C", "C_bos", "C_error", "stable", "wall_s", "steps", "spacing")}})
        tables.append({"title": (f"Numerical viscosity study (h Bos = {st['head']} m, l0 = {st['spacing']} m, "
                                 f"{st['t_end']} s, a comparison between alphas: the head is not yet steady; "
                                 f"nu_art = alpha c0 l0, default alpha = {DEFAULTS['artificial_viscosity']}, "
                                 f"bulk viscosity alpha_b = {DEFAULTS['bulk_viscosity']} in every run)"),
                       "columns": ["alpha", "h measured [m]", "h / h Bos", "C", "C Bos", "error [%]"],
                       "rows": [[f"{r['artificial_viscosity']:g}", f"{r['head']:.4f}", f"{r['head'] / r['head_bos']:.3f}",
                                 f"{r['C']:.3f}", f"{r['C_bos']:.3f}", f"{100 * r['C_error']:.1f}"] for r in study]})
    return {"runs": runs, "plots": plots, "tables": tables, "alpha_study": study,
            "pareto": {"error_metric": "C_error", "cost_metric": "wall_s"}}
