"""wcmps.validation.merge_study_record / write_study: the study files of scripts/."""

from __future__ import annotations

import json
import math
from pathlib import Path

from wcmps.validation import merge_study_record, write_study


def test_a_record_replaces_the_one_with_its_key_and_the_order_holds(tmp_path: Path) -> None:
    out = tmp_path / "sub" / "study.json"  # the folder is made
    key, order = (lambda x: (x["s"], x.get("c", 0.0))), (lambda x: (-x["s"], x.get("c", 0.0)))
    merge_study_record(out, {"s": 0.2, "v": 1, "cpu": "A"}, key, description="d", command="c", order=order)
    merge_study_record(out, {"s": 0.3, "v": 2, "cpu": "B"}, key, description="d", command="c", order=order)
    merge_study_record(out, {"s": 0.3, "c": 0.15, "v": 3, "cpu": "B"}, key, description="d", command="c", order=order)
    data = merge_study_record(out, {"s": 0.2, "c": 0.0, "v": 4, "cpu": "A"}, key, description="d2", command="c2",
                              order=order, cpu_summary=True)
    assert json.loads(out.read_text()) == data
    assert [(r["s"], r["v"]) for r in data["records"]] == [(0.3, 2), (0.3, 3), (0.2, 4)]
    assert (data["description"], data["command"], data["cpu"]) == ("d2", "c2", "A / B")


def test_without_an_order_the_new_record_goes_last_and_nan_is_written_as_null(tmp_path: Path) -> None:
    out = tmp_path / "study.json"
    out.write_text(json.dumps({"records": [{"k": "b"}, {"k": "a"}], "other": 1}))
    data = merge_study_record(out, {"k": "b", "x": math.nan}, lambda x: x["k"], description="d", command="c")
    assert [r["k"] for r in data["records"]] == ["a", "b"] and data["other"] == 1 and "cpu" not in data
    assert json.loads(out.read_text())["records"][1]["x"] is None
    write_study(out, {"records": []})
    assert out.read_text() == '{\n "records": []\n}\n' and not list(tmp_path.glob("*.tmp"))


def test_fields_set_the_study_constants_and_keep_the_other_top_level_entries(tmp_path: Path) -> None:
    out = tmp_path / "study.json"
    out.write_text(json.dumps({"records": [], "other": 1, "depth_m": 0.1}))
    data = merge_study_record(out, {"k": "a"}, lambda x: x["k"], description="d", command="c",
                              fields={"depth_m": 0.2, "period_s": 1.3})
    assert (data["other"], data["depth_m"], data["period_s"]) == (1, 0.2, 1.3)
    assert json.loads(out.read_text()) == data


def test_run_study_reports_a_divergence_as_its_status_and_keeps_going() -> None:
    from wcmps import SimulationDiverged
    from wcmps.validation import run_study

    class Stub:
        def __init__(self, fail: bool) -> None:
            self.fail, self.calls = fail, []

        def run(self, t_end: float, progress: bool) -> None:
            self.calls.append((t_end, progress))
            if self.fail:
                raise SimulationDiverged("a particle left", step=3, time=0.1, particle_ids=[7], good_step=2,
                                         good_time=0.09, status="left_domain")

    ok, bad = Stub(False), Stub(True)
    status, wall = run_study(ok, 1.5)  # type: ignore[arg-type]
    assert status == "ok" and wall >= 0 and ok.calls == [(1.5, False)]
    status, _ = run_study(bad, 1.5)  # type: ignore[arg-type]
    assert status.startswith("diverged: simulation diverged at step 3") and "left_domain" in status
