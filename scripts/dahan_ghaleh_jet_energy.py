"""Energy-line study of the Dahan Ghaleh rung: why the simulated jet leaves the lip faster
than the 1D lip state (not a rung: its output is evidence for the rung's jet-length row).

The rung measures a take-off speed of the jet (from the fitted lower nappe) about 8 % above
the 1D lip state, and above what a lossless particle would keep from the bucket floor's
section-mean state after the 2 m rise to the lip. A section-mean state assumes a hydrostatic
pressure and a uniform velocity over the depth; in the bucket (radius 7 m, about 18 m/s) the
bed pressure is several times hydrostatic and the velocity is not uniform, so the mean-state
energy need not be the flow's energy.

This script runs the rung's own scene (``case.setup``, 600 m3/s, 60 s) and reads, over the
rung's averaging window (the last third), at six vertical sections (toe station, start of
the transition, middle of the chute, bucket invert, 0.6 m before the lip, 1 m past it in the
jet), the particles' own Bernoulli head H_i = y_i + p_i / (rho g) + |u_i|^2 / (2 g):

- ``H_flux``: the discharge-weighted mean of H_i over the section (the energy the flow
  carries);
- ``H_mean_state``: bed + depth + V^2 / (2 g) from the section-mean depth and velocity, as the
  rung's rows and a 1D model see it (depth measured vertically);
- the speed of the section's lowest and highest particle, and the lowest particle's pressure
  head against its depth below the surface.

The 1D check's energy elevations at the toe, the bucket and the lip are written beside them,
and the lossless lip speed sqrt(2 g (H - z_lip)) from each H at the bucket.

Run from the repository root, against the installed package::

    python scripts/dahan_ghaleh_jet_energy.py --spacing 0.3 --threads 2

With ``--manning N`` the walls are rough (``SolverParams.wall_roughness`` from that Manning
n, a what-if: the rung's walls are smooth); with ``--smagorinsky CS`` the run has the source
paper's Smagorinsky turbulence (Cs = 0.15 there; off in the rung). Results merge into
``reports/studies/dahan_ghaleh_jet_energy.json`` (one record per spacing, n and Cs); deterministic for a fixed thread count. ``--refresh`` recomputes the fields
derived from the sections (the 1D comparison) of the stored records without a run.
``H_mean_state`` is meaningful only where the bed is horizontal (toe, transition start,
bucket invert): on a slope a vertical section's depth is not the flow depth.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, Simulation, roughness_from_manning
from wcmps.benchmarks.dahan_ghaleh import case as dg
from wcmps.benchmarks.dahan_ghaleh import geometry as geo
from wcmps.benchmarks.dahan_ghaleh import hydraulics1d as h1d
from wcmps.scene import Kind
from wcmps.validation import cpu_model, merge_study_record, write_study

DISCHARGE = 600.0
T_END = 60.0
SAMPLE_DT = 0.1          # [s], as the rung samples its sections
HALF_WIDTH = 1.5         # section half-width [l0], as the rung's sections


def stations(geom: geo.SpillwayGeometry, q: float) -> dict[str, tuple[float, float | None]]:
    """Section x [m] and bed elevation (None for the jet section) of each station."""
    st = geo.stations(geom)
    xs = {"toe": st["weir_toe"] + dg.rand_pool_length(q, geom.drop_height),
          "transition_start": st["transition_start"] - 1.0,
          "chute_middle": 0.5 * (st["chute_start"] + st["bucket_start"]),
          "bucket_floor": st["bucket_floor"],
          "before_lip": st["lip"] - 0.6}
    out: dict[str, tuple[float, float | None]] = {
        k: (x, float(geo.bed_elevation(geom, np.array([x]))[0])) for k, x in xs.items()}
    out["jet"] = (st["lip"] + 1.0, None)
    return out


def section_sample(x: np.ndarray, y: np.ndarray, u: np.ndarray, v: np.ndarray, p: np.ndarray,
                   xs: float, bed: float | None, l0: float,
                   nut: np.ndarray | None = None) -> dict[str, float] | None:
    """One sample of a vertical section at xs (fluid particles within HALF_WIDTH l0): its
    discharge, the discharge-weighted Bernoulli head, the mean-state head (only with a bed),
    and the lowest and highest particle's speed; None without particles or forward flow.
    With the eddy viscosity ``nut`` (turbulence on), also its value at the lowest particle
    (the layer at the bed), at the highest and its mean over the section."""
    half = HALF_WIDTH * l0
    sel = np.abs(x - xs) <= half
    if not np.any(sel):
        return None
    ys, us, vs, ps = y[sel], u[sel], v[sel], p[sel]
    g, rho = h1d.G, h1d.RHO
    speed2 = us * us + vs * vs
    h = ys + ps / (rho * g) + speed2 / (2 * g)
    flux = float(np.sum(us))
    if not flux > 0:
        return None
    q = flux * l0 * l0 / (2 * half)
    top = float(ys.max() + 0.5 * l0)
    lo, hi = int(np.argmin(ys)), int(np.argmax(ys))
    out = {"q": q, "H_flux": float(np.sum(us * h) / flux),
           "speed_low": float(math.sqrt(speed2[lo])), "speed_high": float(math.sqrt(speed2[hi])),
           "speed_mean": float(np.mean(np.sqrt(speed2))), "top": top,
           "H_max": float(h.max()), "H_min": float(h.min())}
    if nut is not None:
        ns = nut[sel]
        out.update(nut_low=float(ns[lo]), nut_high=float(ns[hi]), nut_mean=float(np.mean(ns)))
    if bed is not None:
        d = top - bed
        vm = q / d if d > 0 else math.nan
        out.update(depth=d, velocity=vm, H_mean_state=bed + d + vm * vm / (2 * g),
                   p_low_head=float(ps[lo] / (rho * g)), depth_above_low=top - float(ys[lo]))
    return out


def run(spacing: float, threads: int, manning: float = 0.0, smagorinsky: float = 0.0) -> dict[str, Any]:
    """The rung's scene at ``spacing`` (prototype scale) to T_END with the sections read;
    with ``manning`` > 0 its walls are rough (``wall_roughness`` from that Manning n), with
    ``smagorinsky`` > 0 the Smagorinsky turbulence is on (``smagorinsky_cs``)."""
    over: dict[str, float] = {"wall_roughness": roughness_from_manning(manning)} if manning > 0 else {}
    if smagorinsky > 0:
        over["smagorinsky_cs"] = smagorinsky
    sim = dg.setup(discharge=DISCHARGE, spacing=spacing, threads=threads, **over)
    geom = geo.DEFAULT
    l0 = sim.params.spacing
    qp = dg.q_per_metre(DISCHARGE)
    sts = stations(geom, sim.inlets[0].discharge(l0))  # type: ignore[attr-defined]
    t_avg = (2.0 / 3.0) * T_END
    turbulent = sim.params.smagorinsky_cs > 0
    samples: dict[str, list[dict[str, float]]] = {k: [] for k in sts}

    def observe(s: Simulation) -> None:
        if s.time < t_avg:
            return
        f = s.view("kind") == Kind.FLUID
        x, y, u, v, p = (np.array(s.view(k)[f]) for k in ("x", "y", "u", "v", "p"))
        nut = np.array(s.view("nut")[f]) if turbulent else None
        for name, (xs, bed) in sts.items():
            r = section_sample(x, y, u, v, p, xs, bed, l0, nut)
            if r is not None:
                samples[name].append(r)

    sim.add_callback(Every(dt=SAMPLE_DT), observe)
    w0 = time.perf_counter()
    sim.run(T_END, progress=False)
    wall_s = time.perf_counter() - w0
    sections: dict[str, Any] = {}
    for name, rows in samples.items():
        keys = sorted({k for r in rows for k in r})
        mean = {k: float(np.nanmean([r.get(k, math.nan) for r in rows])) for k in keys} if rows else {}
        sections[name] = {"x": sts[name][0], "bed": sts[name][1], "samples": len(rows), **mean}
    one_d = h1d.one_d_check(qp)
    lip_z = geom.lip_elevation
    th = geom.lip_angle
    one_d_energy = {
        "toe": geom.toe_elevation + one_d["toe_energy"],
        "bucket_floor": one_d["bucket_energy_elevation"],
        "lip": lip_z + one_d["lip_depth"] * math.cos(th) + one_d["lip_velocity"] ** 2 / (2 * h1d.G),
        "reservoir_level": one_d["reservoir_level"]}
    bk = sections["bucket_floor"]

    def lossless(hh: float) -> float:
        return math.sqrt(2 * h1d.G * (hh - lip_z)) if hh > lip_z else math.nan

    return {"spacing": spacing, "manning": manning, "wall_roughness": sim.params.wall_roughness,
            "smagorinsky_cs": sim.params.smagorinsky_cs,
            "discharge": DISCHARGE, "t_end": T_END, "threads": sim.threads,
            "particles": sim.n_active, "steps": sim.step, "wall_s": wall_s, "cpu": cpu_model(),
            "sections": sections, "one_d_energy_elevation": one_d_energy,
            "lip_speed_lossless_from_bucket_H_flux": lossless(bk.get("H_flux", math.nan)),
            "lip_speed_lossless_from_bucket_mean_state": lossless(bk.get("H_mean_state", math.nan)),
            "lip_speed_1d": one_d["lip_velocity"]}


def one_d_energy_at(xs: dict[str, float]) -> dict[str, float]:
    """The 1D check's energy elevation (standard step, hydrostatic, Manning friction) at each
    section x; NaN outside its profile (the jet)."""
    prof = h1d.one_d_check(dg.q_per_metre(DISCHARGE))["profile"]
    x, e = np.asarray(prof["x"], float), np.asarray(prof["energy_elevation"], float)
    order = np.argsort(x)
    x, e = x[order], e[order]
    return {k: float(np.interp(v, x, e)) if x[0] <= v <= x[-1] else math.nan for k, v in xs.items()}


def _derived(rec: dict[str, Any]) -> None:
    """Fields computed from a record's sections (recomputed on every write)."""
    secs = rec["sections"]
    rec["one_d_energy_at_sections"] = one_d_energy_at({k: v["x"] for k, v in secs.items()})
    rec["loss_toe_to_before_lip"] = {
        "2d_H_flux": secs["toe"].get("H_flux", math.nan) - secs["before_lip"].get("H_flux", math.nan),
        "1d": rec["one_d_energy_at_sections"]["toe"] - rec["one_d_energy_at_sections"]["before_lip"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--spacing", type=float, nargs="+", help="prototype particle spacings [m]")
    ap.add_argument("--threads", type=int, default=1, help="OpenMP threads (default 1)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/dahan_ghaleh_jet_energy.json"))
    ap.add_argument("--manning", type=float, default=0.0,
                    help="rough walls of this Manning n (0 = the rung's smooth walls)")
    ap.add_argument("--smagorinsky", type=float, default=0.0,
                    help="Smagorinsky constant Cs (0 = the rung's: no turbulence model; the paper used 0.15)")
    ap.add_argument("--refresh", action="store_true",
                    help="recompute the derived fields of the records in --out (no runs)")
    a = ap.parse_args(argv)
    if a.threads < 1:
        ap.error(f"--threads must be >= 1, got {a.threads}")
    if any(not (math.isfinite(s) and s > 0) for s in a.spacing or []):
        ap.error("spacings must be positive")
    if not (math.isfinite(a.manning) and a.manning >= 0):
        ap.error("--manning must be >= 0 (0 = smooth walls)")
    if not (math.isfinite(a.smagorinsky) and 0 <= a.smagorinsky <= 1):
        ap.error("--smagorinsky must be in [0, 1]")
    if bool(a.spacing) == a.refresh:
        ap.error("give either --spacing or --refresh")
    if a.refresh:
        data = json.loads(a.out.read_text())
        for rec in data["records"]:
            _derived(rec)
        write_study(a.out, data)
        return 0
    for s in a.spacing:
        rec = run(s, a.threads, a.manning, a.smagorinsky)
        _derived(rec)
        merge_study_record(
            a.out, rec, lambda x: (x["spacing"], x.get("manning", 0.0), x.get("smagorinsky_cs", 0.0)),
            description=__doc__.split("\n\n")[0].replace("\n", " "),
            command="python scripts/dahan_ghaleh_jet_energy.py --spacing S [--manning N] [--smagorinsky CS] --threads 2",
            order=lambda x: (-x["spacing"], x.get("manning", 0.0), x.get("smagorinsky_cs", 0.0)), cpu_summary=True)
        print(f"spacing {s}: {rec['wall_s']:.0f} s", flush=True)
        for name, sec in rec["sections"].items():
            print(f"  {name:16s} H_flux {sec.get('H_flux', math.nan):9.3f}  H_mean_state {sec.get('H_mean_state', math.nan):9.3f}"
                  f"  speed low/high {sec.get('speed_low', math.nan):6.2f} / {sec.get('speed_high', math.nan):6.2f}"
                  f"  q {sec.get('q', math.nan):6.2f}", flush=True)
        print(f"  1D energy: {rec['one_d_energy_elevation']}", flush=True)
        print(f"  lossless lip speed from the bucket: H_flux {rec['lip_speed_lossless_from_bucket_H_flux']:.2f},"
              f" mean state {rec['lip_speed_lossless_from_bucket_mean_state']:.2f}; 1D lip {rec['lip_speed_1d']:.2f}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
