"""Period and damping of a tank's first sloshing mode against linear theory (not a rung:
evidence for how much the scheme damps a slow free-surface motion, and which of its terms
does it).

A tank L = 1 m long holds water h = 0.3 m deep, at rest, with its surface raised to
eta = a cos(pi x / L), a = 0.03 m (a / h = 0.1, k a = 0.094), gravity on from t = 0. Linear
theory: omega^2 = g k tanh(k h), k = pi / L, a period T of 1.319 s, and an inviscid fluid
keeps its amplitude (laminar damping at 1e-6 m2/s takes of the order of 0.1 % per period).

Measured every 0.005 s: the mode's amplitude A(t), the least-squares fit of the water level
at every lattice column (:func:`wcmps.probes.water_level`) to ``mean + A cos(k x)``. The
mode's extremes near every half period (within a quarter period of ``n T / 2``) give the
start-up loss, ``1 -`` the first extreme after the start over the initial amplitude (the
water starts with the lattice's pressure of zero, not the hydrostatic one; the
``gravity_ramp`` variant tells whether that is what the first half period costs), and a
loss per period from the mean ratio of the extremes one period apart after it. A damped cosine
``A0 exp(-gamma t) cos(omega t + phi) + c`` fitted to A(t) from t = T (after the start-up)
to the end gives the period error ``2 pi / omega / T - 1`` and a second reading of the loss
per period, ``1 - exp(-gamma T)``.

Variants: the ladder's defaults (``default_params`` with velocity scale sqrt(g h): c0 = 15
sqrt(g h), bulk viscosity 0.05, shifting 0.01, Koshizuka's min pressure gradient, no-slip
walls) at three resolutions, and at h / l0 = 24 with one change each.

Run from the repository root, against the installed package::

    python scripts/sloshing_damping.py --threads 2

(about 17 min on 2 threads; ``--only NAME ...`` reruns some variants). Writes
``reports/studies/sloshing_damping.json`` (``--out``), one record per variant, replacing a
stored record of the same name and keeping the others; deterministic for a fixed thread
count; each record names its CPU.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit

from wcmps import Every, Polygon, Scene, Simulation
from wcmps.defaults import default_params
from wcmps.probes import water_level
from wcmps.validation import cpu_model, json_safe, merge_study_record, run_study

G = 9.81
LENGTH = 1.0  #: tank length L [m]
DEPTH = 0.3  #: still depth h [m]
AMPLITUDE = 0.03  #: initial surface amplitude a [m]
K = math.pi / LENGTH
PERIOD = 2.0 * math.pi / math.sqrt(G * K * math.tanh(K * DEPTH))  #: linear theory [s]
SAMPLE_DT = 0.005  #: [s]

#: name -> (h / l0, SolverParams overrides of the ladder's defaults)
VARIANTS: dict[str, tuple[int, dict[str, Any]]] = {
    "default h/l0=12": (12, {}),
    "default h/l0=24": (24, {}),
    "default h/l0=36": (36, {}),
    "bulk_viscosity=0": (24, {"bulk_viscosity": 0.0}),
    "shifting=0": (24, {"shifting": 0.0}),
    "pressure_gradient=symmetric": (24, {"pressure_gradient": "symmetric"}),
    "pressure_gradient=standard": (24, {"pressure_gradient": "standard"}),
    "clip_negative_pressure=False": (24, {"clip_negative_pressure": False}),
    "beta=0.9": (24, {"beta": 0.9}),
    "courant=0.1": (24, {"courant": 0.1}),
    "wall_contact=0": (24, {"wall_contact": 0.0}),
    "re_ratio=4.0": (24, {"re_ratio": 4.0}),
    "gravity_ramp=0.1": (24, {"gravity_ramp": 0.1}),
    "free_slip": (24, {"free_slip": True}),
    "c0=10 sqrt(gh)": (24, {"sound_speed_factor": 10.0}),
    "c0=25 sqrt(gh)": (24, {"sound_speed_factor": 25.0}),
    "wall_refinement=2": (24, {"wall_refinement": 2}),
}


def setup(resolution: int, threads: int, **overrides: Any) -> Simulation:
    """The tank at h / l0 = ``resolution``, its surface raised to the first mode."""
    l0 = DEPTH / resolution
    scene = Scene(spacing=l0)
    scene.add_box(0.0, 0.0, LENGTH, DEPTH + 0.2)
    xs = np.linspace(LENGTH, 0.0, 201)  # the surface from the right wall back to the left
    surface = np.column_stack([xs, DEPTH + AMPLITUDE * np.cos(K * xs)])
    scene.add_fluid(Polygon(np.vstack([[[0.0, 0.0], [LENGTH, 0.0]], surface])))
    params = default_params(l0, velocity_scale=math.sqrt(G * DEPTH), threads=threads, **overrides)
    return Simulation(scene, params)


def _damped(t: np.ndarray, a0: float, gamma: float, omega: float, phi: float, c: float) -> np.ndarray:
    return a0 * np.exp(-gamma * t) * np.cos(omega * t + phi) + c


def analyse(t: np.ndarray, amp: np.ndarray) -> dict[str, Any]:
    """Period error and loss per period of the modal amplitude series ``amp(t)``."""
    m = t >= PERIOD
    out: dict[str, Any] = {}
    try:
        p0 = [AMPLITUDE, 0.1, 2 * math.pi / PERIOD, 0.0, 0.0]
        with warnings.catch_warnings():  # the covariance is not used: an exact fit has none
            warnings.simplefilter("ignore", OptimizeWarning)
            popt, _ = curve_fit(_damped, t[m], amp[m], p0=p0, maxfev=20000)
        gamma, omega = float(popt[1]), float(popt[2])
        period = 2 * math.pi / abs(omega)
        resid = amp[m] - _damped(t[m], *popt)
        out.update(period_s=period, period_error=period / PERIOD - 1.0, gamma_per_s=gamma,
                   loss_per_period=1.0 - math.exp(-gamma * period),
                   fit_rms_m=float(np.sqrt(np.mean(resid ** 2))))
    except (RuntimeError, ValueError) as e:  # no damped cosine fits (a diverged or short run)
        out.update(period_s=math.nan, period_error=math.nan, gamma_per_s=math.nan, loss_per_period=math.nan,
                   fit_rms_m=math.nan, fit_failed=str(e))
    extremes = []
    n = 0
    while (n + 0.5) * PERIOD / 2 <= t[-1]:
        w = np.abs(t - n * PERIOD / 2) <= PERIOD / 4
        if w.any():
            extremes.append(float(np.max(amp[w]) if n % 2 == 0 else -np.min(amp[w])))
        n += 1
    out["extremes_m"] = extremes
    out["start_loss"] = 1.0 - extremes[1] / extremes[0] if len(extremes) > 1 and extremes[0] > 0 else math.nan
    ratios = [extremes[i + 2] / extremes[i] for i in range(1, len(extremes) - 2) if extremes[i] > 0]
    out["loss_per_period_extremes"] = 1.0 - float(np.mean(ratios)) if ratios else math.nan
    return out


def slosh_run(name: str, t_end: float, threads: int) -> dict[str, Any]:
    """One variant run to ``t_end``: its amplitude series' period and damping."""
    resolution, overrides = VARIANTS[name]
    sim = setup(resolution, threads, **overrides)
    l0 = sim.params.spacing
    columns = (np.arange(round(LENGTH / l0)) + 0.5) * l0
    basis = np.cos(K * columns)
    rows: list[tuple[float, float]] = []

    def observe(s: Simulation) -> None:
        level = water_level(s, columns)
        ok = np.isfinite(level)
        slope, _ = np.polyfit(basis[ok], level[ok], 1)
        rows.append((s.time, float(slope)))

    sim.add_callback(Every(dt=SAMPLE_DT), observe)
    status, wall = run_study(sim, t_end)
    t, amp = (np.array(c) for c in zip(*rows))
    energies = sim.energies()
    return {"name": name, "resolution": resolution, "overrides": overrides, "status": status,
            "t_end": t_end, "reached": sim.time, "steps": sim.step, "wall_s": wall, "threads": sim.threads,
            "fluid_particles": sim.n_fluid, "c0": sim.params.sound_speed, "initial_amplitude_m": float(amp[0]),
            **analyse(t, amp), "kinetic_energy_end_J_per_m": energies["kinetic"], "cpu": cpu_model()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--t-end", type=float, default=8.0, help="run length [s] (default 8, six periods)")
    ap.add_argument("--threads", type=int, default=2, help="OpenMP threads (default 2)")
    ap.add_argument("--only", nargs="+", choices=sorted(VARIANTS), metavar="NAME",
                    help=f"run only these variants (of: {', '.join(VARIANTS)})")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/sloshing_damping.json"))
    a = ap.parse_args(argv)
    if not (math.isfinite(a.t_end) and 2 * PERIOD <= a.t_end <= 60):
        ap.error(f"--t-end must be in [{2 * PERIOD:.2f}, 60] s (at least one period after the first)")
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    names = list(VARIANTS)
    for name in a.only or names:
        rec = slosh_run(name, a.t_end, a.threads)
        merge_study_record(a.out, rec, lambda r: r["name"],
                           description=__doc__.split("\n\n")[0].replace("\n", " "),
                           command="python scripts/sloshing_damping.py --threads 2",
                           order=lambda r: names.index(r["name"]) if r["name"] in names else len(names),
                           cpu_summary=True, fields={"period_analytic_s": PERIOD, "length_m": LENGTH,
                                                     "depth_m": DEPTH, "amplitude_m": AMPLITUDE})
        print(json.dumps(json_safe({k: v for k, v in rec.items() if k != "extremes_m"})), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
