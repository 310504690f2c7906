"""The open-channel rung's full level (h/l0 = 20, the four cases to their end times), run
case by case into a study file (not the rung's stored result, which is its default level,
h/l0 = 10).

The full level had never been run as a whole: it takes about 1.5-2 h on 2 cores, most of it
in the two subcritical cases. This script runs the rung's own ``run_one`` with the full
level's resolution and time scale (``_levels(Level.FULL)``), one case at a time, and merges
each case's record (every metric the rung stores for a run, less its series) into
``reports/studies/open_channel_full_level.json`` as it finishes, with the CPU, threads, git
revision and the rung's verdicts for its discharge and pressure-noise targets. A run cut
short keeps the cases already done; ``--only`` runs the named ones. ``--param NAME=VALUE``
(repeatable) changes a SolverParams field for a what-if; such records are keyed by their
overrides too and say so (``overrides``), beside the rung's own.

Run from the repository root, against the installed package::

    python scripts/open_channel_full_level.py --threads 2
    python scripts/open_channel_full_level.py --only "subcritical flat" --threads 2
    python scripts/open_channel_full_level.py --only "subcritical flat" --param bulk_viscosity=0.1 --threads 2
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import sys
from pathlib import Path
from typing import Any

from wcmps.benchmarks.open_channel import case as oc
from wcmps.sweep import parse_value
from wcmps.validation import Level, _git_revision, cpu_model, json_safe, merge_study_record

LIMITS = {"q_mid_error": 0.01, "q_out_error": 0.01, "p_noise_rel_inlet": 0.1, "p_noise_rel_outlet": 0.1}
"""The rung's targets on one run (TARGETS: discharge within 1 % at mid-channel and near the
outlet, boundary pressure noise at most 10 % of the mean)."""


def run_case(name: str, threads: int, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    lv = oc._levels(Level.FULL)
    start = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    r = oc.run_one(name, lv["resolution"], lv["t_scale"], threads=threads, progress=False, **(overrides or {}))
    rec = {k: v for k, v in r.items() if not k.startswith("_")}
    rec.update(case=name, level="full", overrides=dict(overrides or {}), cpu=cpu_model(), git_revision=_git_revision(),
               started=start,
               finished=dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"))
    rec["within_targets"] = {k: (None if rec.get(k) is None or not math.isfinite(rec[k]) else bool(rec[k] <= v))
                             for k, v in LIMITS.items()}
    return json_safe(rec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--only", nargs="+", choices=sorted(oc.CASES), help="cases to run (default: all four)")
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="a SolverParams field changed for a what-if (repeatable)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/open_channel_full_level.json"))
    a = ap.parse_args(argv)
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    overrides: dict[str, Any] = {}
    for text in a.param:
        name, eq, value = text.partition("=")
        if not eq or not name.strip():
            ap.error(f"--param takes NAME=VALUE, got {text!r}")
        overrides[name.strip()] = parse_value(value)
    order = list(oc.CASES)

    def key(x: dict[str, Any]) -> tuple[str, str]:
        return x["case"], json.dumps(x.get("overrides") or {}, sort_keys=True)

    for name in a.only or order:
        rec = run_case(name, a.threads, overrides)
        merge_study_record(a.out, rec, key,
                           description=__doc__.split("\n\n")[0].replace("\n", " "),
                           command="python scripts/open_channel_full_level.py --threads 2",
                           order=lambda x: (order.index(x["case"]) if x["case"] in order else len(order),
                                            json.dumps(x.get("overrides") or {}, sort_keys=True)),
                           cpu_summary=True)
        print(json.dumps({k: rec.get(k) for k in ("case", "resolution", "q_mid_error", "q_out_error",
                                                  "p_noise_rel_inlet", "p_noise_rel_outlet", "p_noise_rel_mid",
                                                  "steps", "wall_s")}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
