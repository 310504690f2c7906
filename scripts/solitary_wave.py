"""Speed and height of a solitary wave along a flat channel against Boussinesq theory (not a
rung: evidence for how much the scheme damps a travelling free-surface wave).

Water h = 0.2 m deep lies at rest in a closed channel 40 h long, except for a solitary wave
of first-order Boussinesq theory centred 8 h from the left wall: surface
``eta = a sech^2(K (x - x0))``, ``K = sqrt(3 a / (4 h^3))``, a / h = 0.2, speed
``c = sqrt(g (h + a))`` (1.534 m/s), velocity ``u = c eta / (h + eta)`` at every depth and
``v = -y du/dx`` (continuity). The fluid is one polygon whose top follows eta, and the
velocities are written into the built ParticleSet (a fluid region takes one velocity). The
pressure starts at the lattice's zero, as every run does. Theory keeps the wave's height and
speed; laminar bed friction would take well under 1 % of the height over this travel.

Measured every 0.01 s: the water level at every lattice column
(:func:`wcmps.probes.water_level`), smoothed over three columns; its maximum less the still
level (the median level of the columns ahead of the wave, more than ``3 / K`` beyond the
crest, where theory's eta is below 1 % of a; once no column is that far ahead, the last
such level) is the crest height A(t), and the centre of the wave's part above A / 2 the
crest position. From t = 0.2 s until
the crest is ``6 / K`` (15.5 h) from the far wall, before the wave's foot reaches it: the
crest speed (a straight line through its
position) against c, and the height lost per 10 h of travel (a straight line through A
against the distance travelled).

Variants: the ladder's defaults (``default_params`` with velocity scale sqrt(g h)) at
h / l0 = 10 and 20, and at 20 with a wider kernel (re / l0 = 4.0) and without the bulk
viscosity.

Run from the repository root, against the installed package::

    python scripts/solitary_wave.py --threads 2

(about 8.5 min on 2 threads; ``--only NAME ...`` reruns some variants). Writes
``reports/studies/solitary_wave.json`` (``--out``), one record per variant, replacing a
stored record of the same name and keeping the others; deterministic for a fixed thread
count; each record names its CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, Kind, Polygon, Scene, Simulation
from wcmps.defaults import default_params
from wcmps.probes import water_level
from wcmps.validation import cpu_model, json_safe, merge_study_record, run_study

G = 9.81
DEPTH = 0.2  #: still depth h [m]
AMPLITUDE = 0.2 * DEPTH  #: wave height a [m]
LENGTH = 40 * DEPTH  #: channel length [m]
X0 = 8 * DEPTH  #: initial crest position [m]
K = math.sqrt(3 * AMPLITUDE / (4 * DEPTH ** 3))
SPEED = math.sqrt(G * (DEPTH + AMPLITUDE))  #: Boussinesq's c [m/s]
SAMPLE_DT = 0.01  #: [s]
FIT_FROM = 0.2  #: [s]
#: the fits end when the crest is this far from the far wall [m]: twice the distance (3 / K)
#: at which theory's eta falls to 1 % of a, so the wave's own foot has not reached the wall
#: and the still level is read ahead of it until the end
STOP_BEFORE_WALL = 6 / K

#: name -> (h / l0, SolverParams overrides of the ladder's defaults)
VARIANTS: dict[str, tuple[int, dict[str, Any]]] = {
    "default h/l0=10": (10, {}),
    "default h/l0=20": (20, {}),
    "re_ratio=4.0": (20, {"re_ratio": 4.0}),
    "bulk_viscosity=0": (20, {"bulk_viscosity": 0.0}),
    "wall_refinement=2": (10, {"wall_refinement": 2}),
}


def eta(x: np.ndarray) -> np.ndarray:
    """The theory's surface elevation at x [m]."""
    return AMPLITUDE / np.cosh(K * (x - X0)) ** 2


def setup(resolution: int, threads: int, **overrides: Any) -> Simulation:
    """The channel at h / l0 = ``resolution`` with the wave in it, moving."""
    l0 = DEPTH / resolution
    params = default_params(l0, velocity_scale=math.sqrt(G * DEPTH), threads=threads, **overrides)
    scene = Scene(spacing=l0)
    scene.add_box(0.0, 0.0, LENGTH, DEPTH + 0.2)
    xs = np.linspace(LENGTH, 0.0, 4001)  # the surface from the right wall back to the left
    scene.add_fluid(Polygon(np.vstack([[[0.0, 0.0], [LENGTH, 0.0]], np.column_stack([xs, DEPTH + eta(xs)])])))
    ps = scene.build(params.re_ratio, wall_refinement=params.wall_refinement)
    f = ps.kind == Kind.FLUID
    e = eta(ps.x[f])
    detadx = -2 * K * e * np.tanh(K * (ps.x[f] - X0))
    ps.u[f] = SPEED * e / (DEPTH + e)
    ps.v[f] = -ps.y[f] * SPEED * DEPTH * detadx / (DEPTH + e) ** 2
    return Simulation(ps, params)


def crest(columns: np.ndarray, level: np.ndarray, still: float) -> tuple[float, float, float]:
    """Crest height [m], crest position [m] and still level [m] of one sample of the level at
    ``columns``: the still level is the median level ahead of the wave, more than ``3 / K``
    beyond the crest (where theory's eta is below 1 % of a), or ``still`` where no column
    is that far ahead."""
    ok = np.isfinite(level)
    x, lv = columns[ok], level[ok]
    smooth = np.convolve(lv, np.ones(3) / 3, mode="same")
    i = int(np.argmax(smooth[1:-1])) + 1
    ahead = lv[x > x[i] + 3 / K]
    if ahead.size >= 5:
        still = float(np.median(ahead))
    height = float(smooth[i] - still)
    # the centre of the part above half the height: the lattice's flat-topped crest has no
    # single highest column
    top = np.abs(x - x[i]) < 3 / K
    e = np.where(top, smooth - still, 0.0)
    e = np.where(e > height / 2, e, 0.0)
    return height, float(np.sum(x * e) / np.sum(e)), still


def analyse(t: np.ndarray, height: np.ndarray, position: np.ndarray) -> dict[str, Any]:
    """Crest speed and height loss per 10 h from the crest series."""
    m = (t >= FIT_FROM) & (position <= LENGTH - STOP_BEFORE_WALL)
    if np.count_nonzero(m) < 10:
        return {"speed_m_per_s": math.nan, "speed_error": math.nan, "loss_per_10h": math.nan,
                "travel_h": math.nan, "height_end_over_a": math.nan}
    speed = float(np.polyfit(t[m], position[m], 1)[0])
    travel = position[m] - X0
    slope, intercept = np.polyfit(travel, height[m], 1)
    return {"speed_m_per_s": speed, "speed_error": speed / SPEED - 1.0,
            "loss_per_10h": float(-slope * 10 * DEPTH / intercept),
            "travel_h": float(travel[-1] / DEPTH), "height_end_over_a": float(height[m][-1] / AMPLITUDE)}


def wave_run(name: str, threads: int) -> dict[str, Any]:
    """One variant, run until the wave's crest would be ``6 / K`` from the far wall."""
    resolution, overrides = VARIANTS[name]
    sim = setup(resolution, threads, **overrides)
    l0 = sim.params.spacing
    columns = (np.arange(round(LENGTH / l0)) + 0.5) * l0
    rows: list[tuple[float, float, float]] = []
    still = [DEPTH]  # the last still level measured ahead of the wave

    def observe(s: Simulation) -> None:
        height, position, still[0] = crest(columns, water_level(s, columns), still[0])
        rows.append((s.time, height, position))

    sim.add_callback(Every(dt=SAMPLE_DT), observe)
    t_end = round((LENGTH - X0 - STOP_BEFORE_WALL) / SPEED, 2)
    e0 = sim.energies()["kinetic"]
    status, wall = run_study(sim, t_end)
    t, height, position = (np.array(c) for c in zip(*rows))
    return {"name": name, "resolution": resolution, "overrides": overrides, "status": status,
            "t_end": t_end, "reached": sim.time, "steps": sim.step, "wall_s": wall, "threads": sim.threads,
            "fluid_particles": sim.n_fluid, "c0": sim.params.sound_speed,
            "height_start_over_a": float(height[0] / AMPLITUDE), **analyse(t, height, position),
            "kinetic_energy_end_over_start": sim.energies()["kinetic"] / e0,
            "crest_height_m": [round(float(v), 5) for v in height[::10]],
            "crest_position_m": [round(float(v), 4) for v in position[::10]],
            "still_level_end_m": still[0], "cpu": cpu_model()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--only", nargs="+", choices=sorted(VARIANTS), metavar="NAME",
                    help=f"run only these variants (of: {', '.join(VARIANTS)})")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/solitary_wave.json"))
    a = ap.parse_args(argv)
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    names = list(VARIANTS)
    for name in a.only or names:
        rec = wave_run(name, a.threads)
        merge_study_record(a.out, rec, lambda r: r["name"],
                           description=__doc__.split("\n\n")[0].replace("\n", " "),
                           command="python scripts/solitary_wave.py --threads 2",
                           order=lambda r: names.index(r["name"]) if r["name"] in names else len(names),
                           cpu_summary=True,
                           fields={"speed_theory_m_per_s": SPEED, "depth_m": DEPTH, "amplitude_m": AMPLITUDE,
                                   "length_m": LENGTH, "crest_start_m": X0, "series_every_s": 10 * SAMPLE_DT})
        print(json.dumps(json_safe({k: v for k, v in rec.items() if not k.startswith("crest_")})), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
