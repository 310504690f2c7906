"""The broad-crested weir rung's cases with the walls' pressure from their own number density
(not a rung: what the EOS wall pressure, which the dam break's energy budget and the still
tank's crossing point to, would cost a weir's discharge coefficient).

Runs the rung's own ``run_one`` (the default level's scene, spacing, 6 s, head probe and C
against Bos 1989) for the given heads on the 0.3 m crest, with ``--wall-pressure`` eos or
extrapolated (the rung's), and merges one record per (head, wall pressure) into a JSON file.

Run from the repository root, against the installed package::

    python scripts/broad_crested_wall_pressure.py --wall-pressure eos extrapolated --threads 2

Results merge into ``reports/studies/broad_crested_wall_pressure.json``; deterministic for a
fixed thread count; the JSON records the CPU.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from wcmps import WallPressure
from wcmps.benchmarks.weirs import broad_crested as bc
from wcmps.validation import Level, cpu_model, json_safe, merge_study_record

OUT = Path("reports/studies/broad_crested_wall_pressure.json")
KEYS = ("label", "h_over_L", "spacing", "stable", "steps", "wall_s", "head", "head_se", "C", "C_bos", "C_error",
        "C_error_se", "q_crest", "q_in")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--head", type=float, nargs="+", default=[0.15],
                    help="heads [m] on the 0.3 m crest (default 0.15: the rung's h/L = 0.5, its worst case)")
    ap.add_argument("--wall-pressure", nargs="+", choices=[w.value for w in WallPressure],
                    default=[WallPressure.EOS.value, WallPressure.EXTRAPOLATED.value])
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args(argv)
    if not all(0.02 <= h <= 0.3 for h in a.head):
        ap.error("--head values must be in [0.02, 0.3] m")
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    lv = bc._levels(Level.DEFAULT)
    for head in a.head:
        spacing = bc.case_spacing(head, lv["spacing"], lv.get("min_head_cells"))
        for wp in a.wall_pressure:
            extra = {} if wp == WallPressure.EXTRAPOLATED.value else {"wall_pressure": WallPressure(wp)}
            r = bc.run_one(head, spacing, lv["t_end"], crest_length=bc.L_CREST, threads=a.threads, progress=False,
                           **extra)
            rec: dict[str, Any] = {"head_m": head, "wall_pressure": wp, **{k: r.get(k) for k in KEYS},
                                   "threads": a.threads, "cpu": cpu_model()}
            merge_study_record(a.out, rec, lambda x: (x["head_m"], x["wall_pressure"]),
                               description=__doc__.split("\n\n")[0].replace("\n", " "),
                               command="python scripts/broad_crested_wall_pressure.py [--head H ...] "
                                       "[--wall-pressure WP ...] --threads 2",
                               order=lambda x: (x["head_m"], x["wall_pressure"]))
            print(json.dumps(json_safe(rec)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
