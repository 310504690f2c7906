"""scripts/dahan_ghaleh_wall_roughness.py: its arguments, what it hands the rung's run_one
and how it merges records (the rung's run replaced by a stub: no runs here)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from wcmps import roughness_from_manning

from _scripts import load_script

W = load_script("dahan_ghaleh_wall_roughness.py")


@pytest.fixture
def calls(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """Replaces the rung's run_one by a stub that records its arguments and returns rows
    whose errors grow with the spacing."""
    seen: list[dict[str, Any]] = []

    def fake(discharge: float, spacing: float, t_end: float, **kw: Any) -> dict[str, Any]:
        seen.append({"discharge": discharge, "spacing": spacing, "t_end": t_end, **kw})
        r: dict[str, Any] = {"label": f"dx={spacing}", "spacing": spacing, "wall_s": 1.0}
        for i, k in enumerate(W.dg._ROWS):
            r[k] = 1.0 + i
            r[f"{k}_error"] = 0.01 * (i + 1) * spacing
        r["jet_takeoff_velocity"] = 18.0
        return r

    monkeypatch.setattr(W.dg, "run_one", fake)
    return seen


def test_smooth_walls_with_the_papers_turbulence(calls: list[dict[str, Any]], tmp_path: Path) -> None:
    out = tmp_path / "t.json"
    assert W.main(["--spacing", "0.3", "--manning", "0", "--smagorinsky", "0.15", "--out", str(out)]) == 0
    assert len(calls) == 1
    c = calls[0]
    assert (c["discharge"], c["spacing"], c["t_end"]) == (600.0, 0.3, 60.0)
    assert c["wall_roughness"] == 0.0 and c["smagorinsky_cs"] == 0.15
    data = json.loads(out.read_text())
    assert "--smagorinsky" in data["description"]
    rec = data["records"][0]
    assert rec["manning"] == 0.0 and rec["smagorinsky_cs"] == 0.15 and rec["wall_roughness"] == 0.0
    assert rec["rows_worst_error"] == pytest.approx(0.01 * len(W.dg._ROWS) * 0.3)


def test_records_are_kept_per_spacing_roughness_and_cs(calls: list[dict[str, Any]], tmp_path: Path) -> None:
    out = tmp_path / "t.json"
    W.main(["--spacing", "0.3", "0.2", "--out", str(out)])                       # rough, no turbulence
    W.main(["--spacing", "0.3", "--manning", "0", "--smagorinsky", "0.15", "--out", str(out)])
    W.main(["--spacing", "0.3", "--out", str(out)])                              # replaces its own record
    data = json.loads(out.read_text())
    assert "--smagorinsky" not in data["description"]  # the last run had no turbulence
    recs = data["records"]
    keys = [(r["spacing"], r["manning"], r["smagorinsky_cs"]) for r in recs]
    assert keys == [(0.3, 0.0, 0.15), (0.3, 0.014, 0.0), (0.2, 0.014, 0.0)]
    assert calls[0]["wall_roughness"] == pytest.approx(roughness_from_manning(0.014))
    assert all(c["smagorinsky_cs"] == 0.0 for c in calls if c["wall_roughness"] > 0)


def test_a_record_written_before_the_cs_field_counts_as_cs_0(calls: list[dict[str, Any]], tmp_path: Path) -> None:
    out = tmp_path / "t.json"
    out.write_text(json.dumps({"records": [{"spacing": 0.3, "manning": 0.014, "label": "old"}]}))
    W.main(["--spacing", "0.3", "--out", str(out)])
    recs = json.loads(out.read_text())["records"]
    assert len(recs) == 1 and recs[0]["label"] == "dx=0.3" and recs[0]["smagorinsky_cs"] == 0.0


@pytest.mark.parametrize("args", [["--manning", "-0.01"], ["--manning", "nan"], ["--smagorinsky", "-0.1"],
                                  ["--smagorinsky", "2"], ["--spacing", "0"]])
def test_bad_arguments_stop_before_any_run(calls: list[dict[str, Any]], tmp_path: Path, args: list[str]) -> None:
    base = {"--spacing": "0.3"}
    argv = [a for k, v in base.items() if k not in args for a in (k, v)] + args + ["--out", str(tmp_path / "t.json")]
    with pytest.raises(SystemExit):
        W.main(argv)
    assert calls == []
