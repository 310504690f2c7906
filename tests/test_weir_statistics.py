"""The broad-crested rung's per-head spacing rule and the standard error of its mean head."""

import math

import numpy as np
import pytest

from wcmps.benchmarks.weirs import broad_crested as bc
from wcmps.validation import Level


def test_case_spacing_refines_only_low_heads() -> None:
    assert bc.case_spacing(0.06, 0.0075, 12) == pytest.approx(0.005)
    assert bc.case_spacing(0.15, 0.0075, 12) == 0.0075
    assert bc.case_spacing(0.06, 0.0075, None) == 0.0075
    lv = bc._levels(Level.DEFAULT)
    for h, _ in lv["cases"]:
        assert h / bc.case_spacing(h, lv["spacing"], lv["min_head_cells"]) >= lv["min_head_cells"] - 1e-9
    assert "min_head_cells" not in bc._levels(Level.QUICK)


def test_batch_mean_se_matches_iid_noise() -> None:
    rng = np.random.default_rng(3)
    ses = [bc.batch_mean_se(rng.normal(0.0, 1.0, 600)) for _ in range(400)]
    # iid samples: the standard error of the mean of 600 is 1/sqrt(600)
    assert np.median(ses) == pytest.approx(1 / math.sqrt(600), rel=0.15)


def test_batch_mean_se_sees_a_slow_swing_and_edge_cases() -> None:
    t = np.linspace(0.0, 1.0, 600)
    swing = np.where(t < 0.5, 1.0, -1.0)  # two levels: the block means differ
    assert bc.batch_mean_se(swing) > 0.3
    assert bc.batch_mean_se(np.full(120, 2.0)) == 0.0
    assert math.isnan(bc.batch_mean_se(np.ones(5)))
    assert math.isnan(bc.batch_mean_se(np.full(50, np.nan)))
