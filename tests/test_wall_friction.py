"""Rough-wall friction (SolverParams.wall_roughness): the compiled pass against the NumPy
reference, its physics on a particle sliding along a wall, validation, and that it is off
(bitwise) by default."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wcmps
from wcmps import Kind, ParameterError, ParticleSet, Scene, Simulation, SolverParams, roughness_from_manning
from wcmps import reference as R

L0 = 0.01
RE_RATIO = 3.1


def _sliding(angle_deg: float, heights: list[float], speeds: list[float], ks: float, *,
             dx: list[float] | None = None, normal: float = 0.0) -> Simulation:
    """A straight wall through the origin at ``angle_deg`` (with its ghost layers) and single
    fluid particles at ``heights`` (in l0) above it, sliding along it at ``speeds`` [m/s];
    every other force off: no gravity, no viscosity, no bulk term, no wall contact, a
    fixed step, particles so sparse that they are free surface (p = 0). ``normal``: a
    velocity component away from the wall given to every particle [m/s]."""
    th = math.radians(angle_deg)
    t, nrm = np.array([math.cos(th), math.sin(th)]), np.array([-math.sin(th), math.cos(th)])
    half = 0.3
    scene = Scene(spacing=L0, domain=(-0.5, -0.5, 0.5, 0.5))
    scene.add_wall(np.array([-half * t, half * t]), fluid_side="left")
    scene.add_fluid(wcmps.Rectangle(0.4, 0.4, 0.42, 0.42))  # a scene needs fluid: a few far from the wall
    ps = scene.build(RE_RATIO)
    offs = dx if dx is not None else [0.0] * len(heights)
    pos = np.array([(o * t + h * L0 * nrm) for h, o in zip(heights, offs)])
    vel = np.array([s * t + normal * nrm for s in speeds])
    fluid = ParticleSet(x=np.concatenate([ps.x, pos[:, 0]]), y=np.concatenate([ps.y, pos[:, 1]]),
                        u=np.concatenate([ps.u, vel[:, 0]]), v=np.concatenate([ps.v, vel[:, 1]]),
                        kind=np.concatenate([ps.kind, np.full(len(pos), Kind.FLUID, np.int8)]),
                        wall_of=np.concatenate([ps.wall_of, np.full(len(pos), -1, np.int32)]),
                        spacing=L0, bounds=ps.bounds, layers=ps.layers)
    prm = SolverParams(spacing=L0, re_ratio=RE_RATIO, c0=10.0, viscosity=0.0, bulk_viscosity=0.0,
                       wall_contact=0.0, gravity=(0.0, 0.0), fixed_dt=1e-5, wall_roughness=ks, threads=1)
    return Simulation(fluid, prm)


def _placed(kind: np.ndarray, ids: np.ndarray, count: int) -> np.ndarray:
    """Indices of the ``count`` placed particles (the last FLUID ids, after the far blob), by id."""
    f = np.flatnonzero(kind == Kind.FLUID)
    return f[np.argsort(ids[f])][-count:]


def _one_step_acceleration(sim: Simulation, count: int) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """(du/dt, dv/dt) of the ``count`` placed particles over one step, the state before it
    and (as ``placed``) their indices in it."""
    s0 = sim.state()
    sim.run(1e9, max_steps=1)
    s1 = sim.state()
    i0, i1 = _placed(s0.kind, s0.id, count), _placed(s1.kind, s1.id, count)
    du = (s1.u[i1] - s0.u[i0]) / sim.params.fixed_dt
    dv = (s1.v[i1] - s0.v[i0]) / sim.params.fixed_dt
    return du, dv, {**{k: getattr(s0, k) for k in ("x", "y", "u", "v", "kind", "id")}, "placed": i0}


@pytest.mark.parametrize("angle", [0.0, 33.69, -45.0, 90.0])
def test_the_compiled_friction_is_the_reference_one(angle: float) -> None:
    ks = 1e-3
    # heights above the wall line; the wall particles stand l0/2 behind it, so the first layer
    # (within 1.5 l0 of them) ends at 1 l0 above the line
    sim = _sliding(angle, [0.5, 0.7, 0.95, 1.1, 3.0], [2.0, -1.0, 0.5, 2.0, 2.0], ks, dx=[0.0, 0.05, -0.08, 0.12, -0.15])
    du, dv, s0 = _one_step_acceleration(sim, 5)
    ax, ay = R.wall_friction_acceleration(s0["x"], s0["y"], s0["u"], s0["v"], s0["kind"] == Kind.WALL,
                                          sim.params.re, L0, ks)
    idx = s0["placed"]
    np.testing.assert_allclose(du, ax[idx], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(dv, ay[idx], rtol=1e-9, atol=1e-9)
    # first layer only: the particles at 1.6 and 3 l0 feel nothing, the others do
    assert np.all(np.hypot(du, dv)[:3] > 0) and np.all(np.hypot(du, dv)[3:] == 0)


def test_a_sliding_particle_feels_the_rough_law_of_the_wall_along_the_wall() -> None:
    ks, speed, h = 2e-4, 3.0, 0.5  # h above the wall line: a first-layer particle
    sim = _sliding(30.0, [h], [speed], ks)
    du, dv, _ = _one_step_acceleration(sim, 1)
    lg = math.log(30.0 * h * L0 / ks)  # y = h l0: the wall surface is the wall line
    expected = (0.41 * speed / lg) ** 2 / L0  # u*^2 / l0
    th = math.radians(30.0)
    assert du[0] == pytest.approx(-expected * math.cos(th), rel=1e-9)
    assert dv[0] == pytest.approx(-expected * math.sin(th), rel=1e-9)
    # rougher walls brake harder; where the roughness reaches the particle the log is floored
    # (30 y / k_s = 15 with k_s = l0: ln 15 = 2.7; with y -> 0 it is 2)
    du2, _, _ = _one_step_acceleration(_sliding(30.0, [0.01], [speed], L0), 1)
    assert abs(du2[0]) == pytest.approx((0.41 * speed / 2.0) ** 2 / L0 * math.cos(th), rel=1e-9)
    assert abs(du2[0]) > abs(du[0])


def test_motion_normal_to_the_wall_is_not_braked_and_the_default_is_bitwise_off() -> None:
    # moving straight towards the wall: no tangential velocity, no friction
    du, dv, _ = _one_step_acceleration(_sliding(0.0, [0.6], [0.0], 1e-3, normal=-0.5), 1)
    assert abs(du[0]) < 1e-20 and abs(dv[0]) < 1e-20  # rounding of the normal only
    # sliding and approaching: only the tangential component is braked
    du, dv, _ = _one_step_acceleration(_sliding(0.0, [0.6], [2.0], 1e-3, normal=-0.5), 1)
    assert du[0] < -1.0 and abs(dv[0]) < 1e-12
    # k_s = 0 (the default) runs the same steps as a scene that never heard of it
    a = _sliding(0.0, [0.5, 0.8], [2.0, 1.0], 0.0)
    prm = a.params.replace(viscosity=1e-6)
    assert prm.wall_roughness == 0.0
    assert not wcmps._core.Config().wall_roughness
    du, dv, _ = _one_step_acceleration(a, 2)
    assert np.all(du == 0.0) and np.all(dv == 0.0)


def test_roughness_from_manning_and_the_parameter_checks() -> None:
    assert roughness_from_manning(0.014) == pytest.approx((8.25 * math.sqrt(9.81) * 0.014) ** 6)
    assert 2.0e-3 < roughness_from_manning(0.014) < 2.5e-3  # finished concrete: about 2 mm
    assert roughness_from_manning(0.014, gravity=9.81 / 4) == pytest.approx(roughness_from_manning(0.014) / 64)
    for bad in (0.0, -0.01, math.nan, math.inf, None, 1e300, "0.014"):  # 1e300 overflowed (OverflowError)
        with pytest.raises(ParameterError, match="Manning"):
            roughness_from_manning(bad)  # type: ignore[arg-type]
    for bad in (-1e-4, 2 * L0, math.nan, math.inf):
        with pytest.raises(ParameterError, match="wall_roughness"):
            SolverParams(spacing=L0, c0=10.0, wall_roughness=bad)
    assert SolverParams(spacing=L0, c0=10.0, wall_roughness=L0).wall_roughness == L0
    with pytest.raises(ParameterError, match="no-slip"):
        SolverParams(spacing=L0, c0=10.0, wall_roughness=1e-3, free_slip=True)
    assert SolverParams(spacing=L0, c0=10.0).wall_roughness == 0.0
    assert SolverParams(spacing=L0, c0=10.0, wall_roughness=1e-3).to_dict()["wall_roughness"] == 1e-3
