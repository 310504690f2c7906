"""Tests for wcmps/probes.py: NaN where dry, hydrostatic pressure in a settled tank,
sections, front, grid fields, the ProbeSet recorder and input validation."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from wcmps import Every, InputArrayError, ParameterError, Rectangle, Scene, Simulation, SolverParams
from wcmps.defaults import default_params
from wcmps.probes import ProbeSet, front_position, grid_field, pressure_at, section, water_level

G = 9.81
H = 0.6          # tank depth [m]
W = 0.6          # tank width [m]
L0 = H / 20      # H/l0 = 20
TAU = math.sqrt(H / G)
RHO = 1000.0


@pytest.fixture(scope="module")
def tank() -> tuple[Simulation, pd.DataFrame]:
    """A still-water tank settled for 7 sqrt(H/g) (gravity ramped over 2 sqrt(H/g)),
    probes sampled over the next 6 sqrt(H/g), about two periods of the tank's first sloshing
    mode (0.87 s), which the light default numerical viscosity leaves slowly decaying.
    About 8 s on one thread."""
    scene = Scene(spacing=L0)
    scene.add_box(0.0, 0.0, W, H + 4 * L0)
    scene.add_fluid(Rectangle(0.0, 0.0, W, H))
    params = default_params(L0, velocity_scale=math.sqrt(G * H), gravity_ramp=2 * TAU, threads=1)
    sim = Simulation(scene, params)
    sim.run(7 * TAU)
    probes = ProbeSet()
    for y in (0.1, 0.2, 0.3, 0.4, 0.5):
        probes.pressure(f"y{int(round(y * 100)):02d}", (0.5 * W, y))
    probes.pressure("dry", (0.5 * W, H + 0.1)).level("mid", 0.5 * W).section("mid_section", 0.5 * W, bed=0.0)
    probes.attach(sim, Every(dt=TAU / 20))
    sim.run(13 * TAU)
    return sim, probes.dataframe()


def test_wet_probe_matches_hydrostatic_pressure(tank: tuple[Simulation, pd.DataFrame]) -> None:
    """A wet probe reads the hydrostatic pressure of the water in the tank: within 2 % of
    rho g H at every depth (eta the measured level), within 3 % of the local rho g (eta - y)
    in the lower half, dp/dy = rho g within 2 %, and rho g (H - y) within one spacing of head."""
    sim, df = tank
    assert len(df) >= 55
    eta = float(df["mid_level_m"].mean())
    assert eta == pytest.approx(H, abs=0.5 * L0)
    means = {}
    pgh = RHO * G * H
    for y in (0.1, 0.2, 0.3, 0.4, 0.5):
        col = f"y{int(round(y * 100)):02d}_p_Pa"
        assert df[col].notna().all()
        means[y] = mean = float(df[col].mean())
        # within 2 % of rho g H everywhere against the measured level; against the nominal
        # depth H within the head of one spacing (the surface is resolved to ~l0: at
        # H/l0 = 20 the mid-depth probe reads 2.1 % of rho g H below rho g (H - y))
        assert abs(mean - RHO * G * (eta - y)) <= 0.02 * pgh, f"{col}: {mean:.1f} Pa"
        assert abs(mean - RHO * G * (H - y)) <= RHO * G * L0, f"{col}: {mean:.1f} Pa vs {RHO * G * (H - y):.1f} Pa"
        # and within 3 % of the local value in the lower half of the column (near the
        # surface the p = 0 top row, l0/2 below eta, dominates the relative error). The
        # mid-depth probe's mean moves with the phase of the slow slosh it averages over:
        # builds of the core that differ only in round-off read -1.8 / -2.0 / -2.4 % there
        # (-0.1 to -0.6 % at y = 0.1), so 2 % sat inside that spread
        if y <= 0.3:
            assert mean == pytest.approx(RHO * G * (eta - y), rel=0.03), f"{col}: {mean:.1f} Pa"
    # the vertical pressure gradient is rho g within 2 %
    slope = (means[0.1] - means[0.5]) / 0.4
    assert slope == pytest.approx(RHO * G, rel=0.02)
    # the section sees the still water
    assert float(df["mid_section_depth_m"].mean()) == pytest.approx(eta, abs=1e-9)
    assert abs(float(df["mid_section_q_m2_per_s"].mean())) < 1e-3 * math.sqrt(G * H) * H


def test_dry_probes_are_nan(tank: tuple[Simulation, pd.DataFrame]) -> None:
    sim, df = tank
    assert df["dry_p_Pa"].isna().all()
    # above the water, outside the tank, far away: NaN, never 0
    p = pressure_at(sim, [[0.3, H + 0.1], [W + 0.5, 0.3], [-5.0, -5.0], [0.3, 0.3]])
    assert np.isnan(p[:3]).all() and p[3] > 0
    lv = water_level(sim, [-1.0, W + 0.2, 0.3])
    assert np.isnan(lv[:2]).all() and lv[2] == pytest.approx(H, abs=L0)
    s = section(sim, W + 0.3)
    assert all(math.isnan(v) for v in s.values())
    g = grid_field(sim, "p", np.array([0.3]), np.array([0.3, H + 0.2]))
    assert g.shape == (2, 1) and g[0, 0] > 0 and np.isnan(g[1, 0])
    assert math.isnan(front_position(sim, bed_y=-5.0))
    # no water on a bed above the tank's floor: NaN, not the front on the floor below it
    assert math.isnan(front_position(sim, bed_y=H + 0.3))


def test_probe_dataframe_units_and_metadata(tank: tuple[Simulation, pd.DataFrame]) -> None:
    _, df = tank
    assert list(df.columns[:2]) == ["time_s", "step"]
    assert {"mid_level_m", "mid_section_q_m2_per_s", "mid_section_depth_m",
            "mid_section_velocity_m_per_s", "dry_p_Pa"} <= set(df.columns)
    assert df.attrs["units"]["time_s"] == "s" and df.attrs["units"]["y30_p_Pa"] == "Pa"
    assert df.attrs["units"]["mid_section_q_m2_per_s"] == "m2/s"
    assert df.attrs["probes"]["y30"] == {"kind": "pressure", "point": (0.3, 0.3)}
    assert df["step"].dtype == np.int64 and df["time_s"].is_monotonic_increasing


def test_dam_break_front_and_grid(tmp_path) -> None:
    scene = Scene(spacing=0.01)
    scene.add_box(0.0, 0.0, 0.4, 0.3)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.1, 0.2))
    sim = Simulation(scene, SolverParams(spacing=0.01, c0=15.0, artificial_viscosity=0.05, threads=1))
    probes = ProbeSet().front().level("gate", 0.05).level("far", 0.35)
    probes.attach(sim, Every(steps=50))
    sim.run(10.0, max_steps=300)
    df = probes.dataframe()
    assert len(df) == 7
    assert df["front_x_m"].iloc[0] == pytest.approx(0.095)
    assert df["front_x_m"].is_monotonic_increasing and df["front_x_m"].iloc[-1] > 0.1
    assert df["far_level_m"].isna().all()              # dry there: NaN
    assert (df["gate_level_m"].diff().dropna() <= 1e-12).all()  # the column falls
    xs, ys = np.linspace(0.0, 0.4, 9), np.linspace(0.0, 0.3, 7)
    g = grid_field(sim, "u", xs, ys)
    assert g.shape == (7, 9) and np.isnan(g[-1, -1]) and np.nanmax(g) > 0.1


def test_probe_validation(tank: tuple[Simulation, pd.DataFrame]) -> None:
    sim, _ = tank
    for bad in ([[np.nan, 0.1]], [[0.1, np.inf]]):
        with pytest.raises(InputArrayError, match="NaN or inf"):
            pressure_at(sim, bad)
    with pytest.raises(InputArrayError, match=r"shape \(M, 2\)"):
        pressure_at(sim, [[0.1, 0.2, 0.3]])
    with pytest.raises(InputArrayError):
        pressure_at(sim, "abc")
    with pytest.raises(ParameterError, match="min_support"):
        pressure_at(sim, [0.1, 0.1], min_support=0.0)
    with pytest.raises(InputArrayError, match="NaN or inf"):
        water_level(sim, [0.1, np.nan])
    with pytest.raises(ParameterError, match="width"):
        water_level(sim, 0.1, width=-1.0)
    with pytest.raises(InputArrayError, match="finite"):
        section(sim, math.inf)
    # a strip narrower than one spacing can fall between two particle columns: NaN under water
    with pytest.raises(ParameterError, match="below l0/2"):
        water_level(sim, 0.5 * W, width=0.2 * L0)
    with pytest.raises(ParameterError, match="below l0/2"):
        section(sim, 0.5 * W, width=0.2 * L0)
    assert np.isfinite(water_level(sim, [0.5 * W + k * 0.25 * L0 for k in range(5)], width=0.5 * L0)).all()
    with pytest.raises(ParameterError, match="real number"):
        section(sim, "left")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="supports p, u, v"):
        grid_field(sim, "rho", np.zeros(2), np.zeros(2))
    with pytest.raises(ParameterError, match="coarser grid"):
        grid_field(sim, "p", np.zeros(3000), np.zeros(3000))
    with pytest.raises(ParameterError, match="wcmps.Simulation"):
        pressure_at(object(), [0.1, 0.1])  # type: ignore[arg-type]
    ps = ProbeSet().level("a", 0.1)
    with pytest.raises(ParameterError, match="already used"):
        ps.level("a", 0.2)
    with pytest.raises(ParameterError, match="already used by another probe"):
        ps.pressure("a", (0.1, 0.1))  # another kind: other columns, but attrs['probes'] is keyed by name
    with pytest.raises(ParameterError, match="identifier"):
        ps.level("a b", 0.2)
    with pytest.raises(InputArrayError, match="one point"):
        ps.pressure("p", [[0.1, 0.1], [0.2, 0.2]])
    ps.sample(sim)
    with pytest.raises(ParameterError, match="before the first sample"):
        ps.level("b", 0.2)


def test_empty_point_lists_and_text_coordinates(tank: tuple[Simulation, pd.DataFrame]) -> None:
    """No points in, no values out, whatever the empty container; text is not a coordinate
    (NumPy reads the string "0.1" as 0.1, so water_level took it while section refused it)."""
    sim, _ = tank
    for empty in ([], (), np.empty((0, 2)), np.empty(0)):
        assert pressure_at(sim, empty).shape == (0,)
    assert water_level(sim, []).shape == (0,)
    for bad in ("0.1", ["0.1", "0.2"], [True, False], [None]):
        with pytest.raises(InputArrayError, match="must be numbers"):
            water_level(sim, bad)
    for bad in ("0.1,0.2", [["0.1", "0.2"]], [[True, False]]):
        with pytest.raises(InputArrayError, match="must be numbers"):
            pressure_at(sim, bad)
    with pytest.raises(InputArrayError, match="must be numbers"):
        grid_field(sim, "p", ["0.1"], [0.1])
    assert np.isfinite(pressure_at(sim, np.array([[0.3, 0.1]], dtype=np.float32))[0])  # any real dtype is fine
    assert np.isfinite(water_level(sim, [0, 1])[0])  # integers too (x = 0 and 1 m: on the left wall, beyond)


def test_probe_options_are_checked_when_the_probe_is_added() -> None:
    # not at the first sample inside sim.run: nothing has to run to find the mistake
    for kw in ({"min_support": 0.0}, {"min_support": 1.5}, {"include_walls": "no"}, {"include_walls": 1}):
        with pytest.raises(ParameterError, match=next(iter(kw))):
            ProbeSet().pressure("p", (0.1, 0.1), **kw)  # type: ignore[arg-type]
    for bad in (-1, 2.5, True, "3"):
        with pytest.raises(ParameterError, match="min_neighbors"):
            ProbeSet().front(min_neighbors=bad)  # type: ignore[arg-type]


def test_front_is_found_behind_many_lone_splash_particles() -> None:
    # 300 isolated particles ahead of the front along the bed (more than the 200 leading
    # candidates the probe once tested, when it returned NaN): the front is the column's edge
    scene = Scene(spacing=0.01)
    scene.add_box(0.0, 0.0, 6.5, 0.3)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.1, 0.1))
    for k in range(300):  # 2 l0 apart: two fluid neighbours within re = 3.1 l0, fewer than 3
        x0 = 0.3 + 0.02 * k
        scene.add_fluid(Rectangle(x0, 0.0, x0 + 0.01, 0.01))
    sim = Simulation(scene, SolverParams(spacing=0.01, c0=15.0, threads=1))
    assert front_position(sim, min_neighbors=3) == pytest.approx(0.095)
    assert front_position(sim, min_neighbors=0) == pytest.approx(0.3 + 0.02 * 299 + 0.005)


def test_a_strip_too_narrow_or_into_an_inlet_buffer_is_refused_when_attached() -> None:
    # A user audit: the ProbeSet docstring said every option is checked when the probe is
    # added, but a half-width below l0/2 and a section inside an inlet buffer were refused
    # only by the first sample, inside sim.run().
    from wcmps.open_boundary import Inlet, open_simulation

    scene = Scene(spacing=L0)
    scene.add_wall(np.array([[0.0, 0.3], [0.0, 0.0], [1.0, 0.0]]))
    scene.add_fluid(Rectangle(0.3, 0.0, 0.9, 0.1))
    sim = open_simulation(scene, default_params(L0, velocity_scale=3.0, threads=1),
                          inlets=[Inlet(x=0.3, bed=0.0, depth=0.1, velocity=0.3)])
    for probe, match in ((ProbeSet().level("thin", 0.5, width=0.2 * L0), "probe 'thin': width = .* below l0/2"),
                         (ProbeSet().section("inside", 0.2), "probe 'inside': section x = 0.2 m .* inlet buffer")):
        with pytest.raises(ParameterError, match=match):
            probe.attach(sim, Every(dt=0.1))
        with pytest.raises(ParameterError, match=match):
            probe.sample(sim)
    ok = ProbeSet().level("mid", 0.5, width=L0).section("q", 0.5)
    ok.attach(sim, Every(dt=0.1))
    assert len(ok.sample(sim)) == 2 + 4


def test_a_probe_outside_the_domain_box_is_refused_when_attached_or_first_sampled() -> None:
    # A user audit: ProbeSet.level(x=1e9) was accepted and read NaN at every sample.
    scene = Scene(spacing=L0)
    scene.add_box(0.0, 0.0, W, H + 4 * L0)
    scene.add_fluid(Rectangle(0.0, 0.0, W, H))
    sim = Simulation(scene, default_params(L0, velocity_scale=3.0, threads=1))
    x0, y0, x1, y1 = sim.particles.bounds
    for probe in (ProbeSet().level("far", 1e9), ProbeSet().section("left", x0 - 0.01),
                  ProbeSet().pressure("high", [0.3, y1 + 0.01]), ProbeSet().front(bed_y=1e6)):
        with pytest.raises(ParameterError, match="outside the simulation's domain box"):
            probe.attach(sim, Every(dt=0.1))
        with pytest.raises(ParameterError, match="outside the simulation's domain box"):
            probe.sample(sim)
    ok = ProbeSet().level("mid", 0.3).pressure("bottom", [0.3, 0.02]).front("front")
    ok.attach(sim, Every(dt=0.1))
    assert len(ok.sample(sim)) == 2 + 3
