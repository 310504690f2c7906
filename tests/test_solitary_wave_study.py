"""scripts/solitary_wave.py: its crest reading and analysis on synthetic profiles, and one tiny
real run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from _scripts import load_script

S = load_script("solitary_wave.py")


def test_theory_constants() -> None:
    assert S.SPEED == pytest.approx(math.sqrt(9.81 * 0.24))
    assert S.eta(np.array([S.X0]))[0] == pytest.approx(S.AMPLITUDE)
    assert S.eta(np.array([S.X0 + 3 / S.K]))[0] < 0.01 * S.AMPLITUDE
    # the fits end before the wave's 1 % foot reaches the far wall
    assert S.LENGTH - S.STOP_BEFORE_WALL - S.X0 > 10 * S.DEPTH


def test_the_crest_of_the_theory_profile_is_read_back() -> None:
    x = (np.arange(400) + 0.5) * S.LENGTH / 400
    level = 0.195 + S.eta(x)  # a still level 5 mm below the drawn depth
    height, position, still = S.crest(x, level, still=0.2)
    assert still == pytest.approx(0.195)
    assert height == pytest.approx(S.AMPLITUDE, rel=0.01)
    assert position == pytest.approx(S.X0, abs=S.LENGTH / 400)
    # no column far enough ahead: the still level given is kept
    x2 = x[x < S.X0 + 2 / S.K]
    h2, _, still2 = S.crest(x2, 0.195 + S.eta(x2), still=0.194)
    assert still2 == 0.194 and h2 == pytest.approx(S.AMPLITUDE + 0.001, rel=0.01)


def test_the_analysis_recovers_speed_and_loss() -> None:
    t = np.arange(0.0, 2.0, S.SAMPLE_DT)
    position = S.X0 + 0.97 * S.SPEED * t
    travel = position - S.X0
    height = S.AMPLITUDE * (1 - 0.2 * travel / (10 * S.DEPTH))  # 20 % per 10 h
    r = S.analyse(t, height, position)
    assert r["speed_error"] == pytest.approx(-0.03, abs=1e-9)
    assert r["loss_per_10h"] == pytest.approx(0.2, abs=1e-9)
    assert r["travel_h"] > 9
    short = S.analyse(t[:5], height[:5], position[:5])
    assert math.isnan(short["speed_error"]) and math.isnan(short["loss_per_10h"])


def test_a_coarse_wave_travels_at_about_its_speed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(S, "VARIANTS", {"tiny": (4, {})})
    out = tmp_path / "w.json"
    assert S.main(["--threads", "1", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    (rec,) = d["records"]
    assert rec["status"] == "ok" and rec["steps"] > 0 and rec["reached"] == pytest.approx(rec["t_end"])
    assert abs(rec["speed_error"]) < 0.3 and rec["travel_h"] > 10
    assert 0.3 < rec["height_start_over_a"] < 2 and 0 < rec["height_end_over_a"] < 2
    assert rec["crest_position_m"][-1] > rec["crest_position_m"][0] + 2.0  # it moved 2 m on
    assert d["speed_theory_m_per_s"] == pytest.approx(S.SPEED) and rec["cpu"] and "command" in d


@pytest.mark.parametrize("args", [["--threads", "0"], ["--only", "nonsense"]])
def test_bad_arguments_stop_before_the_run(tmp_path: Path, args: list[str]) -> None:
    with pytest.raises(SystemExit):
        S.main(args + ["--out", str(tmp_path / "w.json")])
    assert not (tmp_path / "w.json").exists()
