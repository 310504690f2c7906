"""Dam-break rung: metric functions on synthetic data and one tiny end-to-end run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wcmps.benchmarks.dam_break import case
from wcmps.probes import pressure_at
from wcmps.scene import Kind

A = case.A


def lattice(x0: float, y0: float, x1: float, y1: float, l0: float) -> tuple[np.ndarray, np.ndarray]:
    """Particle centres of a rectangle on the lattice, as the scene fills it."""
    nx, ny = int(round((x1 - x0) / l0)), int(round((y1 - y0) / l0))
    X, Y = np.meshgrid(x0 + (np.arange(nx) + 0.5) * l0, y0 + (np.arange(ny) + 0.5) * l0)
    return X.ravel(), Y.ravel()


L0 = A / 10
RE = 3.1 * L0


# ----------------------------------------------------------------------------- front / height
def test_front_and_height_of_the_initial_column_are_exact():
    x, y = lattice(0.0, 0.0, A, 2 * A, L0)
    assert case.front_position(x, y, L0, RE) == pytest.approx(A, abs=1e-12)
    assert case.column_height(x, y, L0, RE) == pytest.approx(2 * A, abs=1e-12)


def test_front_ignores_lone_splash_particles_and_airborne_fluid():
    x, y = lattice(0.0, 0.0, A, 2 * A, L0)
    # a lone particle on the bed far ahead, and a blob of fluid in the air further still
    bx, by = lattice(2.5 * A, 0.5 * A, 3.0 * A, 0.8 * A, L0)
    x = np.concatenate([x, [3.0 * A], bx])
    y = np.concatenate([y, [0.5 * L0], by])
    assert case.front_position(x, y, L0, RE) == pytest.approx(A, abs=1e-12)
    # a thin layer (two rows) on the bed does count: it has neighbours
    lx, ly = lattice(A, 0.0, 2.0 * A, 2 * L0, L0)
    x2, y2 = np.concatenate([x, lx]), np.concatenate([y, ly])
    assert case.front_position(x2, y2, L0, RE) == pytest.approx(2.0 * A, abs=1e-12)


def test_height_ignores_a_droplet_and_fluid_away_from_the_wall():
    x, y = lattice(0.0, 0.0, A, A, L0)
    xs = np.concatenate([x, [0.5 * L0], [0.5 * A]])   # a droplet at the wall, a particle inside
    ys = np.concatenate([y, [1.8 * A], [1.9 * A]])
    assert case.column_height(xs, ys, L0, RE) == pytest.approx(A, abs=1e-12)
    # only fluid far from the wall: no height
    fx, fy = lattice(2 * A, 0.0, 3 * A, A, L0)
    assert math.isnan(case.column_height(fx, fy, L0, RE))


def test_no_fluid_gives_nan():
    e = np.array([])
    assert math.isnan(case.front_position(e, e, L0, RE))
    assert math.isnan(case.column_height(e, e, L0, RE))


# ----------------------------------------------------------------------------- errors
def test_compare_mean_absolute_relative_deviation():
    t = np.linspace(0.0, 3.0, 301)
    v = 1.0 + t
    tr = np.array([0.5, 1.0, 2.0, 2.5, 5.0])         # 5.0 lies outside the simulated range
    vr = 1.1 * (1.0 + tr)
    c = case.compare(t, v, tr, vr)
    assert c["n"] == 4
    assert c["mard"] == pytest.approx(0.1 / 1.1, rel=1e-9)
    assert c["mad"] == pytest.approx(np.mean(0.1 * (1 + tr[:4])), rel=1e-9)
    # v_max drops reference points at or beyond the wall
    c = case.compare(t, v, tr, vr, v_max=3.0)
    assert c["n"] == 2
    # NaN in the simulated series is skipped, not propagated
    v2 = v.copy()
    v2[::7] = np.nan
    assert case.compare(t, v2, tr, vr)["mard"] == pytest.approx(0.1 / 1.1, rel=1e-3)
    assert math.isnan(case.compare(t[:1], v[:1], tr, vr)["mard"])


def test_compare_leaves_out_the_release_point():
    # a reference that starts with the initial state (T = 0, Z = 1, as the Koshizuka & Oka
    # curve does) must not add a zero deviation that every run gets by construction
    t = np.linspace(0.0, 3.0, 301)
    v = 1.0 + t
    tr = np.array([0.0, 1.0, 2.0])
    vr = np.array([1.0, 2.2, 3.3])
    c = case.compare(t, v, tr, vr)
    assert c["n"] == 2
    assert c["mard"] == pytest.approx(0.1 / 1.1, rel=1e-9)
    # also with a shift that puts the simulated start before it
    assert case.compare(t, v, tr, vr, shift=-0.5)["n"] == 2
    # the rung's Koshizuka & Oka reference does start there
    T, _ = case.load_reference("ko_front")
    assert T[0] == 0.0


def test_best_shift_recovers_a_known_lag():
    t = np.linspace(0.0, 4.0, 401)
    f = lambda s: 1.0 + 0.2 * s * s  # noqa: E731
    tr = np.linspace(0.5, 3.0, 11)
    shift, mard = case.best_shift(t, f(t), tr, f(tr - 0.2))
    assert shift == pytest.approx(0.2, abs=1e-9)
    assert mard < 1e-3
    assert case.compare(t, f(t), tr, f(tr - 0.2))["mard"] > 0.02


def test_reference_data_load():
    T, Z = case.load_reference("mm_front")
    assert len(T) == 15 and np.all(np.diff(T) > 0) and Z[-1] > 4.0
    tau, H = case.load_reference("mm_height")
    assert len(tau) == 17 and H[0] < 1.0 and np.all(np.diff(H) < 0)
    for key in ("ko_front", "mm_front_lethe"):
        x, y = case.load_reference(key)
        assert len(x) >= 9 and y[0] == pytest.approx(1.0, abs=0.12)


# ----------------------------------------------------------------------------- pressure
def test_pressure_noise_of_a_synthetic_probe_signal():
    dt = 1e-4
    t = np.arange(0.0, 0.6, dt)
    slow = 1000.0 * np.sin(2 * np.pi * 2.0 * t) ** 2 + 500.0
    hf = 200.0 * np.sin(2 * np.pi * 1000.0 * t)
    p = slow + hf
    p[t < 0.1] = np.nan                               # dry before the impact
    s = case.pressure_noise(t, p)
    assert s["wet_t"] == pytest.approx(0.1, abs=2 * dt)
    assert s["hf_rms"] == pytest.approx(200.0 / math.sqrt(2), rel=0.1)
    assert s["peak"] == pytest.approx(1700.0, rel=0.01)
    dry = case.pressure_noise(t, np.full_like(t, np.nan))
    assert math.isnan(dry["wet_t"]) and math.isnan(dry["hf_rms"])


def test_probe_pressure_uniform_field_and_dry_point():
    x, y = lattice(0.0, 0.0, A, A, L0)
    kind = np.full(x.shape, Kind.FLUID, dtype=np.int8)
    p = np.full(x.shape, 1234.0)
    n0 = 1.0
    assert case.probe_pressure(x, y, p, kind, (0.5 * A, 0.5 * A), RE, n0) == pytest.approx(1234.0)
    assert math.isnan(case.probe_pressure(x, y, p, kind, (3 * A, 0.5 * A), RE, n0))


# ----------------------------------------------------------------------------- end to end
def test_tiny_dam_break_runs_and_behaves():
    sim = case.setup(resolution=8, threads=1)
    assert sim.n_fluid == 8 * 16
    r = case.run_one(8, 1.2, threads=1)
    assert r["stable"] == 1
    assert 200 <= r["steps"] <= 1500
    s = r["_series"]
    assert s["Z"][0] == pytest.approx(1.0)
    assert s["Z"][-1] > 1.1                           # the front moved right
    assert s["H"][-1] < 1.0                           # the column fell
    assert np.all(np.isfinite(s["Z"])) and np.all(np.isfinite(s["E"]))
    assert np.nanmax(s["E"]) <= 1.0 + 1e-3            # energy does not grow
    assert s["E"][-1] < 1.0
    assert r["front_points_mm"] >= 1 and math.isfinite(r["front_error_mm"])
    # the cheap probe follows wcmps.probes.pressure_at; the state has no NaN
    sim.run(0.05)
    st = sim.state()
    for a in (st.x, st.y, st.u, st.v, st.p):
        assert np.all(np.isfinite(a))
    pt = (0.5 * A, 0.3 * A)
    mine = case.probe_pressure(sim.view("x"), sim.view("y"), sim.view("p"), sim.view("kind"), pt,
                               sim.params.re, sim.n0)
    assert mine == pytest.approx(float(pressure_at(sim, [pt])[0]), rel=1e-9)
    assert mine > 0


@pytest.mark.parametrize("level", [case.Level.QUICK, case.Level.DEFAULT, case.Level.FULL])
def test_stabiliser_configs_start_with_the_defaults_and_cover_every_gradient_form(level) -> None:
    from wcmps.defaults import DEFAULTS, default_params
    from wcmps.params import PressureGradient

    cfgs = case._stabilisers(level)["configs"]
    g = default_params(1.0, velocity_scale=1.0).pressure_gradient.value
    # the first row is the defaults: the rung reuses its main run of that resolution for it
    assert cfgs[0] == (DEFAULTS["shifting"], DEFAULTS["artificial_viscosity"], DEFAULTS["bulk_viscosity"],
                       case.FREE_SLIP, g)
    assert len(set(cfgs)) == len(cfgs)  # no run twice
    # each gradient form once with everything else at the defaults
    forms = [c[4] for c in cfgs if c[:4] == cfgs[0][:4]]
    assert sorted(forms) == sorted(v.value for v in PressureGradient)
    for c in cfgs:
        PressureGradient(c[4])  # a valid form name (a typo would only fail hours into the rung)


def test_the_figure_series_keeps_the_peaks():
    """Every k-th sample drew the wall-pressure peaks 8.22 / 5.60 against the table's 8.78 / 5.74."""
    t = np.linspace(0.0, 6.0, 30001)
    p = np.exp(-((t - 3.1234) / 0.002) ** 2) * 8.78  # a sharp impact peak between the kept samples
    px, py = case._decimate(t, p)
    assert len(px) <= 2 * 2500 + 2 and max(py) == pytest.approx(8.78, rel=1e-3)
    assert px == sorted(px)  # time order
    short_x, short_y = case._decimate(t[:100], p[:100])
    assert short_x == t[:100].tolist() and short_y == p[:100].tolist()  # short series unchanged
    nan_x, nan_y = case._decimate(t, np.full_like(t, np.nan))
    assert len(nan_x) == math.ceil(t.size / math.ceil(t.size / 2500)) and all(math.isnan(v) for v in nan_y)


def test_energy_rise_sees_a_rise_below_the_initial_energy() -> None:
    """max E/E0 - 1 is 0 for a series that never exceeds E0; the rise above the running
    minimum is not (a dip to 0.90 and a return to 0.912 is a rise of 0.012)."""
    e = np.array([1.0, 0.97, 0.93, 0.90, 0.905, 0.912, 0.91, 0.88])
    assert float(np.max(e) - 1.0) == 0.0
    assert case.energy_rise(e) == pytest.approx(0.012)
    assert case.energy_rise(np.array([1.0, 0.9, 0.8])) == 0.0  # only losses
    assert math.isnan(case.energy_rise(np.array([])))
    assert math.isnan(case.energy_rise(np.array([1.0, np.nan])))
    target = next(t for t in case.TARGETS if t["metric"].startswith("energy"))
    assert target["metric"] == "energy_rise" and target["value"] == 0.01


def test_rederive_adds_energy_rise_from_the_stored_energy_curve() -> None:
    """A result of the code before energy_rise gets it from its own stored E/E0 curve (the
    series run() computes it from); a run that has it keeps it, one without a curve is an error."""
    e = [1.0, 0.97, 0.90, 0.912, None, 0.88]
    front = {"x": [0.0, 1.0, 2.0], "y": [1.0, 1.5, 2.5]}
    result = {"runs": [{"label": "a/l0=20"}, {"label": "a/l0=40", "energy_rise": 0.5}],
              "plots": [{"id": "front", "curves": [{"label": "a/l0=20", **front}, {"label": "a/l0=40", **front}]},
                        {"id": "energy", "curves": [{"label": "a/l0=20", "y": e[:4]},
                                                    {"label": "a/l0=40", "y": e}]}]}
    out = case.rederive(result)
    assert out is result
    assert out["runs"][0]["energy_rise"] == case.energy_rise(np.array(e[:4], dtype=float)) == pytest.approx(0.012)
    assert out["runs"][1]["energy_rise"] == 0.5
    with pytest.raises(ValueError, match="no stored energy curve"):
        case.rederive({"runs": [{"label": "a/l0=80"}], "plots": result["plots"]})
    nan_run = case.rederive({"runs": [{"label": "a/l0=40"}], "plots": result["plots"]})
    assert math.isnan(nan_run["runs"][0]["energy_rise"])  # a gap (None) in the curve: not a number


def test_rederive_recomputes_the_release_point_comparisons_from_the_stored_front() -> None:
    """The Koshizuka & Oka and Lethe errors of a result of the code that counted their T = 0
    point come from the run's own stored front curve; the stabiliser-comparison records (no
    series) lose them, and so does their table."""
    T = np.arange(0.0, 3.05, 0.05)
    Z = 1.0 + 0.35 * T * T                     # a front a little ahead of the experiments
    old = case.front_errors(T, Z)
    ko = case.load_reference("ko_front")
    sel = (ko[1] < case.Z_WALL) & (ko[0] <= T[-1])
    # the old reading: the same mean with the T = 0 point's zero in it
    n = int(sel.sum())
    assert n >= 3 and ko[0][0] == 0.0
    stale = old["front_error_ko"] * (n - 1) / n
    stab = {"resolution": 40, "T_end": 6.0,
            "runs": [{"shifting": 0.01, "artificial_viscosity": 0.0, "bulk_viscosity": 0.05, "walls": "no-slip",
                      "pressure_gradient": "min", "stable": 1, "diverged_T": None, "front_error_mm": 0.1,
                      "front_error_ko": 0.09, "height_error_mm": 0.03, "wall_p_hf_rms_rel": 0.3,
                      "wall_p_peak_rel": 5.0, "wall_s": 1.0}]}
    old_table = {"title": "Stabiliser comparison, a/l0 = 40, to T = 6", "columns": ["front error KO"], "rows": []}
    result = {"runs": [{"label": "a/l0=20", "energy_rise": 0.0, "front_error_ko": stale, "front_error_mm": old["front_error_mm"]}],
              "plots": [{"id": "front", "curves": [{"label": "a/l0=20", "x": T.tolist(), "y": Z.tolist()}]}],
              "stabiliser_comparison": stab, "tables": [{"title": "Stability map"}, old_table]}
    out = case.rederive(result)
    r = out["runs"][0]
    for k in case.RELEASE_POINT_FIELDS:
        assert r[k] == old[k]
    assert r["front_error_ko"] > stale
    assert r["front_error_mm"] == old["front_error_mm"]       # Table 2 has no T = 0 point: untouched
    assert "front_error_ko" not in out["stabiliser_comparison"]["runs"][0]
    assert out["tables"][0] == {"title": "Stability map"}
    assert out["tables"][1] == case._stabiliser_table(out["stabiliser_comparison"])
    assert not any("KO" in c for c in out["tables"][1]["columns"])
    # a run without its front curve cannot be brought up to date
    with pytest.raises(ValueError, match="no stored front curve"):
        case.rederive({"runs": [{"label": "a/l0=80", "energy_rise": 0.0}], "plots": []})
