"""scripts/dahan_ghaleh_scale_viscosity.py: the cases change only the viscosity, by the
Reynolds ratio of a 1:100 Froude model, and the comparisons are the rows' relative
differences (no runs here)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from _scripts import load_script

S = load_script("dahan_ghaleh_scale_viscosity.py")

ROWS = S.dg._ROWS


def _rec(case: str, factor: float, label: str = "Q=600 dx=0.3") -> dict:
    return {"case": case, "label": label, **{k: factor * (i + 1.0) for i, k in enumerate(ROWS)}}


def test_the_cases_differ_in_viscosity_by_the_reynolds_ratio_of_the_scale() -> None:
    assert S.REYNOLDS_RATIO == pytest.approx(1000.0)
    (sp, nup), (sm, num) = S.CASES["proto"], S.CASES["model"]
    assert (sp, sm) == (1.0, 100.0) and nup == num == S.NU
    sf, nuf = S.CASES["model_froude"]
    sx, nux = S.CASES["proto_model"]
    assert sf == 100.0 and nuf == pytest.approx(S.NU / 1000.0)
    assert sx == 1.0 and nux == pytest.approx(S.NU * 1000.0)
    # the twin's Reynolds number: U L / nu with U ~ sqrt(scale), L ~ scale
    assert (1.0 / sf**1.5) / nuf == pytest.approx(1.0 / nup)


def test_differences_are_relative_and_the_worst_ignores_nan() -> None:
    base = _rec("proto", 1.0)
    rec = _rec("model", 1.02)
    rec["jet_length"] = math.nan
    d = S.differences(rec, base)
    assert set(d) == {*ROWS, "worst"}
    for k in ROWS[:-1]:
        assert d[k] == pytest.approx(0.02)
    assert math.isnan(d["jet_length"])
    assert d["worst"] == pytest.approx(0.02)
    assert math.isnan(S.differences({}, base)["worst"])
    zero = dict(base, toe_depth=0.0)
    assert math.isnan(S.differences(rec, zero)["toe_depth"])


def test_pairs_need_both_cases_and_compare_with_stored_runs_by_label() -> None:
    recs = [_rec("proto", 1.0), _rec("model", 1.01, "Q=600 dx=0.3 1:100")]
    stored = {"Q=600 dx=0.3": _rec("proto", 0.98)}
    p = S.pairs(recs, stored)
    assert list(p) == ["model vs proto (the rung's twin against its prototype, one machine)",
                       "proto vs the rung's stored run 'Q=600 dx=0.3'"]
    assert p[list(p)[0]]["worst"] == pytest.approx(0.01)
    assert p[list(p)[1]]["worst"] == pytest.approx(1.0 / 0.98 - 1.0)


def test_merge_combines_outputs_without_running(tmp_path: Path) -> None:
    a, b, out = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "out.json"
    a.write_text(json.dumps({"records": [_rec("model_froude", 1.0), _rec("proto", 1.0)]}))
    b.write_text(json.dumps({"records": [_rec("model", 1.03), _rec("proto_model", 1.03)]}))
    assert S.main(["--merge", str(a), str(b), "--out", str(out), "--results", str(tmp_path / "none.json")]) == 0
    data = json.loads(out.read_text())
    assert [r["case"] for r in data["records"]] == list(S.CASES)
    assert data["records"][1]["difference_from_proto"]["worst"] == pytest.approx(0.03)
    assert "stored_results" not in data
    assert data["cpu"] == "None"  # the test records name no CPU
    assert len(data["pairs"]) == 5


def test_it_asks_for_cases_or_a_merge() -> None:
    with pytest.raises(SystemExit):
        S.main([])
    with pytest.raises(SystemExit):
        S.main(["--case", "proto", "--merge", "x.json"])
