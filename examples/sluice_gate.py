"""A gate of your own: free flow under a sharp-edged vertical sluice gate.

A flume with a horizontal bed at y = 0 and a vertical gate whose sharp lower edge stands
the opening ``a`` above the bed at x = 0 (the gate is a closed solid, 0.04 m thick, its
underside bevelled at 45 degrees up from the edge, so the water leaves the edge cleanly). An
inlet 2 H upstream delivers the discharge per metre q that a gate with the textbook
contraction coefficient would pass under the upstream depth ``depth`` (the flow then finds
its own upstream level); the jet runs out along the bed, supercritical, to a free outlet at
x = 0.6 m.

Measured, time-averaged over the last 40 % of the run: the upstream depth H at x = -H,
the contracted jet depth y2 (mean of the levels at x = 2a, 3a and 4a, past the vena
contracta), the discharge through a section at x = 3a (particle crossings), and from them

- the contraction coefficient Cc = y2 / a, against Cc = pi / (pi + 2) = 0.611, Kirchhoff's
  free-streamline value for a sharp edge as a / H -> 0; experiments and potential-flow
  solutions give about 0.60-0.61 for a / H up to about 0.5 (Henderson 1966, *Open Channel
  Flow*);
- the discharge coefficient Cd = q / (a sqrt(2 g H)) and the velocity coefficient Cv, q over
  the lossless discharge for the measured H and y2, q = y2 H sqrt(2 g / (H + y2)).

The sharp edge is where a particle method is at its coarsest: the kernel reaches 3.1
spacings, a third of the opening at a / l0 = 10. Over 4 s (two threads, AMD EPYC VM, the
upstream level settled, the discharge under the gate the inlet's) this case reads
Cc = 0.730 at a / l0 = 10 (the default, 105 s) and 0.672 at a / l0 = 20 (``--spacing
0.0025``, 881 s): 19.5 and 10.0 % above 0.611, the error halving with the spacing. Read Cc
here as the resolution a gate needs, not as a validated number (docs/user_guide.md,
section 5).

This file is both a script and a *case file* for the command line:

    python examples/sluice_gate.py                    # run, print, plot sluice_gate.png
    python examples/sluice_gate.py --spacing 0.01 --t-end 1   # a quick, coarse look
    wcmps run examples/sluice_gate.py --t-end 1       # VTU/PVD output in runs/sluice_gate/

``setup(**kwargs)`` returns the Simulation (built with ``open_simulation``, the inlet and
outlet attached); ``T_END`` is the default end time of ``wcmps run``; ``measure(sim)``
gives the numbers a sweep stores per task (instantaneous); ``run(sim, t_end)`` runs it and
returns the time-averaged measurement the script prints.
"""

from __future__ import annotations

import argparse
import math
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Every, Polygon, Polyline, Scene, Simulation
from wcmps.defaults import default_params
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.probes import water_level
from wcmps.section_flux import SectionFlux

T_END = 4.0  #: default end time [s] (the upstream level settles within about 2.5 s at the default spacing)
G = 9.81
OPENING = 0.05  #: gate opening a, the lower edge's height above the bed [m]
DEPTH = 0.15  #: upstream depth the inlet starts with and the discharge is set from [m]
THICKNESS = 0.04  #: gate thickness [m]
X_OUTLET = 0.6  #: end of the bed; the free outlet lies 0.05 m beyond it [m]
CC_THEORY = math.pi / (math.pi + 2.0)  #: Kirchhoff's free-streamline contraction, a / H -> 0


def lossless_discharge(head: float, jet: float) -> float:
    """q [m2/s] of a lossless flow from depth ``head`` (at rest but for its own velocity)
    to depth ``jet``: energy and continuity give q = y2 H sqrt(2 g / (H + y2))."""
    return jet * head * math.sqrt(2.0 * G / (head + jet))


def design_discharge(opening: float = OPENING, depth: float = DEPTH) -> float:
    """The discharge per metre [m2/s] a gate of contraction CC_THEORY passes under ``depth``."""
    return lossless_discharge(depth, CC_THEORY * opening)


def gate(opening: float, top: float) -> np.ndarray:
    """The gate's outline [m], a closed loop: the sharp edge at (0, a), the underside
    bevelled at 45 degrees to the downstream face."""
    return np.array([[0.0, top], [0.0, opening], [THICKNESS, opening + THICKNESS], [THICKNESS, top], [0.0, top]])


def setup(spacing: float = 0.005, opening: float = OPENING, depth: float = DEPTH, threads: int = 0,
          **overrides: Any) -> Simulation:
    """The gate at particle spacing ``spacing`` [m] with opening ``opening`` [m], fed with
    :func:`design_discharge` for ``depth`` [m]; ``overrides`` change SolverParams fields."""
    l0 = float(spacing)
    if not 0 < opening < depth:
        raise ValueError(f"the opening must lie between 0 and the depth, got a = {opening} m, depth = {depth} m")
    q = design_discharge(opening, depth)
    params = default_params(l0, velocity_scale=math.sqrt(2 * G * depth), threads=threads, **overrides)
    ncol = math.ceil((params.re + l0) / l0)  # the inlet's buffer lies upstream of its section
    x_in = -2.0 * depth
    top = depth + 0.1
    scene = Scene(spacing=l0)
    scene.add_wall(np.array([[x_in - ncol * l0, top], [x_in - ncol * l0, 0.0], [X_OUTLET, 0.0],
                             [X_OUTLET, -0.1]]))
    scene.add_wall(Polyline(gate(opening, top), fluid_side="right"))  # a closed solid, water outside
    scene.add_fluid(Polygon(np.array([[x_in, 0.0], [0.0, 0.0], [0.0, depth], [x_in, depth]])))
    inlet = Inlet.from_discharge(x=x_in, bed=0.0, depth=depth, discharge=q)
    outlet = Outlet(x=X_OUTLET + 0.05, y_min=-0.05, y_min_from_x=X_OUTLET)
    sim = open_simulation(scene, params, inlets=[inlet], outlets=[outlet])
    _OPENINGS[sim] = float(opening)
    return sim


_OPENINGS: "weakref.WeakKeyDictionary[Simulation, float]" = weakref.WeakKeyDictionary()


def _stations(sim: Simulation) -> tuple[float, list[float]]:
    inlet = sim.inlets[0]  # type: ignore[attr-defined]
    a = gate_opening(sim)
    return -float(inlet.depth), [2 * a, 3 * a, 4 * a]


def gate_opening(sim: Simulation) -> float:
    """The opening a [m] of a simulation :func:`setup` built."""
    try:
        return _OPENINGS[sim]
    except KeyError:
        raise ValueError("not a simulation of this case's setup()") from None


def measure(sim: Simulation) -> dict[str, float]:
    """The upstream depth and the jet depth now (a sweep's numbers), NaN where dry."""
    l0 = sim.params.spacing
    x_up, x_jet = _stations(sim)
    levels = water_level(sim, [x_up, *x_jet], width=1.5 * l0)
    return {"upstream_depth_m": float(levels[0]), "jet_depth_m": float(np.mean(levels[1:]))}


@dataclass
class GateResult:
    """The time-averaged measurement of :func:`run` (window: the last 40 % of the run)."""

    spacing: float  #: particle spacing [m]
    opening: float  #: gate opening a [m]
    q_inlet: float  #: discharge per metre the inlet delivers [m2/s]
    q_jet: float  #: discharge through the section at x = 3a, particle crossings [m2/s]
    upstream_depth: float  #: H [m]
    upstream_drift: float  #: H over the window's second half less over its first half [m]
    jet_depth: float  #: y2 [m]
    Cc: float  #: y2 / a
    Cd: float  #: q / (a sqrt(2 g H))
    Cv: float  #: q over the lossless discharge for H and y2
    steps: int
    particles: int
    wall_s: float


def run(sim: Simulation, t_end: float = T_END, *, progress: bool | None = None) -> tuple[GateResult, np.ndarray]:
    """Run the case ``sim`` (from :func:`setup`) to ``t_end`` [s] and measure it; returns the
    result and the series (columns t [s], H [m], y2 [m])."""
    rows: list[tuple[float, float, float]] = []
    def sample(s: Simulation) -> None:
        m = measure(s)
        rows.append((s.time, m["upstream_depth_m"], m["jet_depth_m"]))

    sim.add_callback(Every(dt=0.02), sample)
    a = gate_opening(sim)
    flux = SectionFlux(x=3 * a, y_min=0.0)
    sim.add_callback(Every(dt=0.02), flux)
    sim.run(t_end, progress=progress)
    series = np.array(rows)
    t0 = 0.6 * t_end
    late = (series[:, 0] >= t0) & np.all(np.isfinite(series[:, 1:]), axis=1)
    mid = 0.5 * (t0 + t_end)
    first, second = late & (series[:, 0] < mid), late & (series[:, 0] >= mid)
    h_up = float(np.mean(series[late, 1])) if np.any(late) else math.nan
    y2 = float(np.mean(series[late, 2])) if np.any(late) else math.nan
    drift = (float(np.mean(series[second, 1]) - np.mean(series[first, 1]))
             if np.any(first) and np.any(second) else math.nan)
    q = sim.inlets[0].discharge(sim.params.spacing)  # type: ignore[attr-defined]
    ok = h_up > y2 > 0
    result = GateResult(spacing=sim.params.spacing, opening=a, q_inlet=q, q_jet=flux.discharge(t_start=t0),
                        upstream_depth=h_up, upstream_drift=drift, jet_depth=y2,
                        Cc=y2 / a if ok else math.nan,
                        Cd=q / (a * math.sqrt(2 * G * h_up)) if ok else math.nan,
                        Cv=q / lossless_discharge(h_up, y2) if ok else math.nan,
                        steps=sim.step, particles=sim.n_active, wall_s=sim.stats.wall_s)
    return result, series


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--spacing", type=float, default=0.005, help="particle spacing l0 [m] (default 0.005)")
    ap.add_argument("--t-end", type=float, default=T_END, help=f"simulated time [s] (default {T_END:g})")
    ap.add_argument("--threads", type=int, default=0, help="OpenMP threads (default 0: all)")
    ap.add_argument("--plot", type=Path, default=Path("sluice_gate.png"), help="figure file (default sluice_gate.png)")
    args = ap.parse_args(argv)
    sim = setup(args.spacing, threads=args.threads)
    r, series = run(sim, args.t_end)
    print(f"a/l0 = {r.opening / r.spacing:.0f}: H = {1e3 * r.upstream_depth:.1f} mm (drift"
          f" {1e3 * r.upstream_drift:+.1f} mm), y2 = {1e3 * r.jet_depth:.1f} mm, q under the gate"
          f" {r.q_jet:.4f} m2/s (inlet {r.q_inlet:.4f}), Cc = {r.Cc:.3f} (theory {CC_THEORY:.3f}),"
          f" Cd = {r.Cd:.3f}, Cv = {r.Cv:.3f}; {r.steps} steps, {r.particles} particles, {r.wall_s:.0f} s")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wcmps import plot

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 7), constrained_layout=True)
    plot.particles(sim, plot.Field.SPEED, ax=ax1)
    ax1.set_title(f"t = {sim.time:.2f} s, speed")
    ax2.plot(series[:, 0], 1e3 * series[:, 1], label="upstream depth H")
    ax2.plot(series[:, 0], 1e3 * series[:, 2], label="jet depth y2")
    ax2.axhline(1e3 * CC_THEORY * r.opening, ls="--", c="k", lw=0.8, label="0.611 a")
    ax2.set(xlabel="t [s]", ylabel="depth [mm]")
    ax2.legend()
    fig.savefig(args.plot, dpi=120)
    print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
