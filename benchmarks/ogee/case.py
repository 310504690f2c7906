"""WES standard ogee crest: discharge coefficient, surface profile and crest pressures.

Physics
    A WES standard crest (vertical upstream face, compound-circle upstream quadrant,
    x^1.85 = 2 Hd^0.85 y downstream, a 0.7:1 face; ``wcmps.builders.wes_ogee_crest``)
    for a design head Hd = 0.1 m with approach height P = 1.5 Hd (>= 1.33 Hd), fed by an
    inlet with the discharge the USBR design chart gives for a total head He:
    q = C(He/Hd, P/Hd) He^1.5 for He/Hd = 0.5, 1.0 and 1.33. The flow down the face is
    taken out 0.1 m below the crest (outlet). The upstream reach starts still at P + He.
    The domain box has the same margin above the water as around the profile (the inlet
    spray that needed 1.5 m of headroom came from a lattice mismatch at the inlet section,
    cured in ``wcmps.open_boundary``).

Modelling choice (this rung only): the crest's wall pressure is ``WallPressure.DYNAMIC``
    (the fluid's pressure carried to the wall with the fluid's own acceleration, not with
    gravity alone) with ``wall_pressure_floor = -rho g Hd`` (walls may carry suction; the
    fluid keeps its clip at 0). Why, measured 2026-12-16 at Hd/l0 = 10 (one run each,
    8 s): with the ladder's static-wall extrapolation the crest pressure stays positive
    at every head (+0.16 rho g Hd minimum at He/Hd = 1.33) and C = 1.807 / 2.005 / 2.010
    at He/Hd = 0.5 / 1 / 1.33 (no rise above He = Hd); the dynamic extrapolation with the
    floor gives a crest minimum of +0.06 / -0.00 / -0.43 rho g Hd (near zero at He = Hd,
    sub-atmospheric above, as the chart's hydraulics say) and C = 1.764 / 2.029 / 2.091.
    The floor is not reached in the steady window (without a floor: C = 2.086 and a
    minimum of -0.41 rho g Hd at He/Hd = 1.33) but caps the start-up transient (without a
    floor the He = Hd run diverged at 0.16 s). Letting the fluid itself go negative instead
    (a floor on the EOS) lowers C (1.99 at -300 Pa, 1.92 at -1000 Pa, He/Hd = 1.33): the
    suction belongs to the wall, the bulk stays clipped.

Measurements (time-averaged over the last 40 % of the run)
    head_ratio          measured total head He/Hd, He = h + U^2/(2g), h and U the surface level
                        and section velocity averaged along x = -3.5 Hd to -2.5 Hd
                        (``HEAD_WINDOW``). Until 2026-12-23 they were read at one station,
                        -3 Hd: the inlet (-4 Hd) sheds a stationary wave train of length
                        2 pi U^2 / g (about 0.97 Hd at He/Hd = 1.33, 0.48 Hd at 1) and at
                        Hd/l0 = 26.7, He/Hd = 1.33 its crest sat on that station (time-mean
                        surface 132.8 mm above the crest there, 129.5 / 129.0 mm at -3.5 and
                        -2.5 Hd). In the rerun of 2026-12-23 the window reads He/Hd = 1.390
                        there (C 2.122), the station 1.405 (C 2.087); at the other runs the
                        two differ by 0.005 or less. The window is shorter than the wave at
                        that head (about 1.2 Hd in the time-mean surface) and the train has
                        not died out before the crest's drawdown: the reach from the inlet
                        to the crest is too short to read the head clear of it (a longer
                        approach reach is the next step). ``head_ratio_station`` and
                        ``C_station``: the single-station reading
    head_drift          He/Hd over the second half of that window less over the first half
                        (how steady the head is; the runs last 8 s because the head of an
                        earlier version of this case was not steady by 3 s: a 3 s run read
                        it about 2 % low and C about 3 % high)
    C                   q / He^1.5 [m^0.5/s] with the measured He
    C_piezometer        the same with the water depth read from the pressure one spacing
                        above the bed at -3 Hd (He_piezometer; a short wave hardly reaches
                        the bed): a cross-check of the surface reading (top of the highest
                        particle + l0/2), not the target
    C_error             |C / C_design(He/Hd) - 1| (C_design from the chart at the measured He/Hd)
    min_crest_pressure  lowest time-averaged wall pressure on the crest between the apex
                        region x in [-0.28 Hd, 1.5 Hd] [Pa] (and over rho g Hd)

Studies
    inlet_study         default/full levels: He = Hd at Hd/l0 = 10 with the inlet depth
                        P + f He, f = 0.8, 1 (the main run), 1.2: the inlet is given both q
                        and a depth; this measures how much that depth moves the head (at
                        the session of 2026-12-15: not beyond the run spread at f = 0.8, +4 %
                        at f = 1.2, an inlet deeper than the flow's own adds head)
    trend               C at He/Hd = 0.5, 1 and 1.33 at each resolution that has the three
                        heads: the rise of C from He/Hd = 0.5 to 1 and from 1 to 1.33 over
                        the chart's rise between the same measured heads (1: the chart's
                        trend; 0: flat; the issue asks for the right trend at the finest)

Reference
    USBR (1987) Design of Small Dams, 3rd ed., Figs. 9-23/9-24 (read from the charts,
    approximate: ``benchmarks/weirs/reference.py``); Hager (1991) closed form as a cross
    check. Issue 4 target: C at He = Hd within 2.1 to 2.3 m^0.5/s at the finest
    resolution, the right trend in He/Hd (here: at the finest resolution C rises with He/Hd
    below and above He = Hd by at least half the chart's rise); crest pressure near zero at
    He = Hd, negative above.

Runtime (2 cores)
    quick: He = Hd at Hd/l0 = 5. default: the three heads at Hd/l0 = 10 and 26.7 (the
    finest, 7 000 to 10 500 particles, ~55 min of the ~70 on one thread alone on the VM; in
    the committed run, one thread beside other reruns, 5171 of the nine runs' 6534 s), He = Hd also at
    Hd/l0 = 6.67, 13.3 and 20, and the inlet study (two more runs at Hd/l0 = 10, ~2 min).
    full: the three heads at Hd/l0 = 20 and 26.7, He = Hd also at 10.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, Rectangle, Scene, Simulation, WallPressure
from wcmps import probes
from wcmps.builders import wes_ogee_crest
from wcmps.defaults import default_params
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.scene import Kind
from wcmps.validation import Level

from ..weirs import reference as ref
from ..weirs.steady import WINDOW_START, steady_window, window_drift

NAME = "ogee"
TITLE = "WES standard ogee crest"
DESCRIPTION = (
    "A WES standard ogee crest (Hd = 0.1 m, P = 1.5 Hd, vertical upstream face, 0.7:1 downstream "
    "face) fed by an inlet with the discharge of the USBR design chart for a total head He; the "
    "total head measured over x = -3.5 to -2.5 Hd upstream of the apex (surface and section velocity "
    "averaged along that reach, which spans the inlet's standing wave) gives C = q / He^1.5, compared "
    "with the chart at the measured He/Hd (chart values read by eye, approximate). Crest pressure from "
    "the wall particles along the "
    "crest, time-averaged; the walls take the dynamic extrapolated pressure (the fluid's own acceleration "
    "carried to the wall) and may carry suction down to -rho g Hd. The flow down the face is taken out "
    "0.1 m below the crest."
)
TARGETS = [
    {"metric": "C", "op": ">=", "value": 2.1, "where": "finest", "label": "C at He = Hd >= 2.1 m^0.5/s",
     "levels": ["default", "full"]},
    {"metric": "C", "op": "<=", "value": 2.3, "where": "finest", "label": "C at He = Hd <= 2.3 m^0.5/s",
     "levels": ["default", "full"]},
    {"metric": "trend_below", "op": ">=", "value": 0.5, "where": "finest", "levels": ["default", "full"],
     "label": "C rises from He/Hd = 0.5 to 1 by >= half the chart's rise (finest)"},
    {"metric": "trend_above", "op": ">=", "value": 0.5, "where": "finest", "levels": ["default", "full"],
     "label": "C rises from He/Hd = 1 to 1.33 by >= half the chart's rise (finest)"},
    {"metric": "C_error", "op": "<=", "value": 0.35, "where": "all", "levels": ["quick"],
     "label": "C vs the chart, coarse CI bound (Hd/l0 = 5)"},
    {"metric": "stable", "op": "==", "value": 1, "where": "all", "label": "no blow-up"},
]
RUNTIME = {"quick": "~30 s", "default": "~70 min", "full": "hours"}

G = 9.81
RHO = 1000.0
HD = 0.1
P_OVER_HD = 1.5


def design_q(he: float) -> float:
    """Chart discharge per metre for total head he [m2/s]."""
    return float(ref.ogee_design_coefficient(he / HD, P_OVER_HD)) * he**1.5


def setup(*, head_ratio: float = 1.0, resolution: float = 10.0, threads: int = 0, inlet_depth_factor: float = 1.0,
          **overrides: Any) -> Simulation:
    """The crest fed with the chart discharge for He = head_ratio Hd, at Hd/l0 = resolution.

    The inlet delivers that discharge over a depth P + inlet_depth_factor * He (1: the
    chart's total head as the water depth; the inlet study varies it to measure how much
    the inlet's depth, rather than the weir, sets the head)."""
    if not (isinstance(inlet_depth_factor, (int, float)) and not isinstance(inlet_depth_factor, bool)
            and math.isfinite(inlet_depth_factor)
            and inlet_depth_factor > 0):
        raise ValueError(f"inlet_depth_factor must be a positive number, got {inlet_depth_factor!r}")
    l0 = HD / resolution
    he = head_ratio * HD
    P = P_OVER_HD * HD
    q = design_q(he)
    depth = P + he
    params = default_params(l0, velocity_scale=math.sqrt(2 * G * depth), threads=threads,
                            wall_pressure=WallPressure.DYNAMIC, wall_pressure_floor=-RHO * G * HD)
    if overrides:
        params = params.replace(**overrides)
    ncol = int(math.ceil((params.re + l0) / l0))
    up = 4 * HD
    crest = wes_ogee_crest(HD, approach_height=P, upstream_length=up + ncol * l0, max_segment=l0 / 2)
    xs = crest[0, 0]
    wall = np.vstack([[xs, depth + 0.1], crest])
    margin = 0.1 * (crest[-1, 0] - xs) + (ncol + 2) * l0  # + the wall and ghost layers
    top = max(depth + margin, wall[0, 1] + l0)  # the upstream wall's top inside the box at any l0
    scene = Scene(spacing=l0, domain=(xs - margin, crest[:, 1].min() - margin, crest[-1, 0] + margin, top))
    scene.add_wall(wall)
    x_in = xs + ncol * l0
    x_face = -0.2818 * HD
    scene.add_fluid(Rectangle(x_in, 0.0, x_face - 0.5 * l0, depth))
    inlet = Inlet.from_discharge(x=x_in, bed=0.0, depth=P + inlet_depth_factor * he, discharge=q)
    outlet = Outlet(x=crest[-1, 0] - l0, y_min=P - 0.1, y_min_from_x=0.0)
    return open_simulation(scene, params, inlets=[inlet], outlets=[outlet])


def _levels(level: Level) -> dict[str, Any]:
    if level == Level.QUICK:
        return {"runs": [(1.0, 5.0)], "t_end": 1.5, "inlet_study": None}
    # inlet study: He = Hd at Hd/l0 = 10 with the inlet depth P + f He for these f (the
    # main run is f = 1); 0.8 and 1.2 put the depth on whole lattice rows (23 and 27 at
    # l0 = 0.01 m), so every run of the study delivers the same discharge
    study = {"resolution": 10.0, "factors": [0.8, 1.2]}
    if level == Level.DEFAULT:
        return {"runs": [(1.0, 6.67), (0.5, 10.0), (1.0, 10.0), (1.33, 10.0), (1.0, 13.3), (1.0, 20.0),
                         (0.5, 26.7), (1.0, 26.7), (1.33, 26.7)], "t_end": 8.0, "inlet_study": study}
    return {"runs": [(1.0, 10.0), (0.5, 20.0), (1.0, 20.0), (1.33, 20.0), (0.5, 26.7), (1.0, 26.7), (1.33, 26.7)],
            "t_end": 8.0, "inlet_study": study}


def inputs(level: Level) -> dict[str, Any]:
    return {"levels": _levels(level), "Hd": HD, "P_over_Hd": P_OVER_HD,
            "params": setup(resolution=3.0).params.to_dict() | {"spacing": None}}


HEAD_WINDOW = (-3.5, -2.5)
"""The head is read over this reach [x / Hd] (``HEAD_STATIONS`` stations, trapezoid mean):
the inlet (-4 Hd) sheds a stationary wave train of length 2 pi U^2 / g (0.97 Hd at He/Hd =
1.33, 0.48 Hd at 1) whose crest sat on the single station at -3 Hd (measured: the surface
3.3 mm higher there than 0.5 Hd either side at Hd/l0 = 26.7, He/Hd = 1.33). One Hd of reach
averages most of it and ends before the crest's drawdown (from about -2 Hd); it does not
remove it, since the train is about 1.2 Hd long there and has not died out (module docstring)."""
HEAD_STATIONS = 21
REACH_PROFILE = (-3.9, -0.5)
"""The time-mean surface is written along this reach [x / Hd] (``REACH_STATIONS`` stations)."""
REACH_STATIONS = 69


def window_mean(x: np.ndarray, y: np.ndarray) -> float:
    """Trapezoid mean of y(x) over [x[0], x[-1]]; NaN if any value is not finite."""
    y = np.asarray(y, dtype=float)
    if not np.all(np.isfinite(y)):
        return math.nan
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)) / (x[-1] - x[0]))


def _time_mean(samples: list[np.ndarray], n: int) -> np.ndarray:
    """Per-station time mean of the samples, ignoring NaN (NaN where a station never had water)."""
    if not samples:
        return np.full(n, np.nan)
    a = np.array(samples)
    cnt = np.sum(np.isfinite(a), axis=0)
    return np.where(cnt > 0, np.nansum(a, axis=0) / np.maximum(cnt, 1), np.nan)


def run_one(head_ratio: float, resolution: float, t_end: float, *, threads: int = 0,
            progress: bool | None = None, inlet_depth_factor: float = 1.0, **overrides: Any) -> dict[str, Any]:
    """One ogee run; ``overrides`` change SolverParams fields (for studies: no level sets any)."""
    sim = setup(head_ratio=head_ratio, resolution=resolution, threads=threads,
                inlet_depth_factor=inlet_depth_factor, **overrides)
    l0 = sim.params.spacing
    P = P_OVER_HD * HD
    q_in = sim.inlets[0].discharge(l0)  # type: ignore[attr-defined]
    x_probe = -3 * HD
    xs_head = np.linspace(HEAD_WINDOW[0] * HD, HEAD_WINDOW[1] * HD, HEAD_STATIONS)
    xs_reach = np.linspace(REACH_PROFILE[0] * HD, REACH_PROFILE[1] * HD, REACH_STATIONS)
    xs_prof = np.linspace(-0.28 * HD, 1.5 * HD, 19)
    kind = sim.view("kind")
    ids = sim.view("id")
    xw, yw = sim.view("x"), sim.view("y")
    crest_w = np.nonzero((kind == Kind.WALL) & (xw > -0.28 * HD) & (xw < 1.5 * HD) & (yw > P - 0.3 * HD))[0]
    crest_ids = np.array(ids[crest_w])  # static particles keep their index and id
    crest_x = np.array(xw[crest_w])
    rec: list[tuple[float, ...]] = []
    p_samples: list[np.ndarray] = []
    prof_samples: list[np.ndarray] = []
    reach_samples: list[np.ndarray] = []

    def observe(s: Simulation) -> None:
        lev = float(probes.water_level(s, [x_probe], width=1.5 * l0)[0])
        sec = probes.section(s, x_probe, bed=0.0, width=1.5 * l0)
        # piezometer: the depth the pressure one spacing above the bed implies
        pz = float(probes.pressure_at(s, [[x_probe, l0]])[0]) / (RHO * G) + l0
        # the head window: level and section velocity averaged over HEAD_WINDOW (trapezoid)
        lev_w = probes.water_level(s, xs_head, width=1.5 * l0)
        u_w = np.array([probes.section(s, float(x), bed=0.0, width=1.5 * l0)["velocity"] for x in xs_head])
        rec.append((s.time, window_mean(xs_head, lev_w), window_mean(xs_head, u_w), pz, lev, sec["velocity"]))
        if s.time >= WINDOW_START * t_end:
            p_samples.append(np.array(s.view("p")[crest_w]))
            prof_samples.append(probes.water_level(s, xs_prof, width=1.5 * l0))
            reach_samples.append(probes.water_level(s, xs_reach, width=1.5 * l0))

    sim.add_callback(Every(dt=0.02), observe)
    stable, message = 1, ""
    w0 = time.perf_counter()
    try:
        sim.run(t_end, progress=progress)
    except Exception as exc:  # SimulationDiverged: recorded
        stable, message = 0, str(exc)
    wall = time.perf_counter() - w0
    arr = np.array(rec) if rec else np.full((1, 6), np.nan)
    ok = steady_window(arr[:, 0], t_end) & np.isfinite(arr[:, 1]) & np.isfinite(arr[:, 2])

    def total_head(sel: np.ndarray, lev: int = 1, vel: int = 2) -> tuple[float, float, float]:
        if not np.any(sel):
            return math.nan, math.nan, math.nan
        hh, uu = float(np.mean(arr[sel, lev]) - P), float(np.mean(arr[sel, vel]))
        return hh, uu, hh + uu * uu / (2 * G)

    h, U, he = total_head(ok)
    oks = steady_window(arr[:, 0], t_end) & np.isfinite(arr[:, 4]) & np.isfinite(arr[:, 5])
    h_st, _, he_st = total_head(oks, 4, 5)
    okp = ok & np.isfinite(arr[:, 3])
    he_pz = float(np.mean(arr[okp, 3]) - P + U * U / (2 * G)) if np.any(okp) else math.nan
    drift = window_drift(arr[:, 0], lambda sel: total_head(sel)[2], ok, t_end) / HD
    C = q_in / he**1.5 if he > 0 else math.nan
    try:
        c_design = float(ref.ogee_design_coefficient(he / HD, P_OVER_HD)) if he > 0 else math.nan
    except ValueError:
        c_design = math.nan
    pc = np.mean(p_samples, axis=0) if p_samples else np.full(len(crest_w), np.nan)
    pmin = float(np.min(pc[np.isfinite(pc)])) if np.any(np.isfinite(pc)) else math.nan
    order = np.argsort(crest_x)
    prof = _time_mean(prof_samples, len(xs_prof))
    reach = _time_mean(reach_samples, len(xs_reach))
    return {
        "label": f"He/Hd={head_ratio:g} Hd/l0={resolution:g}" + (
            f" inlet {inlet_depth_factor:g}" if inlet_depth_factor != 1.0 else ""), "head_ratio_set": head_ratio,
        "resolution": resolution if head_ratio == 1.0 else resolution - 1e-3,  # 'finest' = He = Hd run
        "spacing": l0, "particles": sim.n_active, "wall_contacts": sim.wall_contacts, "steps": sim.step, "wall_s": wall, "threads": sim.threads,
        "particle_steps_per_s": sim.stats.particle_steps_per_s, "stable": stable, "message": message,
        "q_in": q_in, "h": h, "approach_velocity": U, "He": he, "head_ratio": he / HD, "head_drift": drift,
        "He_piezometer": he_pz, "C_piezometer": q_in / he_pz**1.5 if he_pz > 0 else math.nan,
        "h_station": h_st, "He_station": he_st, "head_ratio_station": he_st / HD,
        "C_station": q_in / he_st**1.5 if he_st > 0 else math.nan,
        "inlet_depth_factor": inlet_depth_factor,
        "C": C, "C_design": c_design, "C_error": abs(C / c_design - 1) if c_design > 0 else math.nan,
        "C_hager": float(ref.hager_standard_crest_coefficient(he / HD)) if he > 0 else math.nan,
        "min_crest_pressure": pmin,
        "min_crest_pressure_over_rho_g_Hd": pmin / (RHO * G * HD),
        "_crest": (crest_x[order] / HD, pc[order] / (RHO * G * HD)), "_profile": (xs_prof / HD, (prof - P) / HD),
        "_reach": (xs_reach / HD, (reach - P) / HD),
        "crest_ids": int(crest_ids.size),
    }


TREND_HEADS = (0.5, 1.0, 1.33)


def _resolution(r: dict[str, Any]) -> float:
    """Hd/l0 of a run, rounded to group runs by resolution."""
    return round(HD / r["spacing"], 2)


def trend(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The trend of C in He/Hd at each resolution that has the three heads ``TREND_HEADS``.

    The rise of C from the lowest head to He = Hd ("below") and from He = Hd to the highest
    ("above"), measured and from the chart at the same measured heads, and their ratio
    (1: the chart's trend, 0: flat, negative: the wrong way). The ratios are also put on
    the He = Hd run as ``trend_below`` and ``trend_above`` (the targets read them there)."""
    groups: dict[float, dict[float, dict[str, Any]]] = {}
    for r in runs:
        if r.get("inlet_depth_factor", 1.0) == 1.0:
            groups.setdefault(_resolution(r), {})[r["head_ratio_set"]] = r
    out = []
    for res, g in sorted(groups.items()):
        if not all(h in g for h in TREND_HEADS):
            continue
        lo, mid, hi = (g[h] for h in TREND_HEADS)
        row: dict[str, Any] = {"resolution": res, "head_ratios": [lo["head_ratio"], mid["head_ratio"], hi["head_ratio"]],
                               "C": [lo["C"], mid["C"], hi["C"]],
                               "C_design": [lo["C_design"], mid["C_design"], hi["C_design"]]}
        for side, a, b in (("below", lo, mid), ("above", mid, hi)):
            meas, chart = b["C"] / a["C"] - 1.0, b["C_design"] / a["C_design"] - 1.0
            ratio = meas / chart if chart > 0 else math.nan
            row |= {f"rise_{side}": meas, f"chart_rise_{side}": chart, f"trend_{side}": ratio}
            mid[f"trend_{side}"] = ratio
        out.append(row)
    return out


def run(level: Level, *, results_dir: Path, threads: int = 0, progress: bool | None = None) -> dict[str, Any]:
    lv = _levels(level)
    runs = [run_one(hr, res, lv["t_end"], threads=threads, progress=progress) for hr, res in lv["runs"]]
    trends = trend(runs)
    pc, pf, pr = [], [], []
    for r in runs:
        cx, cp = r.pop("_crest")
        px, py = r.pop("_profile")
        rx, ry = r.pop("_reach")
        pc.append({"label": r["label"], "x": cx.tolist(), "y": cp.tolist(), "style": "markers"})
        pf.append({"label": r["label"], "x": px.tolist(), "y": py.tolist(), "style": "line"})
        pr.append({"label": r["label"], "x": rx.tolist(), "y": (ry / r["head_ratio_set"]).tolist(), "style": "line"})
    hr = np.linspace(0.3, 1.5, 25)
    plots = [
        {"id": "C", "kind": "line", "title": "Discharge coefficient of the WES crest", "xlabel": "He/Hd [-]",
         "ylabel": "C [m^0.5/s]", "curves": [
             {"label": "USBR chart (P/Hd = 1.5)", "x": hr.tolist(),
              "y": [float(ref.ogee_design_coefficient(v, P_OVER_HD)) for v in hr], "style": "line"},
             {"label": "Hager (1991)", "x": hr.tolist(), "y": ref.hager_standard_crest_coefficient(hr).tolist(),
              "style": "line"},
             *({"label": f"wcmps Hd/l0 = {res:g}", "x": [r["head_ratio"] for r in runs
                                                          if _resolution(r) == res],
                "y": [r["C"] for r in runs if _resolution(r) == res], "style": "markers"}
               for res in sorted({_resolution(r) for r in runs}))]},
        {"id": "crest_pressure", "kind": "line", "title": "Crest pressure (time-averaged wall particles)",
         "xlabel": "x / Hd [-]", "ylabel": "p / (rho g Hd) [-]", "curves": pc, "hlines": [{"y": 0.0, "label": "0"}]},
        {"id": "surface", "kind": "line", "title": "Free surface over the crest", "xlabel": "x / Hd [-]",
         "ylabel": "(y - P) / Hd [-]", "curves": pf},
        {"id": "approach", "kind": "line",
         "title": "Approach reach: time-mean surface over the set head (inlet at -4 Hd; dotted: the head window)",
         "xlabel": "x / Hd [-]", "ylabel": "(y - P) / (He,set) [-]", "curves": pr,
         "vlines": [{"x": HEAD_WINDOW[0], "label": "head window"}, {"x": HEAD_WINDOW[1], "label": ""}]},
    ]
    rows = [[r["label"], f"{r['q_in']:.4f}", f"{r['head_ratio']:.3f}", f"{r['head_drift']:+.3f}", f"{r['C']:.3f}",
             f"{r['C_design']:.3f}", f"{100 * r['C_error']:.1f}", f"{r['min_crest_pressure']:.0f}"] for r in runs]
    tables = [{"title": "Ogee crest", "columns": ["run", "q [m2/s]", "He/Hd", "He/Hd drift", "C [m^0.5/s]",
                                                 "C chart", "error [%]", "min crest p [Pa]"], "rows": rows,
               "note": f"Time averages over the last 40 % of {lv['t_end']:g} s; drift: the second half of that "
                       "window less the first half."}]
    tables[0]["columns"] += ["C piezometer", "He/Hd at -3 Hd", "C at -3 Hd"]  # type: ignore[operator]  # the table's columns are a list (made above)
    for row, r in zip(rows, runs):
        row += [f"{r['C_piezometer']:.3f}", f"{r['head_ratio_station']:.3f}", f"{r['C_station']:.3f}"]
    tables[0]["note"] += (f" He is read over x = {HEAD_WINDOW[0]:g} Hd to {HEAD_WINDOW[1]:g} Hd (the surface and the"  # type: ignore[operator]  # its rows are lists (made above)
                          " section velocity averaged along that reach): the inlet sheds a stationary wave of"
                          " length 2 pi U^2 / g, about 1 Hd at He/Hd = 1.33. C piezometer: C with the depth from"
                          " the pressure one spacing above the bed at -3 Hd (a cross-check, not the target);"
                          " at -3 Hd: the single-station reading the rung used until 2026-12-23.")
    if trends:
        tables.append({"title": "Trend of C in He/Hd (the rise of C between the measured heads, measured and from "
                                "the chart at the same heads)",
                       "columns": ["Hd/l0", "He/Hd", "C", "C chart", "rise to He = Hd [%] (chart)",
                                   "rise above [%] (chart)", "trend below / above (1 = chart's)"],
                       "rows": [[f"{t['resolution']:g}", " / ".join(f"{v:.3f}" for v in t["head_ratios"]),
                                 " / ".join(f"{v:.3f}" for v in t["C"]),
                                 " / ".join(f"{v:.3f}" for v in t["C_design"]),
                                 f"{100 * t['rise_below']:+.1f} ({100 * t['chart_rise_below']:+.1f})",
                                 f"{100 * t['rise_above']:+.1f} ({100 * t['chart_rise_above']:+.1f})",
                                 f"{t['trend_below']:.2f} / {t['trend_above']:.2f}"] for t in trends],
                       "note": ("The target asks for at least half the chart's rise on both sides at the finest "
                                "resolution. Above He = Hd the chart's C rises because the nappe pulls on the crest "
                                "(sub-atmospheric crest pressure). This rung's walls take the dynamic extrapolated "
                                "pressure with a floor of -rho g Hd (the case docstring: with the ladder's "
                                "static-wall extrapolation the crest stayed positive at every head and C did not "
                                "rise above He = Hd, measured at Hd/l0 = 10).")})
    study: list[dict[str, Any]] = []
    st = lv["inlet_study"]
    if st:
        # The inlet delivers q over a depth it is given; does that depth set the head? Rerun He = Hd
        # at one resolution with the inlet depth P + f He: the weir sets the head if He stays put.
        base = next((r for r in runs if r["head_ratio_set"] == 1.0 and r["resolution"] == st["resolution"]), None)
        extra = [run_one(1.0, st["resolution"], lv["t_end"], threads=threads, progress=progress,
                         inlet_depth_factor=f) for f in st["factors"]]
        for r in ([base] if base else []) + extra:
            for k in ("_crest", "_profile", "_reach"):
                r.pop(k, None)
            study.append({k: r[k] for k in ("label", "inlet_depth_factor", "q_in", "He", "head_ratio", "head_drift",
                                            "C", "C_design", "C_error", "stable", "wall_s", "steps")})
        study.sort(key=lambda r: r["inlet_depth_factor"])
        tables.append({"title": (f"Inlet-depth study (He = Hd, Hd/l0 = {st['resolution']:g}): the inlet delivers "
                                 "the chart discharge over a depth P + f He"),
                       "columns": ["f", "inlet depth [m]", "q [m2/s]", "He/Hd", "He/Hd drift", "C", "error [%]"],
                       "rows": [[f"{r['inlet_depth_factor']:g}", f"{P_OVER_HD * HD + r['inlet_depth_factor'] * HD:.3f}",
                                 f"{r['q_in']:.4f}", f"{r['head_ratio']:.3f}", f"{r['head_drift']:+.3f}",
                                 f"{r['C']:.3f}", f"{100 * r['C_error']:.1f}"] for r in study],
                       "note": ("Every inlet depth here is a whole number of lattice rows, so every run delivers the "
                                "same discharge. A head that stays put (within the spread between runs, about 1 %) "
                                "while the inlet depth moves is set by the weir, not by the inlet; a head that "
                                "follows the inlet depth is partly the inlet's.")})
    return {"runs": runs, "plots": plots, "tables": tables, "inlet_study": study, "trend": trends,
            "pareto": {"error_metric": "C_error", "cost_metric": "wall_s"}}
