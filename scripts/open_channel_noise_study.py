"""Pressure-noise study of the open-channel rung (not a rung: its output is evidence for the
rung's explanation of its pressure-noise miss).

The rung's supercritical cases read a pressure noise of 0.6-1.0 of the mean pressure at
every probe, inlet, outlet and mid-channel alike, at the row-passing frequency U / l0. The
explanation this script tests: the water slides over the fixed lattice of wall particles,
so the wall particles' share of each near-bed particle's number density changes with the
phase of the fluid rows against the wall rows. The Tait equation turns a change dn into
dp ~ rho c0^2 dn / n0, so the forcing grows with c0^2 and with how much the wall-lattice sum
varies with phase at the kernel's radius, and does not shrink with resolution (the lattice
is the same in units of l0, and c0 is set by the flow). The script runs the rung's own
``run_one`` (flat bed, U = 2 m/s, h = 0.1 m, 1.5 s, same probes) with one parameter changed
at a time: the sound speed factor (c0 / u_scale; u_scale = 4 m/s here), re / l0, the
resolution h / l0, and the walls' pressure from their own number density (``eos_wall``).
It writes the noise at the three probes next to the forcing the wall lattice predicts for
the first two fluid rows above the bed,
``std over phase of sum_wall W / n0`` times ``rho c0^2 / (rho g h)``.

Run from the repository root, against the installed package::

    python scripts/open_channel_noise_study.py --threads 2              # every variant
    python scripts/open_channel_noise_study.py --only c0x10 re4.0 --threads 2

Results merge into ``reports/studies/open_channel_noise.json`` (one record per variant);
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
from wcmps import reference as R
from wcmps.benchmarks.open_channel import case as oc
from wcmps.validation import cpu_model, merge_study_record

CASE = "supercritical flat"
WALL_LAYERS = 4
"""Wall rows below the bed in the lattice sum (the scene's wall + ghost layers reach beyond re)."""

VARIANTS: dict[str, dict[str, Any]] = {
    "rung": {"resolution": 10, "overrides": {}},
    "c0x10": {"resolution": 10, "overrides": {"sound_speed_factor": 10.0}},
    "c0x7.5": {"resolution": 10, "overrides": {"sound_speed_factor": 7.5}},
    "re2.1": {"resolution": 10, "overrides": {"re_ratio": 2.1}},
    "re4.0": {"resolution": 10, "overrides": {"re_ratio": 4.0}},
    "h/l0=20": {"resolution": 20, "overrides": {}},
    "Cs0.15": {"resolution": 10, "overrides": {"smagorinsky_cs": 0.15}},
    "eos_wall": {"resolution": 10, "overrides": {"wall_pressure": WallPressure.EOS}},
}
"""One change at a time from the rung's default-level case (``rung``)."""

KEYS = ("p_noise_inlet", "p_noise_outlet", "p_noise_mid", "p_mean_inlet", "p_mean_outlet", "p_mean_mid",
        "p_noise_rel_inlet", "p_noise_rel_outlet", "p_noise_rel_mid", "p_slow_rel_inlet", "p_slow_rel_outlet",
        "p_slow_rel_mid", "q_mid_error", "q_out_error", "depth_mid", "particles", "steps", "wall_s", "threads",
        "stable", "message", "resolution", "spacing")


def wall_lattice_variation(re_ratio: float, rows: int = 2, phases: int = 200) -> list[float]:
    """For fluid rows 1..``rows`` spacings above the top row of a flat wall lattice (spacing
    l0 = 1, ``WALL_LAYERS`` rows deep): the standard deviation over the horizontal phase of
    the wall particles' kernel sum, over the lattice constant n0."""
    n0, _ = R.lattice_constants(re_ratio, 1.0)
    reach = int(math.ceil(re_ratio)) + 1
    k = np.arange(-reach, reach + 1, dtype=float)
    m = np.arange(WALL_LAYERS, dtype=float)
    K, M = np.meshgrid(k, m)
    out = []
    for row in range(1, rows + 1):
        sums = np.array([R.kernel(np.hypot(s - K, row + M), re_ratio).sum()
                         for s in np.linspace(0.0, 1.0, phases, endpoint=False)])
        out.append(float(np.std(sums) / n0))
    return out


def run_variant(name: str, threads: int) -> dict[str, Any]:
    v = VARIANTS[name]
    c = oc.CASES[CASE]
    sim = oc.setup(velocity=c["U"], slope=c["slope"], resolution=v["resolution"], threads=threads, **v["overrides"])
    prm = sim.params
    c0 = prm.sound_speed
    stiffness = oc.RHO * c0 * c0 / (oc.RHO * oc.G * oc.DEPTH)  # rho c0^2 / (rho g h)
    var = wall_lattice_variation(prm.re_ratio)
    r = oc.run_one(CASE, v["resolution"], 1.0, threads=threads, progress=False, **v["overrides"])
    rec = {k: r.get(k) for k in KEYS}
    rec.update(variant=name, overrides=v["overrides"], c0=c0, re_ratio=prm.re_ratio, stiffness=stiffness,
               wall_sum_std_rows=var, forcing_rows=[x * stiffness for x in var], cpu=cpu_model(), case=CASE)
    return rec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--only", nargs="+", choices=sorted(VARIANTS), help="variants to run (default: all)")
    ap.add_argument("--threads", type=int, default=1, help="OpenMP threads (default 1)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/open_channel_noise.json"))
    a = ap.parse_args(argv)
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    for name in a.only or list(VARIANTS):
        rec = run_variant(name, a.threads)
        order = list(VARIANTS)
        merge_study_record(a.out, rec, lambda x: x["variant"],
                           description=__doc__.split("\n\n")[0].replace("\n", " "),
                           command="python scripts/open_channel_noise_study.py [--only VARIANT ...] --threads 2",
                           order=lambda x: order.index(x["variant"]) if x["variant"] in order else len(order))
        print(json.dumps({k: rec[k] for k in ("variant", "c0", "re_ratio", "resolution", "p_noise_mid",
                                              "p_noise_inlet", "p_noise_outlet", "forcing_rows", "wall_s")}),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
