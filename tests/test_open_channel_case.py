"""The open-channel rung's set-up: the subcritical slope case's outlet depth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wcmps.benchmarks.open_channel import case as oc


def test_outlet_depth_is_the_frictionless_subcritical_state() -> None:
    h = oc.outlet_depth(0.5, 0.02)
    q = 0.5 * oc.DEPTH
    energy_in = oc.DEPTH + q**2 / (2 * oc.G * oc.DEPTH**2)
    assert h + q**2 / (2 * oc.G * h**2) == pytest.approx(energy_in + 0.02 * oc.LENGTH, rel=1e-12)
    assert q / h / math.sqrt(oc.G * h) < 1.0 and h > oc.DEPTH       # subcritical, deeper than the inflow
    assert oc.outlet_depth(0.5, 0.0) == pytest.approx(oc.DEPTH, rel=1e-9)  # flat bed: uniform
    with pytest.raises(ValueError, match="not subcritical"):
        oc.outlet_depth(2.0, 0.02)


def test_every_case_builds_and_the_slope_outlet_imposes_its_depth() -> None:
    for name, c in oc.CASES.items():
        sim = oc.setup(velocity=c["U"], slope=c["slope"], resolution=5,
                       imposed_level=c.get("imposed_level", False), threads=1)
        assert sim.n_fluid > 0, name
    c = oc.CASES["subcritical 2% slope"]
    sim = oc.setup(velocity=c["U"], slope=c["slope"], resolution=5, imposed_level=True, threads=1)
    level = sim.outlets[0].level  # type: ignore[attr-defined]
    assert level == pytest.approx(-c["slope"] * oc.LENGTH + oc.outlet_depth(c["U"], c["slope"]))


def test_the_slope_case_starts_in_its_frictionless_steady_state() -> None:
    c = oc.CASES["subcritical 2% slope"]
    sim = oc.setup(velocity=c["U"], slope=c["slope"], resolution=5, imposed_level=True, threads=1)
    st = sim.state()
    fl = st.fluid()
    x, y, u = st.x[fl], st.y[fl], st.u[fl]
    assert len(np.unique(np.round(np.c_[x, y] / (1e-6 * sim.params.spacing)), axis=0)) == len(x)  # no duplicate
    q = c["U"] * oc.DEPTH
    for xs in (0.2, 0.75, 1.3):
        near = np.abs(x - xs) < 0.75 * sim.params.spacing
        h = oc.frictionless_depth(xs, c["U"], c["slope"])
        top = (y[near] + c["slope"] * xs).max() + 0.5 * sim.params.spacing
        assert top == pytest.approx(h, abs=sim.params.spacing)       # the depth of the energy balance
        assert np.mean(u[near]) == pytest.approx(q / h, rel=0.03)    # u = q / h
    assert u.max() < c["U"] * 1.0001 and u.min() > 0.0


def test_the_discharge_figure_windows_the_crossing_count() -> None:
    """The figure drew the strip probe (std 2-9 % in the supercritical cases) against +-1 %
    lines that the target reads on the particle-crossing count; it now draws that count's
    discharge over windows of the run."""
    l0 = 0.01
    t = np.arange(0.0, 1.5 + 1e-9, 0.01)
    n = np.floor(200.0 * t * 10)  # 10 rows crossing at 200 particles per second each: q = 2000 l0^2 = 0.2 m2/s
    tw, qw = oc._windowed_discharge(t, n, l0, 0.1)
    assert tw.size == 15 and tw[-1] == pytest.approx(1.5)
    assert np.allclose(qw, 0.2, rtol=1e-2)
    stalled = np.where(t < 0.75, n, n[t < 0.75][-1])  # no crossing in the second half
    _, q2 = oc._windowed_discharge(t, stalled, l0, 0.1)
    assert q2[-1] == 0.0 and q2[0] == pytest.approx(0.2, rel=1e-2)
    assert oc._windowed_discharge(t[:1], n[:1], l0, 0.1)[0].size == 0
