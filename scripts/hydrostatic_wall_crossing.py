"""Where and how far the hydrostatic rung's long run puts a fluid particle past the tank's
wall surface (not a rung: evidence for the rung's ``wall_crossings`` miss).

The rung counts a fluid particle as crossed when its centre is ever found outside the tank
(x < 0, x > width or y < 0: the wall surface, half a spacing in front of the wall
particles' centres). This script reruns the rung's long run (``setup`` of the rung, the
same observation schedule, so the state is bitwise the rung's) and records every such
sample: the particle, the time, how far past the surface its centre was, its distance to
the nearest wall particle, its free-surface flag, pressure and number density; and the
final kinetic / potential energy, to tie the run to the rung's.

Run from the repository root, against the installed package::

    python scripts/hydrostatic_wall_crossing.py --threads 2

(about 2 min on 2 threads; the rung's long run is H/l0 = 40 for 50 sqrt(H/g)). Writes
``reports/studies/hydrostatic_wall_crossing.json`` (``--out``); deterministic for a fixed
thread count; the JSON records the CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from wcmps import Every, Simulation
from wcmps.benchmarks.hydrostatic import case as hc
from wcmps.scene import Kind
from wcmps.validation import cpu_model, json_safe, write_study

DEPTH = 0.6
WIDTH = 1.0


def crossing_run(resolution: int, duration: float, threads: int) -> dict[str, Any]:
    """The rung's tank at H/l0 = ``resolution`` run for ``duration`` sqrt(H/g), sampled as
    the rung samples it; returns the samples outside the tank and the final energies."""
    sim = hc.setup(depth=DEPTH, width=WIDTH, resolution=resolution, threads=threads)
    l0 = sim.params.spacing
    width = round(WIDTH / l0) * l0  # as snapped by setup()
    tau = math.sqrt(DEPTH / hc.G)
    st0 = sim.state()
    solid = st0.kind == Kind.WALL
    walls = cKDTree(np.column_stack([st0.x[solid], st0.y[solid]]))
    samples: list[dict[str, Any]] = []

    def observe(s: Simulation) -> None:
        k = s.view("kind") == Kind.FLUID
        x, y = s.view("x")[k], s.view("y")[k]
        past = np.maximum.reduce([-x, x - width, -y])  # > 0: the centre is past a wall surface
        for j in np.nonzero(past > 0)[0]:
            d, _ = walls.query([x[j], y[j]])
            samples.append({"t_sqrt_H_g": s.time / tau, "id": int(s.view("id")[k][j]),
                            "x_l0": float(x[j] / l0), "y_l0": float(y[j] / l0),
                            "past_surface_l0": float(past[j] / l0), "to_wall_particle_l0": float(d / l0),
                            "surface": int(s.view("surface")[k][j]), "p_Pa": float(s.view("p")[k][j]),
                            "n_over_n0": float(s.view("n")[k][j] / s.n0)})

    sim.add_callback(Every(dt=tau / 20), observe)  # the rung's schedule: the same steps
    sim.run(duration * tau, progress=False)
    e = sim.energies()
    return {"resolution": resolution, "duration_sqrt_H_g": duration, "threads": sim.threads, "steps": sim.step,
            "samples": samples, "particles_crossed": len({s["id"] for s in samples}),
            "max_past_surface_l0": max((s["past_surface_l0"] for s in samples), default=0.0),
            "kinetic_energy_ratio": e["kinetic"] / e["potential"], "cpu": cpu_model()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=int, default=40, help="H / l0 (default 40, the rung's long run)")
    ap.add_argument("--duration", type=float, default=50.0, help="run length in sqrt(H/g) (default 50)")
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2, as the stored rung)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/hydrostatic_wall_crossing.json"))
    a = ap.parse_args(argv)
    if a.resolution < 4:
        ap.error("--resolution must be >= 4")
    if not (math.isfinite(a.duration) and 0 < a.duration <= 500):
        ap.error("--duration must be in (0, 500] sqrt(H/g)")
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    rec = crossing_run(a.resolution, a.duration, a.threads)
    write_study(a.out, {"description": __doc__.split("\n\n")[0].replace("\n", " "),
                        "command": "python scripts/hydrostatic_wall_crossing.py --threads 2", **rec})
    print(json.dumps(json_safe({k: v for k, v in rec.items() if k != "samples"})), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
