"""scripts/carry_over_equivalent.py: results are carried over a code change only when the
rung's quick level gives bitwise the same numbers (timings aside), on the same machine and
thread count, and the stored result did not change in between."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from _scripts import load_script

REPO = Path(__file__).resolve().parents[1]
C = load_script("carry_over_equivalent.py")


def _quick(front: float = 0.0667, wall_s: float = 1.0) -> dict:
    return {"schema": 1, "rung": "dam_break", "level": "quick", "command": "wcmps validate ...",
            "provenance": {"timestamp": f"t{wall_s}", "elapsed_s": 3 * wall_s, "input_hash": "q"},
            "runs": [{"label": "a/l0=10", "front_error_mm": front, "steps": 5808, "wall_s": wall_s,
                      "particle_steps_per_s": 7e6 / wall_s}],
            "tables": [{"title": "map", "columns": ["Courant", "wall p noise / rho g 2a", "wall s"],
                        "rows": [[0.2, 0.92, wall_s], [0.5, 0.46, 2 * wall_s]]}],
            "pareto": {"cost_metric": "wall_s"}}


def test_timings_and_provenance_are_left_out_and_physics_kept() -> None:
    n = C.numbers_only(_quick())
    assert "provenance" not in n and "command" not in n and "pareto" not in n
    assert n["runs"] == [{"label": "a/l0=10", "front_error_mm": 0.0667, "steps": 5808}]
    assert n["tables"][0]["columns"] == ["Courant", "wall p noise / rho g 2a"]  # wall pressure stays
    assert n["tables"][0]["rows"] == [[0.2, 0.92], [0.5, 0.46]]


def test_digest_ignores_timings_and_sees_the_last_bit_of_a_number() -> None:
    assert C.digest(_quick(wall_s=1.0)) == C.digest(_quick(wall_s=7.5))
    a = 0.0667
    b = math.nextafter(a, 1.0)  # one ulp away
    assert a != b and C.digest(_quick(front=a)) != C.digest(_quick(front=b))


@pytest.fixture
def world(tmp_path, monkeypatch):
    """A results folder with one stored rung, and a fake installation whose code hash and
    quick level the test sets."""
    res = tmp_path / "results"
    res.mkdir()
    stored = {"schema": 1, "rung": "dam_break", "level": "default", "runs": [],
              "provenance": {"input_hash": "OLD", "git_revision": "aaa"}}
    (res / "dam_break.json").write_text(json.dumps(stored))
    state = {"hash": "OLD", "quick": _quick(), "cpu": "CPU X"}
    monkeypatch.setattr(C.v, "input_hash", lambda rung, level: state["hash"])
    monkeypatch.setattr(C.v, "cpu_model", lambda: state["cpu"])
    monkeypatch.setattr(C, "_quick", lambda rung, work, threads: state["quick"])
    monkeypatch.setattr(C, "_git_rev", lambda repo: "rev-" + state["hash"])
    return res, state, tmp_path


def _carry(res: Path, tmp: Path) -> int:
    return C.carry(res, tmp / "new", 2, REPO, tmp / "old" / "record.json")


def test_an_identical_quick_level_carries_the_result_over(world) -> None:
    res, state, tmp = world
    assert C.record(res, tmp / "old", 2, REPO) == 0
    state["hash"], state["quick"] = "NEW", _quick(wall_s=9.0)  # changed code, same numbers
    assert _carry(res, tmp) == 0
    prov = json.loads((res / "dam_break.json").read_text())["provenance"]
    assert prov["input_hash"] == "NEW"
    (c,) = prov["carried_over"]
    assert (c["from_hash"], c["to_hash"], c["from_revision"], c["to_revision"]) == ("OLD", "NEW", "rev-OLD", "rev-NEW")
    assert c["cpu"] == "CPU X" and c["threads"] == 2 and c["quick_digest"] == C.digest(state["quick"])


@pytest.mark.parametrize("change", ["numbers", "stored", "cpu"])
def test_anything_else_leaves_the_result_as_it_was(world, change) -> None:
    res, state, tmp = world
    C.record(res, tmp / "old", 2, REPO)
    state["hash"] = "NEW"
    before = (res / "dam_break.json").read_text()
    if change == "numbers":
        state["quick"] = _quick(front=0.0668)
    elif change == "stored":  # rerun (or edited) after the record
        d = json.loads(before)
        d["provenance"]["input_hash"] = "OTHER"
        before = json.dumps(d)
        (res / "dam_break.json").write_text(before)
    else:
        state["cpu"] = "CPU Y"
    rc = _carry(res, tmp)
    assert rc == (2 if change == "cpu" else 0)
    assert (res / "dam_break.json").read_text() == before


def test_a_result_the_installed_code_did_not_make_is_not_recorded(world) -> None:
    res, state, tmp = world
    state["hash"] = "SOMETHING ELSE"  # the stored result is stale under the installed code
    C.record(res, tmp / "old", 2, REPO)
    assert json.loads((tmp / "old" / "record.json").read_text())["rungs"] == {}


def test_timing_rungs_are_never_carried(world) -> None:
    res, state, tmp = world
    (res / "dam_break.json").rename(res / "performance.json")
    d = json.loads((res / "performance.json").read_text())
    d["rung"] = "performance"
    (res / "performance.json").write_text(json.dumps(d))
    C.record(res, tmp / "old", 2, REPO)
    assert json.loads((tmp / "old" / "record.json").read_text())["rungs"] == {}


def test_a_description_only_change_carries_only_when_asked(world) -> None:
    """--description: the rung's prose corrected, every number bitwise the same."""
    res, state, tmp = world
    state["quick"] = _quick() | {"description": "the head 3 Hd upstream"}
    C.record(res, tmp / "old", 2, REPO)
    state["hash"], state["quick"] = "NEW", _quick() | {"description": "the head over -3.5 to -2.5 Hd"}
    before = (res / "dam_break.json").read_text()
    assert _carry(res, tmp) == 0
    assert (res / "dam_break.json").read_text() == before  # not asked: left stale
    assert C.carry(res, tmp / "new", 2, REPO, tmp / "old" / "record.json", description=True) == 0
    d = json.loads((res / "dam_break.json").read_text())
    assert d["description"] == "the head over -3.5 to -2.5 Hd" and d["provenance"]["input_hash"] == "NEW"
    assert "description replaced" in d["provenance"]["carried_over"][0]["evidence"]


def test_a_description_change_does_not_hide_a_change_of_numbers(world) -> None:
    res, state, tmp = world
    state["quick"] = _quick() | {"description": "old words"}
    C.record(res, tmp / "old", 2, REPO)
    state["hash"], state["quick"] = "NEW", _quick(front=0.0668) | {"description": "new words"}
    before = (res / "dam_break.json").read_text()
    assert C.carry(res, tmp / "new", 2, REPO, tmp / "old" / "record.json", description=True) == 0
    assert (res / "dam_break.json").read_text() == before


def test_record_can_be_limited_to_named_rungs(world) -> None:
    res, state, tmp = world
    assert C.record(res, tmp / "old", 2, REPO, ["ogee"]) == 2  # not stored: refused
    assert C.record(res, tmp / "old", 2, REPO, ["dam_break"]) == 0
    assert list(json.loads((tmp / "old" / "record.json").read_text())["rungs"]) == ["dam_break"]


def test_carry_refuses_another_thread_count(world) -> None:
    res, state, tmp = world
    C.record(res, tmp / "old", 2, REPO)
    state["hash"] = "NEW"
    before = (res / "dam_break.json").read_text()
    assert C.carry(res, tmp / "new", 4, REPO, tmp / "old" / "record.json") == 2
    assert (res / "dam_break.json").read_text() == before


def test_unchanged_code_carries_nothing_and_a_second_carry_keeps_the_first(world) -> None:
    res, state, tmp = world
    C.record(res, tmp / "old", 2, REPO)
    before = (res / "dam_break.json").read_text()
    assert C.carry(res, tmp / "new", 2, REPO, tmp / "old" / "record.json") == 0  # same hash
    assert (res / "dam_break.json").read_text() == before
    state["hash"] = "MID"
    assert C.carry(res, tmp / "new", 2, REPO, tmp / "old" / "record.json") == 0
    C.record(res, tmp / "mid", 2, REPO)
    state["hash"] = "NEW"
    assert C.carry(res, tmp / "new2", 2, REPO, tmp / "mid" / "record.json") == 0
    prov = json.loads((res / "dam_break.json").read_text())["provenance"]
    assert [(c["from_hash"], c["to_hash"]) for c in prov["carried_over"]] == [("OLD", "MID"), ("MID", "NEW")]
    assert prov["input_hash"] == "NEW"


@pytest.mark.parametrize("argv", [["record", "--description"], ["carry", "--rung", "ogee", "--record", "r.json"]])
def test_an_option_of_the_other_phase_is_refused(argv, tmp_path) -> None:
    with pytest.raises(SystemExit) as exc:
        C.main([*argv, "--results", str(tmp_path), "--work", str(tmp_path / "w"), "--threads", "1"])
    assert exc.value.code == 2


class _RungWithRederive:
    """A rung whose new code adds ``twice`` (twice the front error) to every run, from what
    the result already stores, and has one more target."""
    DESCRIPTION = "new words"
    TARGETS = [{"metric": "front_error_mm", "op": "<=", "value": 0.05},
               {"metric": "twice", "op": "<=", "value": 0.2, "levels": ["default", "full"]}]

    @staticmethod
    def rederive(result: dict) -> dict:
        for r in result["runs"]:
            r.setdefault("twice", 2 * r["front_error_mm"])
        return result


def _completed(quick: dict, level: str) -> dict:
    out = json.loads(json.dumps(quick))
    _RungWithRederive.rederive(out)
    out["targets"] = [t for t in _RungWithRederive.TARGETS if level in t.get("levels", [level])]
    out["description"] = "new words"
    return out


def test_a_field_derived_from_stored_series_carries_only_when_asked_and_completes_the_stored_result(
        world, monkeypatch) -> None:
    """--rederive: the old quick result completed by the new code's rederive() (with its
    targets and description) is bitwise the new quick result; the stored result gets the
    field from its own numbers, nothing else of it changes."""
    res, state, tmp = world
    monkeypatch.setattr(C.v, "rung_module", lambda rung: _RungWithRederive)
    stored = json.loads((res / "dam_break.json").read_text())
    stored["runs"] = [{"label": "a/l0=80", "front_error_mm": 0.1129}]
    (res / "dam_break.json").write_text(json.dumps(stored))
    assert C.record(res, tmp / "old", 2, REPO, revision="05d3679") == 0
    rec = json.loads((tmp / "old" / "record.json").read_text())
    assert rec["git_revision"] == "05d3679"
    assert json.loads((tmp / "old" / rec["rungs"]["dam_break"]["quick_result"]).read_text()) == state["quick"]
    state["hash"], state["quick"] = "NEW", _completed(_quick(wall_s=4.0), "quick")
    before = (res / "dam_break.json").read_text()
    assert _carry(res, tmp) == 0
    assert (res / "dam_break.json").read_text() == before  # not asked: left stale
    assert C.carry(res, tmp / "new", 2, REPO, tmp / "old" / "record.json", rederive=True) == 0
    d = json.loads((res / "dam_break.json").read_text())
    assert d["runs"] == [{"label": "a/l0=80", "front_error_mm": 0.1129, "twice": 0.2258}]
    assert [t["metric"] for t in d["targets"]] == ["front_error_mm", "twice"]  # the default level's
    assert d["description"] == "new words" and d["provenance"]["input_hash"] == "NEW"
    (c,) = d["provenance"]["carried_over"]
    assert "rederive()" in c["evidence"] and c["from_revision"] == "05d3679"


def test_a_derived_field_does_not_hide_a_change_of_numbers(world, monkeypatch) -> None:
    res, state, tmp = world
    monkeypatch.setattr(C.v, "rung_module", lambda rung: _RungWithRederive)
    C.record(res, tmp / "old", 2, REPO)
    state["hash"], state["quick"] = "NEW", _completed(_quick(front=0.0668), "quick")  # a run changed too
    before = (res / "dam_break.json").read_text()
    assert C.carry(res, tmp / "new", 2, REPO, tmp / "old" / "record.json", rederive=True) == 0
    assert (res / "dam_break.json").read_text() == before


@pytest.mark.parametrize("argv", [["record", "--rederive"], ["carry", "--revision", "abc", "--record", "r.json"]])
def test_rederive_and_revision_belong_to_their_phase(argv, tmp_path) -> None:
    with pytest.raises(SystemExit) as exc:
        C.main([*argv, "--results", str(tmp_path), "--work", str(tmp_path / "w"), "--threads", "1"])
    assert exc.value.code == 2
