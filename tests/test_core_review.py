"""What a review of the C++ core found (2026-12-24): inlets in series that threw each
other's water across their buffers, open boundaries under tilted gravity, a capacity the
machine cannot hold (killed by the OS instead of an error), a Courant number above the
scheme's bound, an inlet travel state of the wrong length, and the Smagorinsky strain
rate that counted free-slip walls as still water."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import wcmps
from wcmps import _core
from wcmps import simulation as simmod
from wcmps.errors import GeometryError, ParameterError
from wcmps.open_boundary import Inlet, Outlet, open_simulation
from wcmps.params import COURANT_BOUND, WcmpsWarning

L0 = 0.02


def _channel(length: float = 1.4) -> wcmps.Scene:
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(wcmps.Polyline(np.array([[-0.3, 0.4], [-0.3, 0.0], [length, 0.0]])))
    scene.add_fluid(wcmps.Rectangle(0.1, 0.0, 1.2, 0.06))  # the reach starts with a layer of water
    return scene


def _params(**kw) -> wcmps.SolverParams:
    return wcmps.SolverParams(spacing=L0, c0=10.0, threads=1, **kw)


def test_inlets_at_two_sections_are_refused() -> None:
    """Two inlets 0.7 m apart: the downstream one's buffer became fluid at the first step
    (past the upstream inlet's section) and the run diverged at step 3."""
    a = Inlet(x=0.1, bed=0.0, depth=0.06, velocity=0.3)
    b = Inlet(x=0.8, bed=0.0, depth=0.06, velocity=0.3)
    with pytest.raises(GeometryError, match="different sections"):
        open_simulation(_channel(), _params(), inlets=[a, b], outlets=[Outlet(x=1.3)])
    high = Inlet(x=0.8, bed=0.2, depth=0.06, velocity=0.3)  # not even at other heights
    with pytest.raises(GeometryError, match="different sections"):
        open_simulation(_channel(), _params(), inlets=[a, high], outlets=[Outlet(x=1.3)])
    # stacked at one section: still fine
    top = Inlet(x=0.1, bed=0.06, depth=0.04, velocity=0.3)
    sim = open_simulation(_channel(), _params(), inlets=[a, top], outlets=[Outlet(x=1.3)])
    assert sim.core.n_active > 0


def test_open_boundaries_refuse_gravity_off_the_vertical() -> None:
    """The outlet's hydrostatic pressure uses gravity along -y; the walls use the vector."""
    inlet = Inlet(x=0.1, bed=0.0, depth=0.06, velocity=0.3)
    with pytest.raises(ParameterError, match="gravity along -y"):
        open_simulation(_channel(), _params(gravity=(1.0, -9.8)), inlets=[inlet], outlets=[Outlet(x=1.3)])


def test_a_courant_number_above_the_schemes_bound_warns() -> None:
    with pytest.warns(WcmpsWarning, match="above the scheme's bound"):
        _params(courant=0.6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _params(courant=COURANT_BOUND)  # the bound itself is fine
    with pytest.raises(ParameterError, match="courant"):
        _params(courant=1.5)


def _tank() -> tuple[wcmps.Scene, wcmps.SolverParams]:
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(wcmps.Polyline(np.array([[0.0, 0.3], [0.0, 0.0], [0.3, 0.0], [0.3, 0.3]])))
    scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.3, 0.1))
    return scene, _params()


def test_a_capacity_the_machine_cannot_hold_is_refused_before_it_is_allocated(monkeypatch) -> None:
    scene, params = _tank()
    ps = scene.build(params.re_ratio)
    monkeypatch.setattr(simmod, "_physical_memory", lambda: 64.0 * 2**20)  # a 64 MiB machine
    with pytest.raises(ParameterError, match="GiB"):
        wcmps.Simulation(ps, params, capacity=len(ps) + 10**6)
    wcmps.Simulation(ps, params)  # the tank alone fits
    monkeypatch.setattr(simmod, "_physical_memory", lambda: None)  # a platform that does not say
    wcmps.Simulation(ps, params, capacity=len(ps) + 10**5)


def test_the_memory_estimate_counts_the_neighbour_rows() -> None:
    """Every capacity slot keeps a neighbour row: index, scratch and pair term (4 bytes each)
    of 2.5 times the lattice neighbours within re + skin."""
    cfg = _core.Config()
    cfg.l0, cfg.re_ratio = L0, 3.1
    one, many = _core.memory_bytes(cfg, 1000), _core.memory_bytes(cfg, 100_000)
    assert many == pytest.approx(100 * one)
    stride = math.ceil(2.5 * math.pi * (3.1 + cfg.skin_ratio) ** 2) + 8
    assert one / 1000 >= 12 * stride + 8 * 10  # rows plus at least the ten always-sized doubles
    assert one / 1000 < 2 * (12 * stride + 8 * 30)
    cfg.re_ratio = 8.0
    assert _core.memory_bytes(cfg, 1000) > 4 * one  # a wide kernel is a long row


def test_the_inlet_travel_state_needs_one_entry_per_row() -> None:
    inlet = Inlet(x=0.1, bed=0.0, depth=0.06, velocity=0.3)
    sim = open_simulation(_channel(), _params(), inlets=[inlet], outlets=[Outlet(x=1.3)])
    travel = list(sim.core.inlet_travel)
    assert len(travel) == 3
    sim.core.inlet_travel = travel  # the right length round-trips
    assert list(sim.core.inlet_travel) == travel
    for wrong in (travel[:-1], travel + [0.0]):
        with pytest.raises(ValueError, match="one entry per inlet row"):
            sim.core.inlet_travel = wrong
    assert list(sim.core.inlet_travel) == travel  # left as it was


def test_reset_timers_clears_them() -> None:
    scene, params = _tank()
    sim = wcmps.Simulation(scene, params)
    sim.run(0.005)
    assert sum(sim.core.timers().values()) > 0.0
    sim.core.reset_timers()
    assert sum(sim.core.timers().values()) == 0.0


def _eddy_viscosity_of_a_uniform_stream(free_slip: bool) -> tuple[np.ndarray, np.ndarray]:
    """nu_t of the fluid after one step of a layer sliding at 0.5 m/s over a bed, no gravity."""
    scene = wcmps.Scene(spacing=L0)
    scene.add_wall(wcmps.Polyline(np.array([[-1.0, 0.0], [1.0, 0.0]])))
    scene.add_fluid(wcmps.Rectangle(-0.4, 0.0, 0.4, 0.12))
    params = _params(gravity=(0.0, 0.0), smagorinsky_cs=0.15, free_slip=free_slip, viscosity=0.0,
                     fixed_dt=1e-5)
    sim = wcmps.Simulation(scene, params)
    kind = np.asarray(sim.view("kind"))
    fluid = kind == wcmps.Kind.FLUID
    sim.core.view("u")[fluid] = 0.5
    sim.run(1e-5)
    y = np.asarray(sim.view("y"))[fluid]
    return np.asarray(sim.view("nut"))[fluid], y


def test_free_slip_walls_add_no_eddy_viscosity_to_a_uniform_stream() -> None:
    """A free-slip wall does not hold the water back: a uniform stream along it has no
    strain, so no eddy viscosity. The strain rate used to count the wall particles (at rest)
    as neighbours and gave the layers next to the bed an eddy viscosity."""
    nut_slip, y = _eddy_viscosity_of_a_uniform_stream(free_slip=True)
    nut_stick, _ = _eddy_viscosity_of_a_uniform_stream(free_slip=False)
    near_bed = y < 2.5 * L0
    assert np.max(nut_stick[near_bed]) > 1e-5            # no-slip: the bed shears the stream
    assert np.max(nut_slip) < 1e-3 * np.max(nut_stick)   # free slip: (almost) none anywhere
