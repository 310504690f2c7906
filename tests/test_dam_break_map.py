"""The dam-break stability-map rung: its grid, the default's neighbourhood and the cells."""

from __future__ import annotations

import math

from wcmps.benchmarks.dam_break_map import case as m
from wcmps.defaults import DEFAULTS
from wcmps.validation import Level


def test_the_grid_is_the_issue_grid_at_a_over_l0_40() -> None:
    g = m._grid(Level.DEFAULT)
    pts = [tuple(p) for p in g["points"]]
    assert g["resolution"] == 40 and g["T_end"] == 6.0
    assert len(pts) == 60 and len(set(pts)) == 60
    assert set(pts) == {(c, f, r) for c in (0.1, 0.2, 0.3, 0.4, 0.5) for f in (10.0, 15.0, 20.0, 30.0)
                        for r in (2.1, 3.1, 4.0)}
    assert m.DEFAULT_POINT in pts and m._grid(Level.FULL)["points"] == g["points"]
    assert len({m.label(*p) for p in pts}) == 60  # labels name the runs uniquely


def test_the_default_point_is_the_ladder_default() -> None:
    assert m.DEFAULT_POINT == (DEFAULTS["courant"], DEFAULTS["sound_speed_factor"], DEFAULTS["re_ratio"])
    assert all(t["where"] == m.label(*m.DEFAULT_POINT) for t in m.TARGETS)


def test_neighbours_are_the_box_around_a_point_clipped_at_the_grid() -> None:
    nb = m._neighbours(m.DEFAULT_POINT)
    assert len(nb) == 26 and m.DEFAULT_POINT not in nb and len(set(nb)) == 26
    assert all(abs(m.COURANT.index(p[0]) - m.COURANT.index(0.2)) <= 1 for p in nb)
    assert len(m._neighbours((0.1, 10.0, 2.1))) == 7        # a corner
    assert len(m._neighbours((0.3, 10.0, 3.1))) == 17       # a face: 3 x 3 x 2 - 1


def test_cells_say_what_happened() -> None:
    assert m._cell(None) == "not run"
    assert m._cell({"stable": 0, "diverged_T": 3.214}) == "DIVERGED T=3.21"
    assert m._cell({"stable": 0, "diverged_T": None}) == "DIVERGED"
    assert m._cell({"stable": 1, "front_error_mm": 0.104, "wall_p_hf_rms_rel": 0.333}) == "10.4 % / 0.33"
    assert m._cell({"stable": 1, "front_error_mm": math.nan, "wall_p_hf_rms_rel": None}) == "- / -"


def test_an_incomplete_map_names_the_folder_its_points_are_kept_in(tmp_path) -> None:
    """The note named results/runs/dam_break_map/ whatever --results said."""
    import json

    from wcmps.cli import main

    res = tmp_path / "elsewhere"
    assert main(["validate", "dam_break_map", "--quick", "--time-budget", "0", "--results", str(res), "--no-report",
                 "--no-progress", "--threads", "1"]) == 0
    data = json.loads((res / "dam_break_map.json").read_text())
    note = next(t["note"] for t in data["tables"] if t["title"] == "Map summary")
    assert "INCOMPLETE" in note and f"{res / 'runs' / 'dam_break_map'}/" in note


def test_the_quick_level_description_says_what_it_runs() -> None:
    """The stored (default) description names the whole grid; the quick level's names its
    few points, its resolution and end time instead of claiming 60 runs at a/l0 = 40."""
    from wcmps.benchmarks.dam_break_map import case as dbm
    from wcmps.validation import Level

    assert dbm.description(Level.DEFAULT) == dbm.DESCRIPTION == dbm.description(Level.FULL)
    g = dbm._grid(Level.QUICK)
    quick = dbm.description(Level.QUICK)
    assert "60 runs" not in quick and "a/l0 = 40" not in quick and "T = 6" not in quick
    assert f"{len(g['points'])} of the grid's 60 points" in quick and f"a/l0 = {g['resolution']}" in quick


def test_rederive_drops_the_comparisons_a_point_cannot_recompute() -> None:
    """A map stored before 2026-12-25 carried the Koshizuka & Oka and Lethe errors (which
    counted their T = 0 point); a point keeps no series, so they are dropped, and nothing else."""
    run = {"label": "C=0.2", "stable": 1, "front_error_mm": 0.1, "front_error_ko": 0.09,
           "front_abs_dev_ko_mm": 4.0, "front_error_lethe": 0.08}
    out = m.rederive({"runs": [dict(run)]})
    assert out["runs"] == [{"label": "C=0.2", "stable": 1, "front_error_mm": 0.1}]
    assert set(m.db.RELEASE_POINT_FIELDS) == {"front_error_ko", "front_abs_dev_ko_mm", "front_error_lethe"}
