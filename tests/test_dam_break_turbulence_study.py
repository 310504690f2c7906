"""scripts/dam_break_turbulence.py: what it hands the rung's run_one, how it merges records,
and its bad arguments (the rung's run replaced by a stub: no runs here)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from _scripts import load_script

D = load_script("dam_break_turbulence.py")


@pytest.fixture
def calls(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    seen: list[dict[str, Any]] = []

    def fake(resolution: int, t_end_T: float, **kw: Any) -> dict[str, Any]:
        seen.append({"resolution": resolution, "t_end_T": t_end_T, **kw})
        return {k: float(resolution) for k in D.KEYS}

    monkeypatch.setattr(D.db, "run_one", fake)
    return seen


def test_runs_the_rung_to_T6_with_the_given_cs(calls: list[dict[str, Any]], tmp_path: Path) -> None:
    out = tmp_path / "t.json"
    assert D.main(["--resolution", "20", "40", "--smagorinsky", "0.15", "--threads", "1", "--out", str(out)]) == 0
    assert [(c["resolution"], c["t_end_T"], c["smagorinsky_cs"], c["threads"]) for c in calls] == \
        [(20, 6.0, 0.15, 1), (40, 6.0, 0.15, 1)]
    D.main(["--resolution", "20", "--smagorinsky", "0.1", "--out", str(out)])
    D.main(["--resolution", "20", "--smagorinsky", "0.15", "--out", str(out)])  # replaces its own record
    recs = json.loads(out.read_text())["records"]
    assert [(r["cs"], r["resolution"]) for r in recs] == [(0.1, 20), (0.15, 20), (0.15, 40)]
    assert recs[1]["front_error_mm"] == 20.0 and recs[1]["threads"] == 2


def test_wall_roughness_is_handed_on_and_keys_the_record(calls: list[dict[str, Any]], tmp_path: Path) -> None:
    out = tmp_path / "t.json"
    # a record from before the k_s field counts as a k_s = 0 run
    out.write_text(json.dumps({"records": [{"cs": 0.0, "resolution": 20, "front_error_mm": 1.0}]}))
    D.main(["--resolution", "20", "--smagorinsky", "0", "--wall-roughness", "3e-5", "--out", str(out)])
    assert calls[-1]["wall_roughness"] == 3e-5 and calls[-1]["smagorinsky_cs"] == 0.0
    D.main(["--resolution", "20", "--smagorinsky", "0", "--out", str(out)])  # replaces the old record
    assert "wall_roughness" not in calls[-1]  # smooth walls: the rung's own default, not passed
    recs = json.loads(out.read_text())["records"]
    assert [(r["cs"], r.get("ks"), r["resolution"]) for r in recs] == [(0.0, 0.0, 20), (0.0, 3e-5, 20)]


@pytest.mark.parametrize("args", [["--resolution", "2"], ["--resolution", "20", "--wall-roughness", "-1e-4"],
                                  ["--resolution", "20", "--wall-roughness", "inf"], ["--resolution", "20", "--smagorinsky", "-1"],
                                  ["--resolution", "20", "--smagorinsky", "nan"], ["--resolution", "20", "--threads", "0"]])
def test_bad_arguments_stop_before_any_run(calls: list[dict[str, Any]], tmp_path: Path, args: list[str]) -> None:
    with pytest.raises(SystemExit):
        D.main(args + ["--out", str(tmp_path / "t.json")])
    assert calls == []


def test_wall_pressure_is_handed_on_and_keys_the_record(calls: list[dict[str, Any]], tmp_path: Path) -> None:
    from wcmps import WallPressure

    out = tmp_path / "t.json"
    # a record from before the wall-pressure field counts as an extrapolated run
    out.write_text(json.dumps({"records": [{"cs": 0.0, "ks": 0.0, "resolution": 20, "front_error_mm": 1.0}]}))
    D.main(["--resolution", "20", "--smagorinsky", "0", "--wall-pressure", "eos", "--out", str(out)])
    assert calls[-1]["wall_pressure"] == WallPressure.EOS
    D.main(["--resolution", "20", "--smagorinsky", "0", "--out", str(out)])  # replaces the old record
    assert "wall_pressure" not in calls[-1]  # the rung's own default, not passed
    recs = json.loads(out.read_text())["records"]
    assert [(r["wall_pressure"], r["resolution"]) for r in recs] == [("eos", 20), ("extrapolated", 20)]
    assert recs[0]["energy_rise"] is None  # the stub has no energy series
    with pytest.raises(SystemExit):
        D.main(["--resolution", "20", "--wall-pressure", "no_such", "--out", str(out)])
