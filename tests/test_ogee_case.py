"""Ogee rung set-up: the inlet-depth option of the inlet study, and its bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wcmps.benchmarks.ogee import case
from wcmps.scene import Kind

P = case.P_OVER_HD * case.HD


@pytest.mark.parametrize("factor", [0.8, 1.0, 1.2])
def test_inlet_depth_follows_the_factor_and_keeps_the_discharge(factor: float) -> None:
    sim = case.setup(head_ratio=1.0, resolution=4.0, threads=1, inlet_depth_factor=factor)
    inlet = sim.inlets[0]
    assert inlet.depth == pytest.approx(P + factor * case.HD)
    l0 = sim.params.spacing
    rows_y, _ = inlet.rows(l0)
    # whole lattice rows: the top row's top edge within half a spacing of the asked depth
    assert abs(rows_y[-1] + 0.5 * l0 - inlet.depth) <= 0.5 * l0 + 1e-12
    # the discharge is the chart's up to the rounding of the depth to whole rows
    q = case.design_q(case.HD)
    assert inlet.discharge(l0) == pytest.approx(q, rel=0.5 * l0 / inlet.depth + 1e-12)
    # the buffer particles sit on those rows
    kind = np.asarray(sim.view("kind"))
    yb = np.asarray(sim.view("y"))[kind == Kind.INFLOW]
    assert yb.size > 0 and yb.max() == pytest.approx(rows_y[-1])


@pytest.mark.parametrize("bad", [0.0, -0.5, math.nan, math.inf, "1"])
def test_bad_inlet_depth_factor_is_a_clear_error(bad: object) -> None:
    with pytest.raises(ValueError, match="inlet_depth_factor"):
        case.setup(resolution=4.0, inlet_depth_factor=bad)  # type: ignore[arg-type]
