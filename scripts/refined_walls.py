"""Refined walls (``SolverParams.wall_refinement``) against the ladder's walls at the fluid's
spacing, on what a wall lattice does to a flow sliding over it (not a rung: evidence for
the option, which no rung uses).

Every rung's walls are rows of particles at the fluid's spacing l0. Water sliding over them
at U meets a row every l0 / U: the number density of the fluid next to the wall ripples at
that frequency, and in a fast shallow flow the pressure swings by 70-98 % of its mean
(the open-channel rung's noise targets miss by that). With ``wall_refinement = 2`` the wall
and ghost particles lie at l0 / 2, each weighted 1/4 in the pair sums: the ripple of a wall
row's kernel sum is about a hundred times smaller. Variants, each with m = 1 (the ladder's)
and m = 2, one parameter changed:

- ``slug``: a slug of water 0.1 m deep and 5 m long sliding at 2 m/s over a flat bed (no inlet,
  no outlet, h/l0 = 10): the pressure at 0.5 h and 0.1 h above the bed at x = 2 m and at
  0.5 h at x = 2.3 m, read every 5 steps from 0.4 s to 1.0 s (before the slug's ends reach
  the probes). The wall alone.
- ``open_channel_flat``, ``open_channel_slope``: the open-channel rung's two supercritical cases
  (its own ``run_one``, h/l0 = 10, 1.5 s): discharge, depth and the pressure noise at its
  inlet, mid-channel and outlet probes. With refined walls the inlet lays its rows where the
  lattice sums give n0 (``wcmps.lattice``), as ``open_simulation`` does.
- ``open_channel_subcritical_flat``, ``open_channel_subcritical_slope``: the rung's two subcritical
  cases (24 s each, an imposed outlet level), refined walls only: with m = 1 they are the
  rung's stored runs.
- ``open_channel_flat_lattice_inlet``, ``open_channel_slope_lattice_inlet`` (refined walls only):
  the same with the inlet's rows left on the lattice (the lift patched to zero), as before
  the settled rows: a fluid row next to a wall at l0 / 2 has up to 1.5 % more number
  density than n0 there, and the buffer's rows are held.
- ``open_channel_flat_long_buffer``: the flat case with an inlet buffer of 2 re + l0 instead of
  re + l0, so that no buffer particle whose pressure the water feels sees the buffer's
  upstream end, where a particle enters each row every l0 / U.
- ``open_channel_flat_no_shifting``: the flat case without particle shifting (0.01 in the rung).
- ``open_channel_flat_inlet_hydrostatic`` (exploratory, m = 1 and 2): the flat case with the
  inlet's rows also compacted so that their EOS pressure is the hydrostatic one under the
  inlet's top (Tait inverted; 0.0013 l0 over the depth at h/l0 = 10). Not merged.
- ``dam_break``: the dam-break rung's ``run_one`` at a/l0 = 40 to T = 6: front and height errors,
  energy, wall-pressure peak.
- ``hydrostatic``: the hydrostatic rung's ``run_one`` at H/l0 = 40 over 10 sqrt(H/g).

Run from the repository root, against the installed package::

    python scripts/refined_walls.py --threads 2

(about 50 min on 2 threads; ``--only NAME ...`` reruns some variants). Writes
``reports/studies/refined_walls.json`` (``--out``), one record per variant and m, replacing
stored records of the same name and keeping the others; deterministic for a fixed thread
count; each record names its CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

from wcmps import Every, Polygon, Scene, Simulation, probes
from wcmps.defaults import default_params
from wcmps.validation import cpu_model, json_safe, merge_study_record, run_study

G = 9.81
RHO = 1000.0
SLUG_DEPTH = 0.1  #: [m]
SLUG_U = 2.0  #: [m/s]
SLUG_RES = 10  #: h / l0
SLUG_T_END = 1.0  #: [s]
SLUG_WINDOW = 0.4  #: the probes are read from this time on [s]
SLUG_PROBES = {"mid": (2.0, 0.5), "low": (2.0, 0.1), "mid_downstream": (2.3, 0.5)}  #: x [m], height / h
REFINEMENTS = (1, 2)
#: variants run only with refined walls (m > 1): the lattice-inlet ones differ from the plain
#: ones only there, and the subcritical cases with m = 1 are the rung's own stored runs
#: (results/open_channel.json; 12 min of a run that the rung already made)
REFINED_ONLY = ("open_channel_flat_lattice_inlet", "open_channel_slope_lattice_inlet",
                "open_channel_subcritical_flat", "open_channel_subcritical_slope")


def slug(m: int, threads: int) -> dict[str, Any]:
    """The slug over a flat bed with walls refined ``m`` times: mean and standard deviation
    of the pressure at each probe over rho g h, from SLUG_WINDOW to SLUG_T_END."""
    h, l0 = SLUG_DEPTH, SLUG_DEPTH / SLUG_RES
    params = default_params(l0, velocity_scale=max(2.0 * SLUG_U, 2.0 * math.sqrt(G * h)), threads=threads,
                            wall_refinement=m)
    scene = Scene(spacing=l0)
    scene.add_wall(np.array([[-3.0, 0.4], [-3.0, 0.0], [9.0, 0.0], [9.0, 0.4]]))
    scene.add_fluid(Polygon(np.array([[-2.0, 0.0], [3.0, 0.0], [3.0, h], [-2.0, h]]), velocity=(SLUG_U, 0.0)))
    sim = Simulation(scene, params)
    pts = [[x, f * h] for x, f in SLUG_PROBES.values()]
    rec: list[list[float]] = []
    sim.add_callback(Every(steps=5), lambda s: rec.append([s.time, *map(float, probes.pressure_at(s, pts))]))
    status, wall = run_study(sim, SLUG_T_END)
    a = np.array(rec)
    late = a[a[:, 0] >= SLUG_WINDOW]
    pgh = RHO * G * h
    out: dict[str, Any] = {"status": status, "wall_s": wall, "steps": sim.step, "particles": sim.n_active,
                           "samples": int(len(late))}
    for k, name in enumerate(SLUG_PROBES, start=1):
        v = late[:, k]
        out[f"p_mean_{name}"] = float(np.mean(v)) / pgh
        out[f"p_noise_{name}"] = float(np.std(v)) / pgh
    return out


_OC_KEYS = ("stable", "message", "wall_s", "steps", "particles", "q_mid_error", "q_out_error", "depth_mid",
            "p_mean_inlet", "p_noise_inlet", "p_noise_rel_inlet", "p_mean_mid", "p_noise_mid", "p_noise_rel_mid",
            "p_mean_outlet", "p_noise_outlet", "p_noise_rel_outlet", "p_slow_rel_inlet", "p_slow_rel_mid",
            "p_slow_rel_outlet")


def _hydrostatic_rows(real: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
    """The inlet's row lift plus a compaction of its rows so that their EOS pressure is the
    hydrostatic one under the inlet's top: row k's target n/n0 is the Tait equation inverted
    at rho g (top - y_k), the first row half a compressed spacing above the bed and the
    rows a compressed spacing apart (the exploratory variant, not merged)."""
    def lift(ry: np.ndarray, section_bed: float, params: Any) -> np.ndarray:
        l0 = params.spacing
        k_bulk = params.density * params.sound_speed**2 / params.gamma
        top = float(np.max(ry)) + 0.5 * l0
        c = (1.0 + params.density * -params.gravity[1] * (top - ry) / k_bulk) ** (1.0 / params.gamma)
        h = np.empty_like(ry)
        h[0] = 0.5 * l0 / c[0]
        for k in range(1, len(ry)):
            h[k] = h[k - 1] + l0 / (0.5 * (c[k - 1] + c[k]))
        return real(ry, section_bed, params) + (h - (np.arange(len(ry)) + 0.5) * l0) / l0
    return lift


def _open_channel(case: str, rows: str = "settled", long_buffer: bool = False,
                  **overrides: float) -> Callable[[int, int], dict[str, Any]]:
    """The rung's ``run_one`` for ``case`` at h/l0 = 10; ``rows``: ``"settled"`` (as
    ``open_simulation`` lays them), ``"lattice"`` (the lift patched to zero) or
    ``"hydrostatic"`` (:func:`_hydrostatic_rows`); ``long_buffer``: the rung's own ``Inlet``
    call with ``buffer_length`` 2 re + l0; ``overrides``: SolverParams fields."""
    def run(m: int, threads: int) -> dict[str, Any]:
        from wcmps import open_boundary as ob
        from wcmps.benchmarks.open_channel import case as oc

        real, real_inlet = ob._settled_lift, oc.Inlet
        if rows == "lattice":
            ob._settled_lift = lambda ry, bed, params: np.zeros(len(ry))  # type: ignore[assignment]  # the variant's rows
        elif rows == "hydrostatic":
            ob._settled_lift = _hydrostatic_rows(real)
        if long_buffer:
            l0 = oc.DEPTH / 10
            length = (2 * default_params(l0, velocity_scale=4.0).re_ratio + 1) * l0  # 2 re + l0

            def longer(**kw: Any) -> Any:
                return real_inlet(**kw, buffer_length=length)
            oc.Inlet = longer  # type: ignore[assignment,misc]  # the rung's setup() reads the module's name
        try:
            r = oc.run_one(case, 10, 1.0, threads=threads, progress=False, wall_refinement=m, **overrides)
        finally:
            ob._settled_lift = real
            oc.Inlet = real_inlet  # type: ignore[misc]
        extra = {"buffer_length_m": length} if long_buffer else {}
        return {k: r[k] for k in _OC_KEYS} | {"inlet_rows": rows} | extra | dict(overrides)
    return run


_DB_KEYS = ("stable", "message", "wall_s", "steps", "particles", "front_error_mm", "front_error_ko", "height_error_mm",
            "front_shift_T", "front_error_mm_shifted", "energy_growth", "energy_end_ratio", "wall_p_peak_rel",
            "wall_p_peak_smooth_rel")


def dam_break(m: int, threads: int) -> dict[str, Any]:
    from wcmps.benchmarks.dam_break import case as db

    r = db.run_one(40, 6.0, threads=threads, progress=False, wall_refinement=m)
    return {k: r.get(k) for k in _DB_KEYS}


_HS_KEYS = ("stable", "wall_s", "steps", "particles", "pressure_rms_error", "bottom_pressure_error",
            "kinetic_energy_ratio", "wall_crossings", "wall_contacts", "max_drift_l0")


def hydrostatic(m: int, threads: int) -> dict[str, Any]:
    from wcmps.benchmarks.hydrostatic import case as hs

    r = hs.run_one(40, 10.0, threads=threads, progress=False, wall_refinement=m)
    return {k: r.get(k) for k in _HS_KEYS}


VARIANTS: dict[str, Callable[[int, int], dict[str, Any]]] = {
    "slug": slug,
    "open_channel_flat": _open_channel("supercritical flat"),
    "open_channel_slope": _open_channel("supercritical 2% slope"),
    "open_channel_subcritical_flat": _open_channel("subcritical flat"),
    "open_channel_subcritical_slope": _open_channel("subcritical 2% slope"),
    "open_channel_flat_lattice_inlet": _open_channel("supercritical flat", "lattice"),
    "open_channel_slope_lattice_inlet": _open_channel("supercritical 2% slope", "lattice"),
    "open_channel_flat_long_buffer": _open_channel("supercritical flat", long_buffer=True),
    "open_channel_flat_no_shifting": _open_channel("supercritical flat", shifting=0.0),
    # exploratory (not merged): the inlet's rows also compacted to the hydrostatic pressure
    "open_channel_flat_inlet_hydrostatic": _open_channel("supercritical flat", "hydrostatic"),
    "dam_break": dam_break,
    "hydrostatic": hydrostatic,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--only", nargs="+", choices=sorted(VARIANTS), metavar="NAME",
                    help=f"run only these variants (of: {', '.join(VARIANTS)})")
    ap.add_argument("--refinement", nargs="+", type=int, default=list(REFINEMENTS), metavar="M",
                    help="wall refinements to run (default 1 2)")
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/refined_walls.json"))
    a = ap.parse_args(argv)
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    if any(not 1 <= m <= 4 for m in a.refinement):
        ap.error("--refinement values must be in [1, 4]")
    for name in a.only or list(VARIANTS):
        for m in a.refinement:
            if name in REFINED_ONLY and m == 1:
                continue
            rec = {"variant": name, "wall_refinement": m, "threads": a.threads, "cpu": cpu_model(),
                   **VARIANTS[name](m, a.threads)}
            merge_study_record(a.out, json_safe(rec), lambda r: (r["variant"], r["wall_refinement"]),
                               description=__doc__.split("\n\n")[0].replace("\n", " "),
                               command="python scripts/refined_walls.py --threads 2",
                               order=lambda r: (list(VARIANTS).index(r["variant"]) if r["variant"] in VARIANTS
                                                else len(VARIANTS), r["wall_refinement"]),
                               cpu_summary=True,
                               fields={"slug": {"depth_m": SLUG_DEPTH, "u_m_per_s": SLUG_U, "h_over_l0": SLUG_RES,
                                                "t_end_s": SLUG_T_END, "window_from_s": SLUG_WINDOW,
                                                "probes": SLUG_PROBES}})
            print(json.dumps(json_safe(rec)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
