"""scripts/dam_break_energy_budget.py: the rung's own run with the compression energy beside
E, its variants, how it merges records, and its bad arguments (tiny runs: a/l0 = 4)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from _scripts import load_script

D = load_script("dam_break_energy_budget.py")


def test_rise_is_the_largest_rise_above_the_lowest_value_so_far() -> None:
    e = np.array([1.0, 0.9, 0.95, 0.8, 0.84, 0.7])
    r, j, k = D.rise(e)
    assert r == pytest.approx(0.05) and (j, k) == (1.0, 2.0)
    assert D.rise(np.array([1.0, 0.9, 0.8]))[0] == 0.0


def test_records_both_budgets_per_resolution_and_variant(tmp_path: Path) -> None:
    out = tmp_path / "e.json"
    assert D.main(["--resolution", "4", "--variant", "rung", "eos_wall_pressure", "--threads", "1",
                   "--out", str(out)]) == 0
    D.main(["--resolution", "4", "--threads", "1", "--out", str(out)])  # replaces its own record
    recs = json.loads(out.read_text())["records"]
    assert [(r["variant"], r["resolution"]) for r in recs] == [("rung", 4), ("eos_wall_pressure", 4)]
    for r in recs:
        assert r["stable"] == 1 and r["simulated_T"] == pytest.approx(D.T_END)
        assert r["compression_max"] > 0.0 and r["rise_mechanical"] >= 0.0 and r["rise_with_compression"] >= 0.0
        s = r["series_every_0.1_T"]
        assert len(s["T"]) == len(s["E"]) == len(s["Ec"]) and s["E"][0] == 1.0 and s["Ec"][0] == 0.0


def test_every_variant_is_one_solver_change_from_the_rung() -> None:
    assert D.VARIANTS["rung"] == {}
    assert all(len(v) == 1 for k, v in D.VARIANTS.items() if k != "rung")
    with pytest.raises(ValueError):
        D._variant_name({"courant": 0.3})


@pytest.mark.parametrize("args", [["--resolution", "2"], ["--resolution", "20", "--threads", "0"],
                                  ["--resolution", "20", "--variant", "no_such"]])
def test_bad_arguments_stop_before_any_run(tmp_path: Path, args: list[str]) -> None:
    with pytest.raises(SystemExit):
        D.main(args + ["--out", str(tmp_path / "e.json")])
    assert not (tmp_path / "e.json").exists()
