"""Hydrostatic rung: the gradient-form study's configuration."""

from __future__ import annotations

import pytest

from wcmps.benchmarks.hydrostatic import case
from wcmps.defaults import default_params
from wcmps.params import PressureGradient
from wcmps.validation import Level


def test_gradient_study_is_off_at_the_quick_level() -> None:
    assert case._gradient_study(Level.QUICK) == []


@pytest.mark.parametrize("level", [Level.DEFAULT, Level.FULL])
def test_gradient_study_reruns_the_long_run_with_other_valid_forms(level: Level) -> None:
    forms = case._gradient_study(level)
    default = default_params(1.0, velocity_scale=1.0).pressure_gradient
    assert forms and all(PressureGradient(f) != default for f in forms)
    assert len(set(forms)) == len(forms)
    assert any(label == "long" for _, _, label in case._levels(level))  # the run it repeats exists
