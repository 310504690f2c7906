"""Scene.build: solids that a user audit (2026-12-24) found built wrong without a word.

Walls added as separate pieces, the closing vertex of a loop, a solid thinner than a
spacing, water deep inside a solid, trim_fluid at a corner, a polyline that turns back on
itself, and add_wall arguments a Polyline ignores. Each test fails on the code before.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.spatial import cKDTree

from wcmps import GeometryError, Kind, Polyline, Rectangle, Scene, Simulation, WcmpsWarning
from wcmps.defaults import default_params

L0 = 0.02
TANK = [[0.0, 0.6], [0.0, 0.0], [0.5, 0.0], [0.5, 0.6]]


def _solid_set(ps) -> set[tuple[int, int, int]]:
    s = (ps.kind == Kind.WALL) | (ps.kind == Kind.GHOST)
    return {(round(x / (1e-6 * L0)), round(y / (1e-6 * L0)), int(k)) for x, y, k in zip(ps.x[s], ps.y[s], ps.kind[s])}


def _tank(pieces: bool) -> Scene:
    s = Scene(L0)
    if pieces:
        s.add_wall(np.array(TANK[:2]))
        s.add_wall(np.array(TANK[1:3]))
        s.add_wall(np.array(TANK[2:]))
    else:
        s.add_wall(np.array(TANK))
    s.add_fluid(Rectangle(0.0, 0.0, 0.5, 0.3))
    return s


def test_walls_added_in_pieces_build_the_tank_of_one_polyline() -> None:
    # before: 85 wall / 255 ghost against 87 / 285, the corner blocks missing
    one, pieces = _tank(False).build(3.1), _tank(True).build(3.1)
    assert _solid_set(pieces) == _solid_set(one)
    assert pieces.n_fluid == one.n_fluid


def test_pieces_given_in_any_order_join() -> None:
    s = Scene(L0)
    s.add_wall(np.array(TANK[2:]))
    s.add_wall(np.array(TANK[:2]))
    s.add_wall(np.array(TANK[1:3]))
    s.add_fluid(Rectangle(0.0, 0.0, 0.5, 0.3))
    assert _solid_set(s.build(3.1)) == _solid_set(_tank(False).build(3.1))


def test_still_water_in_a_tank_of_pieces_stays_in_it() -> None:
    # before: the water leaked out of a corner and the run stopped (left_domain) at 0.13 s
    sim = Simulation(_tank(True), default_params(L0, velocity_scale=math.sqrt(2 * 9.81 * 0.3), threads=1))
    sim.run(0.3)
    st = sim.state()
    f = st.fluid()
    assert not np.any((st.x[f] < 0.0) | (st.x[f] > 0.5) | (st.y[f] < 0.0))


def test_pieces_that_meet_with_different_layers_warn() -> None:
    s = Scene(L0)
    s.add_wall(np.array(TANK[:2]), layers=4)
    s.add_wall(np.array(TANK[1:]), layers=5)
    s.add_fluid(Rectangle(0.0, 0.0, 0.5, 0.3))
    with pytest.warns(WcmpsWarning, match="corner between them is not filled"):
        s.build(3.1)


def _corner_blocks(ps, x0: float, y0: float, x1: float, y1: float) -> dict[str, int]:
    solid = (ps.kind == Kind.WALL) | (ps.kind == Kind.GHOST)
    out = {}
    for name, (cx, cy, sx, sy) in {"bl": (x0, y0, -1, -1), "br": (x1, y0, 1, -1), "tr": (x1, y1, 1, 1),
                                   "tl": (x0, y1, -1, 1)}.items():
        out[name] = int(np.count_nonzero(solid & (sx * (ps.x - cx) > 0) & (sy * (ps.y - cy) > 0)))
    return out


def test_a_closed_box_fills_the_corner_where_its_polyline_closes() -> None:
    # before: 16 solid particles in three corner blocks and 0 at the top left (the closure)
    s = Scene(L0)
    s.add_box(0.0, 0.0, 0.4, 0.3, closed_top=True)
    s.add_fluid(Rectangle(0.0, 0.0, 0.4, 0.2))
    blocks = _corner_blocks(s.build(3.1), 0.0, 0.0, 0.4, 0.3)
    assert blocks["tl"] == blocks["bl"] == blocks["br"] == blocks["tr"] == 16


def test_a_loop_that_closes_on_a_smooth_vertex_has_no_gap_there() -> None:
    # a round pier (a polygon of 48 sides, no sharp vertex), clockwise: water outside
    a = np.linspace(0.0, -2 * math.pi, 49)
    pier = np.column_stack([0.5 + 0.1 * np.cos(a), 0.3 + 0.1 * np.sin(a)])
    pier[-1] = pier[0]
    s = Scene(L0)
    s.add_box(0.0, 0.0, 1.0, 0.6)
    s.add_wall(Polyline(pier))
    s.add_fluid(Rectangle(0.0, 0.0, 1.0, 0.5))
    ps = s.build(3.1, trim_fluid=True)
    wall = (ps.kind == Kind.WALL) & (np.hypot(ps.x - 0.5, ps.y - 0.3) < 0.1)
    P = np.column_stack([ps.x[wall], ps.y[wall]])
    d, _ = cKDTree(P).query(P, k=3)
    # the ring l0/2 inside the surface: every particle has both neighbours about l0 away,
    # the one at the closure (angle 0) too
    assert d[:, 2].max() < 1.3 * L0
    assert d[:, 1].min() > 0.7 * L0


def _plate(th: float, resample: float | None = None) -> Scene:
    """A bed with a plate ``th`` thick standing on it, water upstream."""
    from wcmps import builders

    wall = np.array([[0, 0.3], [0, 0], [0.3, 0], [0.3, 0.15], [0.3 + th, 0.15], [0.3 + th, 0], [0.6, 0]])
    s = Scene(L0)
    s.add_wall(wall if resample is None else builders.resample(wall, resample))
    return s.add_fluid(Rectangle(0.0, 0.0, 0.3, 0.2))


@pytest.mark.parametrize("thickness", [0.2, 0.5, 0.9])
def test_a_solid_thinner_than_a_spacing_is_refused(thickness: float) -> None:
    # before: a plate 0.2-0.8 l0 thick got no particle at all and the water ran through it
    with pytest.raises(GeometryError, match="thinner than about one spacing"):
        _plate(thickness * L0).build(3.1)


@pytest.mark.parametrize("thickness", [1.0, 2.0, 4.0])
def test_a_solid_a_spacing_thick_or_more_builds(thickness: float) -> None:
    th = thickness * L0
    ps = _plate(th).build(3.1)
    plate = (ps.kind == Kind.WALL) & (ps.x > 0.3) & (ps.x < 0.3 + th) & (ps.y > 0.01)
    assert np.count_nonzero(plate) >= 7  # a column of wall particles up the plate at least


def test_water_deep_inside_a_solid_is_an_error_or_trimmed() -> None:
    # before: 130 fluid particles inside a dam block were accepted, with or without trim_fluid
    bed = np.array([[0, 1.0], [0, 0], [1.0, 0], [1.0, 0.6], [1.6, 0.6], [1.6, 0], [2.5, 0], [2.5, 1.0]])
    s = Scene(L0)
    s.add_wall(bed)
    s.add_fluid(Rectangle(0, 0, 0.9, 0.5))
    s.add_fluid(Rectangle(1.2, 0.15, 1.4, 0.4))  # 7.5 l0 or more from every face of the block
    with pytest.raises(GeometryError, match="130 fluid particles lie inside a wall"):
        s.build(3.1)
    ps = s.build(3.1, trim_fluid=True)
    f = ps.kind == Kind.FLUID
    assert not np.any(f & (ps.x > 1.0) & (ps.x < 1.6) & (ps.y < 0.6))
    assert ps.n_fluid == Scene(L0).add_wall(bed).add_fluid(Rectangle(0, 0, 0.9, 0.5)).build(3.1).n_fluid
    assert any("inside a solid" in n for n in ps.notes)


def test_trim_fluid_empties_a_pier() -> None:
    # before: 84 fluid particles stayed inside the pier with trim_fluid=True
    s = Scene(L0)
    s.add_box(0, 0, 1.0, 0.8)
    s.add_wall(Polyline(np.array([[0.4, 0.1], [0.4, 0.5], [0.7, 0.5], [0.7, 0.1], [0.4, 0.1]])))
    s.add_fluid(Rectangle(0, 0, 1.0, 0.6))
    ps = s.build(3.1, trim_fluid=True)
    f = ps.kind == Kind.FLUID
    assert not np.any(f & (ps.x > 0.4) & (ps.x < 0.7) & (ps.y > 0.1) & (ps.y < 0.5))


def test_trim_fluid_drops_an_overlap_past_a_corner() -> None:
    # before: "fluid particle at (-0.07, -0.07) is 0 m from a wall particle" although trim was asked
    s = Scene(L0)
    s.add_wall(np.array(TANK))
    s.add_fluid(Rectangle(-0.1, -0.1, 0.5, 0.3))
    ps = s.build(3.1, trim_fluid=True)
    f = ps.kind == Kind.FLUID
    assert ps.n_fluid == _tank(False).build(3.1).n_fluid
    assert not np.any(f & ((ps.x < 0) | (ps.y < 0)))


def test_water_beyond_an_open_walls_end_is_not_inside_it() -> None:
    # the nearest-surface rule leaves a point whose nearest wall point is an open end alone
    s = Scene(L0, domain=(-0.5, -0.5, 0.5, 0.5))
    s.add_wall(np.array([[0.0, -0.3], [0.0, 0.3]]))  # water on its left (x < 0)
    s.add_fluid(Rectangle(0.4, 0.4, 0.42, 0.42))  # on its right, beyond its upper end
    assert s.build(3.1).n_fluid == 1


def test_a_polyline_that_turns_back_on_itself_is_refused() -> None:
    with pytest.raises(GeometryError, match="turns back on itself at \\(0.3, 0.2\\)"):
        Polyline(np.array([[0.0, 0.0], [0.3, 0.0], [0.3, 0.2], [0.3, 0.0], [0.6, 0.0]]))


def test_add_wall_refuses_arguments_a_polyline_would_ignore() -> None:
    s = Scene(L0)
    with pytest.raises(GeometryError, match="keeps its own"):
        s.add_wall(Polyline(np.array(TANK)), fluid_side="right")
    with pytest.raises(GeometryError, match="keeps its own"):
        s.add_wall(Polyline(np.array(TANK)), layers=5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s.add_wall(np.array(TANK[::-1]), fluid_side="right", layers=5)
    assert s.walls[0].layers == 5 and np.array_equal(s.walls[0].oriented, np.array(TANK, dtype=float))


# --------------------------------------------------------------- a property audit (2026-12-24), second round


def test_a_thin_plate_drawn_with_short_segments_is_refused_too() -> None:
    # before: the thin-solid check skipped segments under 2 l0, so the same 0.5 l0 plate
    # resampled every l0 was accepted with no particle at all
    with pytest.raises(GeometryError, match="thinner than about one spacing"):
        _plate(0.5 * L0, resample=L0).build(3.1)


@pytest.mark.parametrize("sunk", [0.3, 0.5, 0.9, 2.0])
def test_a_block_sunk_into_the_floor_builds_and_holds_no_water(sunk: float) -> None:
    # before: sunk 0.1-0.9 l0 it was refused as "thinner than a spacing" (the floor's layers
    # under it dropped), and sunk 2 l0 it kept 4 fluid particles inside it with trim_fluid
    y0 = -sunk * L0
    block = np.array([[0.4, y0], [0.4, 0.2], [0.6, 0.2], [0.6, y0], [0.4, y0]])  # clockwise: solid inside
    s = Scene(L0)
    s.add_box(0, 0, 1, 1)
    s.add_wall(block)
    s.add_fluid(Rectangle(0.0, 0.0, 1.0, 0.5))
    ps = s.build(3.1, trim_fluid=True)
    f = ps.kind == Kind.FLUID
    assert not np.any(f & (ps.x > 0.4) & (ps.x < 0.6) & (ps.y < 0.2))
    # the floor stays whole under the block: every floor particle of the tank without it has
    # a solid particle within l0/2
    bare = Scene(L0).add_box(0, 0, 1, 1).add_fluid(Rectangle(0.0, 0.0, 1.0, 0.5)).build(3.1)
    fl = ((bare.kind == Kind.WALL) | (bare.kind == Kind.GHOST)) & (bare.x > 0.3) & (bare.x < 0.7) & (bare.y < 0)
    solid = (ps.kind == Kind.WALL) | (ps.kind == Kind.GHOST)
    d, _ = cKDTree(np.column_stack([ps.x[solid], ps.y[solid]])).query(np.column_stack([bare.x[fl], bare.y[fl]]))
    assert np.count_nonzero(fl) == 20 * 4 and d.max() < 0.5 * L0


def test_water_beyond_an_open_beds_end_is_neither_inside_nor_trimmed() -> None:
    # before: 13 particles beyond the end of a bed (1 l0 or more from any solid particle)
    # were "inside a wall", and trim_fluid cut a quarter disc of radius 4 l0 out of the water
    s = Scene(L0)
    s.add_wall(np.array([[0.0, 0.0], [1.0, 0.0]]))
    s.add_fluid(Rectangle(1.0, -0.1, 1.2, 0.1))
    ps = s.build(3.1)
    assert ps.n_fluid == 100


def test_a_polyline_closed_to_within_the_joint_tolerance_is_a_loop() -> None:
    # before: a box whose last vertex missed the first by 2e-7 l0 was built open, its
    # closing corner block missing (368 static particles against 384)
    box = np.array([[0, 0.3], [0, 0], [0.4, 0], [0.4, 0.3], [0, 0.3 + 2e-7 * L0]])
    exact = box.copy()
    exact[-1] = exact[0]
    built = []
    for v in (box, exact):
        s = Scene(L0)
        s.add_wall(v)
        s.add_fluid(Rectangle(0.0, 0.0, 0.4, 0.2))
        built.append(_solid_set(s.build(3.1)))
    assert built[0] == built[1]


def test_a_corner_angle_the_offsets_cannot_blend_is_refused() -> None:
    # before: corner_angle up to 180 was accepted and above 120 the blended vertices' first
    # layer fell in front of its l0/2 depth and was dropped
    Polyline(np.array(TANK), corner_angle=120.0)
    with pytest.raises(GeometryError, match="corner_angle"):
        Polyline(np.array(TANK), corner_angle=121.0)


def test_a_closed_block_is_never_chained_to_the_bed() -> None:
    # an audit: a clockwise block starting at a bed piece's end was joined into the bed, which
    # then "turned back on itself" (or, with no bed under the block, leaked)
    bed1, bed2 = np.array([[0.0, 0.3], [0.0, 0.0], [0.8, 0.0]]), np.array([[0.8, 0.0], [1.6, 0.0], [1.6, 0.3]])
    block = np.array([[0.8, 0.0], [0.8, 0.1], [1.0, 0.1], [1.0, 0.0], [0.8, 0.0]])
    for order in ((bed1, bed2, block), (bed1, block, bed2), (block, bed1, bed2)):
        s = Scene(L0)
        for w in order:
            s.add_wall(w)
        s.add_fluid(Rectangle(0.0, 0.0, 0.7, 0.2))
        ps = s.build(3.1)
        f = ps.kind == Kind.FLUID
        assert not np.any(f & (ps.x > 0.8) & (ps.x < 1.0) & (ps.y < 0.1))


def test_pieces_meeting_end_to_end_warn() -> None:
    s = Scene(L0)
    s.add_wall(np.array(TANK[:2]))
    s.add_wall(np.array(TANK[1:3])[::-1].copy())  # the floor drawn the other way
    s.add_fluid(Rectangle(0.0, 0.1, 0.5, 0.3))
    with pytest.warns(WcmpsWarning, match="both starting or both ending"):
        try:
            s.build(3.1, trim_fluid=True)
        except GeometryError:
            pass
