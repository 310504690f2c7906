"""Hydrostatic tank: still water in a closed tank must stay still with p = rho g (H - y).

Physics
    A tank W = 1.0 m wide holds water H = 0.6 m deep (SPEC 3.1). At rest the pressure is
    hydrostatic, p = rho g (H - y). With c0 = 15 sqrt(g H) (the ladder default, 15 x the
    velocity scale sqrt(g H)) the Tait EOS lets the density
    vary by about 1 %, so a good weakly compressible scheme gets the pressure within a few
    per cent and stays at rest indefinitely.

Set-up
    Particles start on the lattice with p = 0; gravity is ramped smoothly over
    2 sqrt(H/g) (``gravity_ramp``) so the column settles without a pressure shock (a
    start-up choice, stated in the report). Walls: one wall layer + ghost layers to cover
    the kernel. The solver defaults (``wcmps.defaults.default_params``) otherwise.

Measurements (at the end of each run, pressure time-averaged over the last sqrt(H/g))
    pressure_rms_error      RMS over depth of the row-averaged pressure profile minus
                            rho g (H - y), excluding the top row, divided by rho g H
    bottom_pressure_error   bed pressure (fluid profile extrapolated to y = 0) vs rho g H
    kinetic_energy_ratio    kinetic / potential energy of the fluid at the end
    wall_crossings          fluid particles ever found outside the tank
    max_drift_l0            largest particle displacement after settling, in l0

Reference
    Hydrostatics. Targets from issue 2: pressure RMS <= 2 % of rho g H, bottom pressure
    within 2 %, zero wall crossings, kinetic energy ratio <= 1e-4 after >= 50 sqrt(H/g).

Studies
    gradient_study          default/full levels: the long run again with the symmetric
                            pressure gradient (p_j + p_i, momentum conserving pair by pair)
                            beside the default min form: E_k / E_p, wall crossings, drift

Runtime (2 cores)
    quick: H/l0 = 10, 20 over 10 sqrt(H/g), seconds. default: H/l0 = 20, 40, 80 over
    10 sqrt(H/g) plus the 50 sqrt(H/g) stress run at H/l0 = 40 (and again for the
    gradient study), minutes. full: every resolution over 50 sqrt(H/g).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, Rectangle, Scene, Simulation
from wcmps.defaults import default_params
from wcmps.scene import Kind
from wcmps.validation import Level

# ----------------------------------------------------------------------------- case
NAME = "hydrostatic"
TITLE = "Hydrostatic tank"
DESCRIPTION = (
    "Still water, 0.6 m deep, in a 1.0 m wide tank. Reference: p = rho g (H - y). "
    "Gravity is ramped from 0 over 2 sqrt(H/g) so the column settles without a shock; "
    "c0 = 15 sqrt(gH) (the ladder default); the tank width is snapped to whole lattice columns. Pressure is time-averaged over the last sqrt(H/g) and averaged "
    "along each particle row. The long run (50 sqrt(H/g)) is the stability stress test."
)
TARGETS = [
    {"metric": "pressure_rms_error", "op": "<=", "value": 0.02, "where": "finest",
     "label": "pressure RMS error / rho g H", "levels": ["default", "full"]},
    {"metric": "bottom_pressure_error", "op": "<=", "value": 0.02, "where": "finest",
     "label": "bottom pressure error", "levels": ["default", "full"]},
    {"metric": "pressure_rms_error", "op": "<=", "value": 0.04, "where": "finest", "levels": ["quick"],
     "label": "pressure RMS error / rho g H, coarse CI bound (H/l0 = 20)"},
    {"metric": "wall_crossings", "op": "==", "value": 0, "where": "all", "label": "wall crossings"},
    {"metric": "kinetic_energy_ratio", "op": "<=", "value": 1e-4, "where": "long",
     "label": "kinetic / potential energy after 50 sqrt(H/g)", "levels": ["default", "full"]},
    {"metric": "stable", "op": "==", "value": 1, "where": "all", "label": "no blow-up"},
]

RUNTIME = {"quick": "~20 s", "default": "~13 min", "full": "~55 min"}
G = 9.81
RHO = 1000.0


def setup(*, depth: float = 0.6, width: float = 1.0, resolution: int = 20, threads: int = 0,
          **overrides: Any) -> Simulation:
    """The tank at H/l0 = ``resolution``; ``overrides`` change SolverParams fields."""
    l0 = depth / resolution
    width = round(width / l0) * l0  # whole lattice columns: no gap at the right wall
    scene = Scene(spacing=l0)
    scene.add_box(0.0, 0.0, width, depth + 4 * l0)
    scene.add_fluid(Rectangle(0.0, 0.0, width, depth))
    tau = math.sqrt(depth / G)
    params = default_params(l0, velocity_scale=math.sqrt(G * depth), gravity_ramp=2 * tau, threads=threads)
    if overrides:
        params = params.replace(**overrides)
    return Simulation(scene, params)


def _levels(level: Level) -> list[tuple[int, float, str]]:
    """(resolution, duration in sqrt(H/g), label) per run."""
    if level == Level.QUICK:
        return [(10, 10.0, "H/l0=10"), (20, 10.0, "H/l0=20")]
    if level == Level.DEFAULT:
        return [(20, 10.0, "H/l0=20"), (40, 10.0, "H/l0=40"), (80, 10.0, "H/l0=80"), (40, 50.0, "long")]
    return [(20, 50.0, "H/l0=20"), (40, 50.0, "H/l0=40"), (80, 50.0, "long")]


def inputs(level: Level) -> dict[str, Any]:
    return {"levels": _levels(level), "gradient_study": _gradient_study(level), "depth": 0.6, "width": 1.0,
            "params": setup(resolution=10).params.to_dict() | {"spacing": None}}


# ----------------------------------------------------------------------------- measurement
def _row_profile(y: np.ndarray, p: np.ndarray, l0: float) -> tuple[np.ndarray, np.ndarray]:
    rows = np.floor(y / l0).astype(int)
    rows = np.clip(rows, 0, None)
    nrow = rows.max() + 1
    prof = np.array([p[rows == r].mean() if np.any(rows == r) else np.nan for r in range(nrow)])
    return (np.arange(nrow) + 0.5) * l0, prof


def run_one(resolution: int, duration: float, *, threads: int = 0, progress: bool | None = None,
            depth: float = 0.6, width: float = 1.0, **overrides: Any) -> dict[str, Any]:
    sim = setup(depth=depth, width=width, resolution=resolution, threads=threads, **overrides)
    l0 = sim.params.spacing
    width = round(width / l0) * l0  # as snapped by setup()
    tau = math.sqrt(depth / G)
    t_end = duration * tau
    crossed: set[int] = set()
    samples: list[np.ndarray] = []
    energy: list[tuple[float, float, float]] = []
    settled: dict[str, np.ndarray] = {}

    def observe(s: Simulation) -> None:
        k = s.view("kind") == Kind.FLUID
        x, y = s.view("x")[k], s.view("y")[k]
        out = (x < 0) | (x > width) | (y < 0)
        if np.any(out):
            crossed.update(int(i) for i in s.view("id")[k][out])
        e = s.energies()
        energy.append((s.time, e["kinetic"], e["potential"]))
        if s.time >= t_end - tau - 1e-12:
            samples.append(np.column_stack([s.view("id")[k], y, s.view("p")[k]]).copy())
        if not settled and s.time >= 4 * tau:
            order = np.argsort(s.view("id")[k])
            settled["x"] = np.array(x[order])
            settled["y"] = np.array(y[order])

    sim.add_callback(Every(dt=tau / 20), observe)
    stable = 1
    w0 = time.perf_counter()
    try:
        sim.run(t_end, progress=progress)
    except Exception:  # SimulationDiverged: recorded as unstable
        stable = 0
    wall = time.perf_counter() - w0
    st = sim.state()
    f = st.fluid()
    # time-averaged pressure profile
    if samples:
        ids = samples[-1][:, 0]
        pav = np.mean([s[np.argsort(s[:, 0]), 2] for s in samples if len(s) == len(ids)], axis=0)
        yav = samples[-1][np.argsort(samples[-1][:, 0]), 1]
    else:
        pav, yav = st.p[f], st.y[f]
    yc, prof = _row_profile(yav, pav, l0)
    ref = RHO * G * (depth - yc)
    pgh = RHO * G * depth
    rms = float(np.sqrt(np.nanmean((prof[:-1] - ref[:-1]) ** 2)) / pgh)
    p_bed = prof[0] + 0.5 * (prof[0] - prof[1])
    ke, pe = energy[-1][1], energy[-1][2]
    drift = math.nan
    if settled:
        drift = float(np.max(np.hypot(st.x[f] - settled["x"], st.y[f] - settled["y"])) / l0)
    n = sim.n_active
    return {
        "label": "", "resolution": resolution, "spacing": l0, "particles": n, "fluid_particles": int(f.sum()),
        "steps": sim.step, "wall_s": wall, "threads": sim.threads,
        "particle_steps_per_s": sim.stats.particle_steps_per_s, "duration_sqrt_H_g": duration,
        "simulated_s": sim.time, "stable": stable,
        "pressure_rms_error": rms, "bottom_pressure_error": float(abs(p_bed - pgh) / pgh),
        "kinetic_energy_ratio": float(ke / pe) if pe > 0 else math.nan,
        "wall_crossings": len(crossed), "wall_contacts": sim.wall_contacts, "max_drift_l0": drift,
        "_profile": (yc / depth, prof / pgh), "_energy": np.array(energy),
        "_snapshot": (st.x[f], st.y[f], st.p[f]),
    }


def run(level: Level, *, results_dir: Path, threads: int = 0, progress: bool | None = None) -> dict[str, Any]:
    runs = []
    for res, dur, label in _levels(level):
        r = run_one(res, dur, threads=threads, progress=progress)
        r["label"] = label
        runs.append(r)
    # plots
    # x is the depth below the surface (H - y) / H, y the pressure / rho g H: the hydrostatic line is y = x
    prof_curves = [{"label": "rho g (H - y)", "x": [0.0, 1.0], "y": [0.0, 1.0], "style": "line"}]
    ke_curves = []
    for r in runs:
        yc, prof = r.pop("_profile")
        prof_curves.append({"label": r["label"], "x": (1 - yc).tolist(), "y": prof.tolist(), "style": "markers"})
        e = r.pop("_energy")
        tau = math.sqrt(0.6 / G)
        ratio = np.where(e[:, 2] > 0, e[:, 1] / np.maximum(e[:, 2], 1e-300), np.nan)
        ke_curves.append({"label": r["label"], "x": (e[:, 0] / tau).tolist(), "y": np.maximum(ratio, 1e-14).tolist(),
                          "style": "line"})
        snap = r.pop("_snapshot")
    finest = max((r for r in runs if r["label"] != "long"), key=lambda r: r["resolution"])
    sx, sy, sp = snap if finest is runs[-1] else (None, None, None)
    plots = [
        {"id": "profile", "kind": "line", "title": "Pressure profile (time-averaged, row means)",
         "xlabel": "depth (H - y)/H [-]", "ylabel": "p / (rho g H) [-]", "curves": prof_curves},
        {"id": "kinetic", "kind": "line", "title": "Kinetic / potential energy", "logy": True,
         "xlabel": "t / sqrt(H/g) [-]", "ylabel": "E_k / E_p [-]", "curves": ke_curves,
         "hlines": [{"y": 1e-4, "label": "target 1e-4"}]},
    ]
    if sx is not None:
        npz = results_dir / "snapshots" / "hydrostatic_final.npz"
        np.savez_compressed(npz, x=sx.astype(np.float32), y=sy.astype(np.float32), c=sp.astype(np.float32))  # type: ignore[union-attr]  # sy and sp are set whenever sx is
        plots.append({"id": "snapshot", "kind": "scatter", "title": f"Pressure at the end ({runs[-1]['label']})",
                      "xlabel": "x [m]", "ylabel": "y [m]", "clabel": "p [Pa]",
                      "npz": "snapshots/hydrostatic_final.npz"})
    # Gradient-form study: the long run again with each other pressure-gradient form. The
    # default min form (p_j - min p) is not antisymmetric in i, j (momentum is not conserved
    # pair by pair); the symmetric form (p_j + p_i) is, and this shows what that does to the
    # still tank's slow circulation (the long run's kinetic energy and drift).
    study: list[dict[str, Any]] = []
    tables: list[dict[str, Any]] = []
    forms = _gradient_study(level)
    if forms:
        long = next(r for r in runs if r["label"] == "long")
        default = default_params(1.0, velocity_scale=1.0).pressure_gradient.value
        study.append({"pressure_gradient": default, **{k: long[k] for k in _STUDY_KEYS}})
        res, dur, _ = next(t for t in _levels(level) if t[2] == "long")
        for form in forms:
            r = run_one(res, dur, threads=threads, progress=progress, pressure_gradient=form)
            study.append({"pressure_gradient": form, **{k: r[k] for k in _STUDY_KEYS}})
        tables.append({
            "title": f"Pressure-gradient form, long run (H/l0 = {res}, {dur:g} sqrt(H/g))",
            "columns": ["gradient", "stable", "E_k / E_p", "wall crossings", "max drift [l0]", "pressure RMS",
                        "bottom p error", "wall s"],
            "rows": [[r["pressure_gradient"] + (" (default)" if r["pressure_gradient"] == default else ""), r["stable"],
                      f"{r['kinetic_energy_ratio']:.2e}", r["wall_crossings"], f"{r['max_drift_l0']:.1f}",
                      f"{100 * r['pressure_rms_error']:.2f} %", f"{100 * r['bottom_pressure_error']:.2f} %",
                      f"{r['wall_s']:.0f}"] for r in study],
            "note": ("The targets are read on the default (min) form. Why the symmetric form is not the ladder "
                     "default, measured 2026-12-15 with it in every rung's defaults: broad-crested weir (l0 = 7.5 mm, "
                     "6 s) C error 0.9 / 3.2 / 6.1 % at h/L = 0.2 / 0.35 / 0.5 (min form 2.2 / 2.8 / 2.9 %: the 3 % "
                     "target fails at h/L = 0.35 and 0.5); Dahan Ghaleh 0.3 m jet length error 25 % (min 20 %), toe depth 12.7 % (min 16 %); "
                     "ogee C at Hd/l0 = 10 1.97 (min 2.00); dam break a/l0 = 40 front 10.6 % (min 10.4 %), wall "
                     "pressure noise 0.32 (min 0.33), in the dam-break stabiliser table.")})
    return {"runs": runs, "plots": plots, "tables": tables, "gradient_study": study,
            "pareto": {"error_metric": "pressure_rms_error", "cost_metric": "wall_s"}}


_STUDY_KEYS = ("stable", "kinetic_energy_ratio", "wall_crossings", "max_drift_l0", "pressure_rms_error",
               "bottom_pressure_error", "wall_s")


def _gradient_study(level: Level) -> list[str]:
    """The pressure-gradient forms the long run is repeated with (none at the quick level)."""
    return [] if level == Level.QUICK else ["symmetric"]
