"""Wall-roughness and turbulence what-ifs of the Dahan Ghaleh rung (not a rung: evidence for
the rung's jet-length row and for what a wall-friction or a turbulence model changes).

The rung's walls are smooth: no-slip wall particles with the water's laminar viscosity,
whose shear is negligible at prototype scale, so the 2D chute loses less than half the head
the 1D check with Manning n = 0.014 loses (``scripts/dahan_ghaleh_jet_energy.py``). This
script reruns the rung's own ``run_one`` with rough walls, ``SolverParams.wall_roughness`` =
the sand roughness of that Manning n (``wcmps.roughness_from_manning``: k_s = 2.2 mm for
0.014), nothing else changed, and records the six rows, their errors against the design
report and the jet take-off state.

With ``--smagorinsky CS`` the run also has the source paper's sub-particle-scale turbulence
(Smagorinsky, ``SolverParams.smagorinsky_cs``; the paper used Cs = 0.15), off in the rung;
``--manning 0`` keeps the walls smooth, so ``--manning 0 --smagorinsky 0.15`` is the paper's
turbulence model alone.

Run from the repository root, against the installed package::

    python scripts/dahan_ghaleh_wall_roughness.py --spacing 0.3 --manning 0.014 --threads 1
    python scripts/dahan_ghaleh_wall_roughness.py --spacing 0.3 --manning 0 --smagorinsky 0.15 \
        --out reports/studies/dahan_ghaleh_turbulence.json

Results merge into ``--out`` (default ``reports/studies/dahan_ghaleh_wall_roughness.json``;
one record per spacing, n and Cs); deterministic for a fixed thread count; the JSON records
the CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from wcmps import roughness_from_manning
from wcmps.benchmarks.dahan_ghaleh import case as dg
from wcmps.validation import cpu_model, merge_study_record

DISCHARGE = 600.0
T_END = 60.0
KEYS = ("label", "spacing", "particles", "steps", "wall_s", "threads", "stable", "message", "wall_contacts",
        *dg._ROWS, *(f"{k}_error" for k in dg._ROWS), "rows_worst_error", "jet_height", "jet_length_centreline",
        "jet_takeoff_angle", "jet_takeoff_velocity", "lip_velocity_1d", "reservoir_level", "q_bucket",
        "min_cavitation_index", "min_cavitation_chainage")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--spacing", type=float, nargs="+", required=True, help="prototype particle spacings [m]")
    ap.add_argument("--manning", type=float, default=0.014,
                    help="Manning n of the walls (default 0.014; 0 = smooth walls, the rung's)")
    ap.add_argument("--smagorinsky", type=float, default=0.0,
                    help="Smagorinsky constant Cs (default 0, the rung's; the paper used 0.15)")
    ap.add_argument("--threads", type=int, default=1, help="OpenMP threads (default 1)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/dahan_ghaleh_wall_roughness.json"))
    a = ap.parse_args(argv)
    if a.threads < 1:
        ap.error(f"--threads must be >= 1, got {a.threads}")
    if any(not (math.isfinite(s) and s > 0) for s in a.spacing):
        ap.error("spacings must be positive")
    if not (math.isfinite(a.manning) and a.manning >= 0):
        ap.error("--manning must be >= 0 (0 = smooth walls)")
    if not (math.isfinite(a.smagorinsky) and 0 <= a.smagorinsky <= 1):
        ap.error("--smagorinsky must be in [0, 1]")
    ks = roughness_from_manning(a.manning) if a.manning > 0 else 0.0
    for s in a.spacing:
        r = dg.run_one(DISCHARGE, s, T_END, threads=a.threads, progress=False, wall_roughness=ks,
                       smagorinsky_cs=a.smagorinsky)
        errs = [r[f"{k}_error"] for k in dg._ROWS if math.isfinite(r.get(f"{k}_error", math.nan))]
        r["rows_worst_error"] = max(errs) if errs else math.nan
        rec: dict[str, Any] = {k: r.get(k) for k in KEYS}
        rec.update(manning=a.manning, wall_roughness=ks, smagorinsky_cs=a.smagorinsky, discharge=DISCHARGE,
                   t_end=T_END, cpu=cpu_model())
        parts = __doc__.split("\n\n")  # the turbulence paragraph too where it applies
        merge_study_record(
            a.out, rec, lambda x: (x["spacing"], x["manning"], x.get("smagorinsky_cs", 0.0)),
            description=" ".join(parts[:3:2] if a.smagorinsky > 0 else parts[:1]).replace("\n", " "),
            command="python scripts/dahan_ghaleh_wall_roughness.py --spacing S --manning N [--smagorinsky CS] --threads 1",
            order=lambda x: (-x["spacing"], x["manning"], x.get("smagorinsky_cs", 0.0)), cpu_summary=True)
        print(json.dumps({k: rec[k] for k in ("label", "manning", "smagorinsky_cs", *dg._ROWS, "jet_takeoff_velocity",
                                              "wall_s")}),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
