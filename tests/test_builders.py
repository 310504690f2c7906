"""Tests for wcmps/builders.py (geometry builders) and benchmarks/weirs/reference.py.

Both modules are loaded by path, so these tests run before the compiled extension
``wcmps._core`` exists (``wcmps/__init__.py`` may import it).
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str, rel: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / rel)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


B = _load("wcmps_builders_under_test", "wcmps/builders.py")
R = _load("weirs_reference_under_test", "benchmarks/weirs/reference.py")

HD = 0.1
P = 0.2


def ogee(**kw):
    args = dict(approach_height=P, upstream_length=0.5, downstream_length=0.2)
    args.update(kw)
    return B.wes_ogee_crest(args.pop("design_head", HD), **args)


def _index_of(poly, point, tol=1e-12):
    d = np.hypot(*(poly - np.asarray(point)).T)
    i = int(np.argmin(d))
    assert d[i] <= tol, f"vertex {point} not in polyline (nearest {d[i]:.3g})"
    return i


# ---------------------------------------------------------------------------
# primitives
# ---------------------------------------------------------------------------
def test_line_and_arc_sampling():
    pts = B.line((0, 0), (1, 0), max_segment=0.3)
    assert len(pts) == 5 and np.allclose(pts[:, 0], [0, 0.25, 0.5, 0.75, 1.0])
    assert len(B.line((0, 0), (1, 1))) == 2
    assert len(B.line((0, 0), (1, 1), 7)) == 7
    a = B.arc((1.0, 2.0), 0.5, 0.0, math.pi, 0.05)
    assert np.allclose(np.hypot(a[:, 0] - 1.0, a[:, 1] - 2.0), 0.5)
    assert np.allclose(a[0], (1.5, 2.0)) and np.allclose(a[-1], (0.5, 2.0))
    assert B.segment_lengths(a).max() <= 0.05 * (1 + 1e-12)
    # clockwise when theta1 < theta0
    cw = B.arc((0, 0), 1.0, math.pi / 2, 0.0, n=4)
    assert len(cw) == 5 and np.all(B.turning_angles(cw) < 0)


def test_concat_removes_joint_duplicates():
    p = B.concat(B.line((0, 0), (1, 0)), B.line((1, 0), (1, 1)), [(1, 1), (2, 1)])
    assert p.shape == (4, 2)
    assert np.allclose(p, [(0, 0), (1, 0), (1, 1), (2, 1)])
    assert B.concat().shape == (0, 2)


def test_resample_keeps_corners_and_length():
    p = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 0.35)])
    r = B.resample(p, 0.1)
    assert B.segment_lengths(r).max() <= 0.1 + 1e-15
    assert math.isclose(B.polyline_length(r), 1.35, rel_tol=1e-14)
    for v in p:
        _index_of(r, v)


def test_function_graph_points_on_curve_and_spacing():
    pts = B.function_graph(lambda x: np.sin(3 * x), 0.0, 2.0, 0.02, n=5)
    assert np.array_equal(pts[:, 1], np.sin(3 * pts[:, 0]))
    L = B.segment_lengths(pts)
    assert L.max() <= 0.02 and L.min() > 0.5 * 0.02


def test_polyline_from_segments_tangent_arc():
    theta = math.atan2(-2.0, 3.0)
    p = B.polyline_from_segments((0.0, 10.0), [("line", 2.0), ("by", (3.0, -2.0)),
                                               ("arc", 7.0, -theta), ("line", 1.0)],
                                 max_segment=0.05)
    assert B.segment_lengths(p).max() <= 0.05 * (1 + 1e-12)
    ang = B.tangent_angles(p)
    assert math.isclose(ang[-1], 0.0, abs_tol=1e-12)  # horizontal after the bucket
    turns = B.turning_angles(p)
    # the only corner is the line -> slope joint; the arc joins the slope tangentially
    big = np.flatnonzero(np.abs(turns) > 0.05 / 7.0 * 1.01)
    assert len(big) == 1 and math.isclose(turns[big[0]], theta, rel_tol=1e-12)
    with pytest.raises(ValueError):
        B.polyline_from_segments((0, 0), [("spline", 1.0)])


def test_offset_polyline_distance():
    p = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)])
    o = B.offset_polyline(p, 0.1)  # fluid side = left = inside the corner
    assert np.allclose(o, [(0.0, 0.1), (0.9, 0.1), (0.9, 1.0)])


def test_measurement_helpers():
    sq = np.array([(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)], dtype=float)
    assert B.polyline_length(sq) == 4.0
    assert np.allclose(B.turning_angles(sq), [math.pi / 2] * 3)
    assert np.allclose(B.left_normals(sq)[0], (0, 1))


# ---------------------------------------------------------------------------
# WES ogee crest
# ---------------------------------------------------------------------------
def test_wes_constants_follow_from_tangent_construction():
    k = B.wes_ogee_key_points(1.0, approach_height=2.0)
    # the vertical face position 0.2818 Hd is reproduced by the tangent construction
    assert math.isclose(k["face_top"][0], -B.WES_UPSTREAM_FACE_X, abs_tol=1e-12)
    assert math.isclose(2.0 - k["face_top"][1], B.WES_UPSTREAM_FACE_DEPTH, abs_tol=5e-5)
    assert np.allclose(k["arc_joints"][:, 0], [-0.175, -0.276], atol=1e-14)
    assert np.allclose(k["arc_radii"], B.WES_UPSTREAM_RADII)
    # tangent point of the 0.7:1 face (x_t = 1.6675 Hd, y_t = 1.2877 Hd)
    assert math.isclose(k["tangent_point"][0], 1.66752, abs_tol=1e-5)
    assert math.isclose(2.0 - k["tangent_point"][1], 1.28766, abs_tol=1e-5)


def test_ogee_apex_floor_and_ends():
    p = ogee(crest_x=1.5)
    k = B.wes_ogee_key_points(HD, approach_height=P, crest_x=1.5, upstream_length=0.5,
                              downstream_length=0.2)
    i = _index_of(p, (1.5, P), tol=1e-15)
    assert p[i, 1] == P and np.max(p[:, 1]) == P  # apex is the highest point
    assert np.allclose(p[0], (1.0, 0.0)) and np.allclose(p[-1], k["end"])
    assert np.allclose(k["end"], k["toe"] + (0.2, 0.0))
    assert np.min(p[:, 1]) == 0.0  # the floor at approach_height below the apex
    q = ogee(crest_y=10.0)
    assert math.isclose(q[:, 1].max(), 10.0) and math.isclose(q[:, 1].min(), 10.0 - P)


def test_ogee_downstream_points_on_power_law():
    p = ogee()
    k = B.wes_ogee_key_points(HD, approach_height=P, upstream_length=0.5)
    xt = k["tangent_point"][0]
    m = (p[:, 0] >= 0.0) & (p[:, 0] <= xt)
    x, y = p[m, 0], P - p[m, 1]  # y down from the apex
    assert m.sum() > 20
    assert np.allclose(x ** 1.85, 2.0 * HD ** 0.85 * y, rtol=1e-12, atol=1e-15)
    assert np.allclose(p[m, 1] - P, B.wes_crest_elevation(x, HD), atol=1e-15)


def test_ogee_upstream_points_on_compound_circles():
    p = ogee()
    k = B.wes_ogee_key_points(HD, approach_height=P, upstream_length=0.5)
    bounds = [0.0, -0.175 * HD, -0.276 * HD, -0.2818 * HD]
    for c, r, hi, lo in zip(k["arc_centers"], k["arc_radii"], bounds[:-1], bounds[1:]):
        m = (p[:, 0] <= hi + 1e-15) & (p[:, 0] >= lo - 1e-15) & (p[:, 1] > k["face_top"][1] - 1e-15)
        assert m.sum() >= 8
        assert np.allclose(np.hypot(*(p[m] - c).T), r, rtol=0, atol=1e-14)


def test_ogee_vertical_face_and_floor():
    p = ogee()
    k = B.wes_ogee_key_points(HD, approach_height=P, upstream_length=0.5)
    i0, i1 = _index_of(p, k["heel"]), _index_of(p, k["face_top"])
    assert i1 > i0 + 1
    assert np.all(p[i0:i1 + 1, 0] == k["heel"][0])  # exactly vertical
    assert np.all(np.diff(p[i0:i1 + 1, 1]) > 0)  # walked upwards
    assert np.all(p[: i0 + 1, 1] == 0.0)


def test_ogee_fluid_left_orientation():
    p = ogee()
    n = B.left_normals(p)
    t = B.tangent_angles(p)
    floor = np.abs(t) < 1e-14
    assert np.allclose(n[floor], (0.0, 1.0))  # interior normal up on floor and apron
    k = B.wes_ogee_key_points(HD, approach_height=P, upstream_length=0.5)
    face = np.isclose(p[:-1, 0], k["heel"][0]) & np.isclose(p[1:, 0], k["heel"][0])
    assert face.any() and np.allclose(n[face], (-1.0, 0.0))  # vertical face: fluid upstream
    # every normal on the crest points into the upper half plane (fluid above the crest)
    crest = (p[:-1, 0] > k["face_top"][0] + 1e-12) & (p[1:, 0] <= k["toe"][0] + 1e-12)
    assert np.all(n[crest, 1] > 0.0)
    # net turning: +90 at the heel, then through the crest to the face, back to 0
    assert math.isclose(np.sum(B.turning_angles(p)), 0.0, abs_tol=1e-12)


def test_ogee_c1_at_joints_analytic():
    k = B.wes_ogee_key_points(HD, approach_height=P, upstream_length=0.5)
    c, r, j = k["arc_centers"], k["arc_radii"], k["arc_joints"]
    # R1 tangent to the horizontal at the apex: centre straight below
    assert np.allclose(c[0], k["apex"] - (0.0, r[0]), atol=1e-15)
    # internal tangency: joint, and both centres collinear, |c_i - c_{i+1}| = R_i - R_{i+1}
    for i in range(2):
        assert math.isclose(np.hypot(*(j[i] - c[i])), r[i], rel_tol=1e-13)
        assert math.isclose(np.hypot(*(j[i] - c[i + 1])), r[i + 1], rel_tol=1e-13)
        assert math.isclose(np.hypot(*(c[i] - c[i + 1])), r[i] - r[i + 1], rel_tol=1e-13)
    # R3 meets the vertical face with a vertical tangent: centre level with face top
    assert math.isclose(c[2][1], k["face_top"][1], abs_tol=1e-15)
    assert math.isclose(c[2][0] - r[2], k["face_top"][0], abs_tol=1e-15)
    # power law slope at the tangent point equals the face slope V/H = 1/0.7
    xt = k["tangent_point"][0]
    slope = 1.85 * xt ** 0.85 / (2.0 * HD ** 0.85)
    assert math.isclose(slope, 1.0 / 0.7, rel_tol=1e-13)
    face_dir = k["toe"] - k["tangent_point"]
    assert math.isclose(face_dir[0] / -face_dir[1], 0.7, rel_tol=1e-12)


@pytest.mark.parametrize("joint", ["face_top", "arc_joint_0", "arc_joint_1", "apex",
                                   "tangent_point"])
def test_ogee_c1_at_joints_discrete(joint):
    """The turn at each smooth joint is O(spacing): it shrinks as the spacing shrinks."""
    turns = []
    for h in (HD / 50, HD / 400):
        p = ogee(max_segment=h, n=1)
        k = B.wes_ogee_key_points(HD, approach_height=P, upstream_length=0.5)
        pt = k["arc_joints"][int(joint[-1])] if joint.startswith("arc") else k[joint]
        i = _index_of(p, pt, tol=1e-14)
        turns.append(abs(B.turning_angles(p)[i - 1]))
    assert turns[0] < 0.2  # a sampled smooth curve, not a corner
    assert turns[1] < turns[0] / 4.0  # -> 0 with refinement (apex: ~h^0.85)


def test_ogee_max_segment_respected():
    for ms in (None, HD / 7.0, 0.003):
        p = ogee(max_segment=ms)
        lim = HD / 50 if ms is None else ms
        assert B.segment_lengths(p).max() <= lim * (1 + 1e-9)
        assert B.segment_lengths(p).min() > 0.0


def test_ogee_other_slopes_and_low_weir():
    p = ogee(downstream_slope=(1.0, 1.0))
    k = B.wes_ogee_key_points(HD, approach_height=P, downstream_slope=1.0, upstream_length=0.5)
    assert math.isclose(1.85 * k["tangent_point"][0] ** 0.85 / (2 * HD ** 0.85), 1.0)
    _index_of(p, k["tangent_point"], tol=1e-14)
    # P/Hd = 0.5 is below the tangent depth: the power law runs down to the floor
    low = B.wes_ogee_key_points(HD, approach_height=0.05, upstream_length=0.5)
    assert low["truncated"] and low["tangent_point"] is None
    q = ogee(approach_height=0.05)
    assert math.isclose(low["toe"][0] ** 1.85, 2 * HD ** 0.85 * 0.05, rel_tol=1e-12)
    assert np.allclose(q[-1], low["toe"] + (0.2, 0.0))


def test_ogee_scales_exactly_with_hd():
    base = B.wes_ogee_crest(1.0, approach_height=2.0, upstream_length=3.0,
                            downstream_length=0.5)
    for s in (0.01, 0.37, 25.0):
        p = B.wes_ogee_crest(s, approach_height=2.0 * s, upstream_length=3.0 * s,
                             downstream_length=0.5 * s)
        assert p.shape == base.shape
        assert np.allclose(p, s * base, rtol=1e-13, atol=1e-13 * s)


@settings(max_examples=25, deadline=None, database=None)
@given(hd=st.floats(1e-3, 1e3), p_ratio=st.floats(0.2, 5.0), slope=st.floats(0.3, 3.0),
       up=st.floats(0.3, 6.0))
def test_ogee_property_valid_any_head(hd, p_ratio, slope, up):
    p = B.wes_ogee_crest(hd, approach_height=p_ratio * hd, downstream_slope=slope,
                         upstream_length=up * hd, downstream_length=hd)
    assert p.dtype == np.float64 and p.ndim == 2 and p.shape[1] == 2
    assert np.all(np.isfinite(p))
    L = B.segment_lengths(p)
    assert L.min() > 0.0 and L.max() <= hd / 50 * (1 + 1e-9)
    assert math.isclose(p[:, 1].max(), p_ratio * hd, rel_tol=1e-12)
    assert math.isclose(p[:, 1].min(), 0.0, abs_tol=1e-12 * hd)
    assert np.all(np.diff(p[:, 0]) >= -1e-12 * hd)  # x never decreases (no overhang)
    n = B.left_normals(p)
    assert np.all(n[:, 1] > -1e-9)  # fluid never below a wall segment
    # scale invariance of the dimensionless profile
    q = B.wes_ogee_crest(1.0, approach_height=p_ratio, downstream_slope=slope,
                         upstream_length=up, downstream_length=1.0)
    assert q.shape == p.shape and np.allclose(p / hd, q, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("kw, msg", [
    (dict(design_head=0.0), "design_head"),
    (dict(design_head=-1.0), "design_head"),
    (dict(design_head=float("nan")), "design_head"),
    (dict(approach_height=0.0), "approach_height"),
    (dict(approach_height=float("nan")), "approach_height"),
    (dict(approach_height=0.01), "upstream quadrant"),
    (dict(downstream_slope=(0.0, 1.0)), "downstream_slope"),
    (dict(downstream_slope=-0.7), "downstream_slope"),
    (dict(downstream_slope=(0.7, float("nan"))), "downstream_slope"),
    (dict(downstream_slope=1e-200), "downstream_slope H/V"),  # was OverflowError
    (dict(downstream_slope=(1.0, 1e300)), "downstream_slope H/V"),
    (dict(design_head=True), r"design_head \(Hd\) must be a real number"),  # booleans and text were read
    (dict(design_head="2"), r"design_head \(Hd\) must be a real number"),
    (dict(upstream_length=0.0), "upstream_length"),
    (dict(upstream_length=0.02), "upstream_length"),
    (dict(downstream_length=-0.1), "downstream_length"),
    (dict(max_segment=0.0), "max_segment"),
    (dict(crest_x=float("inf")), "crest_x"),
    (dict(n=0), "n must"),
])
def test_ogee_input_validation(kw, msg):
    with pytest.raises(ValueError, match=msg):
        ogee(**kw)


def test_a_numpy_scalar_slope_is_its_number():
    """np.array(0.7) raised TypeError: len() of unsized object."""
    assert np.array_equal(ogee(downstream_slope=np.array(0.7)), ogee(downstream_slope=0.7))


# ---------------------------------------------------------------------------
# broad-crested weir
# ---------------------------------------------------------------------------
def test_broad_crested_vertical_faces():
    p = B.broad_crested_weir(0.5, 0.2, upstream_length=1.0, downstream_length=0.8, x0=2.0,
                             floor_y=-1.0)
    assert np.allclose(p, [(1.0, -1.0), (2.0, -1.0), (2.0, -0.8), (2.5, -0.8),
                           (2.5, -1.0), (3.3, -1.0)])
    assert np.allclose(B.turning_angles(p), [math.pi / 2, -math.pi / 2, -math.pi / 2,
                                             math.pi / 2])
    n = B.left_normals(p)
    assert np.allclose(n[0], (0, 1)) and np.allclose(n[2], (0, 1))
    assert np.allclose(n[1], (-1, 0)) and np.allclose(n[3], (1, 0))


def test_broad_crested_sloped_faces_and_resample():
    p = B.broad_crested_weir(1.0, 0.5, upstream_length=1.0, downstream_length=1.0,
                             upstream_face_slope=(1.0, 1.0), downstream_face_slope=2.0,
                             max_segment=0.05)
    assert B.segment_lengths(p).max() <= 0.05 * (1 + 1e-12)
    for v in [(-1.5, 0), (-0.5, 0), (0, 0.5), (1, 0.5), (2, 0), (3, 0)]:
        _index_of(p, v)
    assert np.all(B.left_normals(p)[:, 1] > 0)  # sloped faces: fluid always above


@pytest.mark.parametrize("kw", [dict(crest_length=0), dict(weir_height=-1),
                                dict(upstream_length=0), dict(downstream_length=float("nan")),
                                dict(upstream_face_slope=0.0), dict(downstream_face_slope=(1, 0)),
                                dict(x0=float("nan"))])
def test_broad_crested_validation(kw):
    args = dict(crest_length=0.5, weir_height=0.2, upstream_length=1.0, downstream_length=1.0)
    args.update(kw)
    with pytest.raises(ValueError):
        B.broad_crested_weir(**args)


# ---------------------------------------------------------------------------
# Bos (1989) and ogee reference coefficients
# ---------------------------------------------------------------------------
def test_reference_data_copied_with_headers():
    for f in (R.BOS_C_FILE, R.BOS_CV_FILE):
        text = f.read_text()
        assert text.startswith("# Source: Bos")
        assert f.parent == ROOT / "benchmarks" / "weirs" / "data"
    assert list(R.bos_C_table().columns) == ["h_over_L", "C"]
    assert len(R.bos_C_table()) == 27 and len(R.bos_Cv_table()) == 31


def test_bos_C_values_and_range():
    for r in (0.1, 0.2, 0.3):
        assert math.isclose(R.bos_C(r), 0.848, abs_tol=1e-3)
    assert math.isclose(R.bos_C(1.5335), 1.0554, abs_tol=1e-3)
    # non-decreasing up to the digitising noise (0.84851 -> 0.84844 near h/L = 0.2)
    assert np.all(np.diff(R.bos_C(np.linspace(0.07, 1.53, 50))) >= -1e-4)
    assert isinstance(R.bos_C(0.2), float) and R.bos_C([0.2, 0.4]).shape == (2,)
    for bad in (0.05, 1.6):
        with pytest.raises(ValueError, match="data range"):
            R.bos_C(bad)
    assert R.bos_C(2.0, extrapolate=True) == R.bos_C(1.53350586882)
    with pytest.raises(ValueError):
        R.bos_C(float("nan"))


def test_bos_Cv_deep_approach_and_theory():
    assert R.bos_Cv(0.0) == 1.0
    assert math.isclose(R.bos_Cv(1e-4), 1.0, abs_tol=1e-4)
    x = np.linspace(0.0, 0.4, 41)
    assert np.allclose(R.bos_Cv(x), R.bos_Cv_theory(x), rtol=1e-3)
    assert R.bos_Cv_theory(0.0) == 1.0
    cv = R.bos_Cv_theory(0.5)
    assert math.isclose(cv ** (2 / 3), 1 + 4 / 27 * 0.25 * cv ** 2, rel_tol=1e-13)
    with pytest.raises(ValueError):
        R.bos_Cv(0.8)
    assert math.isclose(R.bos_Cv(0.8, extrapolate=True), R.bos_Cv_theory(0.8))
    with pytest.raises(ValueError):
        R.bos_Cv(-0.1)


def test_broad_crested_discharge_deep_approach():
    # deep approach: Cv = 1, q = (2/3) sqrt(2/3 g) C h^1.5 with C = 0.848
    h, L = 0.1, 0.5
    q = R.broad_crested_discharge(h, L)
    assert math.isclose(q, 2 / 3 * math.sqrt(2 / 3 * 9.81) * R.bos_C(h / L) * h ** 1.5,
                        rel_tol=1e-14)
    Q_deep, info = R.broad_crested_discharge(h, L, P=1e6, full_output=True)
    assert math.isclose(info["Cv"], 1.0, abs_tol=1e-6) and math.isclose(Q_deep, q, rel_tol=1e-6)
    assert math.isclose(R.broad_crested_discharge(h, L, b=3.0), 3 * q, rel_tol=1e-14)
    qs = R.broad_crested_discharge(np.array([0.05, 0.1]), L)
    assert qs.shape == (2,) and math.isclose(qs[1], q)


def test_broad_crested_discharge_approach_velocity():
    h, L, P = 0.1, 0.5, 0.2
    Q, info = R.broad_crested_discharge(h, L, P=P, full_output=True)
    # consistency of the iterated state: Cv from C A*/A, H1 = h Cv^(2/3), C from H1/L
    assert math.isclose(info["Cv"], R.bos_Cv(info["C"] * h / (h + P)), rel_tol=1e-14)
    assert math.isclose(info["H1"], h * info["Cv"] ** (2 / 3), rel_tol=1e-14)
    assert math.isclose(info["C"], R.bos_C(info["H1"] / L), rel_tol=1e-12)
    # energy balance: H1 = h + v^2 / 2g with v = q / (h + P), within the digitising error
    v = Q / (h + P)
    assert math.isclose(info["H1"], h + v * v / (2 * 9.81), rel_tol=2e-3)
    assert info["Cv"] > 1.0 and Q > R.broad_crested_discharge(h, L)
    Qs = R.broad_crested_discharge(h, L, P=P, head="static")
    assert math.isclose(Qs, Q, rel_tol=1e-3)  # C is flat there: the abscissa hardly matters
    with pytest.raises(ValueError, match="0.35"):
        R.broad_crested_discharge(0.2, 0.5, P=0.2)
    for bad in (dict(h=0.0), dict(h=-1), dict(L=0), dict(P=0), dict(b=float("nan"))):
        args = dict(h=0.1, L=0.5, b=1.0, P=0.2)
        args.update(bad)
        with pytest.raises(ValueError):
            R.broad_crested_discharge(**args)


@settings(max_examples=25, deadline=None, database=None)
@given(h=st.floats(0.02, 0.5), hl=st.floats(0.08, 1.4), hp=st.floats(0.01, 0.33))
def test_broad_crested_round_trip(h, hl, hp):
    L = h / hl
    P = h / hp - h  # h/(h+P) = hp <= 0.33
    q, info = R.broad_crested_discharge(h, L, P=P, full_output=True, extrapolate=True)
    C, back = R.broad_crested_C_from_measurement(q, h, L, P, full_output=True,
                                                 extrapolate=True)
    assert math.isclose(C, info["C"], rel_tol=1e-11)
    assert math.isclose(back["Cv"], info["Cv"], rel_tol=1e-11)
    assert math.isclose(back["H1"], info["H1"], rel_tol=1e-11)


def test_C_from_measurement_basic():
    h, L, P = 0.1, 0.5, 0.3
    q = R.broad_crested_discharge(h, L, P=P)
    C, info = R.broad_crested_C_from_measurement(q, h, L, P, full_output=True)
    assert math.isclose(C, 0.848, abs_tol=1e-3) and math.isclose(info["C_bos"], C, rel_tol=1e-12)
    # ignoring the approach velocity would overstate C by Cv
    assert math.isclose(R.broad_crested_C_from_measurement(q, h, L), C * info["Cv"],
                        rel_tol=1e-13)
    with pytest.raises(ValueError):
        R.broad_crested_C_from_measurement(-1.0, h, L, P)


def test_ogee_design_coefficient():
    c = R.ogee_design_coefficient(1.0)  # deep approach, He = Hd
    assert math.isclose(c, 3.95 * math.sqrt(0.3048), rel_tol=1e-12)
    assert math.isclose(c, 2.18, abs_tol=0.005)
    assert math.isclose(R.ogee_design_coefficient(1.0, 1.33), 2.18, abs_tol=0.015)
    assert math.isclose(R.ogee_design_coefficient(1.0, units="ft"), 3.95)
    # lower below the design head, higher above
    assert 0.88 <= R.ogee_design_coefficient(0.5) / c <= 0.92
    assert math.isclose(R.ogee_design_coefficient(1.33) / c, 1.04, abs_tol=0.01)
    he = np.linspace(0.05, 1.6, 60)
    assert np.all(np.diff(R.ogee_design_coefficient(he)) > 0)
    assert np.all(np.diff(R.ogee_design_coefficient(1.0, np.linspace(0, 3, 31))) >= 0)
    assert R.ogee_design_coefficient(1.0, 0.5) < c
    # independent closed form (Hager): within 1 % for a deep approach
    assert np.allclose(R.hager_standard_crest_coefficient(he), R.ogee_design_coefficient(he),
                       rtol=0.01)
    with pytest.raises(ValueError, match="chart range"):
        R.ogee_design_coefficient(2.0)
    assert R.ogee_design_coefficient(2.0, extrapolate=True) == R.ogee_design_coefficient(1.6)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            R.ogee_design_coefficient(bad)
    with pytest.raises(ValueError):
        R.ogee_design_coefficient(1.0, -0.1)


def test_offset_polyline_miter_limit_is_checked():
    p = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    for bad in (0.5, 0.0, -1.0, float("nan"), float("inf"), None):
        with pytest.raises(ValueError, match="miter_limit"):
            B.offset_polyline(p, 0.1, miter_limit=bad)
    # a 90 degree turn: miter factor sqrt(2), capped at the limit when the limit is lower
    np.testing.assert_allclose(np.hypot(*(B.offset_polyline(p, 0.1)[1] - p[1])), 0.1 * math.sqrt(2))
    np.testing.assert_allclose(np.hypot(*(B.offset_polyline(p, 0.1, miter_limit=1.0)[1] - p[1])), 0.1)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), [0.1, float("nan")]])
def test_wes_crest_elevation_refuses_non_finite_x(bad):
    with pytest.raises(ValueError, match="finite"):
        B.wes_crest_elevation(bad, 1.0)
    assert np.all(np.isfinite(B.wes_crest_elevation(np.linspace(-0.28, 2.0, 50), 1.0)))


# ---------------------------------------------------------------------------
# bad counts and runaway sizes get a plain ValueError naming the argument
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("call, name", [
    (lambda: B.line((0, 0), (1, 0), n="a"), "n"),
    (lambda: B.line((0, 0), (1, 0), n=2.5), "n"),
    (lambda: B.line((0, 0), (1, 0), n=True), "n"),
    (lambda: B.arc((0, 0), 1.0, 0.0, 1.0, n=None or "3"), "n"),
    (lambda: B.function_graph(np.sin, 0.0, 1.0, 0.1, n=float("nan")), "n"),
    (lambda: B.function_graph(np.sin, 0.0, 1.0, 0.1, oversample="many"), "oversample"),
    (lambda: ogee(n="eight"), "n"),
])
def test_bad_counts_name_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"^{name} must be an integer"):
        call()


def test_integral_float_counts_still_accepted():
    assert np.array_equal(B.line((0, 0), (1, 0), n=3.0), B.line((0, 0), (1, 0), n=3))


@pytest.mark.parametrize("call", [
    lambda: ogee(downstream_slope=1e6),  # a 1e6 H : 1 V face runs 1e5 m at Hd/50 vertices
    lambda: B.line((0, 0), (1e9, 0), max_segment=1e-3),
    lambda: B.resample([[0, 0], [1e9, 0]], 1e-3),
    lambda: B.arc((0, 0), 1.0, 0.0, 1e9, max_segment=0.1),
    lambda: B.arc((0, 0), 1.0, 0.0, 1.0, n=10 ** 9),
])
def test_runaway_sizes_are_refused_before_allocating(call):
    with pytest.raises(ValueError, match="segments"):
        call()



def test_degenerate_builder_calls_get_a_message() -> None:
    """An audit: a full-circle arc without max_segment came back as one vertex, a None list
    of segments raised a bare TypeError, and a graph whose arc length the oversampled grid
    misses (oscillations finer than it) reached a RuntimeError marked as unreachable."""
    with pytest.raises(ValueError, match="needs max_segment or n"):
        B.arc((0, 0), 1.0, 0.0, 2 * np.pi)
    with pytest.raises(ValueError, match="needs max_segment or n"):
        B.polyline_from_segments((0, 0), [("arc", 1.0, 2 * np.pi)])
    assert len(B.arc((0, 0), 1.0, 0.0, 2 * np.pi, n=8)) == 9
    assert len(B.arc((0, 0), 1.0, 0.0, 0.5 * np.pi)) == 2  # below pi the chord stays the default
    with pytest.raises(ValueError, match="segments must be a list"):
        B.polyline_from_segments((0, 0), None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="raise oversample"):
        B.function_graph(lambda x: 0.01 * np.sin(2e4 * x), 0.0, 1.0, 0.01)
