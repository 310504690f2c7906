"""Where the dam break's energy rise comes from: the fluid's compression energy measured
beside its kinetic and potential energy (not a rung: evidence for the rung's energy target).

The rung's energy target reads E = E_k + E_p (kinetic plus potential energy of the fluid)
and counts the largest rise of E above its lowest value so far (``energy_rise``). In a weakly
compressible fluid part of the energy is stored in the compression itself: a particle at
pressure p holds the Tait equation's internal energy

    e = m int_{rho0}^{rho} p / rho'^2 drho'
      = l0^2 B [ (r^(gamma-1) - 1) / (gamma - 1) + 1 / r - 1 ],   r = rho / rho0 = n / n0,

with B = rho0 c0^2 / gamma and r read back from the particle's pressure,
r = (1 + p / B)^(1 / gamma), so a free-surface particle (p = 0) or a clipped one holds none
(``Simulation.energies()["compression"]``, ``wcmps.reference.tait_internal_energy``).
If the rise of E at the wall impact is energy the compressed fluid gives back, then
E + E_c, the weakly compressible fluid's mechanical energy, does not rise. The variants
(``--variant``) change one thing each: the pressure-gradient form, the wall pressure, the
pressure clip, the Courant number, the wall contact.

This script reruns the rung's own ``setup`` with the rung's observation schedule (every
0.05 in T, so the run is the rung's: its E series is checked against the stored one) to
T = 6 and records E_k, E_p and E_c. Run from the repository root, against the installed
package::

    python scripts/dam_break_energy_budget.py --resolution 20 40 80 --threads 2

Results merge into ``reports/studies/dam_break_energy_budget.json`` (one record per
resolution); deterministic for a fixed thread count; the JSON records the CPU.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, PressureGradient, Simulation, WallPressure
from wcmps.benchmarks.dam_break import case as db
from wcmps.errors import SimulationDiverged
from wcmps.validation import cpu_model, json_safe, merge_study_record

T_END = 6.0
OUT = Path("reports/studies/dam_break_energy_budget.json")


def rise(e: np.ndarray) -> tuple[float, int, int]:
    """(the rung's ``energy_rise`` of the series, the index of the lowest value it rises from,
    the index of the peak it rises to)."""
    k = int(np.argmax(e - np.minimum.accumulate(e)))
    return db.energy_rise(e), int(np.argmin(e[: k + 1])), k


def run(resolution: int, threads: int, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    sim: Simulation = db.setup(resolution=resolution, threads=threads, **(overrides or {}))
    c0 = sim.params.sound_speed
    rows: list[tuple[float, float, float, float]] = []

    def observe(s: Simulation) -> None:
        e = s.energies()
        rows.append((s.time, e["kinetic"], e["potential"], e["compression"]))

    sim.add_callback(Every(dt=db.OBS_DT_T / db.T_SCALE), observe)
    w0 = time.perf_counter()
    stable, reason = 1, ""
    try:
        sim.run(T_END / db.T_SCALE, progress=False)
    except SimulationDiverged as exc:  # a what-if that blows up is a result too: its series up to there
        stable, reason = 0, str(exc.reason)
    wall = time.perf_counter() - w0
    a = np.array(rows)
    T = a[:, 0] * db.T_SCALE
    mech = a[:, 1] + a[:, 2]
    e0 = mech[0]
    out: dict[str, Any] = {"resolution": resolution, "variant": _variant_name(overrides or {}),
                           "stable": stable, "diverged_reason": reason, "simulated_T": sim.time * db.T_SCALE,
                           "steps": sim.step, "wall_s": wall, "threads": threads, "c0": c0, "samples": len(T)}
    for name, series in (("mechanical", mech / e0), ("with_compression", (mech + a[:, 3]) / e0)):
        r, j, k = rise(series)
        out[f"rise_{name}"] = r
        out[f"rise_{name}_from_T"] = float(T[j])
        out[f"rise_{name}_to_T"] = float(T[k])
        out[f"end_{name}"] = float(series[-1])
    ec = a[:, 3] / e0
    out["compression_max"] = float(np.max(ec))
    out["compression_max_T"] = float(T[int(np.argmax(ec))])
    out["_series"] = {"T": T.tolist(), "E": (mech / e0).tolist(), "Ec": ec.tolist()}
    return out


#: what-if variants (``--variant``): solver overrides, each one change from the rung
VARIANTS: dict[str, dict[str, Any]] = {
    "rung": {},
    "no_wall_contact": {"wall_contact": 0.0},
    "standard_gradient": {"pressure_gradient": PressureGradient.STANDARD},
    "symmetric_gradient": {"pressure_gradient": PressureGradient.SYMMETRIC},
    "eos_wall_pressure": {"wall_pressure": WallPressure.EOS},
    "no_pressure_clip": {"clip_negative_pressure": False},
    "half_courant": {"courant": 0.1},
}


def _variant_name(overrides: dict[str, Any]) -> str:
    for k, v in VARIANTS.items():
        if v == overrides:
            return k
    raise ValueError(f"not a variant: {overrides!r}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=int, nargs="+", required=True, help="a / l0 of each run")
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--variant", nargs="+", default=["rung"], choices=sorted(VARIANTS),
                    help="solver what-ifs, each one change from the rung (default: the rung)")
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args(argv)
    if any(r < 4 for r in a.resolution):
        ap.error("resolutions must be >= 4 (a / l0)")
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    for res, var in ((r, v) for r in a.resolution for v in a.variant):
        rec = run(res, a.threads, VARIANTS[var])
        series = rec.pop("_series")
        # the series themselves, decimated to every second sample, for a reader who wants the curve
        rec["series_every_0.1_T"] = {k: v[::2] for k, v in series.items()}
        rec["cpu"] = cpu_model()
        merge_study_record(a.out, rec, lambda x: (x["resolution"], x["variant"]),
                           description=__doc__.split("\n\n")[0].replace("\n", " "),
                           command="python scripts/dam_break_energy_budget.py --resolution A [A ...] [--variant V ...] --threads 2",
                           order=lambda x: (list(VARIANTS).index(x["variant"]), x["resolution"]))
        print(json.dumps(json_safe({k: v for k, v in rec.items() if not k.startswith("series")})), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
