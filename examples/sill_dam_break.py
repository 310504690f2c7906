"""A new geometry from scratch: a dam break onto a sill.

A 1.0 m long, 1.0 m tall tank with a 0.1 m wide, 0.06 m high sill on its floor (at x = 0.6
to 0.7 m) and a 0.24 m wide, 0.3 m high water column at its left end. The walls are one
polyline on the solid surface, drawn so that the fluid is on its left; wall and ghost
particles are generated behind it automatically. The walls are taller than the water
needs because the scene's domain box is the walls' extent plus a margin and a particle
leaving it stops the run: the splash off the sill and the run-up on the far wall reach
0.6-0.8 m at COLUMN_H / l0 = 10-20 (with 0.5 m walls every one of those runs stopped
between t = 0.45 and 0.8 s). At COLUMN_H / l0 = 30 the run-up on the far wall reaches the
top of the 1.0 m walls (1.07 m at t = 0.7 s on two threads; on one thread a particle left
the box at t = 0.545 s): for finer runs, raise the walls.

This file is both a script and a *case file* for the command line:

    python examples/sill_dam_break.py                 # run, probe, plot sill_dam_break.png
    wcmps run examples/sill_dam_break.py --t-end 0.4  # VTU/PVD output in runs/sill_dam_break/
    wcmps sweep examples/sill_dam_break.py --param resolution=10,15,20 --out sweep_sill

``setup(**kwargs)`` returns the Simulation; ``T_END`` is the default end time of
``wcmps run``; ``measure(sim)`` gives the numbers a sweep stores per task.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wcmps import Polyline, Rectangle, Scene, Simulation
from wcmps.defaults import default_params
from wcmps.probes import front_position, pressure_at, water_level

T_END = 0.6  #: default end time [s] for `wcmps run`
COLUMN_H = 0.3  #: initial water column height [m]
COLUMN_W = 0.24  #: initial water column width [m]
WALLS = np.array([[0.0, 1.0], [0.0, 0.0], [0.6, 0.0], [0.6, 0.06], [0.7, 0.06], [0.7, 0.0],
                  [1.0, 0.0], [1.0, 1.0]])  #: the solid surface, fluid on its left [m]


def setup(resolution: int = 15, threads: int = 0, **overrides: Any) -> Simulation:
    """The case at COLUMN_H / l0 = ``resolution``; ``overrides`` change SolverParams fields."""
    l0 = COLUMN_H / resolution
    scene = Scene(spacing=l0)
    scene.add_wall(Polyline(WALLS))
    scene.add_fluid(Rectangle(0.0, 0.0, COLUMN_W, COLUMN_H))
    params = default_params(l0, velocity_scale=math.sqrt(2 * 9.81 * COLUMN_H), threads=threads, **overrides)
    return Simulation(scene, params)


def measure(sim: Simulation) -> dict[str, float]:
    """Probes stored by `wcmps sweep`: front position, water levels, a wall pressure."""
    lv = water_level(sim, [0.1, 0.65])
    return {"front_x_m": front_position(sim), "level_x0.1_m": float(lv[0]), "level_x0.65_m": float(lv[1]),
            "p_left_wall_y0.05_Pa": float(pressure_at(sim, [[0.01, 0.05]])[0])}


def main(t_end: float = T_END, png: str = "sill_dam_break.png") -> None:
    import matplotlib.pyplot as plt

    from wcmps import Every, plot

    sim = setup()
    rows: list[dict[str, float]] = []
    sim.add_callback(Every(dt=0.01), lambda s: rows.append({"t_s": s.time, **measure(s)}))
    sim.run(t_end)
    import pandas as pd

    df = pd.DataFrame(rows)
    print(df.iloc[::10].to_string(index=False))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.5), layout="constrained")
    plot.particles(sim, plot.Field.PRESSURE, ax=ax1, size=6)  # water by pressure, walls grey
    ax2.plot(df["t_s"], df["front_x_m"], label="front position [m]")
    ax2.plot(df["t_s"], df["level_x0.1_m"], label="water level at x = 0.1 m [m]")
    ax2.plot(df["t_s"], df["level_x0.65_m"], label="water level at x = 0.65 m (on the sill) [m]")
    ax2.set(xlabel="t [s]")
    ax2.legend()
    fig.savefig(png, dpi=120)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
