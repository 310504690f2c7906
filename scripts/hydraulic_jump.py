"""A free hydraulic jump on a flat bed against the Belanger equation (not a rung: evidence
for the open boundaries and the sequent depth a stilling basin is designed with).

A supercritical inflow of depth y1 = 0.04 m at Fr1 = 3 (``Inlet.from_discharge`` at
x = 0) meets a tailwater held by an imposed-level outlet at x = 2 m
(``Outlet(level=y2)``) at Belanger's sequent depth ``y2 = y1 (sqrt(1 + 8 Fr1^2) - 1) / 2``
(0.1509 m). The water starts with a jump already drawn: the inflow depth to x = 0.6 m, a
straight rise to y2 over 4 y2, then the tailwater, each slab at the velocity q / depth.

Measured from t = 1 s to the end (``--t-end``, 3.8 s by default), from the water level at
every lattice column every 0.02 s and particle-crossing discharges
(:class:`wcmps.section_flux.SectionFlux`): the depth upstream of the jump (x = 0.25 m) and
downstream (x = 1.7 m, about 7 y2 past the toe, and 1.9 m, just before the outlet), the
discharge there against the inlet's, the toe (the first column at which the level exceeds
y1 + (y2 - y1) / 4 for three columns in a row: its mean, spread and drift) and the head
loss ``E1 - E2`` against Belanger's ``(y2 - y1)^3 / (4 y1 y2)``.

Run from the repository root, against the installed package::

    python scripts/hydraulic_jump.py --threads 2

(about 3 min on 2 threads at y1 / l0 = 6; ``--resolution`` for another). Writes
``reports/studies/hydraulic_jump.json`` (``--out``), one record per resolution, replacing a
stored record of the same resolution and keeping the others; deterministic for a fixed
thread count; each record names its CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, Polygon, Rectangle, Scene, Simulation
from wcmps.defaults import default_params
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.probes import water_level
from wcmps.section_flux import SectionFlux
from wcmps.validation import cpu_model, json_safe, merge_study_record, run_study

G = 9.81
Y1 = 0.04  #: inflow depth [m]
FROUDE = 3.0  #: inflow Froude number
V1 = FROUDE * math.sqrt(G * Y1)
Q = V1 * Y1  #: discharge per metre [m2/s]
Y2 = Y1 * (math.sqrt(1 + 8 * FROUDE ** 2) - 1) / 2  #: Belanger's sequent depth [m]
LOSS = (Y2 - Y1) ** 3 / (4 * Y1 * Y2)  #: Belanger's head loss [m]
LENGTH = 2.0  #: the outlet's section [m]
TOE_START = 0.6  #: the drawn jump's toe [m]
STATIONS = {"upstream": 0.25, "downstream": 1.7, "outlet": 1.9}  #: [m]
WINDOW_START = 1.0  #: [s]


def setup(resolution: float, threads: int) -> tuple[Simulation, Inlet]:
    """The channel at y1 / l0 = ``resolution`` with the jump drawn in it, and its inlet."""
    l0 = Y1 / resolution
    params = default_params(l0, velocity_scale=1.1 * V1, threads=threads)
    re = params.re
    scene = Scene(spacing=l0)
    scene.add_wall(np.array([[-0.3, 0.0], [LENGTH + 2 * re + 2 * l0, 0.0], [LENGTH + 2 * re + 2 * l0, -0.3]]))
    toe = round(TOE_START / l0) * l0
    scene.add_fluid(Rectangle(0.0, 0.0, toe, Y1, velocity=(V1, 0.0)))
    rise_end = toe + round(4 * Y2 / l0) * l0
    edges = np.arange(toe, rise_end + 0.5 * l0, 2 * l0)

    def depth(x: float) -> float:
        return Y1 + (Y2 - Y1) * (x - toe) / (rise_end - toe)

    for xa, xb in zip(edges[:-1], edges[1:]):
        scene.add_fluid(Polygon(np.array([[xa, 0.0], [xb, 0.0], [xb, depth(xb)], [xa, depth(xa)]]),
                                velocity=(Q / depth(0.5 * (xa + xb)), 0.0)))
    scene.add_fluid(Rectangle(float(edges[-1]), 0.0, LENGTH - l0, Y2, velocity=(Q / Y2, 0.0)))
    inlet = Inlet.from_discharge(x=0.0, bed=0.0, depth=Y1, discharge=Q)
    outlet = Outlet(x=LENGTH, level=Y2, buffer_length=re + l0, y_min=-0.2)
    return open_simulation(scene, params, inlets=[inlet], outlets=[outlet]), inlet


def toe_position(columns: np.ndarray, level: np.ndarray) -> float:
    """The first column at which ``level`` exceeds y1 + (y2 - y1) / 4 for three columns in a
    row (a lone splash is not a toe); NaN where there is none."""
    above = np.nan_to_num(level, nan=0.0) > Y1 + 0.25 * (Y2 - Y1)
    run = above[:-2] & above[1:-1] & above[2:]
    return float(columns[int(np.argmax(run))]) if run.any() else math.nan


def energy(depth: float) -> float:
    """Specific energy [m] of the discharge Q at ``depth``."""
    return depth + Q ** 2 / (2 * G * depth ** 2)


def jump_run(resolution: float, t_end: float, threads: int) -> dict[str, Any]:
    """One run to ``t_end``; its time means over ``WINDOW_START``-``t_end``."""
    sim, inlet = setup(resolution, threads)
    l0 = sim.params.spacing
    columns = np.arange(0.02, LENGTH - 0.05, l0)
    fluxes = {name: SectionFlux(x=x) for name, x in STATIONS.items()}
    for f in fluxes.values():
        sim.add_callback(Every(dt=0.01), f)
    samples: list[tuple[float, np.ndarray]] = []
    sim.add_callback(Every(dt=0.02), lambda s: samples.append((s.time, water_level(s, columns))))
    fluid_start = sim.n_fluid
    status, wall = run_study(sim, t_end)
    t = np.array([s[0] for s in samples])
    levels = np.array([s[1] for s in samples])
    w = t >= WINDOW_START
    mean = np.nanmean(levels[w], axis=0) if w.any() else np.full(columns.size, math.nan)
    depth = {name: float(mean[int(np.argmin(np.abs(columns - x)))]) for name, x in STATIONS.items()}
    toes = np.array([toe_position(columns, lv) for lv in levels[w]])
    ok = np.isfinite(toes)
    q_in = inlet.discharge(l0)
    record: dict[str, Any] = {
        "resolution": resolution, "spacing": l0, "status": status, "t_end": t_end, "reached": sim.time,
        "window_s": [WINDOW_START, t_end], "steps": sim.step, "wall_s": wall, "threads": sim.threads,
        "fluid_particles_start": fluid_start, "fluid_particles_end": sim.n_fluid, "q_inlet": q_in}
    for name in STATIONS:
        record[f"depth_{name}_m"] = depth[name]
        q = fluxes[name].discharge(t_start=WINDOW_START) if sim.time > WINDOW_START else math.nan
        record[f"q_{name}_error"] = q / q_in - 1.0
    y1, y2 = depth["upstream"], depth["downstream"]
    record.update(
        sequent_depth_error=y2 / Y2 - 1.0, outlet_depth_over_imposed=depth["outlet"] / Y2,
        toe_mean_m=float(np.mean(toes[ok])) if ok.any() else math.nan,
        toe_std_m=float(np.std(toes[ok])) if ok.any() else math.nan,
        toe_drift_m_per_s=float(np.polyfit(t[w][ok], toes[ok], 1)[0]) if np.count_nonzero(ok) > 2 else math.nan,
        head_loss_m=energy(y1) - energy(y2), head_loss_error=(energy(y1) - energy(y2)) / LOSS - 1.0,
        head_loss_belanger_measured_depths_m=(y2 - y1) ** 3 / (4 * y1 * y2),
        profile_x_m=[round(float(x), 4) for x in columns[::5]],
        profile_mean_level_m=[round(float(v), 5) for v in mean[::5]], cpu=cpu_model())
    return record


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--resolution", type=float, default=6.0, help="y1 / l0 (default 6)")
    ap.add_argument("--t-end", type=float, default=3.8, help="run length [s] (default 3.8)")
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/hydraulic_jump.json"))
    a = ap.parse_args(argv)
    if not (math.isfinite(a.resolution) and 2 <= a.resolution <= 40):
        ap.error("--resolution must be in [2, 40] (y1 / l0)")
    if not (math.isfinite(a.t_end) and WINDOW_START + 0.2 <= a.t_end <= 120):
        ap.error(f"--t-end must be in [{WINDOW_START + 0.2:g}, 120] s (the means start at {WINDOW_START:g} s)")
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    rec = jump_run(a.resolution, a.t_end, a.threads)
    merge_study_record(a.out, rec, lambda r: r["resolution"],
                       description=__doc__.split("\n\n")[0].replace("\n", " "),
                       command="python scripts/hydraulic_jump.py --threads 2",
                       order=lambda r: r["resolution"], cpu_summary=True,
                       fields={"y1_m": Y1, "froude_1": FROUDE, "q_m2_per_s": Q, "y2_belanger_m": Y2,
                               "head_loss_belanger_m": LOSS, "stations_m": STATIONS})
    print(json.dumps(json_safe({k: v for k, v in rec.items() if not k.startswith("profile_")})), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
