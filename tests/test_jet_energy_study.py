"""scripts/dahan_ghaleh_jet_energy.py: the section's particle Bernoulli head against the
section-mean state, on synthetic columns (no runs here)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from _scripts import load_script

J = load_script("dahan_ghaleh_jet_energy.py")

G, RHO = J.h1d.G, J.h1d.RHO
L0 = 0.1


def _column(n: int, bed: float, speed) -> tuple[np.ndarray, ...]:
    """n rows of three particles (at x = -l0, 0, l0) above the bed, hydrostatic pressure."""
    yy = bed + L0 * (np.arange(n) + 0.5)
    top = yy.max() + 0.5 * L0
    x = np.repeat([-L0, 0.0, L0], n)
    y = np.tile(yy, 3)
    u = np.asarray(speed(y), dtype=float) * np.ones_like(y)
    return x, y, u, np.zeros_like(y), RHO * G * (top - y)


def test_uniform_hydrostatic_flow_has_the_mean_state_head() -> None:
    x, y, u, v, p = _column(10, 5.0, lambda y: 3.0)
    r = J.section_sample(x, y, u, v, p, 0.0, 5.0, L0)
    assert r is not None
    assert r["depth"] == pytest.approx(1.0)
    assert r["velocity"] == pytest.approx(3.0)
    assert r["H_flux"] == pytest.approx(6.0 + 9.0 / (2 * G))
    assert r["H_mean_state"] == pytest.approx(r["H_flux"])
    assert r["p_low_head"] == pytest.approx(r["depth_above_low"])


def test_a_faster_surface_carries_more_energy_than_its_mean_state() -> None:
    # a sheared column (u grows with height): the flux-weighted head exceeds the mean state's
    x, y, u, v, p = _column(10, 0.0, lambda y: 10.0 + 5.0 * y)
    r = J.section_sample(x, y, u, v, p, 0.0, 0.0, L0)
    assert r is not None
    assert r["H_flux"] > r["H_mean_state"] + 0.05
    assert r["speed_high"] > r["speed_low"]


def test_no_particles_or_no_forward_flow_gives_none_and_the_jet_has_no_bed() -> None:
    x, y, u, v, p = _column(4, 0.0, lambda y: -1.0)
    assert J.section_sample(x, y, u, v, p, 0.0, 0.0, L0) is None
    assert J.section_sample(x, y, -u, v, p, 5.0, 0.0, L0) is None
    r = J.section_sample(x, y, -u, v, p, 0.0, None, L0)
    assert r is not None and "H_mean_state" not in r
    st = J.stations(J.geo.DEFAULT, 10.0)
    xs = [v[0] for v in st.values()]
    assert xs == sorted(xs)
    assert st["jet"][1] is None and all(b is not None for k, (_, b) in st.items() if k != "jet")
    assert st["bucket_floor"][1] == pytest.approx(J.geo.DEFAULT.bucket_invert_elevation)
    assert math.isfinite(st["toe"][0])


def test_the_1d_energy_line_falls_along_the_stations_and_is_nan_past_the_lip() -> None:
    st = J.stations(J.geo.DEFAULT, 10.0)
    e = J.one_d_energy_at({k: v[0] for k, v in st.items()})
    line = [e[k] for k in ("toe", "transition_start", "chute_middle", "bucket_floor", "before_lip")]
    assert all(a > b for a, b in zip(line, line[1:]))  # friction only takes energy out
    assert math.isnan(e["jet"])
    assert e["bucket_floor"] == pytest.approx(J.h1d.one_d_check(10.0)["bucket_energy_elevation"], abs=1e-6)


def test_refresh_recomputes_the_derived_fields_without_a_run(tmp_path: Path) -> None:
    import json
    st = J.stations(J.geo.DEFAULT, 10.0)
    rec = {"spacing": 0.3, "sections": {k: {"x": x, "bed": b, "H_flux": 1040.0 - i} for i, (k, (x, b)) in enumerate(st.items())}}
    out = tmp_path / "s.json"
    out.write_text(json.dumps({"records": [rec]}))
    assert J.main(["--refresh", "--out", str(out)]) == 0
    r = json.loads(out.read_text())["records"][0]
    assert r["loss_toe_to_before_lip"]["2d_H_flux"] == pytest.approx(4.0)
    assert r["loss_toe_to_before_lip"]["1d"] > 0
    with pytest.raises(SystemExit):
        J.main(["--out", str(out)])


def test_eddy_viscosity_is_read_at_the_bed_layer_the_top_and_on_average() -> None:
    x, y, u, v, p = _column(6, 5.0, lambda y: 3.0)
    nut = 0.01 * (y - 5.0)  # grows with the height above the bed
    r = J.section_sample(x, y, u, v, p, 0.0, 5.0, L0, nut)
    assert r is not None
    assert r["nut_low"] == pytest.approx(0.01 * 0.5 * L0)
    assert r["nut_high"] == pytest.approx(0.01 * 5.5 * L0)
    assert r["nut_mean"] == pytest.approx(0.01 * 3.0 * L0)
    assert "nut_low" not in J.section_sample(x, y, u, v, p, 0.0, 5.0, L0)
