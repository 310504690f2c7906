"""Dahan Ghaleh 2D rung: set-up, Froude scaling of the set-up and the measurement helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wcmps.benchmarks.dahan_ghaleh import case
from wcmps.benchmarks.dahan_ghaleh import geometry as geo
from wcmps.benchmarks.dahan_ghaleh import hydraulics1d as h1d
from wcmps.scene import Kind


def test_rand_pool_length_matches_the_formula() -> None:
    q, drop = 10.0, 2.0
    D = q * q / (9.81 * drop**3)
    assert case.rand_pool_length(q, drop) == pytest.approx(4.30 * D**0.27 * drop)
    # dimensionless in D: a Froude model gives the same length / scale
    s = 100.0
    assert case.rand_pool_length(q / s**1.5, drop / s) == pytest.approx(case.rand_pool_length(q, drop) / s)


def test_nappe_fit_recovers_an_analytic_parabola() -> None:
    x_lip, z_lip, floor, l0 = 100.0, 1022.0, 1018.0, 0.1
    x = x_lip + np.linspace(0.25, 40.0, 80)
    xr = x - x_lip
    y = z_lip + 0.6 * xr - 0.03 * xr**2            # apex 3.0 m above the lip at 10 m
    y = np.where(y > floor + 3 * l0, y, np.nan)   # the solver only sees the airborne part
    length, height = case._fit_nappe(x, y, x_lip, z_lip, floor, l0)
    root = (0.6 + math.sqrt(0.36 + 4 * 0.03 * 4.0)) / (2 * 0.03)
    assert length == pytest.approx(root, rel=1e-9)
    assert height == pytest.approx(3.0, rel=1e-9)
    # too few airborne points: no landing, NaN (never a made-up number)
    length, height = case._fit_nappe(x[:3], y[:3], x_lip, z_lip, floor, l0)
    assert math.isnan(length) and math.isnan(height)


def test_jet_takeoff_recovers_a_ballistic_flight_and_its_length() -> None:
    x_lip, z_lip, floor, l0, g = 100.0, 1022.0, 1018.0, 0.1, 9.81
    theta, V = math.radians(36.0), 17.5
    xr = np.linspace(0.25, 40.0, 160)
    y = z_lip + xr * math.tan(theta) - g * xr**2 / (2 * V**2 * math.cos(theta) ** 2)
    y = np.where(y > floor + 3 * l0, y, np.nan)
    th, v = case.jet_takeoff(x_lip + xr, y, x_lip, floor, l0, g)
    assert th == pytest.approx(theta, rel=1e-9) and v == pytest.approx(V, rel=1e-9)
    # the fitted length is the ballistic length of that take-off (the jet table's premise)
    length, _ = case._fit_nappe(x_lip + xr, y, x_lip, z_lip, floor, l0)
    assert length == pytest.approx(h1d.jet_ballistic(V, theta, z_lip - floor, g=g)["length"], rel=1e-9)
    # a faster or steeper take-off throws farther
    assert h1d.jet_ballistic(V * 1.05, theta, 4.0)["length"] > h1d.jet_ballistic(V, theta, 4.0)["length"]
    # nothing airborne: NaN, not a number made up
    th, v = case.jet_takeoff(x_lip + xr[:3], y[:3], x_lip, floor, l0, g)
    assert math.isnan(th) and math.isnan(v)


def test_model_scale_setup_is_the_prototype_divided_by_the_scale() -> None:
    proto = case.setup(discharge=600.0, spacing=1.0, threads=1)
    model = case.setup(discharge=600.0, spacing=1.0, scale=100.0, threads=1)
    assert proto.n_active == model.n_active
    kp, km = proto.view("kind"), model.view("kind")
    np.testing.assert_array_equal(kp, km)
    np.testing.assert_allclose(model.view("x") * 100.0, proto.view("x"), rtol=0, atol=1e-9)
    np.testing.assert_allclose(model.view("y") * 100.0, proto.view("y"), rtol=0, atol=1e-9)
    # velocities (inflow buffer) scale by sqrt(scale), the sound speed too
    inflow = kp == Kind.INFLOW
    assert np.any(inflow)
    np.testing.assert_allclose(model.view("u")[inflow] * 10.0, proto.view("u")[inflow], rtol=1e-12)
    assert model.params.sound_speed * 10.0 == pytest.approx(proto.params.sound_speed, rel=1e-12)
    # the start-up gravity ramp is a time: prototype / sqrt(scale)
    assert proto.params.gravity_ramp == pytest.approx(case.START_RAMP)
    assert model.params.gravity_ramp * 10.0 == pytest.approx(proto.params.gravity_ramp, rel=1e-12)
    # the inlet delivers q = Q / 60 (prototype) within one lattice row of rounding
    q_proto = proto.inlets[0].discharge(proto.params.spacing)  # type: ignore[attr-defined]
    assert q_proto == pytest.approx(600.0 / 60.0, rel=0.05)


def test_setup_puts_the_reservoir_at_the_1d_level_and_rejects_a_bad_scale() -> None:
    sim = case.setup(discharge=461.0, spacing=0.5, threads=1)
    f = sim.view("kind") == Kind.FLUID
    top = float(sim.view("y")[f].max()) + 0.25
    level = case.h1d.reservoir_level(461.0 / 60.0)
    assert abs(top - level) <= 0.5
    x_lip = geo.stations(geo.DEFAULT)["lip"]
    assert float(sim.view("x")[f].max()) < geo.stations(geo.DEFAULT)["crest_end"] < x_lip
    with pytest.raises(ValueError, match="scale"):
        case.setup(scale=0.5)


def _jet_curve(label: str, k: float) -> dict:
    return {"label": label, "x": [0.0, 1.0], "y": [k, k + 1.0], "style": "line"}


def test_the_jet_figure_splits_into_the_resolution_study_and_the_discharges() -> None:
    """27 curves in one panel (three per run, two references per discharge) were unreadable:
    the figure is regrouped into the 600 m3/s resolution study and the three discharges at
    the spacing they share, every curve the old figure's own."""
    runs = ["Q=600 dx=0.4", "Q=600 dx=0.3", "Q=600 dx=0.1", "Q=600 dx=0.3 1:100", "Q=461 dx=0.3", "Q=904 dx=0.3"]
    curves = [_jet_curve(f"{r} {n}", i) for i, r in enumerate(runs) for n in ("lower", "upper", "centreline")]
    curves += [_jet_curve(f"Q={q} {n} (1D lip state)", q) for q in (461, 600, 904)
               for n in ("USBR", "ballistic lower")]
    old = {"id": "jet", "kind": "line", "title": case.JET_TITLE_ALL, "xlabel": "x", "ylabel": "y", "curves": curves,
           "hlines": [{"y": -4.0, "label": "pool floor"}]}
    other = {"id": "sigma", "kind": "line", "curves": []}
    out = case.split_jet_plot([other, old])
    assert [p["id"] for p in out] == ["sigma", "jet", "jet_discharge"]
    labels = {p["id"]: [c["label"] for c in p["curves"]] for p in out[1:]}
    assert labels["jet"] == ["Q=600 dx=0.4 centreline", "Q=600 dx=0.3 centreline", "Q=600 dx=0.1 centreline",
                             "Q=600 dx=0.3 1:100 centreline", "Q=600 dx=0.1 lower", "Q=600 dx=0.1 upper",
                             "Q=600 USBR (1D lip state)", "Q=600 ballistic lower (1D lip state)"]
    assert labels["jet_discharge"][:4] == ["Q=461 dx=0.3 lower", "Q=461 dx=0.3 upper", "Q=461 USBR (1D lip state)",
                                           "Q=461 ballistic lower (1D lip state)"]
    assert len(labels["jet_discharge"]) == 12 and "0.3 m" in out[2]["title"]
    assert all(p["hlines"] == old["hlines"] and p["kind"] == "line" for p in out[1:])
    by_label = {c["label"]: c for c in curves}
    assert all(c is by_label[c["label"]] for p in out[1:] for c in p["curves"])  # regrouped, not recomputed
    assert case.split_jet_plot(out) == out  # already split: unchanged
    one = case.split_jet_plot([dict(old, curves=[c for c in curves if c["label"].startswith("Q=600 dx=0.4")
                                                  or c["label"].startswith("Q=600 USBR")])])
    assert [p["id"] for p in one] == ["jet"]  # one discharge (the quick level): no discharge panel
    with pytest.raises(ValueError, match="unexpected curve"):
        case.split_jet_plot([dict(old, curves=curves + [_jet_curve("something else", 0)])])


def test_rederive_splits_a_stored_jet_figure() -> None:
    result = {"plots": [{"id": "jet", "kind": "line", "title": case.JET_TITLE_ALL,
                         "curves": [_jet_curve("Q=600 dx=0.4 lower", 0), _jet_curve("Q=600 dx=0.4 upper", 1),
                                    _jet_curve("Q=600 dx=0.4 centreline", 2)]}]}
    out = case.rederive(result)
    assert out is result and result["plots"][0]["title"] != case.JET_TITLE_ALL
