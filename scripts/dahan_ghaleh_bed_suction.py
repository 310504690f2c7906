"""Bed-pressure study of the Dahan Ghaleh rung with walls that can carry suction (not a rung:
its output is evidence for the rung's "no negative bed pressure" check).

The rung runs with the solver's defaults: the fluid's negative pressure is clipped to 0 and
the wall particles take the fluid's pressure extrapolated with gravity, floored at 0. Its
``min_bed_pressure`` therefore cannot be negative, and "no negative bed pressure on weir,
chute or bucket" cannot fail there. This script reruns the rung's own ``run_one`` (same
scene, 600 m3/s, 60 s) with the wall model the ogee rung uses for crest suction: the
``DYNAMIC`` wall pressure (the fluid's own acceleration carried to the wall, which sees the
u^2/R of a curved bed) with a floor at the vacuum limit, ``-(p_atm - p_v)`` at the site, so
the bed pressure may go as low as the physics allows. It records the lowest time-averaged bed
pressure overall and per reach (weir crest to toe, transfer channel and transition, chute,
bucket to lip), with its chainage, and the cavitation index, next to the six rows.

Run from the repository root, against the installed package::

    python scripts/dahan_ghaleh_bed_suction.py --spacing 0.4 --threads 1

Results merge into ``reports/studies/dahan_ghaleh_bed_suction.json`` (one record per spacing);
they are deterministic for a fixed thread count, and the JSON records the threads and the CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import WallPressure
from wcmps.benchmarks.dahan_ghaleh import case as dg
from wcmps.benchmarks.dahan_ghaleh import geometry as geo
from wcmps.benchmarks.dahan_ghaleh import hydraulics1d as h1d
from wcmps.validation import cpu_model, merge_study_record

DISCHARGE = 600.0
T_END = 60.0
FLOOR = -(h1d.P_ATM_SITE - h1d.P_VAPOUR)  # the vacuum limit at the site [Pa]
REACHES = (("weir", "crest_start", "weir_toe"), ("channel", "weir_toe", "chute_start"),
           ("chute", "chute_start", "bucket_start"), ("bucket", "bucket_start", "lip"))
KEYS = ("label", "spacing", "wall_pressure", "wall_pressure_floor", "particles", "steps", "wall_s", "threads",
        "stable", "message", "min_bed_pressure", "min_cavitation_index", "min_cavitation_chainage",
        *(f"{k}_error" for k in dg._ROWS), *dg._ROWS)


def _reach_minima(ch: np.ndarray, pb: np.ndarray, wet: np.ndarray) -> dict[str, Any]:
    """Per reach: the lowest time-averaged pressure over the wetted wall particles (those
    with a cavitation index, i.e. flow above 1 m/s over them, as the rung defines it) and
    over all of them (a never-wetted particle averages exactly 0), with chainage and the
    share below 0."""
    g = geo.DEFAULT
    st = geo.stations(g)
    c = {k: float(geo.chainage(g, np.array([v]))[0]) for k, v in st.items()}
    out: dict[str, Any] = {}
    for name, a, b in REACHES:
        row: dict[str, Any] = {"from": c[a], "to": c[b]}
        for tag, mask in (("", np.ones(ch.size, bool)), ("wet_", wet)):
            m = (ch >= c[a]) & (ch <= c[b]) & np.isfinite(pb) & mask
            if not np.any(m):
                row.update({f"{tag}min_pressure": None, f"{tag}chainage": None, f"{tag}negative_share": None})
                continue
            i = int(np.argmin(np.where(m, pb, np.inf)))
            row.update({f"{tag}min_pressure": float(pb[i]), f"{tag}chainage": float(ch[i]),
                        f"{tag}negative_share": float(np.mean(pb[m] < 0.0))})
        out[name] = row
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--spacing", type=float, nargs="+", required=True, help="prototype particle spacings [m]")
    ap.add_argument("--threads", type=int, default=1, help="OpenMP threads (default 1)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/dahan_ghaleh_bed_suction.json"))
    a = ap.parse_args(argv)
    if a.threads < 1:
        ap.error(f"--threads must be >= 1, got {a.threads}")
    if any(not (math.isfinite(s) and s > 0) for s in a.spacing):
        ap.error("spacings must be positive")
    for s in a.spacing:
        r = dg.run_one(DISCHARGE, s, T_END, threads=a.threads, progress=False,
                       wall_pressure=WallPressure.DYNAMIC, wall_pressure_floor=FLOOR)
        ch, pb, sigma = r["_bed"]
        rec: dict[str, Any] = {k: r.get(k) for k in KEYS}
        rec.update(wall_pressure=WallPressure.DYNAMIC.value, wall_pressure_floor=FLOOR,
                   min_bed_chainage=float(ch[int(np.nanargmin(pb))]) if np.any(np.isfinite(pb)) else math.nan,
                   reaches=_reach_minima(ch, pb, np.isfinite(sigma)), cpu=cpu_model(), t_end=T_END,
                   discharge=DISCHARGE)
        merge_study_record(a.out, rec, lambda x: x["spacing"], description=__doc__.split("\n\n")[0].replace("\n", " "),
                           command="python scripts/dahan_ghaleh_bed_suction.py --spacing S --threads 1",
                           order=lambda x: -x["spacing"])
        print(json.dumps({k: rec[k] for k in ("label", "min_bed_pressure", "min_bed_chainage", "min_cavitation_index",
                                              "min_cavitation_chainage", "wall_s")}), flush=True)
        for name, v in rec["reaches"].items():
            def kpa(x: Any) -> str:
                return "-" if x is None else f"{x / 1e3:.2f} kPa"
            print(f"  {name:8s} chainage {v['from']:.1f}-{v['to']:.1f} m: min {kpa(v['min_pressure'])}"
                  f" (wetted: {kpa(v['wet_min_pressure'])} at {v['wet_chainage']} m)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
