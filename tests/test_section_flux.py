"""Discharge through a section from particle crossings (wcmps.section_flux)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wcmps
from wcmps import Every, Kind
from wcmps.defaults import default_params
from wcmps.errors import InputArrayError, ParameterError
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.section_flux import SectionFlux

F = Kind.FLUID


def test_crossings_count_net_particles_through_a_section() -> None:
    c = SectionFlux(1.0)
    k = np.full(5, F)
    assert c.update(0.0, np.array([5, 3, 9, 7]), np.array([0.5, 0.9, 1.2, 0.1]), np.zeros(4), k[:4], 0.01) == 0
    # 5 and 3 cross forward, 9 crosses back, 7 stays; 11 is new (not counted)
    assert c.update(0.1, np.array([9, 11, 5, 3, 7]), np.array([0.95, 1.5, 1.1, 1.0, 0.2]), np.zeros(5), k, 0.01) == 1
    # particles that leave or appear change nothing by themselves; walls are not water
    assert c.update(0.2, np.array([3, 7, 2]), np.array([1.3, 1.4, 2.0]), np.zeros(3),
                    np.array([F, F, Kind.WALL]), 0.01) == 2
    np.testing.assert_array_equal(c.counts, [0, 1, 2])
    assert c.discharge() == pytest.approx(10 * 1e-4)  # 1 particle per 0.1 s, l0^2 each
    assert list(c.dataframe().columns) == ["time_s", "net_crossings", "volume_m2_per_m"]
    with pytest.raises(ParameterError, match="time order"):
        c.update(0.1, np.array([3]), np.array([1.0]), np.zeros(1), k[:1], 0.01)


def test_section_flux_update_checks_its_arrays() -> None:
    c = SectionFlux(1.0)
    k = np.full(3, F)
    ids, x, y = np.array([1, 2, 3]), np.array([0.5, 0.9, 1.2]), np.zeros(3)
    with pytest.raises(InputArrayError, match="one length"):
        c.update(0.0, ids, x[:2], y, k, 0.01)
    with pytest.raises(InputArrayError, match="one length"):
        c.update(0.0, ids[:, None], x, y, k, 0.01)
    with pytest.raises(InputArrayError, match="ids must be an array of integers"):
        c.update(0.0, ids.astype(float), x, y, k, 0.01)
    with pytest.raises(InputArrayError, match="kind must be an array of integers"):
        c.update(0.0, ids, x, y, [True, True, True], 0.01)  # type: ignore[arg-type]
    with pytest.raises(InputArrayError, match="share an id"):
        c.update(0.0, np.array([1, 2, 1]), x, y, k, 0.01)
    for bad in (-5.0, math.nan, "0.01"):
        with pytest.raises(ParameterError, match="spacing"):
            c.update(0.0, ids, x, y, k, bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="SectionFlux t"):
        c.update(math.nan, ids, x, y, k, 0.01)
    assert c.times.size == 0  # nothing refused was recorded
    # plain lists of the right kinds are arrays too
    assert c.update(0.0, [1, 2, 3], [0.5, 0.9, 1.2], [0.0] * 3, [int(F)] * 3, 0.01) == 0  # type: ignore[arg-type]
    assert c.update(0.1, [1, 2, 3], [1.5, 0.9, 1.2], [0.0] * 3, [int(F)] * 3, 0.01) == 1  # type: ignore[arg-type]


def test_section_flux_input_is_checked() -> None:
    with pytest.raises(ParameterError):
        SectionFlux(float("nan"))
    with pytest.raises(ParameterError, match="y_max > y_min"):
        SectionFlux(0.5, y_min=1.0, y_max=0.5)
    with pytest.raises(ParameterError):
        SectionFlux(0.5)(object())  # type: ignore[arg-type]
    assert math.isnan(SectionFlux(0.5).discharge())


def test_section_flux_measures_the_inflow_of_a_steady_channel() -> None:
    # supercritical channel (Fr 1.4), the section well away from the inlet buffer
    l0 = 0.01
    scene = wcmps.Scene(spacing=l0, domain=(-0.45, -0.2, 0.85, 0.6))
    scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0], [0.7, -0.15]]))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.69, 0.05, velocity=(1.0, 0.0)))
    params = default_params(l0, velocity_scale=2.0, threads=1)
    sim = open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.05, velocity=1.0)],
                          outlets=[Outlet(x=0.75, y_min=-0.1)])
    flux = SectionFlux(0.35)
    sim.add_callback(Every(dt=0.005), flux)
    sim.run(0.6)
    assert flux.discharge(t_start=0.3) == pytest.approx(0.05, rel=0.02)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(min_value=1, max_value=40), st.integers(min_value=2, max_value=8), st.integers(0, 2**31 - 1))
def test_net_crossings_equal_the_change_of_the_downstream_count(n: int, samples: int, seed: int) -> None:
    # particles that exist at every sample: the net count is exactly the change in how many
    # lie downstream of the section, whatever they do in between (and in any id order)
    rng = np.random.default_rng(seed)
    ids = rng.permutation(10 * n)[:n]
    c = SectionFlux(0.0)
    first = last = None
    for k in range(samples):
        x = rng.uniform(-1.0, 1.0, n)
        perm = rng.permutation(n)
        c.update(float(k), ids[perm], x[perm], np.zeros(n), np.full(n, F), 0.01)
        first = np.count_nonzero(x >= 0.0) if first is None else first
        last = np.count_nonzero(x >= 0.0)
    assert c.counts[-1] == last - first


def test_a_section_outside_the_domain_box_is_refused_at_its_first_sample() -> None:
    # A user audit: SectionFlux(x=100) was accepted and read 0 at every sample.
    scene = wcmps.Scene(spacing=0.02)
    scene.add_box(0.0, 0.0, 0.4, 0.4)
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.2, 0.2))
    sim = wcmps.Simulation(scene, default_params(0.02, velocity_scale=2.0, threads=1))
    with pytest.raises(ParameterError, match="outside the simulation's domain box"):
        SectionFlux(x=100.0)(sim)
    flux = SectionFlux(x=0.3)
    flux(sim)  # inside the box: sampled
    assert list(flux.counts) == [0]
