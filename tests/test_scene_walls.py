"""Scene.build: the wall layers where two walls come close (a gate over a bed, a thin plate)."""

from __future__ import annotations

import numpy as np
import pytest

import wcmps
from wcmps import Kind, Polyline, Rectangle, Scene
from wcmps.defaults import default_params

L0 = 0.02
BED = np.array([[0.0, 0.5], [0.0, 0.0], [1.6, 0.0], [1.6, 0.5]])


def _gate(opening: float) -> Polyline:
    """A gate 2 spacings thick hanging down to ``opening`` above the bed (clockwise: water on the left)."""
    return Polyline(np.array([[0.84, 0.5], [0.84, opening], [0.80, opening], [0.80, 0.5], [0.84, 0.5]]))


def _solid(scene: Scene, re_ratio: float = 3.1) -> np.ndarray:
    ps = scene.build(re_ratio)
    s = (ps.kind == Kind.WALL) | (ps.kind == Kind.GHOST)
    return np.column_stack([ps.x[s], ps.y[s], ps.kind[s]])


@pytest.mark.parametrize("rows", [0, 1, 2, 3, 4])
def test_a_gate_a_few_spacings_above_the_bed_leaves_the_bed_layers_whole(rows: int) -> None:
    # A user audit: at re/l0 = 3.1 (4 layers) a gate hung less than 4 spacings above the bed
    # deleted the bed's layers under it (3 l0: the wall layer; 1 l0 or less: all of them),
    # and the water fell through. The bed's layers are now kept by the nearest-surface rule.
    bare = Scene(spacing=L0)
    bare.add_wall(BED)
    bare.add_fluid(Rectangle(0.0, 0.0, 0.78, 0.3))
    gated = Scene(spacing=L0)
    gated.add_wall(BED)
    gated.add_wall(_gate(rows * L0))
    gated.add_fluid(Rectangle(0.0, 0.0, 0.78, 0.3))
    under = lambda s: s[(s[:, 1] < 0.0) & (s[:, 0] > 0.7) & (s[:, 0] < 0.94)]  # noqa: E731
    a, b = under(_solid(bare)), under(_solid(gated))
    assert len(a) == 4 * 12  # 4 layers (ceil(3.1)) over 12 columns
    np.testing.assert_array_equal(a[np.lexsort(a.T[:2])], b[np.lexsort(b.T[:2])])


def test_a_thin_plate_keeps_its_layers_inside_it() -> None:
    # the layers one face of a 2-spacing plate generates past the other face are dropped
    scene = Scene(spacing=L0)
    scene.add_wall(BED)
    scene.add_wall(_gate(0.1))
    scene.add_fluid(Rectangle(0.0, 0.0, 0.78, 0.3))
    s = _solid(scene)
    plate = s[(s[:, 1] > 0.1 - 1e-9) & (s[:, 0] > 0.7) & (s[:, 0] < 0.94)]
    assert len(plate) > 0
    assert np.all((plate[:, 0] > 0.80) & (plate[:, 0] < 0.84))  # inside the plate, none in the water
    assert np.any(plate[:, 2] == Kind.WALL)


def test_water_under_a_low_gate_stays_above_the_bed() -> None:
    scene = Scene(spacing=L0)
    scene.add_wall(BED)
    scene.add_wall(_gate(3 * L0))
    scene.add_fluid(Rectangle(0.0, 0.0, 0.78, 0.3))
    sim = wcmps.Simulation(scene, default_params(L0, velocity_scale=2.43, threads=1))
    sim.run(0.3)
    st = sim.state()
    assert np.count_nonzero(st.fluid() & (st.x > 0.80)) > 0  # water has passed under the gate
    assert not np.any(st.fluid() & (st.y < 0.0))


@pytest.mark.parametrize("flag", ["no", 0, 1, None])
def test_add_box_closed_top_must_be_a_bool(flag):
    with pytest.raises(wcmps.GeometryError, match="closed_top must be True or False"):
        Scene(spacing=0.01).add_box(0, 0, 0.1, 0.1, closed_top=flag)


def test_wall_ends_that_nearly_meet_are_warned_of() -> None:
    # A user audit: a step drawn to a point 0.1 mm off the other piece's end (0.007 l0) gave
    # no warning; water leaked into the steps through the unfilled corner until it left the box.
    from wcmps import WcmpsWarning

    l0 = 0.015
    steps = np.array([[-0.3, 0.4], [0.0, 0.4], [0.0, 0.3], [0.15, 0.3], [0.15, 0.2], [0.5, 0.2]])

    def build(pieces: list[np.ndarray]) -> None:
        s = Scene(spacing=l0)
        for piece in pieces:
            s.add_wall(piece)
        s.add_fluid(Rectangle(-0.3, 0.4, -0.1, 0.5))
        s.build(3.1)

    for gap in (1e-4, 0.01, 1.9 * l0):
        tail = steps[3:].copy()
        tail[0, 0] += gap
        with pytest.warns(WcmpsWarning, match=r"wall ends at \(0.15, 0.3\) and .* do not meet"):
            build([steps[:4], tail])
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build([steps])  # one polyline
        build([steps[:4], steps[3:]])  # pieces that meet are joined
        tail = steps[3:].copy()
        tail[0, 0] += 2.5 * l0  # an opening of 2.5 l0 is meant
        build([steps[:4], tail])
