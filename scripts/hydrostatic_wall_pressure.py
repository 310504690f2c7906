"""The still tank's long run with the wall pressure and the pressure gradient changed, one at
a time (not a rung: evidence for the hydrostatic rung's kinetic-energy and wall-crossing
misses).

The hydrostatic rung's long run (H/l0 = 40 over 50 sqrt(H/g)) ends with E_k / E_p = 5.3e-4
(target 1e-4) and one wall crossing. The rung's gradient study puts it on Koshizuka's min
pressure gradient (the symmetric form reads 2.3e-5). The dam break's energy budget
(``scripts/dam_break_energy_budget.py``) found a second source of spurious work: the
extrapolated wall pressure, which a settling tank's energy budget shows too
(``tests/test_compression_energy.py``). This script reruns the rung's own ``run_one`` with
the wall pressure from the walls' own number density (``WallPressure.EOS``), the symmetric
gradient, and both, beside the rung itself, and records the rung's measures.

Run from the repository root, against the installed package::

    python scripts/hydrostatic_wall_pressure.py --threads 2

Results merge into ``reports/studies/hydrostatic_wall_pressure.json`` (one record per
variant and resolution); deterministic for a fixed thread count; the JSON records the CPU.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from wcmps import PressureGradient, WallPressure
from wcmps.benchmarks.hydrostatic import case as hc
from wcmps.validation import cpu_model, json_safe, merge_study_record

OUT = Path("reports/studies/hydrostatic_wall_pressure.json")
DURATION = 50.0  # sqrt(H/g): the rung's long run
KEYS = ("stable", "steps", "wall_s", "kinetic_energy_ratio", "wall_crossings", "wall_contacts",
        "pressure_rms_error", "bottom_pressure_error", "max_drift_l0")

#: one change each from the rung (``rung`` is the rung itself)
VARIANTS: dict[str, dict[str, Any]] = {
    "rung": {},
    "eos_wall_pressure": {"wall_pressure": WallPressure.EOS},
    "symmetric_gradient": {"pressure_gradient": PressureGradient.SYMMETRIC},
    "eos_wall_symmetric_gradient": {"wall_pressure": WallPressure.EOS,
                                    "pressure_gradient": PressureGradient.SYMMETRIC},
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=int, nargs="+", default=[40], help="H / l0 of each run (default 40)")
    ap.add_argument("--variant", nargs="+", default=list(VARIANTS), choices=list(VARIANTS),
                    help="solver what-ifs (default: all)")
    ap.add_argument("--duration", type=float, default=DURATION, help="run length in sqrt(H/g) (default 50)")
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args(argv)
    if any(r < 4 for r in a.resolution):
        ap.error("resolutions must be >= 4 (H / l0)")
    if not (a.duration > 0 and a.duration <= 200):
        ap.error("--duration must be in (0, 200]")
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    for res in a.resolution:
        for var in a.variant:
            r = hc.run_one(res, a.duration, threads=a.threads, progress=False, **VARIANTS[var])
            rec: dict[str, Any] = {"variant": var, "resolution": res, "duration_sqrt_H_g": a.duration,
                                   **{k: r.get(k) for k in KEYS}, "threads": a.threads, "cpu": cpu_model()}
            merge_study_record(a.out, rec, lambda x: (x["variant"], x["resolution"], x["duration_sqrt_H_g"]),
                               description=__doc__.split("\n\n")[0].replace("\n", " "),
                               command="python scripts/hydrostatic_wall_pressure.py [--resolution R ...] "
                                       "[--variant V ...] --threads 2",
                               order=lambda x: (list(VARIANTS).index(x["variant"]), x["resolution"]))
            print(json.dumps(json_safe(rec)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
