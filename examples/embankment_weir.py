"""A structure of your own in an open channel: flow over a trapezoidal embankment weir.

A flume with a horizontal bed at y = 0; an embankment weir of height P = 0.15 m from
x = 0 (upstream face 1:1, H:V), a 0.15 m crest, a 1:2 downstream face; a 0.3 m apron
below it that ends at a brink, where the flow falls into an outlet. An inlet 0.6 m
upstream of the weir delivers the discharge per metre Q (0.03 m2/s); the upstream
reach, over the upstream face too, starts still at the inlet's depth (P plus a first
guess of the head), and the flow finds its own level. Measured, time-averaged over the last 40 % of the run:
the head h over the crest 0.3 m upstream of the weir, the discharge through a section
on the crest (particle crossings), and the discharge coefficient C of
q = C (2/3) sqrt((2/3) g) h^1.5 (measured head, no approach-velocity correction), with
the head's drift (second half of the window less the first) to show whether the run was
long enough.

This file is both a script and a *case file* for the command line:

    python examples/embankment_weir.py                 # run, print, plot embankment_weir.png
    python examples/embankment_weir.py --spacing 0.02 --t-end 2   # a quick, coarse look
    wcmps run examples/embankment_weir.py --t-end 2    # VTU/PVD output in runs/embankment_weir/

``setup(**kwargs)`` returns the Simulation (built with ``open_simulation``, the inlet and
outlet attached); ``T_END`` is the default end time of ``wcmps run``; ``measure(sim)``
gives the numbers a sweep stores per task (instantaneous: the head and crest discharge
now); ``run(sim, t_end)`` runs it and returns the time-averaged measurement the script
prints.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, Polygon, Scene, Simulation
from wcmps.defaults import default_params
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.probes import section, water_level
from wcmps.section_flux import SectionFlux

T_END = 5.0  #: default end time [s] (the head settles within about 3 s at the default spacing)
G = 9.81
P = 0.15  #: weir height above the flume bed [m]
CREST = 0.15  #: crest length [m]
UP_SLOPE = 1.0  #: upstream face, horizontal per vertical
DOWN_SLOPE = 2.0  #: downstream face, horizontal per vertical
APRON = 0.3  #: apron from the downstream toe to the brink [m]
UPSTREAM = 0.6  #: from the inlet section to the upstream toe [m]
Q = 0.03  #: discharge per metre [m2/s]
HEAD_GUESS = 1.5 * (Q**2 / G) ** (1 / 3)  #: first guess of the head: 1.5 critical depths [m]
X_HEAD = -0.3  #: head probe [m], twice the crest length upstream of the toe
X_CREST = round(UP_SLOPE * P + 0.5 * CREST, 12)  #: discharge section on the crest [m]


def walls(x_end_wall: float, top: float) -> np.ndarray:
    """The solid surface, fluid on its left: the upstream end wall, the bed, the weir,
    the apron and the brink [m]."""
    # stations rounded to 1e-12 m, so that sums like 0.6 + 0.3 give the literal 0.9 of the
    # user guide's block of this case, which is then bitwise this one
    x_crest0 = round(UP_SLOPE * P, 12)
    x_crest1 = round(x_crest0 + CREST, 12)
    x_toe = round(x_crest1 + DOWN_SLOPE * P, 12)
    x_brink = round(x_toe + APRON, 12)
    return np.array([[x_end_wall, top], [x_end_wall, 0.0], [0.0, 0.0], [x_crest0, P], [x_crest1, P],
                     [x_toe, 0.0], [x_brink, 0.0], [x_brink, -0.15]])


def setup(spacing: float = 0.01, discharge: float = Q, threads: int = 0, **overrides: Any) -> Simulation:
    """The weir at particle spacing ``spacing`` [m] fed with ``discharge`` [m2/s];
    ``overrides`` change SolverParams fields."""
    l0 = float(spacing)
    depth = P + 1.5 * (discharge**2 / G) ** (1 / 3)
    params = default_params(l0, velocity_scale=math.sqrt(2 * G * depth), threads=threads, **overrides)
    # the inlet's buffer (the kernel radius plus one spacing) lies upstream of the inlet
    # section, inside the flume: the end wall is that far upstream of it
    ncol = math.ceil((params.re + l0) / l0)
    x_in = -UPSTREAM
    wall = walls(x_in - ncol * l0, depth + 0.15)
    scene = Scene(spacing=l0)
    scene.add_wall(wall)
    # still water at the inlet's depth up to the crest's upstream edge, over the upstream face
    # too (water only up to the toe would first fall into the empty space above the face)
    scene.add_fluid(Polygon([[x_in, 0.0], [0.0, 0.0], [UP_SLOPE * P, P], [UP_SLOPE * P, depth], [x_in, depth]]))
    inlet = Inlet.from_discharge(x=x_in, bed=0.0, depth=depth, discharge=discharge)
    # the falling nappe is taken out 0.1 m below the apron, beyond the brink
    outlet = Outlet(x=float(wall[-1, 0]) + 0.1, y_min=-0.1, y_min_from_x=float(wall[-1, 0]))
    return open_simulation(scene, params, inlets=[inlet], outlets=[outlet])


def measure(sim: Simulation) -> dict[str, float]:
    """The head over the crest and the strip discharge on the crest now (a sweep's numbers)."""
    l0 = sim.params.spacing
    return {"head_m": float(water_level(sim, [X_HEAD], width=1.5 * l0)[0]) - P,
            "q_crest_m2s": section(sim, X_CREST, bed=P)["q"]}


def discharge_coefficient(q: float, head: float) -> float:
    """C in q = C (2/3) sqrt((2/3) g) h^1.5 (NaN for a head that is not positive)."""
    if not head > 0:
        return math.nan
    return q / ((2 / 3) * math.sqrt(2 / 3 * G) * head**1.5)


@dataclass
class WeirResult:
    """The time-averaged measurement of :func:`run` (window: the last 40 % of the run)."""

    spacing: float  #: particle spacing [m]
    q_inlet: float  #: discharge per metre the inlet delivers [m2/s]
    q_crest: float  #: discharge through the crest section, particle crossings [m2/s]
    head: float  #: upstream head over the crest [m]
    head_drift: float  #: head over the window's second half less over its first half [m]
    C: float  #: discharge coefficient from q_inlet and head
    steps: int
    particles: int
    wall_s: float


def run(sim: Simulation, t_end: float = T_END, *, progress: bool | None = None) -> tuple[WeirResult, np.ndarray]:
    """Run the case ``sim`` (from :func:`setup`) to ``t_end`` [s] and measure it; returns the
    result and the head series (columns t [s], head [m])."""
    l0 = sim.params.spacing
    heads: list[tuple[float, float]] = []
    sim.add_callback(Every(dt=0.02), lambda s: heads.append(
        (s.time, float(water_level(s, [X_HEAD], width=1.5 * l0)[0]) - P)))
    flux = SectionFlux(x=X_CREST, y_min=P)
    sim.add_callback(Every(dt=0.02), flux)
    sim.run(t_end, progress=progress)
    series = np.array(heads)
    t0 = 0.6 * t_end
    late = (series[:, 0] >= t0) & np.isfinite(series[:, 1])
    mid = 0.5 * (t0 + t_end)
    first, second = late & (series[:, 0] < mid), late & (series[:, 0] >= mid)
    head = float(np.mean(series[late, 1])) if np.any(late) else math.nan
    drift = (float(np.mean(series[second, 1]) - np.mean(series[first, 1]))
             if np.any(first) and np.any(second) else math.nan)
    q_in = sim.inlets[0].discharge(l0)  # type: ignore[attr-defined]
    result = WeirResult(spacing=l0, q_inlet=q_in, q_crest=flux.discharge(t_start=t0), head=head, head_drift=drift,
                        C=discharge_coefficient(q_in, head), steps=sim.step, particles=sim.n_active,
                        wall_s=sim.stats.wall_s)
    return result, series


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--spacing", type=float, default=0.01, help="particle spacing l0 [m] (default 0.01)")
    ap.add_argument("--t-end", type=float, default=T_END, help=f"simulated time [s] (default {T_END:g})")
    ap.add_argument("--threads", type=int, default=0, help="OpenMP threads (default 0: all processors)")
    ap.add_argument("--png", default="embankment_weir.png", help="figure to write")
    a = ap.parse_args(argv)
    # before the run, not after it: the averaging window (the last 40 %) needs a run long
    # enough to have one, and the figure a folder to go to
    if not a.t_end > 0.0:
        ap.error(f"--t-end must be > 0, got {a.t_end:g}")
    if not Path(a.png).resolve().parent.is_dir():
        ap.error(f"--png {a.png}: its folder does not exist")
    import matplotlib.pyplot as plt

    from wcmps import ParameterError, plot

    try:
        sim = setup(a.spacing, threads=a.threads)
    except ParameterError as exc:
        ap.error(str(exc))
    r, series = run(sim, a.t_end)
    print(f"l0 = {r.spacing:g} m, {r.particles} particles, {r.steps} steps, {r.wall_s:.0f} s")
    print(f"q inlet {r.q_inlet:.4f} m2/s, q over the crest {r.q_crest:.4f} m2/s; head {1e3 * r.head:.1f} mm"
          f" (drift {1e3 * r.head_drift:+.1f} mm); C = {r.C:.3f}")
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), layout="constrained")
    plot.particles(sim, plot.Field.SPEED, ax=ax1, size=3)  # water by speed, walls grey
    ax2.plot(series[:, 0], 1e3 * series[:, 1], label=f"head at x = {X_HEAD} m")
    ax2.axvline(0.6 * a.t_end, color="grey", ls=":", label="averaging window starts")
    ax2.set(xlabel="t [s]", ylabel="h [mm]")
    ax2.legend()
    fig.savefig(a.png, dpi=120)
    print(f"wrote {a.png}")


if __name__ == "__main__":
    main()
