"""Dahan Ghaleh spillway: reconstructed geometry and the independent 1D hydraulic check.

The modules are loaded by file path (the ``wcmps`` package need not be installed)."""

from __future__ import annotations

import importlib.util
import math
import sys
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest

_DIR = Path(__file__).resolve().parents[1] / "benchmarks" / "dahan_ghaleh"


def _load(name: str, filename: str):
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, _DIR / filename)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


geo = _load("dg_geometry", "geometry.py")
hyd = _load("dg_hydraulics1d", "hydraulics1d.py")

G0 = geo.DEFAULT
TH = math.atan(2.0 / 3.0)


# ---------------------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------------------
def _segments(poly):
    a, b = poly[:-1], poly[1:]
    d = b - a
    L = np.hypot(d[:, 0], d[:, 1])
    return a, b, d, L


def test_profile_is_continuous_and_matches_the_analytic_bed():
    p = geo.profile(G0)
    assert p.ndim == 2 and p.shape[1] == 2 and np.all(np.isfinite(p))
    _, _, d, L = _segments(p)
    assert np.all(L > 0), "no repeated vertices"
    # x never decreases: the profile runs upstream -> downstream
    assert np.all(d[:, 0] >= -1e-12)
    # every vertex that is not on a vertical face lies on the analytic bed
    vert = np.zeros(len(p), dtype=bool)
    vx = np.abs(d[:, 0]) < 1e-12
    vert[:-1] |= vx
    vert[1:] |= vx
    z = geo.bed_elevation(G0, p[~vert, 0])
    np.testing.assert_allclose(z, p[~vert, 1], atol=1e-9)
    # piece joints coincide
    pcs = list(geo.profile_pieces(G0).values())
    for a, b in zip(pcs[:-1], pcs[1:]):
        np.testing.assert_array_equal(a[-1], b[0])


def test_fluid_is_on_the_left_of_the_bed():
    p = geo.profile(G0, spacing=0.1)
    a, b, d, L = _segments(p)
    m = 0.5 * (a + b)
    nrm = np.column_stack([-d[:, 1], d[:, 0]]) / L[:, None]
    eps = 1e-4
    wet = m + eps * nrm
    dry = m - eps * nrm
    assert np.all(wet[:, 1] > geo.bed_elevation(G0, wet[:, 0]) - 1e-9)
    assert np.all(dry[:, 1] < geo.bed_elevation(G0, dry[:, 0]) + 1e-9)


def test_tangent_joints_and_designed_corners():
    st = geo.stations(G0)
    tangent = ["crest_start", "transition_start", "chute_start", "bucket_start",
               "bucket_end"]
    h = 1e-7
    for k in tangent:
        x = st[k]
        a0, a1 = geo.bed_angle(G0, np.array([x - h, x + h]))
        assert abs(a0 - a1) < 1e-5, k
        z0, z1 = geo.bed_elevation(G0, np.array([x - h, x + h]))
        assert abs(z0 - z1) < 1e-5, k
    # polyline turning angles: small everywhere except the designed sharp corners
    p = geo.profile(G0)
    _, _, d, _ = _segments(p)
    ang = np.arctan2(d[:, 1], d[:, 0])
    turn = np.degrees(np.abs(np.angle(np.exp(1j * np.diff(ang)))))
    big = p[1:-1][turn > 1.0 + 1e-6]
    expected = [(st["weir_upstream_face"], G0.reservoir_bed_elevation),
                (st["crest_end"], G0.crest_elevation), (st["weir_toe"], G0.toe_elevation),
                (st["lip"], G0.lip_elevation), (st["pool_start"], G0.pool_floor_elevation)]
    assert len(big) == len(expected)
    for (x, y), e in zip(big, expected):
        assert abs(x - e[0]) < 1e-9 and abs(y - e[1]) < 1e-9
    # sharpest corner: the lip (reverse slope up, then the vertical lip face down)
    assert turn.max() == pytest.approx(90.0 + math.degrees(TH), abs=1e-6)


def test_transition_parabola_and_chute():
    st = geo.stations(G0)
    x0 = st["transition_start"]
    assert math.isclose(G0.transition_length, 11.111, abs_tol=1e-3)
    assert math.isclose(G0.transition_drop, 3.7037, abs_tol=1e-4)
    assert math.isclose(st["chute_start"] - x0, 100.0 / 9.0, rel_tol=1e-12)
    u = np.linspace(0.0, G0.transition_length, 57)
    z = geo.bed_elevation(G0, x0 + u)
    np.testing.assert_allclose(G0.toe_elevation - z, 0.03 * u * u, atol=1e-10)
    # slope of the parabola at its end = the 3H:2V chute
    a_end = geo.bed_angle(G0, np.array([st["chute_start"] - 1e-9]))[0]
    assert math.isclose(math.tan(a_end), 2.0 / 3.0, rel_tol=1e-6)
    xs = np.linspace(st["chute_start"], st["bucket_start"], 11)
    np.testing.assert_allclose(np.diff(geo.bed_elevation(G0, xs)) / np.diff(xs), -2.0 / 3.0,
                               rtol=1e-10)
    # curvature of the convex transition
    k0 = geo.bed_curvature(G0, np.array([x0 + 1e-9]))[0]
    assert math.isclose(k0, -0.06, rel_tol=1e-6)


def test_bucket_invert_radius_and_lip():
    st = geo.stations(G0)
    pcs = geo.profile_pieces(G0, spacing=0.05)
    b = pcs["bucket"]
    xc, zc = st["bucket_floor"], 1020.0 + 7.0
    np.testing.assert_allclose(np.hypot(b[:, 0] - xc, b[:, 1] - zc), 7.0, atol=1e-10)
    assert math.isclose(geo.bed_elevation(G0, np.array([xc]))[0], 1020.0, abs_tol=1e-12)
    xs = np.linspace(st["bucket_start"], st["bucket_end"], 2001)
    assert geo.bed_elevation(G0, xs).min() >= 1020.0 - 1e-12
    np.testing.assert_allclose(geo.bed_curvature(G0, xs[1:-1]), 1.0 / 7.0)
    # the arc is tangent to the 3H:2V chute and to the 2V:3H reverse slope
    z_t = 1020.0 + 7.0 * (1.0 - math.cos(TH))
    assert math.isclose(geo.bed_elevation(G0, np.array([st["bucket_start"]]))[0], z_t,
                        abs_tol=1e-9)
    assert math.isclose(geo.bed_elevation(G0, np.array([st["bucket_end"]]))[0], z_t,
                        abs_tol=1e-9)
    assert math.isclose(st["bucket_end"] - st["bucket_floor"], 7.0 * math.sin(TH), rel_tol=1e-12)
    # lip near 1022 m: 4.0 m above the 1018 m pool floor
    assert math.isclose(G0.lip_elevation, 1022.0, abs_tol=0.05)
    assert math.isclose(G0.lip_elevation - G0.pool_floor_elevation, 4.0, abs_tol=1e-12)
    zr = geo.bed_elevation(G0, np.array([st["bucket_end"], st["lip"]]))
    assert math.isclose((zr[1] - zr[0]) / (st["lip"] - st["bucket_end"]), 2.0 / 3.0, rel_tol=1e-9)
    assert pcs["pool_floor"][0, 1] == 1018.0 and pcs["pool_floor"][-1, 1] == 1018.0


def test_fillet_builder_reproduces_the_bucket():
    st = geo.stations(G0)
    # intersection of the chute line and the reverse-slope line
    xa, za = st["chute_start"], geo.bed_elevation(G0, np.array([st["chute_start"]]))[0]
    xb, zb = st["lip"], G0.lip_elevation
    # za - s (x - xa) = zb + s (x - xb), s = 2/3
    s = 2.0 / 3.0
    xv = (za - zb + s * xa + s * xb) / (2.0 * s)
    zv = za - s * (xv - xa)
    f = geo.fillet_arc((xv, zv), (1.5, -1.0), (1.5, 1.0), 7.0)
    b = geo.bucket_arc((st["bucket_floor"], 1020.0), 7.0, TH, TH)
    assert f.shape == b.shape
    np.testing.assert_allclose(f, b, atol=1e-9)


def test_spacing_controls_curve_discretisation():
    for sp in (0.5, 0.1, 0.02):
        pcs = geo.profile_pieces(G0, spacing=sp)
        for name in ("nose", "transition", "bucket"):
            _, _, _, L = _segments(pcs[name])
            assert L.max() <= 0.5 * sp + 1e-12, (name, sp)
    # without spacing: arcs at <= 1 degree
    _, _, d, _ = _segments(geo.profile_pieces(G0)["bucket"])
    ang = np.arctan2(d[:, 1], d[:, 0])
    assert np.degrees(np.abs(np.diff(ang))).max() <= 1.0 + 1e-9


def test_scaled_geometry_is_exactly_one_over_scale():
    m = geo.scaled(G0, 100.0)
    assert m.scale == 100.0
    for sp in (None, 0.1):
        pp = geo.profile(G0, spacing=sp)
        pm = geo.profile(m, spacing=None if sp is None else sp / 100.0)
        assert pp.shape == pm.shape
        np.testing.assert_allclose(pm, pp / 100.0, rtol=1e-13, atol=0)
    sp_, sm_ = geo.stations(G0), geo.stations(m)
    for k in sp_:
        assert math.isclose(sm_[k], sp_[k] / 100.0, rel_tol=1e-13, abs_tol=1e-15)
    x = np.linspace(0.0, sp_["pool_end"], 777)
    np.testing.assert_allclose(geo.bed_elevation(m, x / 100.0), geo.bed_elevation(G0, x) / 100.0,
                               rtol=1e-13)
    np.testing.assert_allclose(geo.chainage(m, x / 100.0), geo.chainage(G0, x) / 100.0,
                               rtol=1e-12, atol=1e-13)
    assert m.transition_coefficient == pytest.approx(3.0)
    back = geo.scaled(m, 0.01)
    for f in fields(G0):
        assert getattr(back, f.name) == pytest.approx(getattr(G0, f.name), rel=1e-13)


def test_chainage_is_the_flow_path_length():
    st = geo.station_table(G0)
    x = np.linspace(0.0, st["pool_end"]["x"], 5001)
    s = geo.chainage(G0, x)
    assert s[0] == 0.0 and np.all(np.diff(s) >= 0)
    # compare with the length of a finely discretised profile, vertical faces excluded
    p = geo.profile(G0, spacing=0.002)
    _, _, d, L = _segments(p)
    L = np.where(np.abs(d[:, 0]) < 1e-12, 0.0, L)
    assert math.isclose(L.sum(), st["pool_end"]["chainage"], rel_tol=2e-6)
    # the chute + bucket + lip reach lies in the paper's low-sigma chainage 110-140 m
    assert 109.0 <= st["chute_start"]["chainage"] <= 111.0
    assert 135.0 <= st["lip"]["chainage"] <= 140.0
    ds = st["bucket_start"]["chainage"] - st["chute_start"]["chainage"]
    dx = st["bucket_start"]["x"] - st["chute_start"]["x"]
    assert math.isclose(ds, dx / math.cos(TH), rel_tol=1e-12)


def test_reservoir_polygon():
    level = hyd.reservoir_level(hyd.DESIGN_Q)
    assert math.isclose(level - G0.crest_elevation, 2.778, abs_tol=1e-3)
    poly = geo.reservoir_polygon(G0, level, spacing=0.01)
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert area > 0, "counter-clockwise"
    xe = geo.stations(G0)["crest_end"]
    assert math.isclose(x.max(), xe) and math.isclose(y.max(), level) and x.min() == 0.0
    xs = np.linspace(0.0, xe, 400001)
    exact = np.trapezoid(level - geo.bed_elevation(G0, xs), xs)
    assert math.isclose(area, exact, rel_tol=1e-5)
    # a level below the crest ends on the upstream face / nose
    low = geo.reservoir_polygon(G0, G0.crest_elevation - 1.0)
    assert low[:, 0].max() == pytest.approx(G0.reservoir_length)
    assert low[:, 1].max() == pytest.approx(G0.crest_elevation - 1.0)
    with pytest.raises(ValueError):
        geo.reservoir_polygon(G0, G0.reservoir_bed_elevation - 0.1)


def test_assumption_table_matches_the_defaults():
    names = [a.name for a in geo.ASSUMPTIONS]
    assert len(names) == len(set(names))
    field_names = {f.name for f in fields(G0)}
    for a in geo.ASSUMPTIONS:
        assert a.source_or_reasoning.split("]")[0] in (
            "[paper", "[SPEC", "[derived", "[assumed", "[derived, weak"), a.name
        if a.name in field_names:
            assert getattr(G0, a.name) == pytest.approx(a.value), a.name
    md = geo.assumptions_markdown()
    assert md.count("\n") == len(geo.ASSUMPTIONS) + 2
    assert "crest_elevation" in md and "|---|" in md
    byname = {a.name: a.value for a in geo.ASSUMPTIONS}
    assert byname["weir_coefficient"] == pytest.approx(hyd.WEIR_C, abs=1e-3)
    assert byname["manning_n"] == 0.014 and byname["vapour_pressure"] == hyd.P_VAPOUR


def test_derived_dimensions_are_reproduced():
    # crest elevation: bucket-floor velocity 18.12 m/s at q = 10 with n = 0.014
    zc = hyd.derive_crest_elevation(G0, ds=0.1)
    assert abs(zc - G0.crest_elevation) < 0.05
    # transfer channel: chute start at chainage 110 m
    assert abs(hyd.derive_transfer_channel_length(G0) - G0.transfer_channel_length) < 0.5
    sv = geo.short_channel_variant()
    assert abs(hyd.derive_crest_elevation(sv, ds=0.1) - sv.crest_elevation) < 0.05
    # drop below the crest: E_toe(1.10 m, 9.10 m/s) - H(600)
    e_toe = 1.10 + 9.10 ** 2 / (2 * 9.81)
    assert math.isclose(e_toe - hyd.weir_head(10.0), G0.drop_height, abs_tol=0.02)


def test_package_import_uses_the_relative_import():
    import importlib

    name = "dg_pkg_dahan_ghaleh"
    spec = importlib.util.spec_from_file_location(
        name, _DIR / "__init__.py", submodule_search_locations=[str(_DIR)])
    pkg = importlib.util.module_from_spec(spec)
    sys.modules[name] = pkg
    try:
        spec.loader.exec_module(pkg)
        h = importlib.import_module(name + ".hydraulics1d")
        assert h._geo.__name__ == name + ".geometry"
        assert h.one_d_check(10.0, ds=0.2)["bucket_velocity"] == pytest.approx(18.12, rel=0.01)
    finally:
        for k in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
            del sys.modules[k]


def test_invalid_geometry_is_rejected():
    with pytest.raises(ValueError):
        replace(G0, crest_elevation=1025.0)
    with pytest.raises(ValueError):
        replace(G0, lip_elevation=1021.0)
    with pytest.raises(ValueError):
        replace(G0, bucket_radius=-1.0)
    with pytest.raises(ValueError):
        geo.scaled(G0, 0.0)


# ---------------------------------------------------------------------------------------
# 1D hydraulics
# ---------------------------------------------------------------------------------------
def test_weir_and_spec_consistency_numbers():
    assert hyd.WEIR_C == pytest.approx(1.659, abs=1e-3)
    assert hyd.weir_head(10.0) == pytest.approx(3.31, abs=0.01)
    assert hyd.weir_head(15.07) == pytest.approx(4.35, abs=0.01)
    assert hyd.weir_head(7.68) == pytest.approx(2.778, abs=1e-3)
    # bucket floor 0.55 m at 18.12 m/s: Fr 7.8, E 17.28 m, centrifugal 25.9 kPa
    assert 18.12 / math.sqrt(9.81 * 0.55) == pytest.approx(7.80, abs=0.01)
    assert 0.55 + 18.12 ** 2 / (2 * 9.81) == pytest.approx(17.28, abs=0.01)
    assert 1000.0 * 10.0 * 18.12 / 7.0 == pytest.approx(25.9e3, rel=0.01)
    # parabola = USBR y = x^2/(4 K E) with K = 1.5, E = 5.56 m
    assert 1.0 / (4.0 * 1.5 * 0.03) == pytest.approx(5.56, abs=0.01)
    assert hyd.P_ATM_SITE == pytest.approx(89.44e3, rel=1e-3)
    assert hyd.standard_atmosphere_pressure(0.0) == pytest.approx(101325.0)
    assert hyd.cavitation_index(0.0, 10.0, p_atm=100000.0) == pytest.approx(
        (100000.0 - 2330.0) / 50000.0)


def test_jets_from_the_spec_lip_state():
    u = hyd.jet_usbr(0.6, 16.54, TH, 4.0, K=0.9)
    assert u["length"] == pytest.approx(29.1, rel=0.01)
    assert u["length"] == pytest.approx(29.14, abs=0.01)
    b = hyd.jet_ballistic(16.54, TH, 4.0)
    assert b["length"] == pytest.approx(30.8, rel=0.01)
    # the trajectory passes through the landing point and peaks at the stated height
    j = hyd.jet_trajectories(0.6, 16.54, G0)
    end = j["usbr_path"][-1]
    assert end[1] == pytest.approx(1018.0, abs=1e-9)
    assert end[0] - j["lip_x"] == pytest.approx(u["length"])
    assert j["usbr_path"][:, 1].max() - 1022.0 == pytest.approx(u["height"], rel=1e-3)
    for name in ("lower", "centre", "upper"):
        assert j[f"ballistic_{name}_path"][-1, 1] == pytest.approx(1018.0, abs=1e-9)
    assert (j["ballistic_lower"]["length"] < j["ballistic_centre"]["length"]
            < j["ballistic_upper"]["length"])


def test_design_report_values_table():
    rows = hyd.design_report_values()
    assert [r["row"] for r in rows] == [1, 2, 3, 4, 5, 6]
    dv = {r["key"]: (r["design_report"], r["paper_wcmps"], r["paper_error_percent"])
          for r in rows}
    assert dv["toe_depth"] == (1.10, 1.191, 8.1)
    assert dv["toe_velocity"] == (9.10, 8.42, 7.47)
    assert dv["bucket_depth"] == (0.55, 0.59, 6.78)
    assert dv["bucket_velocity"] == (18.12, 16.84, 7.06)
    assert dv["bucket_froude"] == (7.8, 6.93, 11.1)
    assert dv["jet_length"] == (29.1, 25.55, 12.9)


@pytest.fixture(scope="module")
def check600():
    return hyd.one_d_check(10.0, G0, 0.014)


def test_one_d_check_reproduces_the_design_report(check600):
    r = check600
    assert not r["choked"]
    # predicted (not calibrated): toe and lip states, jets
    assert r["toe_depth"] == pytest.approx(1.10, rel=0.03)
    assert r["toe_velocity"] == pytest.approx(9.10, rel=0.03)
    assert r["lip_depth"] == pytest.approx(0.6, rel=0.03)
    assert r["lip_velocity"] == pytest.approx(16.54, rel=0.02)
    assert r["jet_length"] == pytest.approx(29.1, rel=0.03)
    assert r["jet_length_ballistic"] == pytest.approx(30.8, rel=0.03)
    # calibrated through the crest elevation (bucket-floor velocity) -> tight
    assert r["bucket_velocity"] == pytest.approx(18.12, rel=0.01)
    assert r["bucket_depth"] == pytest.approx(0.55, rel=0.02)
    assert r["bucket_froude"] == pytest.approx(7.8, rel=0.02)
    assert r["head"] == pytest.approx(3.31, abs=0.01)
    # bucket pressure = hydrostatic + rho q V / R (25.9 kPa centrifugal)
    assert r["bucket_pressure"] == pytest.approx(
        1000 * 9.81 * r["bucket_depth"] + 1000 * 10.0 * r["bucket_velocity"] / 7.0, rel=1e-9)
    assert r["bucket_energy_elevation"] == pytest.approx(1037.28, abs=0.05)
    for k in ("toe_depth", "toe_velocity", "bucket_depth", "bucket_velocity", "bucket_froude",
              "jet_length", "jet_length_ballistic", "jet_height", "lip_depth", "lip_velocity"):
        assert isinstance(r[k], float) and math.isfinite(r[k]), k


def test_one_d_profile_is_physically_ordered(check600):
    p = check600["profile"]
    st = geo.stations(G0)
    x = p["x"]
    assert np.all(np.diff(p["chainage"]) > 0)
    assert np.all(np.diff(p["energy_elevation"]) <= 1e-12), "energy only decreases"
    chute = (x >= st["chute_start"]) & (x <= st["bucket_start"])
    assert chute.sum() > 50
    assert np.all(np.diff(p["depth"][chute]) < 0)
    assert np.all(np.diff(p["velocity"][chute]) > 0)
    # the velocity peaks in the bucket, just upstream of the invert (friction > slope there)
    i_max = int(np.argmax(p["velocity"]))
    assert st["bucket_start"] < x[i_max] <= st["bucket_floor"]
    assert np.all(p["froude"] > 1.0), "supercritical from toe to lip"
    assert np.all(p["bed_pressure"] > 0), "no negative pressure (as in the paper)"
    q = 10.0
    np.testing.assert_allclose(p["depth"] * p["velocity"], q, rtol=1e-12)
    # specific energy consistent with the total head
    np.testing.assert_allclose(p["z_bed"] + p["specific_energy"], p["energy_elevation"],
                               atol=1e-8)
    # the lowest cavitation index is in the paper's 110-140 m chainage reach
    assert 110.0 <= check600["min_sigma_chainage"] <= 140.0


def test_trends_with_discharge():
    rows = hyd.results_table()
    assert [round(r["q"], 2) for r in rows] == [7.68, 10.0, 15.07]
    for a, b in zip(rows[:-1], rows[1:]):
        assert b["jet_length"] > a["jet_length"]
        assert b["jet_length_ballistic"] > a["jet_length_ballistic"]
        assert b["jet_height"] > a["jet_height"]
        assert b["toe_depth"] > a["toe_depth"]
        assert b["bucket_depth"] > a["bucket_depth"]
        assert b["bucket_pressure"] > a["bucket_pressure"]
        assert b["head"] > a["head"]
        assert not b["choked"]
    md = hyd.results_markdown()
    assert "461 m3/s" in md and "904 m3/s" in md


def test_model_scale_gives_the_same_prototype_numbers(check600):
    s = 100.0
    m = geo.scaled(G0, s)
    r = hyd.one_d_check(10.0 / s ** 1.5, m, 0.014 / s ** (1.0 / 6.0))
    for k in ("toe_depth", "bucket_depth", "lip_depth", "jet_length", "jet_length_ballistic",
              "jet_height"):
        assert r[k] * s == pytest.approx(check600[k], rel=1e-8), k
    for k in ("toe_velocity", "bucket_velocity", "lip_velocity"):
        assert r[k] * math.sqrt(s) == pytest.approx(check600[k], rel=1e-8), k
    assert r["bucket_froude"] == pytest.approx(check600["bucket_froude"], rel=1e-8)


def test_start_and_drop_options():
    base = hyd.one_d_check(10.0)
    wh = hyd.one_d_check(10.0, start="weir_head")
    assert wh["toe_depth"] < base["toe_depth"]          # no crest loss -> more energy
    assert wh["toe_depth"] == pytest.approx(1.10, abs=0.01)
    rd = hyd.one_d_check(10.0, drop_loss="rand")
    assert rd["toe_depth"] == pytest.approx(1.197, abs=0.002)   # Rand 1955, ~paper WC-MPS 1.191
    assert rd["toe_velocity"] == pytest.approx(8.35, abs=0.01)
    assert rd["bucket_velocity"] < base["bucket_velocity"]
    with pytest.raises(ValueError):
        hyd.one_d_check(10.0, start="nope")
    # a rougher bed slows the flow; friction is a parameter, not tuned per quantity
    rough = hyd.one_d_check(10.0, n_manning=0.018)
    assert rough["bucket_velocity"] < base["bucket_velocity"]
    assert rough["jet_length"] < base["jet_length"]


def test_jet_and_weir_helpers_refuse_impossible_input_and_keep_nan() -> None:
    """An audit: weir_head(-1) returned a complex number, jet_ballistic(0, ...) divided by zero
    and a landing level above the path's apex raised 'math domain error'."""
    with pytest.raises(ValueError, match="q >= 0"):
        hyd.weir_head(-1.0)
    assert math.isnan(hyd.weir_head(math.nan))
    with pytest.raises(ValueError, match="V > 0"):
        hyd.jet_ballistic(0.0, 0.5, 4.0)
    assert math.isnan(hyd.jet_ballistic(math.nan, 0.5, 4.0)["length"])
    assert math.isnan(hyd.jet_ballistic(5.0, 0.5, -100.0)["length"])  # the pool floor above the apex
    j = hyd.jet_ballistic(10.0, 0.5, 4.0)
    assert j["length"] > j["x_top"] > 0.0
