"""One whole time step of the compiled solver against the same step written in plain
NumPy from the reference operators (``wcmps.reference``): predictor, number density,
Tait EOS with the free-surface test, extrapolated wall and ghost pressure, the min-form
pressure correction, with and without the bulk viscosity, and with and without particle
shifting (its number-density gradient at x* and the near-surface rule: no shift for a
particle on the free surface or within re of one). Checks that the core's fused and cached
loops (the pair terms W / r^2 kept from the pressure pass for the corrector, the split row
ranges, the near-surface flags scattered from the surface particles' rows) compute the
scheme they document."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wcmps
from wcmps import reference as R
from wcmps.defaults import default_params


def _moving_column(threads: int, bulk: float = 0.0, shifting: float = 0.0, refinement: int = 1) -> wcmps.Simulation:
    """A collapsing water column in a box, a few steps after release (pressure built up,
    particles off their lattice), with the passes this step reproduces: no viscosity,
    no wall contact, a fixed time step (shifting off unless asked)."""
    l0 = 0.01
    scene = wcmps.Scene(spacing=l0)
    scene.add_box(0.0, 0.0, 0.4, 0.3)
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.12, 0.2))
    params = default_params(l0, velocity_scale=math.sqrt(2 * 9.81 * 0.2), viscosity=0.0, artificial_viscosity=0.0,
                            shifting=shifting, wall_contact=0.0, fixed_dt=2e-5, bulk_viscosity=bulk,
                            threads=threads, wall_refinement=refinement)
    sim = wcmps.Simulation(scene, params)
    sim.run(1e9, max_steps=400)  # t = 8 ms: the column is moving, the pressure is up
    return sim


def _numpy_step(sim: wcmps.Simulation) -> dict[str, np.ndarray]:
    prm = sim.params
    s = sim.state()
    dt = prm.fixed_dt
    gx, gy = prm.gravity
    rho, c0, n0, re = prm.density, prm.sound_speed, sim.n0, prm.re
    kind = s.kind
    fluid = kind == wcmps.Kind.FLUID
    wall = kind == wcmps.Kind.WALL
    ghost = kind == wcmps.Kind.GHOST
    # each particle's weight in the pair sums: 1 / m^2 for wall and ghost particles of walls
    # refined m times (SolverParams.wall_refinement)
    mass = np.where(wall | ghost, 1.0 / prm.wall_refinement**2, 1.0)
    # predictor
    u, v = s.u.copy(), s.v.copy()
    u[fluid] += dt * gx
    v[fluid] += dt * gy
    x, y = s.x.copy(), s.y.copy()
    x[fluid] += dt * u[fluid]
    y[fluid] += dt * v[fluid]
    # number density, EOS, free surface (ghosts get no flag: the core's EOS skips them)
    xs, ys = x.copy(), y.copy()
    n = R.number_density(x, y, re, weight=mass)
    surface = (n < prm.beta * n0) & ~ghost
    p = np.where(surface, 0.0, R.tait_pressure(n, n0, rho, c0, prm.gamma))
    # wall particles: kernel average of the water around them, carried hydrostatically
    pairs_star = R.pairs(x, y, re)  # at x*: the wall sums here, the shifting gradient below
    i, j = pairs_star
    w = R.kernel(np.hypot(x[j] - x[i], y[j] - y[i]), re)
    keep = wall[i] & fluid[j]
    i, j, w = i[keep], j[keep], w[keep]
    sw = np.bincount(i, weights=w, minlength=x.size)
    sp = np.bincount(i, weights=w * (p[j] - rho * (gx * (x[j] - x[i]) + gy * (y[j] - y[i]))), minlength=x.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        pw = np.where(sw > 0, np.maximum(0.0, sp / sw), 0.0)
    p[wall] = pw[wall]
    # ghosts: their wall particle's pressure plus the hydrostatic offset
    g = np.flatnonzero(ghost)
    wo = sim.particles.wall_of[s.id[g]]
    pg = p[wo] + rho * (gx * (x[g] - x[wo]) + gy * (y[g] - y[wo]))
    p[g] = np.where(p[wo] > 0, np.maximum(0.0, pg), 0.0)
    # corrector: min-form pressure gradient over every neighbour within re
    ax, ay = R.pressure_acceleration(x, y, p, re, n0, rho, variant="min", weight=mass)
    if prm.bulk_viscosity > 0.0:
        # bulk viscosity: -(1/rho) grad(-rho zeta div u), water neighbours only, at x*, u*
        zeta = prm.bulk_viscosity * c0 * prm.spacing
        bx, by = R.bulk_viscous_acceleration(x, y, u, v, re, n0, zeta, water=fluid)
        ax += bx
        ay += by
    du, dv = dt * ax[fluid], dt * ay[fluid]
    u[fluid] += du
    v[fluid] += dv
    x[fluid] += dt * du
    y[fluid] += dt * dv
    moved = 0
    if prm.shifting > 0.0:
        # dr = -kappa l0^2 grad(n) / n0 from the gradient at x*, capped at 0.05 l0, for fluid
        # particles neither on the surface nor with a surface particle (walls included) within re
        i, j = pairs_star
        dx, dy = xs[j] - xs[i], ys[j] - ys[i]
        r = np.hypot(dx, dy)
        q = np.clip(1.0 - r / re, 0.0, None)
        g = mass[j] * 3.0 * q * q / re / r
        gnx = np.bincount(i, weights=g * dx, minlength=x.size)
        gny = np.bincount(i, weights=g * dy, minlength=x.size)
        near = surface.copy()
        hit = (q > 0.0) & surface[j]
        near[i[hit]] = True
        move = fluid & ~near
        l0 = prm.spacing
        sx, sy = -prm.shifting * l0 * l0 / n0 * gnx, -prm.shifting * l0 * l0 / n0 * gny
        d = np.hypot(sx, sy)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(d > 0.05 * l0, 0.05 * l0 / d, 1.0)
        x[move] += (f * sx)[move]
        y[move] += (f * sy)[move]
        moved = int(np.count_nonzero(move & (d > 0)))
        assert np.count_nonzero(fluid & near & ~surface) > 0  # the rule has particles to act on
    return {"x": x, "y": y, "u": u, "v": v, "p": p, "id": s.id, "fluid": fluid, "du": np.hypot(du, dv),
            "moved": moved}


@pytest.mark.parametrize(("bulk", "shifting", "refinement"), [(0.0, 0.0, 1), (0.5, 0.0, 1), (0.05, 0.01, 1),
                                                              (0.05, 0.01, 2), (0.0, 0.0, 3)])
@pytest.mark.parametrize("threads", [1, 2])
def test_one_step_equals_the_numpy_step(threads: int, bulk: float, shifting: float, refinement: int) -> None:
    sim = _moving_column(threads, bulk, shifting, refinement)
    ref = _numpy_step(sim)
    assert np.max(ref["p"]) > 500.0  # a step with pressure in it
    if shifting > 0.0:
        assert ref["moved"] > 50  # the shift acts on the interior (109 particles here)
    sim.run(1e9, max_steps=1)
    s = sim.state()
    order = np.argsort(s.id)
    ro = np.argsort(ref["id"])
    for k in ("x", "y", "u", "v", "p"):
        got, want = getattr(s, k)[order], ref[k][ro]
        scale = {"p": np.max(np.abs(ref["p"])), "u": np.max(ref["du"]), "v": np.max(ref["du"])}.get(k, 1e-3)
        # the pair term W / r^2 is cached in float (about 6e-8 relative): the pressure
        # correction carries that rounding, the rest is double
        tol = 1e-6 if k in ("u", "v") else 1e-9
        np.testing.assert_allclose(got, want, rtol=0, atol=tol * scale, err_msg=k)
