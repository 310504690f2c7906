"""scripts/sloshing_damping.py: its analysis on synthetic signals, and one tiny real run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from _scripts import load_script

S = load_script("sloshing_damping.py")


def test_linear_theory_period() -> None:
    k, h = math.pi, 0.3
    assert S.PERIOD == pytest.approx(2 * math.pi / math.sqrt(9.81 * k * math.tanh(k * h)))
    assert S.PERIOD == pytest.approx(1.3189, abs=1e-4)


@pytest.mark.parametrize("loss, stretch", [(0.0, 1.0), (0.2, 0.96), (0.05, 1.03)])
def test_the_analysis_recovers_a_damped_cosine(loss: float, stretch: float) -> None:
    period = S.PERIOD * stretch
    gamma = -math.log(1 - loss) / period
    t = np.arange(0.0, 4.0, S.SAMPLE_DT)
    amp = 0.03 * np.exp(-gamma * t) * np.cos(2 * math.pi * t / period) + 0.001
    r = S.analyse(t, amp)
    assert r["period_error"] == pytest.approx(stretch - 1, abs=1e-6)
    assert r["loss_per_period"] == pytest.approx(loss, abs=1e-6)
    assert r["fit_rms_m"] < 1e-9
    # without a fit: the extremes one period apart (the offset and the sampling aside)
    assert r["loss_per_period_extremes"] == pytest.approx(loss, abs=0.02)
    assert r["extremes_m"][0] == pytest.approx(0.031, abs=1e-9)
    assert r["start_loss"] == pytest.approx(1 - r["extremes_m"][1] / 0.031)


def test_a_signal_that_no_damped_cosine_fits_is_nan_not_an_error() -> None:
    t = np.arange(0.0, 3.0, S.SAMPLE_DT)
    r = S.analyse(t, np.full_like(t, np.nan))
    assert math.isnan(r["period_error"]) and math.isnan(r["loss_per_period"]) and "fit_failed" in r


def test_a_tiny_tank_sloshes_at_about_its_period(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(S, "VARIANTS", {"tiny": (6, {})})
    out = tmp_path / "s.json"
    assert S.main(["--t-end", "2.7", "--threads", "1", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    (rec,) = d["records"]
    assert rec["status"] == "ok" and rec["reached"] == pytest.approx(2.7) and rec["steps"] > 0
    assert 0.5 * S.AMPLITUDE < rec["initial_amplitude_m"] < 2 * S.AMPLITUDE  # a lattice of l0 = 2 a
    assert rec["c0"] == pytest.approx(15 * math.sqrt(9.81 * S.DEPTH))
    # the mode swings: its extreme half a period later has the other sign's size
    assert len(rec["extremes_m"]) >= 4 and rec["extremes_m"][1] > 0.3 * S.AMPLITUDE
    assert rec["start_loss"] == pytest.approx(1 - rec["extremes_m"][1] / rec["extremes_m"][0])
    assert abs(rec["period_error"]) < 0.2 and 0 <= rec["loss_per_period"] < 1
    assert d["period_analytic_s"] == pytest.approx(S.PERIOD) and rec["cpu"] and "command" in d


@pytest.mark.parametrize("args", [["--t-end", "2.5"], ["--t-end", "nan"], ["--threads", "0"],
                                  ["--only", "nonsense"]])
def test_bad_arguments_stop_before_the_run(tmp_path: Path, args: list[str]) -> None:
    with pytest.raises(SystemExit):
        S.main(args + ["--out", str(tmp_path / "s.json")])
    assert not (tmp_path / "s.json").exists()


def test_only_replaces_its_own_records_and_keeps_the_others(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(S, "VARIANTS", {"a": (4, {}), "b": (4, {"shifting": 0.0})})
    out = tmp_path / "s.json"
    args = ["--t-end", "2.7", "--threads", "1", "--out", str(out)]
    assert S.main(args + ["--only", "b"]) == 0
    first_b = json.loads(out.read_text())["records"][0]
    assert S.main(args + ["--only", "a"]) == 0
    d = json.loads(out.read_text())
    assert [r["name"] for r in d["records"]] == ["a", "b"]  # in the variants' order
    assert d["records"][1] == first_b and d["records"][1]["overrides"] == {"shifting": 0.0}
    assert d["period_analytic_s"] == pytest.approx(S.PERIOD) and d["cpu"]
