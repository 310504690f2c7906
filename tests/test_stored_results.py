"""The committed results and report, rechecked without wcmps: each error metric the targets
read is recomputed here from the stored series or values and the reference data beside the
rung, from the definitions the rungs document, and every verdict of the committed report's
summary is re-derived from the stored numbers.

A bug in a rung's metric code, a hand-edited results file, or a report not rebuilt after
its results changed fails here. Nothing is run: the files are read (a few milliseconds).
Written from the rung READMEs' definitions after an independent recheck (2026-12-24) found
every metric equal to round-off; no wcmps code is imported, so none is copied into the
check."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"
G = 9.81


def _load(rung: str) -> dict:
    return json.loads((RESULTS / f"{rung}.json").read_text(encoding="utf-8"))


def _curves(data: dict, plot_id: str) -> dict[str, dict]:
    (plot,) = [p for p in data["plots"] if p["id"] == plot_id]
    return {c["label"]: c for c in plot["curves"]}


def _floats(values: list) -> np.ndarray:
    return np.array([math.nan if v is None else v for v in values], dtype=float)


def _mean_abs_rel_dev(t_sim, v_sim, t_ref, v_ref, v_max: float | None = None) -> float:
    """Mean |sim - ref| / |ref| at the reference points inside the simulated time range (and
    below v_max), the simulated curve interpolated linearly."""
    ts, vs = np.asarray(t_sim, float), _floats(v_sim)
    ok = np.isfinite(ts) & np.isfinite(vs)
    ts, vs = ts[ok], vs[ok]
    sel = (t_ref >= ts[0]) & (t_ref <= ts[-1]) & (v_ref != 0)
    if v_max is not None:
        sel &= v_ref < v_max
    return float(np.mean(np.abs(np.interp(t_ref[sel], ts, vs) - v_ref[sel]) / np.abs(v_ref[sel])))


def _reference(name: str) -> tuple[np.ndarray, np.ndarray]:
    df = pd.read_csv(REPO / "benchmarks" / "dam_break" / "data" / name, comment="#")
    return df.iloc[:, 0].to_numpy(float), df.iloc[:, 1].to_numpy(float)


def test_dam_break_front_and_height_errors_follow_from_the_stored_curves() -> None:
    """Front Z = x/a against T = t sqrt(2g/a), Martin & Moyce Table 2 points with Z < 4, no
    shift; height H = h/2a against tau = t sqrt(g/a), Table 6 (the stored curves are the
    full series the metrics read, every 0.05 in T)."""
    d = _load("dam_break")
    front, height = _curves(d, "front"), _curves(d, "height")
    mm_front = _reference("martin_moyce1952_front_n2_2_table2_ocellaris.csv")
    mm_height = _reference("martin_moyce1952_height_n2_2_table6_ocellaris.csv")
    assert len(d["runs"]) >= 3
    for run in d["runs"]:
        f, h = front[run["label"]], height[run["label"]]
        assert np.all(np.diff(f["x"]) > 0) and f["x"][-1] >= 3.0
        assert run["front_error_mm"] == pytest.approx(_mean_abs_rel_dev(f["x"], f["y"], *mm_front, v_max=4.0),
                                                      rel=1e-9)
        assert run["height_error_mm"] == pytest.approx(_mean_abs_rel_dev(h["x"], h["y"], *mm_height), rel=1e-9)
        # the height table's time scale is tau, not T: read against T it would be far off
        assert _mean_abs_rel_dev(f["x"], h["y"], *mm_height) > 5 * run["height_error_mm"]


def test_dahan_ghaleh_row_errors_follow_from_the_stored_values() -> None:
    """Rows 1-6 against the design report (SPEC 3.4) at 600 m3/s; Fr = V / sqrt(g d); the
    1:100 twin against the prototype run at its spacing, worst row."""
    design = {"toe_depth": 1.10, "toe_velocity": 9.10, "bucket_depth": 0.55, "bucket_velocity": 18.12,
              "bucket_froude": 7.8, "jet_length": 29.1}
    runs = _load("dahan_ghaleh")["runs"]
    at_600 = [r for r in runs if r["discharge"] == 600.0]
    assert len(at_600) >= 4
    for r in runs:
        assert r["bucket_froude"] == pytest.approx(r["bucket_velocity"] / math.sqrt(G * r["bucket_depth"]),
                                                   rel=1e-12)
    for r in at_600:
        for row, ref in design.items():
            assert r[f"{row}_error"] == pytest.approx(abs(r[row] / ref - 1.0), rel=1e-9, abs=1e-15), (r["label"], row)
    (twin,) = [r for r in runs if r["scale"] != 1.0]
    (proto,) = [r for r in at_600 if r["scale"] == 1.0 and r["spacing"] == twin["spacing"]]
    worst = max(abs(twin[row] / proto[row] - 1.0) for row in design)
    assert twin["scale_agreement"] == pytest.approx(worst, rel=1e-9)


def test_ogee_discharge_coefficient_follows_from_the_stored_head() -> None:
    """C = q / He^1.5 with the energy head He = h + U^2 / 2g read upstream."""
    runs = _load("ogee")["runs"]
    assert len(runs) >= 9
    for r in runs:
        assert r["He"] == pytest.approx(r["h"] + r["approach_velocity"] ** 2 / (2 * G), rel=1e-12)
        assert r["C"] == pytest.approx(r["q_in"] / r["He"] ** 1.5, rel=1e-12)
        assert r["C_error"] == pytest.approx(abs(r["C"] / r["C_design"] - 1.0), rel=1e-9)


# ------------------------------------------------------------------ report summary

_OPS = {"≤": lambda v, t: v <= t, "<": lambda v, t: v < t, "≥": lambda v, t: v >= t, ">": lambda v, t: v > t,
        "=": lambda v, t: v == t}


def _summary_rows() -> list[dict[str, str]]:
    md = (REPO / "reports" / "validation.md").read_text(encoding="utf-8")
    summary = md.split("\n## Summary\n", 1)[1].split("\n## ", 1)[0]
    rows, rung = [], None
    for line in summary.splitlines():
        if not line.startswith("| ") or line.startswith("| Rung"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        if cells[0]:
            rung = re.search(r"\(`(\w+)`\)", cells[0]).group(1)
        m = re.fullmatch(r"`(\w+)` (\S+) (\S+)", cells[3])
        rows.append({"rung": rung, "metric": m.group(1), "op": m.group(2), "value": m.group(3),
                     "where": cells[4], "measured": cells[5], "result": cells[6]})
    return rows


def _stored_verdict(data: dict, target: dict) -> tuple[float, str]:
    """(value, PASS / MISS / n/a) of one target: 'finest' is the run of largest resolution,
    'all' the worst run (any NaN: n/a), otherwise the run with that label."""
    op = {"<=": "≤", ">=": "≥", "==": "="}.get(target["op"], target["op"])
    runs, where, metric = data["runs"], target["where"], target["metric"]

    def value(run: dict) -> float:
        v = run.get(metric)
        return math.nan if v is None else float(v)

    if where == "finest":
        vals = [value(max(runs, key=lambda r: r["resolution"]))]
    elif where == "all":
        vals = [value(r) for r in runs]
    else:
        vals = [value(r) for r in runs if r["label"] == where]
        assert len(vals) == 1, (data["rung"], where)
    if any(not math.isfinite(v) for v in vals):
        return math.nan, "n/a"
    worst = max(vals) if op in ("≤", "<") else min(vals) if op in ("≥", ">") else \
        next((v for v in vals if v != target["value"]), vals[0])
    return worst, "PASS" if _OPS[op](worst, target["value"]) else "MISS"


def test_every_verdict_of_the_committed_report_follows_from_the_committed_results() -> None:
    rows = _summary_rows()
    expected = []
    for path in sorted(RESULTS.glob("*.json")):
        data = json.loads(path.read_text(encoding="utf-8"))
        for t in data.get("targets", []):
            if data["level"] in t.get("levels", [data["level"]]):
                expected.append((data["rung"], t, *_stored_verdict(data, t)))
    assert len(rows) == len(expected) >= 40
    for row, (rung, t, v, verdict) in zip(rows, expected):
        assert (row["rung"], row["metric"]) == (rung, t["metric"])
        assert row["result"] == verdict, (rung, t["label"])
        if math.isfinite(v):
            assert float(row["measured"]) == pytest.approx(v, rel=2e-3, abs=1e-12), (rung, t["label"])
    head = (REPO / "reports" / "validation.md").read_text(encoding="utf-8").split("\n## Summary", 1)[0]
    n_pass = sum(e[3] == "PASS" for e in expected)
    n_miss = sum(e[3] == "MISS" for e in expected)
    assert f"{len(expected)} target(s): {n_pass} PASS, {n_miss} MISS" in head
