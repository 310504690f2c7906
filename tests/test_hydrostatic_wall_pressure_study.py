"""scripts/hydrostatic_wall_pressure.py: what it hands the rung's run_one, how it merges
records, and its bad arguments (the rung's run replaced by a stub: no runs here)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from _scripts import load_script
from wcmps import PressureGradient, WallPressure

H = load_script("hydrostatic_wall_pressure.py")


@pytest.fixture
def calls(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    seen: list[dict[str, Any]] = []

    def fake(resolution: int, duration: float, **kw: Any) -> dict[str, Any]:
        seen.append({"resolution": resolution, "duration": duration, **kw})
        return {k: float(resolution) for k in H.KEYS}

    monkeypatch.setattr(H.hc, "run_one", fake)
    return seen


def test_runs_the_long_run_once_per_variant(calls: list[dict[str, Any]], tmp_path: Path) -> None:
    out = tmp_path / "h.json"
    assert H.main(["--threads", "1", "--out", str(out)]) == 0
    assert [(c["resolution"], c["duration"], c["threads"]) for c in calls] == [(40, 50.0, 1)] * 4
    assert calls[0].keys() == {"resolution", "duration", "threads", "progress"}  # the rung as it is
    assert calls[1]["wall_pressure"] == WallPressure.EOS and "pressure_gradient" not in calls[1]
    assert calls[3]["wall_pressure"] == WallPressure.EOS and calls[3]["pressure_gradient"] == PressureGradient.SYMMETRIC
    H.main(["--variant", "rung", "--threads", "1", "--out", str(out)])  # replaces its own record
    recs = json.loads(out.read_text())["records"]
    assert [r["variant"] for r in recs] == list(H.VARIANTS)
    assert recs[0]["kinetic_energy_ratio"] == 40.0 and recs[0]["threads"] == 1


@pytest.mark.parametrize("args", [["--resolution", "2"], ["--threads", "0"], ["--duration", "0"],
                                  ["--duration", "nan"], ["--variant", "no_such"]])
def test_bad_arguments_stop_before_any_run(calls: list[dict[str, Any]], tmp_path: Path, args: list[str]) -> None:
    with pytest.raises(SystemExit):
        H.main(args + ["--out", str(tmp_path / "h.json")])
    assert calls == []
