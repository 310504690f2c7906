"""The ogee rung's runs with the walls' pressure from their own number density (not a rung:
what the EOS wall pressure, which the dam break's energy budget and the still tank's crossing
point to, does to the crest's discharge coefficient and its negative pressure).

Runs the rung's own ``run_one`` (the default level's scene, 8 s, head window and crest
probes) at the given He/Hd and Hd/l0, with ``--wall-pressure`` eos or extrapolated (the
rung's), and merges one record per (He/Hd, Hd/l0, wall pressure) into a JSON file. The rung
floors its extrapolated wall pressure at -rho g Hd, so that the crest can carry suction; the
EOS wall pressure takes no floor (``SolverParams`` refuses one), so its runs have none: its
walls' pressure is the clipped Tait pressure, never below 0.

Run from the repository root, against the installed package::

    python scripts/ogee_wall_pressure.py --head-ratio 0.5 1 1.33 --resolution 10 --threads 2

Results merge into ``reports/studies/ogee_wall_pressure.json``; deterministic for a fixed
thread count; the JSON records the CPU.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from wcmps import WallPressure
from wcmps.benchmarks.ogee import case as og
from wcmps.validation import Level, cpu_model, json_safe, merge_study_record

OUT = Path("reports/studies/ogee_wall_pressure.json")
KEYS = ("label", "stable", "steps", "wall_s", "spacing", "He", "head_ratio", "C", "C_error", "C_design",
        "min_crest_pressure", "min_crest_pressure_over_rho_g_Hd")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--head-ratio", type=float, nargs="+", default=[0.5, 1.0, 1.33], help="He / Hd of each run")
    ap.add_argument("--resolution", type=float, nargs="+", default=[10.0], help="Hd / l0 of each run (default 10)")
    ap.add_argument("--wall-pressure", nargs="+", choices=[w.value for w in WallPressure],
                    default=[WallPressure.EOS.value, WallPressure.EXTRAPOLATED.value])
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args(argv)
    if not all(0.2 <= h <= 2.0 for h in a.head_ratio):
        ap.error("--head-ratio values must be in [0.2, 2]")
    if not all(3.0 <= r <= 40.0 for r in a.resolution):
        ap.error("--resolution values must be in [3, 40]")
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    t_end = og._levels(Level.DEFAULT)["t_end"]
    for res in a.resolution:
        for hr in a.head_ratio:
            for wp in a.wall_pressure:
                # the rung floors its extrapolated wall pressure at -rho g Hd (crest suction); a wall
                # pressure from the EOS has no floor to set (SolverParams refuses one), so 0
                extra: dict[str, Any] = {} if wp == WallPressure.EXTRAPOLATED.value else {
                    "wall_pressure": WallPressure(wp), "wall_pressure_floor": 0.0}
                r = og.run_one(hr, res, t_end, threads=a.threads, progress=False, **extra)
                rec: dict[str, Any] = {"head_ratio_set": hr, "resolution": res, "wall_pressure": wp,
                                       **{k: r.get(k) for k in KEYS}, "threads": a.threads, "cpu": cpu_model()}
                merge_study_record(a.out, rec, lambda x: (x["head_ratio_set"], x["resolution"], x["wall_pressure"]),
                                   description=__doc__.split("\n\n")[0].replace("\n", " "),
                                   command="python scripts/ogee_wall_pressure.py [--head-ratio R ...] "
                                           "[--resolution R ...] [--wall-pressure WP ...] --threads 2",
                                   order=lambda x: (x["resolution"], x["head_ratio_set"], x["wall_pressure"]))
                print(json.dumps(json_safe(rec)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
