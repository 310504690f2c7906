"""The dam-break stability map with the stabiliser changed (not a rung: its output is evidence
for the stabiliser's effect on the stability region, next to the rung's own map).

The rung's default level runs a reduced stability map (Courant 0.1-0.5 x c0/U x re/l0 at
a/l0 = 20 to T = 6, ``results/dam_break_stability.json``) with the ladder's defaults, particle
shifting kappa = 0.01 among them; its stabiliser comparison changes one setting at a time at
the default point only. This script reruns the same grid, with the rung's own ``run_one`` and
``stability_map`` loop, with other stabiliser settings (default: shifting off, everything else
the ladder's), so the two stability regions can be set side by side.

Run from the repository root, against the installed package::

    python scripts/dam_break_stabiliser_map.py --shifting 0 --threads 1

The JSON (``reports/studies/dam_break_map_shifting0.json`` by default) holds the map in the
rung's format with the settings used; the script prints both maps point by point. Results are
deterministic for a fixed thread count; the JSON records the threads and the CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from wcmps.benchmarks.dam_break import case as db
from wcmps.validation import Level, cpu_model, json_safe


def _f(x: Any, spec: str) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--shifting", type=float, default=0.0, help="particle shifting kappa (ladder default 0.01)")
    ap.add_argument("--bulk", type=float, default=None, help="bulk viscosity alpha_b (default: the ladder's)")
    ap.add_argument("--threads", type=int, default=1, help="OpenMP threads (default 1)")
    ap.add_argument("--reference", type=Path, default=Path("results/dam_break_stability.json"),
                    help="the rung's map to compare with")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    if a.threads < 1:
        ap.error(f"--threads must be >= 1, got {a.threads}")
    changes = {"shifting": a.shifting}
    if a.bulk is not None:
        changes["bulk_viscosity"] = a.bulk
    out = a.out or Path(f"reports/studies/dam_break_map_{'_'.join(f'{k}{v:g}' for k, v in changes.items())}.json")
    grid = db._map_grid(Level.DEFAULT)
    res, t_end = grid["resolution"], grid["T_end"]
    rows = []
    for courant, factor, rer in grid["points"]:
        r = db.run_one(res, t_end, threads=a.threads, progress=False, courant=courant, sound_speed_factor=factor,
                       re_ratio=rer, **changes)
        row = {"courant": courant, "c0_over_U": factor, "re_over_l0": rer}
        row.update({k: r[k] for k in db._MAP_KEYS})
        rows.append(row)
        print(f"C={courant} c0/U={factor:g} re/l0={rer}: stable={r['stable']} T_div={r['diverged_T']}"
              f" front {_f(r['front_error_mm'], '.4f')} hf {_f(r['wall_p_hf_rms_rel'], '.3g')} {r['wall_s']:.1f} s", flush=True)
    data = {"description": __doc__.split("\n\n")[0].replace("\n", " "), "changes": changes,
            "resolution": res, "T_end": t_end, "threads": a.threads, "cpu": cpu_model(),
            "command": "python scripts/dam_break_stabiliser_map.py " + " ".join(sys.argv[1:] if argv is None else argv),
            "runs": rows}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(json_safe(data), indent=1, allow_nan=False) + "\n")
    if a.reference.exists():
        rd = json.loads(a.reference.read_text())
        if (rd.get("resolution"), rd.get("T_end")) != (res, t_end):
            print(f"\n{a.reference} is a map at a/l0 = {rd.get('resolution')}, T = {rd.get('T_end')}, not"
                  f" {res}, {t_end}: not compared")
            return 0
        ref = {(r["courant"], r["c0_over_U"], r["re_over_l0"]): r for r in rd["runs"]}
        print("\npoint (C, c0/U, re/l0): rung default -> changed  [stable, front error, wall-pressure noise]")
        for r in rows:
            o = ref.get((r["courant"], r["c0_over_U"], r["re_over_l0"]))
            if o is None:
                continue
            print(f"{r['courant']:.1f} {r['c0_over_U']:4.0f} {r['re_over_l0']:.1f}: "
                  f"{o['stable']} {_f(o['front_error_mm'], '.4f')} {_f(o['wall_p_hf_rms_rel'], '.3g')} -> "
                  f"{r['stable']} {_f(r['front_error_mm'], '.4f')} {_f(r['wall_p_hf_rms_rel'], '.3g')}")
        n_ref = sum(int(ref[k]["stable"]) for k in ref)
        print(f"stable: {n_ref} of {len(ref)} (rung) -> {sum(int(r['stable']) for r in rows)} of {len(rows)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
