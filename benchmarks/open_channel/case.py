"""Open channel: steady flow between an inlet and an outlet (particle recycling).

Physics
    A channel 1.5 m long with an inlet at x = 0 (a buffer of inflow particles with a
    uniform velocity U over the depth h) and an outlet at x = 1.5 m. Cases: supercritical
    on a flat bed (h = 0.1 m, U = 2 m/s, Fr = 2.0) and on a 2 % slope (the bed level under
    the inlet buffer, whose rows are horizontal, and sloping from the section), where the water
    leaves over a free overfall at the end of the bed and is returned to the store; and
    subcritical on a flat bed (U = 0.5 m/s, Fr = 0.5), whose depth is set from downstream:
    the outlet imposes the level h (an outflow buffer carrying the hydrostatic pressure
    under that level; the bed continues under it), so the uniform state is the steady one
    (a free overfall would draw the flow down towards critical depth); and subcritical on
    the 2 % slope, where a frictionless flow is not uniform: the depth grows downstream
    (h + q^2 / (2 g h^2) gains the bed drop), and the outlet imposes the depth that energy
    balance gives at x = 1.5 m (0.1358 m), the water starting in that frictionless steady
    state (depth and u = q / h from the energy balance, in slabs 0.05 m wide).

Measurements (time-averaged over the second half of the run)
    q_mid_error, q_out_error   |q / q_in - 1| at mid-channel and 0.1 m before the outlet,
                               q = l0^2 x the rate of net particle crossings of the
                               section (slope of a line fitted to the running count over
                               the window): the discharge through the section in the
                               inlet's own measure (a particle carries l0^2)
    q_mid_strip_error, q_out_strip_error
                               the same from the strip probe ``probes.section`` (sum of u
                               over the particles within l0 of the section, sampled every
                               0.01 s). Reported, not the target: in the supercritical
                               cases the particles move 2 l0 between samples, so every
                               sample sees the lattice at the same phase and the strip
                               mean can be biased (by up to about 1 % in earlier versions
                               of this rung; the run table gives the current values beside
                               the crossing count)
    depth_mid                  mean depth at mid-channel [m]
    p_noise_inlet, p_noise_outlet
                               standard deviation of the kernel-interpolated pressure 2 re
                               downstream of the inlet at mid-depth (0.5 h above the bed) /
                               2 re upstream of the outlet at 0.3 h above the bed (the flow
                               draws down towards a free overfall), divided by rho g h
                               (spurious oscillation)
    p_mean_inlet, p_mean_outlet, p_mean_mid, p_noise_mid
                               the mean pressure there over rho g h, and the same pair at
                               mid-channel 0.5 h above the bed (the interior, for comparison:
                               how much of the noise the boundaries add)
    p_noise_rel_inlet, p_noise_rel_outlet, p_noise_rel_mid
                               noise over the mean pressure at the probe, the issue's "small
                               against the mean pressure" (target: 0.1, our reading of small)
    p_slow_rel_inlet, p_slow_rel_outlet, p_slow_rel_mid
                               the same for the slow part of the signal (a moving mean over
                               4 rows of travel, 4 l0 / U): what is left without the
                               oscillation at the row-passing frequency U / l0
    The pressure probes are read every 5 steps. Until 2026-12-19 they were read with the
    discharge probes every 0.01 s, which in the supercritical cases is 2 l0 of travel: the
    samples caught the lattice at one phase, so the supercritical means and noise were
    aliased (mean 0.078 rho g h at mid-depth on the flat bed, where the properly sampled
    mean is the hydrostatic 0.49).

Reference
    Mass conservation: the discharge through every section equals the prescribed one.
    Target (issue 4): within 1 %. Boundary pressure oscillation small against the mean
    pressure: standard deviation at most 10 % of the mean at both boundary probes.

Runtime (2 cores)
    quick: the supercritical flat case, h/l0 = 8, 1 s, well under a minute. default: all
    four cases at h/l0 = 10 (about 15 min on one thread). full: h/l0 = 20.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, Polygon, Scene, Simulation
from wcmps import probes
from wcmps.defaults import default_params
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.section_flux import SectionFlux
from wcmps.validation import Level

NAME = "open_channel"
TITLE = "Open channel with inlet and outlet"
DESCRIPTION = (
    "Steady flow in a 1.5 m channel between an inlet (a buffer of inflow particles moving at the "
    "prescribed velocity; one particle enters each lattice row every l0/U) and an outlet at its end: a "
    "free overfall for the supercritical cases, an imposed level (the inflow depth, held by an outflow "
    "buffer carrying the hydrostatic pressure under it) for the subcritical one; fluid leaving is "
    "returned to the store. Discharge q = sum(u) l0^2 / (2 l0) over "
    "the particles within l0 of a section (strip probe), and from the net number of particles crossing the "
    "section (l0^2 each), both over the second half of the run; the target is the crossing discharge "
    "within 1 % of the prescribed q (the strip probe is phase-locked to the particle lattice in the "
    "supercritical cases: 2 l0 of travel between samples). Pressure noise: standard deviation of the kernel-interpolated "
    "pressure near the inlet (0.5 h above the bed) and near the outlet (0.3 h above the bed), read every 5 steps, over "
    "rho g h, and over the mean pressure at the probe (target 10 %, the issue's 'small against the mean'); the same "
    "at mid-channel for comparison, and the slow part (a moving mean over 4 rows of travel, without the oscillation "
    "at the row-passing frequency U / l0)."
)
TARGETS = [
    {"metric": "q_mid_error", "op": "<=", "value": 0.01, "where": "all", "label": "discharge at mid-channel (rel.)",
     "levels": ["default", "full"]},
    {"metric": "q_out_error", "op": "<=", "value": 0.01, "where": "all", "label": "discharge near the outlet (rel.)",
     "levels": ["default", "full"]},
    {"metric": "discharge_error", "op": "<=", "value": 0.03, "where": "all", "levels": ["quick"],
     "label": "discharge error, coarse CI bound (h/l0 = 8)"},
    {"metric": "p_noise_rel_inlet", "op": "<=", "value": 0.1, "where": "all",
     "label": "pressure noise near the inlet / mean pressure there", "levels": ["default", "full"]},
    {"metric": "p_noise_rel_outlet", "op": "<=", "value": 0.1, "where": "all",
     "label": "pressure noise near the outlet / mean pressure there", "levels": ["default", "full"]},
    {"metric": "stable", "op": "==", "value": 1, "where": "all", "label": "no blow-up"},
]
RUNTIME = {"quick": "~30 s", "default": "~15 min", "full": "~2 h"}

G = 9.81
RHO = 1000.0
LENGTH = 1.5
DEPTH = 0.1

CASES = {
    "supercritical flat": {"U": 2.0, "slope": 0.0, "t_end": 1.5},
    "supercritical 2% slope": {"U": 2.0, "slope": 0.02, "t_end": 1.5},
    # 24 s (the second half averaged): the subcritical channel keeps a seiche that the
    # numerical viscosity does not damp (depth 0.0975-0.1055 m at mid-channel in one-second
    # means on the flat bed; averaged over 3-6 s the outlet discharge read 4.1 % high, the
    # channel draining over that window). With 12 s, the slope case's 6-12 s window read
    # 1.2 / 1.6 % low at mid-channel / outlet while its one-second means still moved by up to
    # 5 % (2026-12-19, started in its steady state): the window held about one period.
    # Both subcritical cases get the longer window (h/l0 = 10, default parameters, measured)
    "subcritical flat": {"U": 0.5, "slope": 0.0, "t_end": 24.0, "imposed_level": True},
    "subcritical 2% slope": {"U": 0.5, "slope": 0.02, "t_end": 24.0, "imposed_level": True},
}


def frictionless_depth(x: float, velocity: float, slope: float, depth: float = DEPTH) -> float:
    """The subcritical depth at ``x`` of a frictionless flow entering at x = 0 with ``depth``
    and ``velocity``: the specific energy h + q^2 / (2 g h^2) grows by the bed drop slope x."""
    from scipy.optimize import brentq

    q = velocity * depth
    energy = depth + q**2 / (2 * G * depth**2) + slope * x
    h_c = (q**2 / G) ** (1.0 / 3.0)
    if velocity / math.sqrt(G * depth) >= 1.0:
        raise ValueError("frictionless_depth: the inflow is not subcritical")
    return float(brentq(lambda h: h + q**2 / (2 * G * h**2) - energy, h_c, energy))


def outlet_depth(velocity: float, slope: float, depth: float = DEPTH) -> float:
    """The subcritical frictionless depth at the outlet, x = LENGTH (``frictionless_depth``)."""
    return frictionless_depth(LENGTH, velocity, slope, depth)


#: width of the slabs the subcritical slope case's initial state is built from [m]
SLAB = 0.05
#: the pressure probes are read every this many steps (the lattice passes one row in
#: l0 / U, about 150 steps in the supercritical cases at h/l0 = 10)
PRESSURE_STEPS = 5
#: the slow part of the probe pressure: a moving mean over this many rows of travel (l0 / U each)
SLOW_PERIODS = 4


def setup(*, velocity: float = 2.0, slope: float = 0.0, depth: float = DEPTH, resolution: int = 10,
          imposed_level: bool = False, threads: int = 0, **overrides: Any) -> Simulation:
    """The channel at h/l0 = ``resolution``; ``imposed_level`` puts an outlet that imposes
    the inflow depth at x = LENGTH (else a free overfall there); ``overrides`` change
    SolverParams fields."""
    l0 = depth / resolution
    params = default_params(l0, velocity_scale=max(2.0 * velocity, 2.0 * math.sqrt(G * depth)), threads=threads)
    if overrides:
        params = params.replace(**overrides)
    scene = Scene(spacing=l0)
    drop = slope * LENGTH
    re = params.re
    # bed from upstream of the inlet buffer to the brink (or on under the outlet buffer),
    # then a vertical drop face. On the slope the bed is level under the inlet buffer and
    # slopes from the section on: the buffer's rows are horizontal, and a bed rising under
    # them upstream (0.1 l0 over the buffer at h/l0 = 10) compressed its upstream rows
    # (2026-12-25: inlet noise 0.98 of the mean on the 2 % slope, 0.70 on the flat bed)
    end = LENGTH + (2 * re + 2 * l0 if imposed_level else 0.0)
    bed = [[-0.4, 0.0], [0.0, 0.0]] if slope > 0 else [[-0.4, 0.0]]
    scene.add_wall(np.array([*bed, [end, -slope * end], [end, -slope * end - 0.3]]))
    xe = LENGTH - l0
    if imposed_level and slope > 0:
        # the frictionless steady state (depth growing downstream, u = q / h along the bed),
        # as slabs SLAB wide, each with its mid-point's depth and velocity; the slabs overlap by
        # l0 and the scene keeps the first of two coincident particles
        h_out = outlet_depth(velocity, slope, depth)
        edges = np.append(np.arange(0.0, xe, SLAB), xe)
        t = (1.0, -slope) / np.hypot(1.0, slope)
        for xa, xb in zip(edges[:-1], edges[1:]):
            xb = min(xb + l0, xe)
            h = frictionless_depth(0.5 * (xa + xb), velocity, slope, depth)
            u = velocity * depth / h
            scene.add_fluid(Polygon(np.array([[xa, -slope * xa], [xb, -slope * xb], [xb, -slope * xb + h],
                                              [xa, -slope * xa + h]]), velocity=(u * t[0], u * t[1])))
    else:
        # the inflow state (depth h, velocity U) along the bed
        h_out = depth
        scene.add_fluid(Polygon(np.array([[0.0, 0.0], [xe, -slope * xe], [xe, -slope * xe + depth], [0.0, depth]]),
                                velocity=(velocity, 0.0)))
    inlet = Inlet(x=0.0, bed=0.0, depth=depth, velocity=velocity)
    if imposed_level:
        outlet = Outlet(x=LENGTH, level=-drop + h_out, buffer_length=params.re + l0, y_min=-drop - 0.2)
    else:
        outlet = Outlet(x=LENGTH + 0.5 * params.re, y_min=-drop - 0.2)
    return open_simulation(scene, params, inlets=[inlet], outlets=[outlet])


def _levels(level: Level) -> dict[str, Any]:
    if level == Level.QUICK:
        return {"resolution": 8, "cases": ["supercritical flat"], "t_scale": 2.0 / 3.0}
    if level == Level.DEFAULT:
        return {"resolution": 10, "cases": list(CASES), "t_scale": 1.0}
    return {"resolution": 20, "cases": list(CASES), "t_scale": 1.0}


def inputs(level: Level) -> dict[str, Any]:
    return {"levels": _levels(level), "cases": CASES, "length": LENGTH, "depth": DEPTH,
            "params": setup(resolution=4).params.to_dict() | {"spacing": None}}


def run_one(case: str, resolution: int, t_scale: float, *, threads: int = 0,
            progress: bool | None = None, **overrides: Any) -> dict[str, Any]:
    """One case of ``CASES`` at h/l0 = ``resolution`` to ``t_scale`` times its end time;
    ``overrides`` change SolverParams fields (the rung passes none; studies do)."""
    c = CASES[case]
    sim = setup(velocity=c["U"], slope=c["slope"], resolution=resolution, imposed_level=c.get("imposed_level", False),  # type: ignore[arg-type]  # CASES values are mixed: imposed_level is a bool
                threads=threads, **overrides)
    l0 = sim.params.spacing
    q_in = sim.inlets[0].discharge(l0)  # type: ignore[attr-defined]
    t_end = c["t_end"] * t_scale
    x_mid, x_out = 0.5 * LENGTH, LENGTH - 0.1
    x_pin, x_pout = 2 * sim.params.re, LENGTH - 2 * sim.params.re
    rec: list[tuple[float, ...]] = []
    prec: list[tuple[float, ...]] = []
    cross_mid, cross_out = SectionFlux(x_mid), SectionFlux(x_out)
    pts = [[x_pin, -c["slope"] * x_pin + 0.5 * DEPTH], [x_pout, -c["slope"] * x_pout + 0.3 * DEPTH],
           [x_mid, -c["slope"] * x_mid + 0.5 * DEPTH]]

    def observe(s: Simulation) -> None:
        a = probes.section(s, x_mid, bed=-c["slope"] * x_mid)
        b = probes.section(s, x_out, bed=-c["slope"] * x_out)
        cross_mid(s)
        cross_out(s)
        rec.append((s.time, a["q"], a["depth"], b["q"]))

    def pressure(s: Simulation) -> None:
        pr = probes.pressure_at(s, pts)
        prec.append((s.time, float(pr[0]), float(pr[1]), float(pr[2])))

    sim.add_callback(Every(dt=0.01), observe)
    # every few steps, not every 0.01 s: in the supercritical cases 0.01 s is 2 l0 of travel,
    # so samples that far apart see the lattice at one phase and the pressure probe read the
    # same point of its oscillation every time (0.08 rho g h at mid-depth, not 0.5)
    sim.add_callback(Every(steps=PRESSURE_STEPS), pressure)
    stable = 1
    message = ""
    w0 = time.perf_counter()
    try:
        sim.run(t_end, progress=progress)
    except Exception as exc:  # SimulationDiverged: recorded
        stable, message = 0, str(exc)
    wall = time.perf_counter() - w0
    arr = np.array(rec) if rec else np.full((1, 4), np.nan)
    parr = np.array(prec) if prec else np.full((1, 4), np.nan)
    series = arr  # time, q mid, depth mid, q out (strip probe; its means go in the run table)

    def late(a: np.ndarray) -> np.ndarray:
        m = a[:, 0] >= 0.5 * t_end
        return a[m] if np.any(m) else a

    def values(col: int) -> np.ndarray:
        a = late(arr) if col < 4 else late(parr)
        v = a[:, col if col < 4 else col - 3]
        return v[np.isfinite(v)]

    def mean(col: int) -> float:
        v = values(col)
        return float(np.mean(v)) if v.size else math.nan

    def std(col: int) -> float:
        v = values(col)
        return float(np.std(v)) if v.size else math.nan

    def slow_std(col: int) -> float:
        # the part slower than the lattice: a moving mean over SLOW_PERIODS rows of travel
        a = late(parr)
        v, t = a[:, col - 3], a[:, 0]
        ok = np.isfinite(v)
        v, t = v[ok], t[ok]
        if v.size < 3:
            return math.nan
        k = max(1, int(round(SLOW_PERIODS * l0 / c["U"] / float(np.median(np.diff(t))))))
        if k >= v.size:
            return math.nan
        return float(np.std(np.convolve(v, np.ones(k) / k, mode="valid")))

    def rel(x: float, col: int) -> float:
        # NaN where the probe is dry or its mean pressure is not positive (the clip holds p >= 0)
        m = mean(col)
        return x / m if m > 0 else math.nan

    pgh = RHO * G * DEPTH
    q_mid, q_out = cross_mid.discharge(t_start=0.5 * t_end), cross_out.discharge(t_start=0.5 * t_end)
    return {
        "label": case, "case": case, "resolution": resolution, "spacing": l0, "particles": sim.n_active, "wall_contacts": sim.wall_contacts,
        "steps": sim.step, "wall_s": wall, "threads": sim.threads,
        "particle_steps_per_s": sim.stats.particle_steps_per_s, "stable": stable, "message": message,
        "froude": c["U"] / math.sqrt(G * DEPTH), "q_in": q_in, "t_end": t_end,
        "q_mid": q_mid, "q_out": q_out, "q_mid_error": abs(q_mid / q_in - 1.0), "q_out_error": abs(q_out / q_in - 1.0),
        "discharge_error": max(abs(q_mid / q_in - 1.0), abs(q_out / q_in - 1.0)),
        "q_mid_strip": mean(1), "q_out_strip": mean(3), "q_mid_strip_std": std(1), "q_out_strip_std": std(3),
        "q_mid_strip_error": abs(mean(1) / q_in - 1.0), "q_out_strip_error": abs(mean(3) / q_in - 1.0),
        "depth_mid": mean(2), "p_noise_inlet": std(4) / pgh, "p_noise_outlet": std(5) / pgh,
        "p_mean_inlet": mean(4) / pgh, "p_mean_outlet": mean(5) / pgh, "p_mean_mid": mean(6) / pgh,
        "p_noise_mid": std(6) / pgh, "p_noise_rel_inlet": rel(std(4), 4), "p_noise_rel_outlet": rel(std(5), 5),
        "p_noise_rel_mid": rel(std(6), 6),
        "p_slow_rel_inlet": rel(slow_std(4), 4), "p_slow_rel_outlet": rel(slow_std(5), 5),
        "p_slow_rel_mid": rel(slow_std(6), 6), "pressure_samples": int(len(late(parr))),
        "entered": int(sim.core.entered), "removed": int(sim.core.removed),
        "_series": series,
        "_flux": (cross_mid.times, cross_mid.counts, cross_out.counts),
    }


FLUX_WINDOWS = 15
"""The discharge figure divides each run into this many windows (0.1 s of a 1.5 s run)."""


def _windowed_discharge(t: np.ndarray, n: np.ndarray, l0: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Discharge per metre [m2/s] from a running crossing count over consecutive windows of
    ``width`` seconds: l0^2 times the count gained over each window over its length. Returns
    the window ends and the discharges (empty with fewer than two samples)."""
    t = np.asarray(t, dtype=float)
    n = np.asarray(n, dtype=float)
    if t.size < 2 or not width > 0:
        return np.empty(0), np.empty(0)
    edges = np.arange(t[0], t[-1] + 1e-9 * width, width)
    idx = np.searchsorted(t, edges - 1e-9 * width)  # the first sample at or after each edge
    idx = np.clip(idx, 0, t.size - 1)
    te, ne = t[idx], n[idx]
    dt = np.diff(te)
    ok = dt > 0
    return te[1:][ok], (l0 * l0 * np.diff(ne) / np.where(dt > 0, dt, 1.0))[ok]


def run(level: Level, *, results_dir: Path, threads: int = 0, progress: bool | None = None) -> dict[str, Any]:
    lv = _levels(level)
    runs = [run_one(case, lv["resolution"], lv["t_scale"], threads=threads, progress=progress) for case in lv["cases"]]
    q_curves = []
    for r in runs:
        r.pop("_series")  # the strip probe's samples: its means are in the run table, not drawn
        t, n_mid, n_out = r.pop("_flux")
        for label, n in (("mid-channel", n_mid), ("near outlet", n_out)):
            tw, qw = _windowed_discharge(t, n, r["spacing"], r["t_end"] / FLUX_WINDOWS)
            q_curves.append({"label": f"{r['label']}: {label}", "x": (tw / r["t_end"]).tolist(),
                             "y": (qw / r["q_in"]).tolist(), "style": "line"})
    plots = [{"id": "discharge", "kind": "line",
              "title": (f"Discharge from particle crossings (the targets' measure), in {FLUX_WINDOWS} windows of "
                        "the run / prescribed; the targets read the second half"),
              "xlabel": "t / t_end [-] (window ends)", "ylabel": "q / q_in [-]", "curves": q_curves,
              "hlines": [{"y": 1.01, "label": "+1 %"}, {"y": 0.99, "label": "-1 %"}],
              "vlines": [{"x": 0.5, "label": "start of the averaging window"}]}]
    rows = [[r["label"], f"{r['froude']:.2f}", f"{r['q_in']:.4f}", f"{r['q_mid']:.4f}", f"{r['q_out']:.4f}",
             f"{100 * r['q_mid_error']:.2f}", f"{100 * r['q_out_error']:.2f}", f"{100 * r['q_mid_strip_error']:.2f}",
             f"{100 * r['q_out_strip_error']:.2f}", f"{r['depth_mid']:.4f}",
             f"{r['p_noise_inlet']:.3f}", f"{r['p_mean_inlet']:.3f}", f"{r['p_noise_outlet']:.3f}",
             f"{r['p_mean_outlet']:.3f}", f"{r['p_noise_mid']:.3f}", f"{r['p_mean_mid']:.3f}"] for r in runs]
    rel_rows = [[r["label"]] + [f"{r[k]:.3f}" if r[k] is not None and math.isfinite(r[k]) else "-" for k in (
        "p_noise_rel_inlet", "p_slow_rel_inlet", "p_noise_rel_outlet", "p_slow_rel_outlet", "p_noise_rel_mid",
        "p_slow_rel_mid")] + [r["pressure_samples"]] for r in runs]
    tables = [{"title": "Discharge and pressure noise", "columns": [
        "case", "Fr", "q_in [m2/s]", "q mid [m2/s]", "q out [m2/s]", "mid err [%]", "out err [%]",
        "strip probe mid err [%]", "strip probe out err [%]",
        "depth mid [m]", "p noise in [-]", "p mean in [-]", "p noise out [-]", "p mean out [-]",
        "p noise mid [-]", "p mean mid [-]"], "rows": rows,
        "note": "second half of each run; q from the net particle crossings of the section (l0^2 each); "
                "the strip probe (probes.section, sampled every 0.01 s) is phase-locked to the particle "
                "lattice in the supercritical cases (2 l0 of travel between samples); p noise = std / (rho g h), "
                "p mean = mean / (rho g h) at the same probe (in: 2 re downstream of the inlet, 0.5 h above "
                "the bed; out: 2 re upstream of the outlet, 0.3 h; mid: mid-channel, 0.5 h); the targets "
                "take noise / mean at the two boundary probes; the probes are read every "
                f"{PRESSURE_STEPS} steps"},
              {"title": "Pressure noise over the mean pressure at each probe", "columns": [
                  "case", "noise / mean in", "slow / mean in", "noise / mean out", "slow / mean out",
                  "noise / mean mid", "slow / mean mid", "samples"], "rows": rel_rows,
               "note": f"noise: standard deviation of the probe pressure over the second half (read every "
                       f"{PRESSURE_STEPS} steps); slow: the same after a moving mean over {SLOW_PERIODS} rows of "
                       "travel (SLOW_PERIODS l0 / U), i.e. without the oscillation at the row-passing frequency "
                       "U / l0; the targets take noise / mean at the inlet and outlet probes"}]
    return {"runs": runs, "plots": plots, "tables": tables,
            "pareto": {"error_metric": "q_mid_error", "cost_metric": "wall_s"}}
