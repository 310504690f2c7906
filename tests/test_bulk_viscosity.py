"""The bulk (volume) viscosity of the corrector, -(1/rho) grad(-rho zeta div u):

- it only takes energy out: with the symmetric pair form, sum_i u_i . a_i = -zeta sum_i (div u)_i^2
  exactly (the term is minus the adjoint of the MPS divergence), for any velocity field;
- it leaves a divergence-free shear flow alone and damps a compressive wave as
  zeta d^2 u / dx^2 (the continuum grad div u of u = eps sin(k x)).

Its acceleration is isolated as the difference of one step with and without it from the
same state (the pressure part is the same in both)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wcmps
from wcmps import reference as R

L0 = 0.01
DT = 1e-6
C0 = 10.0


def _patch(u: np.ndarray | None, v: np.ndarray | None, bulk: float, jitter: np.ndarray | None = None,
           nx: int = 40, ny: int = 24) -> wcmps.Simulation:
    scene = wcmps.Scene(spacing=L0)
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, nx * L0, ny * L0))
    params = wcmps.SolverParams(spacing=L0, c0=C0, viscosity=0.0, artificial_viscosity=0.0, shifting=0.0,
                                wall_contact=0.0, gravity=(0.0, 0.0), fixed_dt=DT, bulk_viscosity=bulk, threads=1)
    sim = wcmps.Simulation(scene, params)
    core = sim.core
    x, y = core.view("x"), core.view("y")
    if jitter is not None:
        x += jitter[: x.size, 0] * L0
        y += jitter[: x.size, 1] * L0
    if u is not None:
        core.view("u")[:] = u(x.copy(), y.copy()) if callable(u) else u
    if v is not None:
        core.view("v")[:] = v(x.copy(), y.copy()) if callable(v) else v
    return sim


def _bulk_acceleration(u, v, bulk: float, jitter=None) -> tuple[np.ndarray, np.ndarray, wcmps.Simulation]:
    """(a_x, a_y) of the bulk term per particle (id order), and the simulation before its step."""
    out = []
    for b in (0.0, bulk):
        sim = _patch(u, v, b, jitter)
        before = sim.state()
        sim.run(1e9, max_steps=1)
        after = sim.state()
        out.append((after.u - before.u, after.v - before.v))
    ref = _patch(u, v, bulk, jitter)
    return (out[1][0] - out[0][0]) / DT, (out[1][1] - out[0][1]) / DT, ref


def _divergence_at_predicted(sim: wcmps.Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    s = sim.state()
    x, y = s.x + DT * s.u, s.y + DT * s.v  # the predictor (no gravity, no viscosity)
    div = R.divergence(x, y, s.u, s.v, sim.params.re, sim.n0)
    return div, s.u, s.v, sim.params.bulk_viscosity * C0 * L0


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_bulk_term_only_dissipates(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 40 * 24
    jitter = rng.uniform(-0.15, 0.15, size=(n, 2))
    u0, v0 = rng.normal(0, 0.1, n), rng.normal(0, 0.1, n)
    ax, ay, sim = _bulk_acceleration(u0, v0, 0.3, jitter)
    div, u, v, zeta = _divergence_at_predicted(sim)
    power = float(np.sum(u * ax + v * ay))
    assert power < 0.0
    # the energy identity of the symmetric form: sum u.a = -zeta sum div^2
    assert power == pytest.approx(-zeta * float(np.sum(div**2)), rel=1e-6)
    # and the core's term is the NumPy reference's, particle by particle
    s = sim.state()
    rx, ry = R.bulk_viscous_acceleration(s.x + DT * s.u, s.y + DT * s.v, s.u, s.v, sim.params.re, sim.n0, zeta)
    scale = float(np.max(np.hypot(rx, ry)))
    np.testing.assert_allclose(ax, rx, rtol=0, atol=1e-5 * scale)
    np.testing.assert_allclose(ay, ry, rtol=0, atol=1e-5 * scale)


def _interior(sim: wcmps.Simulation, margin: float) -> np.ndarray:
    s = sim.state()
    return (s.x > margin) & (s.x < 40 * L0 - margin) & (s.y > margin) & (s.y < 24 * L0 - margin)


def test_bulk_term_leaves_shear_alone() -> None:
    gamma = 5.0
    ax, ay, sim = _bulk_acceleration(lambda x, y: gamma * y, None, 0.3)
    inner = _interior(sim, 2.5 * sim.params.re)
    assert inner.sum() > 50
    scale = 0.3 * C0 * L0 * gamma / L0  # zeta times a velocity gradient over a spacing
    assert np.max(np.abs(ax[inner])) < 1e-6 * scale
    assert np.max(np.abs(ay[inner])) < 1e-6 * scale
    assert np.max(np.hypot(ax, ay)[~inner]) > 1e-3 * scale  # the truncated edges do feel it


def test_bulk_term_damps_a_compressive_wave() -> None:
    eps, k = 0.01, 2 * math.pi / (40 * L0)
    ax, ay, sim = _bulk_acceleration(lambda x, y: eps * np.sin(k * x), None, 0.3)
    s = sim.state()
    inner = _interior(sim, 2.5 * sim.params.re)
    zeta = 0.3 * C0 * L0
    want = -zeta * k * k * eps * np.sin(k * s.x[inner])
    # MPS operators at re = 3.1 l0 on a wave of 40 l0: the continuum value within 5 % (1.2 % measured)
    err = np.max(np.abs(ax[inner] - want)) / (zeta * k * k * eps)
    assert err < 0.05
    assert np.max(np.abs(ay[inner])) < 0.1 * zeta * k * k * eps
