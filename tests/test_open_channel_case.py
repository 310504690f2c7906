"""The open-channel rung's section discharge by particle crossings."""

from __future__ import annotations

import numpy as np

from wcmps.benchmarks.open_channel.case import _Crossings


def test_crossings_count_net_particles_through_a_section() -> None:
    c = _Crossings(1.0)
    ids = np.array([5, 3, 9, 7])
    assert c.update(ids, np.array([0.5, 0.9, 1.2, 0.1])) == 0.0  # first sample: reference
    # 5 and 3 cross forward, 9 crosses back, 7 stays; 11 is new (not counted)
    assert c.update(np.array([9, 11, 5, 3, 7]), np.array([0.95, 1.5, 1.1, 1.0, 0.2])) == 1.0
    # a particle that leaves (removed) or enters changes nothing by itself
    assert c.update(np.array([3, 7]), np.array([1.3, 1.4])) == 2.0
