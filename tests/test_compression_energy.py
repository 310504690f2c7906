"""The compression energy of the Tait equation of state (reference.tait_internal_energy) and
the energy budget Simulation.energies() reports with it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from wcmps import Every, Kind, Rectangle, Scene, Simulation, WallPressure
from wcmps import reference as R
from wcmps.defaults import default_params

RHO, C0, GAMMA = 1000.0, 20.0, 7.0
B = RHO * C0 * C0 / GAMMA


def _by_quadrature(p: float) -> float:
    """rho0 int_{rho0}^{rho} p(rho') / rho'^2 drho' with the Tait p(rho), integrated numerically."""
    r = (1.0 + p / B) ** (1.0 / GAMMA)
    val, _ = quad(lambda s: B * (s ** GAMMA - 1.0) / (s * s), 1.0, r, epsabs=0.0, epsrel=1e-12)
    return val


@pytest.mark.parametrize("p", [1.0e2, 1.0e4, 3.0e5, -1.0e4, -0.5 * B])
def test_closed_form_is_the_integral_of_p_over_rho_squared(p: float) -> None:
    assert R.tait_internal_energy(p, RHO, C0, GAMMA) == pytest.approx(_by_quadrature(p), rel=1e-9)


def test_small_pressures_store_p_squared_over_two_rho_c0_squared() -> None:
    p = np.array([0.1, 1.0, 10.0])  # p / B <= 1.75e-4: the next term is below 2e-4 of it
    assert R.tait_internal_energy(p, RHO, C0, GAMMA) == pytest.approx(p * p / (2.0 * RHO * C0 * C0), rel=2e-4)


def test_zero_at_zero_pressure_and_nan_where_no_density_gives_the_pressure() -> None:
    e = R.tait_internal_energy([0.0, -B, -2.0 * B, np.nan], RHO, C0, GAMMA)
    assert e[0] == 0.0 and np.isnan(e[1:]).all()


@given(st.floats(min_value=0.0, max_value=1e6), st.floats(min_value=0.0, max_value=1e6))
@settings(max_examples=60, deadline=None)
def test_grows_with_the_compression(p1: float, p2: float) -> None:
    lo, hi = sorted((p1, p2))
    e = R.tait_internal_energy([lo, hi], RHO, C0, GAMMA)
    assert 0.0 <= e[0] <= e[1]


def test_refuses_bad_constants() -> None:
    for args in ((0.0, C0, GAMMA), (RHO, -1.0, GAMMA), (RHO, C0, math.nan)):
        with pytest.raises(ValueError):
            R.tait_internal_energy(1.0, *args)


def _tank() -> Scene:
    """Water 0.1 m deep in a tank 0.2 m wide, l0 = 1 cm, at rest on the lattice."""
    scene = Scene(spacing=0.01)
    scene.add_box(0.0, 0.0, 0.2, 0.14)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.2, 0.1))
    return scene


def _settling_tank(wall_pressure: WallPressure) -> np.ndarray:
    """A still tank released at once under full gravity (no ramp, no viscosity): rows of
    (kinetic, potential, compression) energy every 2 ms over 0.2 s, about five acoustic
    periods of its 10 rows."""
    sim = Simulation(_tank(), default_params(0.01, velocity_scale=1.0, threads=1, viscosity=0.0,
                                             wall_pressure=wall_pressure))
    sim.log_energy(Every(dt=0.002))
    sim.run(0.2, progress=False)
    df = sim.energy()
    assert list(df.columns) == ["time_s", "kinetic_J_per_m", "potential_J_per_m", "compression_J_per_m"]
    return df[["kinetic_J_per_m", "potential_J_per_m", "compression_J_per_m"]].to_numpy()


def _rise(e: np.ndarray) -> float:
    return float(np.max(e - np.minimum.accumulate(e)))


def test_the_compression_energy_closes_the_settling_tanks_budget() -> None:
    """The fluid falls onto the bed and bounces: kinetic plus potential energy swings by the
    energy the compression stores and gives back. With walls that take their pressure from
    their own number density (WallPressure.EOS), adding the compression energy leaves a budget
    that only decays (2026-12-25: a rise of 0.0028 J/m against 0.028 for kinetic plus
    potential; with the default extrapolated wall pressure the sum still rises by 0.025 J/m:
    that wall pressure does work on the fluid)."""
    a = _settling_tank(WallPressure.EOS)
    mech, total = a[:, 0] + a[:, 1], a.sum(axis=1)
    assert a[0, 2] == 0.0 and a[:, 2].max() > 0.3 * (mech.max() - mech.min())  # it does store energy
    assert _rise(total) < 0.2 * _rise(mech)
    assert total[-1] < total[0]  # the scheme dissipates; it does not gain


def test_energies_has_the_compression_of_the_current_pressures() -> None:
    l0 = 0.01
    prm = default_params(l0, velocity_scale=1.0, threads=1)
    sim = Simulation(_tank(), prm)
    assert sim.energies()["compression"] == 0.0  # at rest on the lattice: p = 0 everywhere
    sim.run(0.05, progress=False)
    k = sim.view("kind") == Kind.FLUID
    p = sim.view("p")[k]
    expect = l0 * l0 * float(np.sum(R.tait_internal_energy(p, prm.density, prm.sound_speed, prm.gamma)))
    assert p.max() > 0.0 and sim.energies()["compression"] == pytest.approx(expect, rel=1e-12)
