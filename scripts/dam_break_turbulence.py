"""Turbulence and bed-friction what-ifs of the dam-break rung (not a rung: evidence for the
rung's front miss and for what a sub-particle-scale model or a rough bed changes).

No rung has a turbulence model or wall friction. The source paper's WC-MPS has a Smagorinsky
eddy viscosity with Cs = 0.15 (``SolverParams.smagorinsky_cs``); the solver also has a
log-law wall friction for a sand roughness k_s (``SolverParams.wall_roughness``). This
script reruns the rung's own ``run_one`` to T = 6 with the given Cs and k_s, nothing else
changed, and records the front and height errors against Martin & Moyce (no time shift, and
the labelled shifted extra), the wall pressure noise and the energy.

Run from the repository root, against the installed package::

    python scripts/dam_break_turbulence.py --resolution 20 40 80 --smagorinsky 0.15 --threads 2
    python scripts/dam_break_turbulence.py --resolution 20 40 80 --smagorinsky 0 \
        --wall-roughness 3e-5 --out reports/studies/dam_break_wall_friction.json
    python scripts/dam_break_turbulence.py --resolution 20 40 80 --smagorinsky 0 \
        --wall-pressure eos --out reports/studies/dam_break_wall_pressure.json

``--wall-pressure eos`` gives the walls the pressure of their own number density in place of
the rung's extrapolated one (``WallPressure``; the dam break's energy budget,
``scripts/dam_break_energy_budget.py``, found the extrapolated one doing work on the fluid).

Results merge into the ``--out`` file (default ``reports/studies/dam_break_turbulence.json``;
one record per resolution, Cs, k_s and wall pressure; a record without ``ks`` is a k_s = 0
run, one without ``wall_pressure`` an extrapolated one);
deterministic for a fixed thread count; the JSON records the CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from wcmps import WallPressure
from wcmps.benchmarks.dam_break import case as db
from wcmps.validation import cpu_model, json_safe, merge_study_record

T_END = 6.0
KEYS = ("stable", "front_error_mm", "front_error_mm_shifted", "front_shift_T", "front_error_ko", "height_error_mm",
        "wall_p_hf_rms_rel", "wall_p_peak_rel", "energy_end_ratio", "wall_s", "steps")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=int, nargs="+", required=True, help="a / l0 of each run")
    ap.add_argument("--smagorinsky", type=float, default=0.15, help="Smagorinsky constant Cs (default 0.15, the paper's)")
    ap.add_argument("--wall-roughness", type=float, default=0.0,
                    help="sand roughness k_s of the walls [m] (default 0: smooth, no wall friction)")
    ap.add_argument("--wall-pressure", choices=[w.value for w in WallPressure], default=WallPressure.EXTRAPOLATED.value,
                    help="how the walls get their pressure (default: extrapolated, the rung's)")
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/dam_break_turbulence.json"))
    a = ap.parse_args(argv)
    if any(r < 4 for r in a.resolution):
        ap.error("resolutions must be >= 4 (a / l0)")
    if not (math.isfinite(a.smagorinsky) and 0 <= a.smagorinsky <= 1):
        ap.error("--smagorinsky must be in [0, 1]")
    if not (math.isfinite(a.wall_roughness) and 0 <= a.wall_roughness <= 0.01):
        ap.error("--wall-roughness must be in [0, 0.01] m (and at most the spacing of each run)")
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    for res in a.resolution:
        extra: dict[str, Any] = {"wall_roughness": a.wall_roughness} if a.wall_roughness > 0 else {}
        if a.wall_pressure != WallPressure.EXTRAPOLATED.value:
            extra["wall_pressure"] = WallPressure(a.wall_pressure)
        r = db.run_one(res, T_END, threads=a.threads, progress=False, smagorinsky_cs=a.smagorinsky, **extra)
        rec: dict[str, Any] = {"cs": a.smagorinsky, "ks": a.wall_roughness, "wall_pressure": a.wall_pressure,
                               "resolution": res,
                               **{k: r.get(k) for k in KEYS},
                               "energy_rise": db.energy_rise(r["_series"]["E"]) if "_series" in r else None,
                               "threads": a.threads, "cpu": cpu_model()}
        merge_study_record(a.out, rec, lambda x: (x["resolution"], x["cs"], x.get("ks", 0.0),
                                                  x.get("wall_pressure", WallPressure.EXTRAPOLATED.value)),
                           description=__doc__.split("\n\n")[0].replace("\n", " "),
                           command="python scripts/dam_break_turbulence.py --resolution A [A ...] --smagorinsky CS"
                                   " [--wall-roughness KS] [--wall-pressure WP] [--out FILE] --threads 2",
                           order=lambda x: (x.get("wall_pressure", WallPressure.EXTRAPOLATED.value), x["cs"],
                                            x.get("ks", 0.0), x["resolution"]))
        print(json.dumps(json_safe(rec)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
