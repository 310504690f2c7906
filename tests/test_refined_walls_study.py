"""scripts/refined_walls.py: its records (one per variant and wall refinement, merged into
the study file) with the variants faked, and its slug probe reading on a short real run."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from _scripts import load_script

S = load_script("refined_walls.py")


def test_records_are_keyed_by_variant_and_refinement(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    calls: list[tuple[str, int, int]] = []

    def fake(name: str):
        def run(m: int, threads: int) -> dict[str, Any]:
            calls.append((name, m, threads))
            return {"stable": 1, "value": 10 * m + len(calls)}
        return run

    monkeypatch.setattr(S, "VARIANTS", {"slug": fake("slug"), "dam_break": fake("dam_break")})
    out = tmp_path / "rw.json"
    assert S.main(["--threads", "1", "--out", str(out)]) == 0
    assert calls == [("slug", 1, 1), ("slug", 2, 1), ("dam_break", 1, 1), ("dam_break", 2, 1)]
    recs = json.loads(out.read_text())["records"]
    assert [(r["variant"], r["wall_refinement"]) for r in recs] == [("slug", 1), ("slug", 2), ("dam_break", 1),
                                                                    ("dam_break", 2)]
    # rerunning one variant at one refinement replaces that record only
    assert S.main(["--only", "dam_break", "--refinement", "2", "--threads", "1", "--out", str(out)]) == 0
    recs2 = json.loads(out.read_text())["records"]
    assert len(recs2) == 4
    changed = [r for r, o in zip(recs2, recs) if r != o]
    assert [(r["variant"], r["wall_refinement"]) for r in changed] == [("dam_break", 2)]


def test_the_slug_reads_its_probes_over_the_window(monkeypatch: pytest.MonkeyPatch) -> None:
    # a short, coarse slug: the probes are read from the window's start and normalised by rho g h
    monkeypatch.setattr(S, "SLUG_RES", 5)
    monkeypatch.setattr(S, "SLUG_T_END", 0.12)
    monkeypatch.setattr(S, "SLUG_WINDOW", 0.06)
    r = S.slug(1, 1)
    assert r["status"] == "ok" and r["samples"] > 10
    assert 0.3 < r["p_mean_mid"] < 0.7 and 0.6 < r["p_mean_low"] < 1.2  # about hydrostatic
    assert r["p_noise_mid"] > 0.0
