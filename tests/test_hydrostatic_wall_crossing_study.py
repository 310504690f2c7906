"""scripts/hydrostatic_wall_crossing.py: what it records, on tiny tanks (real runs, about a
second each)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from _scripts import load_script

S = load_script("hydrostatic_wall_crossing.py")


def test_a_still_tank_records_no_crossing_and_its_energy(tmp_path: Path) -> None:
    out = tmp_path / "c.json"
    assert S.main(["--resolution", "8", "--duration", "2", "--threads", "1", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["samples"] == [] and d["particles_crossed"] == 0 and d["max_past_surface_l0"] == 0.0
    assert d["resolution"] == 8 and d["threads"] == 1 and d["steps"] > 0
    assert 0 <= d["kinetic_energy_ratio"] < 0.05 and "command" in d and d["cpu"]


def test_fluid_past_the_surface_it_is_told_of_is_recorded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # the tank built 20 % wider than the script's width: the fluid beyond it counts as crossed
    real = S.hc.setup

    def wider(**kw: Any):  # type: ignore[no-untyped-def]
        kw["width"] = kw["width"] * 1.2
        return real(**kw)

    monkeypatch.setattr(S.hc, "setup", wider)
    rec = S.crossing_run(8, 0.2, 1)
    assert rec["particles_crossed"] > 0
    s = rec["samples"][0]
    assert s["past_surface_l0"] > 0 and s["x_l0"] > 1.0 / (0.6 / 8)
    assert s["to_wall_particle_l0"] > 0 and s["surface"] in (0, 1)


@pytest.mark.parametrize("args", [["--resolution", "2"], ["--duration", "0"], ["--duration", "nan"],
                                  ["--threads", "0"]])
def test_bad_arguments_stop_before_the_run(tmp_path: Path, args: list[str]) -> None:
    with pytest.raises(SystemExit):
        S.main(args + ["--out", str(tmp_path / "c.json")])
    assert not (tmp_path / "c.json").exists()
