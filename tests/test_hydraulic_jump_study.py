"""scripts/hydraulic_jump.py: Belanger's numbers, the toe reading, and one coarse real run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from _scripts import load_script

S = load_script("hydraulic_jump.py")


def test_belanger_numbers() -> None:
    assert S.Y2 / S.Y1 == pytest.approx((math.sqrt(73) - 1) / 2)
    assert S.Y2 == pytest.approx(0.1509, abs=1e-4)
    # the momentum function is the same on both sides of a jump, the energy is not
    m1, m2 = S.Q ** 2 / (9.81 * S.Y1) + S.Y1 ** 2 / 2, S.Q ** 2 / (9.81 * S.Y2) + S.Y2 ** 2 / 2
    assert m1 == pytest.approx(m2)
    assert S.energy(S.Y1) - S.energy(S.Y2) == pytest.approx(S.LOSS)


def test_the_toe_is_the_first_of_three_columns_above_the_threshold() -> None:
    x = np.arange(0.0, 1.0, 0.01)
    level = np.where(x < 0.5, S.Y1, S.Y2)
    level[20] = S.Y2  # a lone splash upstream
    level[30:32] = np.nan  # dry columns
    assert S.toe_position(x, level) == pytest.approx(0.5)
    assert math.isnan(S.toe_position(x, np.full_like(x, S.Y1)))


def test_a_coarse_jump_keeps_its_discharge(tmp_path: Path) -> None:
    out = tmp_path / "j.json"
    assert S.main(["--resolution", "3", "--t-end", "1.3", "--threads", "1", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    (rec,) = d["records"]
    assert rec["status"] == "ok" and rec["reached"] == pytest.approx(1.3)
    assert abs(rec["q_upstream_error"]) < 0.05  # the supercritical reach is steady at once
    assert rec["depth_upstream_m"] < 2 * S.Y1 < rec["depth_downstream_m"]  # a jump between them
    assert 0.3 < rec["toe_mean_m"] < 1.5 and math.isfinite(rec["head_loss_m"])
    assert d["y2_belanger_m"] == pytest.approx(S.Y2) and rec["cpu"] and "command" in d


@pytest.mark.parametrize("args", [["--resolution", "1"], ["--resolution", "nan"], ["--t-end", "1.0"],
                                  ["--threads", "0"]])
def test_bad_arguments_stop_before_the_run(tmp_path: Path, args: list[str]) -> None:
    with pytest.raises(SystemExit):
        S.main(args + ["--out", str(tmp_path / "j.json")])
    assert not (tmp_path / "j.json").exists()
