"""Independent 1D hydraulic check of the Dahan Ghaleh spillway (weir, GVF, bucket, jet).

What it computes, along the reconstructed profile of ``geometry.py``:

(a) the head over the broad-crested weir from ``q = C H^1.5`` with ``C = 1.659 m^0.5/s``
    (the paper's design-flood head 2.778 m at q = 461/60 = 7.68 m2/s);
(b) a 1D energy (gradually-varied-flow, standard-step) computation of the supercritical
    flow from the weir toe down the transfer channel, the parabolic transition, the chute,
    the bucket and up the reverse slope to the lip, on the curvilinear bed, with Manning
    friction (``S_f = n^2 V^2 / R_h^(4/3)``, ``R_h = B d/(B + 2d)``, B = 60 m) and the bed
    slope included through the total head ``H = z_b + d cos(theta) + V^2/(2g)`` (d normal to
    the bed). It returns depth, velocity, Froude number ``V/sqrt(g d)``, specific energy
    ``d cos(theta) + V^2/2g`` and bed pressure ``rho g d cos(theta) + rho q V kappa``
    (hydrostatic + centrifugal, ``kappa`` = signed bed curvature: +1/R in the bucket, < 0 on
    the convex parabola) and the cavitation index ``sigma = (p_atm + p - p_v)/(rho V^2/2)``;
(c) the jet from the lip: the USBR trajectory ``y = x tan(theta) - x^2/(K 4 (d + hv)
    cos^2 theta)``, K = 0.9 (USBR, Design of Small Dams), and a pure ballistic jet (lower
    nappe from the lip point, centreline from d/2 and upper nappe from d above the lip,
    normal to the reverse slope), with the jet length to the impact on the plunge-pool floor
    (1018 m) and the maximum jet height above the lip.

Start of (b). Default ``start="critical"``: critical depth at the downstream brink of the
crest, i.e. the crest energy is ``1.5 y_c`` (this is the loss ``H - 1.5 y_c`` = 1.8 % of H
implied by C being 97 % of the ideal 1.705); ``start="weir_head"`` takes the energy as
``H`` (no loss). Across the drop, ``drop_loss="none"`` (default, the design report's
lossless balance) or ``"rand"`` (Rand 1955 free overfall, ``y1 = 0.54 D^0.425 h``,
``D = q^2/(g h^3)``).

Calibration, stated: n = 0.014 is not tuned. The crest elevation, which the paper does not
give, is derived (``derive_crest_elevation``) so that this model reproduces the design
report's bucket-floor velocity 18.12 m/s at q = 10 m2/s; so rows 3-5 at 600 m3/s are matched
by construction and are not an independent check; the toe state, the lip state (0.6 m,
16.54 m/s in the paper) and the jets are predictions.

Only numpy/scipy and the sibling ``geometry`` module are used; this file works imported
as part of the package or loaded by path.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.optimize import brentq

try:  # package import
    from . import geometry as _geo
except ImportError:  # loaded by file path (no parent package)
    import importlib.util as _ilu
    import sys as _sys
    from pathlib import Path as _Path

    _NAME = "_dahan_ghaleh_geometry"
    _geo = _sys.modules.get(_NAME)  # type: ignore[assignment]  # a module once loaded (the branch below)
    if _geo is None:
        _spec = _ilu.spec_from_file_location(_NAME, _Path(__file__).with_name("geometry.py"))
        _geo = _ilu.module_from_spec(_spec)
        _sys.modules[_NAME] = _geo
        _spec.loader.exec_module(_geo)

__all__ = [
    "G", "RHO", "P_VAPOUR", "DESIGN_HEAD", "DESIGN_Q", "WEIR_C", "USBR_K", "SITE_ELEVATION",
    "P_ATM_SITE", "DISCHARGES", "WIDTH", "SPEC_LIP_DEPTH", "SPEC_LIP_VELOCITY",
    "weir_head", "critical_depth", "reservoir_level", "friction_slope", "hydraulic_radius",
    "standard_atmosphere_pressure", "cavitation_index", "supercritical_depth",
    "rand_drop_depth", "gvf_profile", "jet_usbr", "jet_ballistic", "jet_trajectories",
    "one_d_check", "design_report_values", "derive_crest_elevation",
    "derive_transfer_channel_length", "results_table", "results_markdown",
]

G = 9.81                 #: gravity, m/s2
RHO = 1000.0             #: water density, kg/m3
P_VAPOUR = 2330.0        #: vapour pressure of water used by the paper, Pa
WIDTH = 60.0             #: weir and channel width, m (paper)
DESIGN_Q = 461.0 / WIDTH  #: design-flood discharge per metre, m2/s (7.68)
DESIGN_HEAD = 2.778      #: head over the crest at the design flood, m (paper: 0.02778 m at 1:100)
WEIR_C = DESIGN_Q / DESIGN_HEAD ** 1.5   #: 1.659 m^0.5/s
USBR_K = 0.9             #: USBR trajectory factor (SPEC 3.4)
SITE_ELEVATION = 1040.0  #: m, for the atmospheric pressure (assumption)
#: discharges of the paper (m3/s): design (100-year routed), chute/bucket design, 1000-year
DISCHARGES = (461.0, 600.0, 904.0)
SPEC_LIP_DEPTH = 0.6     #: jet depth at the lip at 600 m3/s, m (paper)
SPEC_LIP_VELOCITY = 16.54  #: jet velocity at the lip at 600 m3/s, m/s (paper)


# ---------------------------------------------------------------------------------------
# Elementary relations
# ---------------------------------------------------------------------------------------
def weir_head(q: float, C: float = WEIR_C) -> float:
    """Head over the broad crest from ``q = C H^1.5`` (m); NaN for a NaN ``q``. Raises
    ValueError for a negative ``q`` or a ``C`` that is not positive (a negative number to
    the power 2/3 is a complex one in Python)."""
    if q < 0.0 or not C > 0.0:
        raise ValueError(f"weir_head needs q >= 0 and C > 0, got q = {q!r}, C = {C!r}")
    return (q / C) ** (2.0 / 3.0)


def critical_depth(q: float, g: float = G, cos_theta: float = 1.0) -> float:
    """Critical depth ``(q^2/(g cos theta))^(1/3)`` (m)."""
    return (q * q / (g * cos_theta)) ** (1.0 / 3.0)


def reservoir_level(q: float, geom=None, C: float = WEIR_C) -> float:
    """Reservoir (energy) level crest + H(q). H is treated as the energy head; the still
    water level for an initial fill is this value (the approach velocity head, 4-5 % of H
    with the 3 m weir height, is neglected)."""
    geom = _geo.DEFAULT if geom is None else geom
    return geom.crest_elevation + weir_head(q, C)


def hydraulic_radius(d, width: float | None = WIDTH):
    """``B d/(B + 2d)``; ``width=None`` gives the wide-channel value ``d``."""
    d = np.asarray(d, dtype=float)
    return d if width is None else width * d / (width + 2.0 * d)


def friction_slope(q: float, d, n: float, width: float | None = WIDTH):
    """Manning friction slope ``n^2 V^2 / R_h^(4/3)``."""
    d = np.asarray(d, dtype=float)
    V = q / d
    return n * n * V * V / hydraulic_radius(d, width) ** (4.0 / 3.0)


def standard_atmosphere_pressure(z: float | np.ndarray) -> float | np.ndarray:
    """ISA pressure (Pa) at altitude ``z`` (m): ``101325 (1 - 2.25577e-5 z)^5.25588``.
    At 1040 m: 89.44 kPa."""
    out = 101325.0 * (1.0 - 2.25577e-5 * np.asarray(z, dtype=float)) ** 5.25588
    return float(out) if np.ndim(out) == 0 else out


P_ATM_SITE = standard_atmosphere_pressure(SITE_ELEVATION)  #: 89.44 kPa at 1040 m


def cavitation_index(p_gauge, v, p_atm: float = P_ATM_SITE, p_v: float = P_VAPOUR,  # type: ignore[assignment]  # P_ATM_SITE is a float (computed from the site elevation)
                     rho: float = RHO):
    """``sigma = (p_atm + p_gauge - p_v) / (rho v^2 / 2)`` (paper eqs. 28-29)."""
    v = np.asarray(v, dtype=float)
    return (p_atm + np.asarray(p_gauge, dtype=float) - p_v) / (0.5 * rho * v * v)


def supercritical_depth(H_rel: float, q: float, cos_theta: float = 1.0, g: float = G,
                        guess: float | None = None) -> tuple[float, bool]:
    """Supercritical root ``d`` of ``d cos(theta) + q^2/(2 g d^2) = H_rel``. Returns
    ``(d, choked)``; when ``H_rel`` is below the minimum specific energy the critical depth
    is returned with ``choked=True`` (a jump would form there). Newton from ``guess`` (or
    from the lower bracket), falling back to Brent's method if it leaves the bracket."""
    dc = critical_depth(q, g, cos_theta)
    Emin = 1.5 * dc * cos_theta
    if H_rel <= Emin:
        return dc, True
    k = q * q / (2.0 * g)

    def f(d):
        return d * cos_theta + k / (d * d) - H_rel

    lo = q / math.sqrt(2.0 * g * H_rel)      # f(lo) > 0 (velocity head alone = H_rel)
    d = lo if guess is None or not (lo < guess < dc) else guess
    for _ in range(50):
        fp = cos_theta - 2.0 * k / d ** 3     # < 0 on the supercritical branch
        dn = d - f(d) / fp
        if not (lo <= dn < dc):
            break
        if abs(dn - d) <= 1e-14 * d:
            return dn, False
        d = dn
    return brentq(f, lo, dc, xtol=1e-14, rtol=1e-14), False


def rand_drop_depth(q: float, drop: float, g: float = G) -> float:
    """Depth at the foot of a free (vertical) overfall, Rand (1955):
    ``y1 = 0.54 D^0.425 h`` with the drop number ``D = q^2/(g h^3)``."""
    D = q * q / (g * drop ** 3)
    return 0.54 * D ** 0.425 * drop


# ---------------------------------------------------------------------------------------
# GVF along the profile
# ---------------------------------------------------------------------------------------
def _grid(geom, ds: float | None) -> np.ndarray:
    st = _geo.stations(geom)
    keys = ["weir_toe", "transition_start", "chute_start", "bucket_start", "bucket_floor",
            "bucket_end", "lip"]
    xs = [st[k] for k in keys]
    s = _geo.chainage(geom, np.array(xs))
    if ds is None:
        ds = (s[-1] - s[0]) / 4000.0
    parts = []
    for i in range(len(xs) - 1):
        if xs[i + 1] <= xs[i]:
            continue
        n = max(int(math.ceil((s[i + 1] - s[i]) / ds)), 2)
        parts.append(np.linspace(xs[i], xs[i + 1], n + 1)[:-1])
    parts.append(np.array([xs[-1]]))
    return np.concatenate(parts)


def gvf_profile(q: float, geom=None, n_manning: float = 0.014, *, start: str = "critical",
                drop_loss: str = "none", crest_loss: float = 0.0, weir_C: float = WEIR_C,
                width: float | None | str = "geometry", g: float = G, rho: float = RHO,
                p_atm: float = P_ATM_SITE, p_v: float = P_VAPOUR, ds: float | None = None  # type: ignore[assignment]  # as above
                ) -> dict:
    """Supercritical energy profile from the weir toe to the lip (see the module doc).

    ``q`` (m2/s), lengths and ``n_manning`` are in the geometry's units (for a 1:s model use
    q/s^1.5 and n/s^(1/6)). ``width``: "geometry" (geom.width), a number, or None (wide
    channel, R_h = d). Returns arrays x, chainage, z_bed, theta, curvature, depth, velocity,
    froude, specific_energy, energy_elevation, friction_slope, bed_pressure, sigma, choked,
    plus the scalars head, critical_depth_crest, crest_energy_elevation and toe_energy."""
    geom = _geo.DEFAULT if geom is None else geom
    if width == "geometry":
        width = geom.width
    H = weir_head(q, weir_C)
    yc = critical_depth(q, g)
    if start == "critical":
        Hc = geom.crest_elevation + 1.5 * yc - crest_loss
    elif start == "weir_head":
        Hc = geom.crest_elevation + H - crest_loss
    else:
        raise ValueError("start must be 'critical' or 'weir_head'")
    x = _grid(geom, ds)
    s = _geo.chainage(geom, x)
    z = _geo.bed_elevation(geom, x)
    th = _geo.bed_angle(geom, x)
    kap = _geo.bed_curvature(geom, x)
    # the first point is the toe, on the channel (below a vertical drop, whose x it shares)
    z[0], th[0], kap[0] = geom.toe_elevation, 0.0, 0.0
    c = np.cos(th)
    n = len(x)
    d = np.empty(n)
    choked = np.zeros(n, dtype=bool)
    Hline = np.empty(n)
    if drop_loss == "none":
        d[0], choked[0] = supercritical_depth(Hc - z[0], q, c[0], g)
    elif drop_loss == "rand":
        d[0] = rand_drop_depth(q, geom.drop_height, g)
    else:
        raise ValueError("drop_loss must be 'none' or 'rand'")
    Hline[0] = z[0] + d[0] * c[0] + q * q / (2.0 * g * d[0] ** 2)
    sf = np.empty(n)
    sf[0] = friction_slope(q, d[0], n_manning, width)  # type: ignore[arg-type]  # "geometry" was replaced by geom.width above
    for i in range(1, n):
        dsi = s[i] - s[i - 1]
        Hn = Hline[i - 1] - sf[i - 1] * dsi
        di = d[i - 1]
        for _ in range(8):
            di, ch = supercritical_depth(Hn - z[i], q, c[i], g, guess=di)
            sfi = float(friction_slope(q, di, n_manning, width))  # type: ignore[arg-type]  # as above
            Hnew = Hline[i - 1] - 0.5 * (sf[i - 1] + sfi) * dsi
            if abs(Hnew - Hn) < 1e-10:
                Hn = Hnew
                break
            Hn = Hnew
        di, ch = supercritical_depth(Hn - z[i], q, c[i], g, guess=di)
        d[i], choked[i], sf[i] = di, ch, float(friction_slope(q, di, n_manning, width))  # type: ignore[arg-type]  # as above
        Hline[i] = z[i] + di * c[i] + q * q / (2.0 * g * di * di) if not ch else Hn
    V = q / d
    p_bed = rho * g * d * c + rho * q * V * kap
    return {
        "x": x, "chainage": s, "z_bed": z, "theta": th, "curvature": kap,
        "depth": d, "velocity": V, "froude": V / np.sqrt(g * d),
        "specific_energy": d * c + V * V / (2.0 * g), "energy_elevation": Hline,
        "friction_slope": sf, "bed_pressure": p_bed,
        "sigma": cavitation_index(p_bed, V, p_atm, p_v, rho), "choked": choked,
        "head": H, "critical_depth_crest": yc, "crest_energy_elevation": Hc,
        "toe_energy": float(Hline[0] - z[0]),
    }


# ---------------------------------------------------------------------------------------
# Jets
# ---------------------------------------------------------------------------------------
def _landing(A: float, tan_t: float, y0: float, drop: float) -> float:
    """Positive root x of ``y0 + x tan - x^2/A = -drop``; NaN when the path never comes
    down to that level (its apex below it)."""
    disc = tan_t * tan_t + 4.0 * (drop + y0) / A
    return 0.5 * A * (tan_t + math.sqrt(disc)) if disc >= 0.0 else math.nan


def jet_usbr(d: float, V: float, theta: float, drop: float, K: float = USBR_K,
             g: float = G) -> dict:
    """USBR flip-bucket trajectory ``y = x tan(theta) - x^2/(K 4 (d + hv) cos^2 theta)``
    from the lip (x, y relative to the lip point). ``drop`` = lip - landing elevation.
    Returns length (x at y = -drop), height (max y = K (d+hv) sin^2 theta), x_top."""
    E = d + V * V / (2.0 * g)
    A = K * 4.0 * E * math.cos(theta) ** 2
    t = math.tan(theta)
    return {"length": _landing(A, t, 0.0, drop), "height": K * E * math.sin(theta) ** 2,
            "x_top": 0.5 * A * t, "A": A, "energy": E}


def jet_ballistic(V: float, theta: float, drop: float, x0: float = 0.0, y0: float = 0.0,
                  g: float = G) -> dict:
    """Frictionless ballistic path leaving (x0, y0) (relative to the lip point) at speed V
    and angle theta. Returns length (x of the landing at y = -drop, from the lip), height
    (max y above the lip), x_top. Raises ValueError for a speed that is not positive
    (NaN passes through as NaN)."""
    if V <= 0.0:
        raise ValueError(f"jet_ballistic needs a take-off speed V > 0, got {V!r}")
    A = 2.0 * V * V * math.cos(theta) ** 2 / g
    t = math.tan(theta)
    return {"length": x0 + _landing(A, t, y0, drop), "height": y0 + 0.25 * A * t * t,
            "x_top": x0 + 0.5 * A * t, "A": A}


def jet_trajectories(d: float, V: float, geom=None, K: float = USBR_K, g: float = G,
                     n_points: int = 200) -> dict:
    """USBR and ballistic jets from the lip of ``geom`` for a lip state (d, V).

    Ballistic nappes start on the normal to the reverse slope through the lip: lower at the
    lip point, centreline at d/2, upper at d. All lengths are horizontal distances from the
    lip to the impact on the pool floor; heights are above the lip point. Trajectory arrays
    are in absolute coordinates (x, elevation)."""
    geom = _geo.DEFAULT if geom is None else geom
    th = geom.lip_angle
    x_lip = _geo.stations(geom)["lip"]
    drop = geom.lip_elevation - geom.pool_floor_elevation
    out = {"lip_x": x_lip, "lip_elevation": geom.lip_elevation, "theta": th, "drop": drop}
    u = jet_usbr(d, V, th, drop, K, g)
    out["usbr"] = u
    xs = np.linspace(0.0, u["length"], n_points)
    out["usbr_path"] = np.column_stack(
        [x_lip + xs, geom.lip_elevation + xs * math.tan(th) - xs * xs / u["A"]])
    nrm = np.array([-math.sin(th), math.cos(th)])
    for name, frac in (("lower", 0.0), ("centre", 0.5), ("upper", 1.0)):
        x0, y0 = (float(v) for v in frac * d * nrm)
        b = jet_ballistic(V, th, drop, x0, y0, g)
        out[f"ballistic_{name}"] = b
        xs = np.linspace(x0, b["length"], n_points)
        xr = xs - x0
        out[f"ballistic_{name}_path"] = np.column_stack(
            [x_lip + xs, geom.lip_elevation + y0 + xr * math.tan(th) - xr * xr / b["A"]])
    return out


# ---------------------------------------------------------------------------------------
# The check
# ---------------------------------------------------------------------------------------
def one_d_check(q: float = 10.0, geom=None, n_manning: float = 0.014, **kw) -> dict:
    """1D check at ``q`` (m2/s): keys toe_depth, toe_velocity, bucket_depth,
    bucket_velocity, bucket_froude, bucket_pressure (bed, at the invert), jet_length (USBR
    from the 1D lip state), jet_length_ballistic (lower nappe, from the lip point, as in
    SPEC 3.4), jet_length_ballistic_centre, jet_length_ballistic_upper, jet_height (USBR,
    above the lip), jet_height_ballistic (centreline), lip_depth, lip_velocity, head,
    reservoir_level, min_sigma and its chainage/x, max_bed_pressure, choked, and the profile
    arrays under "profile" (see :func:`gvf_profile`; keyword arguments go to it, plus
    ``K`` for the USBR jet). Also "jets": :func:`jet_trajectories` output."""
    geom = _geo.DEFAULT if geom is None else geom
    K = kw.pop("K", USBR_K)
    g = kw.get("g", G)
    prof = gvf_profile(q, geom, n_manning, **kw)
    x = prof["x"]
    i_inv = int(np.argmin(np.abs(x - _geo.stations(geom)["bucket_floor"])))
    d_lip, V_lip = float(prof["depth"][-1]), float(prof["velocity"][-1])
    jets = jet_trajectories(d_lip, V_lip, geom, K, g)
    i_sig = int(np.argmin(prof["sigma"]))
    return {
        "q": q,
        "n_manning": n_manning,
        "head": prof["head"],
        "reservoir_level": geom.crest_elevation + prof["head"],
        "toe_depth": float(prof["depth"][0]),
        "toe_velocity": float(prof["velocity"][0]),
        "toe_froude": float(prof["froude"][0]),
        "toe_energy": prof["toe_energy"],
        "transition_start_energy": float(np.interp(
            _geo.stations(geom)["transition_start"], x, prof["specific_energy"])),
        "bucket_depth": float(prof["depth"][i_inv]),
        "bucket_velocity": float(prof["velocity"][i_inv]),
        "bucket_froude": float(prof["froude"][i_inv]),
        "bucket_pressure": float(prof["bed_pressure"][i_inv]),
        "bucket_energy_elevation": float(prof["energy_elevation"][i_inv]),
        "lip_depth": d_lip,
        "lip_velocity": V_lip,
        "jet_length": jets["usbr"]["length"],
        "jet_height": jets["usbr"]["height"],
        "jet_length_ballistic": jets["ballistic_lower"]["length"],
        "jet_length_ballistic_centre": jets["ballistic_centre"]["length"],
        "jet_length_ballistic_upper": jets["ballistic_upper"]["length"],
        "jet_height_ballistic": jets["ballistic_centre"]["height"],
        "min_sigma": float(prof["sigma"][i_sig]),
        "min_sigma_chainage": float(prof["chainage"][i_sig]),
        "min_sigma_x": float(x[i_sig]),
        "max_bed_pressure": float(np.max(prof["bed_pressure"])),
        "min_bed_pressure": float(np.min(prof["bed_pressure"])),
        "choked": bool(np.any(prof["choked"])),
        "profile": prof,
        "jets": jets,
    }


def design_report_values() -> list[dict]:
    """SPEC 3.4 / paper Table 2, rows 1-6, at 600 m3/s (q = 10 m2/s): design report value,
    the paper's WC-MPS value and the paper's error %. ``key`` names the matching
    :func:`one_d_check` entry."""
    rows = [
        (1, "depth at the start of the channel (weir toe)", "toe_depth", "m", 1.10, 1.191, 8.1),
        (2, "velocity at the weir toe", "toe_velocity", "m/s", 9.10, 8.42, 7.47),
        (3, "depth at the bucket floor", "bucket_depth", "m", 0.55, 0.59, 6.78),
        (4, "velocity at the bucket floor", "bucket_velocity", "m/s", 18.12, 16.84, 7.06),
        (5, "Froude number at the bucket floor", "bucket_froude", "-", 7.8, 6.93, 11.1),
        (6, "jet length from the lip", "jet_length", "m", 29.1, 25.55, 12.9),
    ]
    return [{"row": r, "quantity": qn, "key": k, "unit": u, "design_report": dv,
             "paper_wcmps": pv, "paper_error_percent": e} for r, qn, k, u, dv, pv, e in rows]


def derive_crest_elevation(geom=None, q: float = 10.0, target_bucket_velocity: float = 18.12,
                           n_manning: float = 0.014, **kw) -> float:
    """Crest elevation for which :func:`one_d_check` gives ``target_bucket_velocity`` at the
    bucket floor (the design report's 18.12 m/s at q = 10 m2/s), all else as ``geom``."""
    geom = _geo.DEFAULT if geom is None else geom
    lay_min = (geom.bucket_invert_elevation + geom.bucket_radius * (1 - math.cos(geom.chute_angle))
               + geom.drop_height + geom.transition_drop)

    def f(zc):
        g2 = replace(geom, crest_elevation=zc)
        return one_d_check(q, g2, n_manning, **kw)["bucket_velocity"] - target_bucket_velocity

    return brentq(f, lay_min + 1e-3, lay_min + 60.0, xtol=1e-6)


def derive_transfer_channel_length(geom=None, chute_start_chainage: float = 110.0) -> float:
    """Transfer-channel length that puts the chute start at ``chute_start_chainage``."""
    geom = _geo.DEFAULT if geom is None else geom
    s_cs = _geo.station_table(geom)["chute_start"]["chainage"]
    return geom.transfer_channel_length + (chute_start_chainage - s_cs)  # type: ignore[operator]  # the station table's chainage is a number


# ---------------------------------------------------------------------------------------
# Tables
# ---------------------------------------------------------------------------------------
def results_table(discharges=DISCHARGES, geom=None, n_manning: float = 0.014, **kw) -> list[dict]:
    """one_d_check (scalars only) at the three discharges (m3/s, divided by geom.width)."""
    geom = _geo.DEFAULT if geom is None else geom
    out = []
    for Q in discharges:
        r = one_d_check(Q / geom.width, geom, n_manning, **kw)
        out.append({"Q": Q, **{k: v for k, v in r.items() if k not in ("profile", "jets")}})
    return out


def results_markdown(discharges=DISCHARGES, geom=None, n_manning: float = 0.014, **kw) -> str:
    """Markdown table of :func:`results_table`."""
    rows = results_table(discharges, geom, n_manning, **kw)
    items = [("q [m2/s]", "q", 2), ("head H [m]", "head", 3),
             ("reservoir level [m]", "reservoir_level", 2), ("toe depth [m]", "toe_depth", 3),
             ("toe velocity [m/s]", "toe_velocity", 2), ("toe Froude", "toe_froude", 2),
             ("E at transition start [m]", "transition_start_energy", 2),
             ("bucket-floor depth [m]", "bucket_depth", 3),
             ("bucket-floor velocity [m/s]", "bucket_velocity", 2),
             ("bucket-floor Froude", "bucket_froude", 2),
             ("bucket-floor pressure [kPa]", "bucket_pressure", 1),
             ("lip depth [m]", "lip_depth", 3), ("lip velocity [m/s]", "lip_velocity", 2),
             ("jet length USBR K=0.9 [m]", "jet_length", 2),
             ("jet length ballistic, lower nappe [m]", "jet_length_ballistic", 2),
             ("jet length ballistic, centreline [m]", "jet_length_ballistic_centre", 2),
             ("jet length ballistic, upper nappe [m]", "jet_length_ballistic_upper", 2),
             ("jet height USBR above lip [m]", "jet_height", 2),
             ("jet height ballistic centreline [m]", "jet_height_ballistic", 2),
             ("min sigma", "min_sigma", 2), ("at chainage [m]", "min_sigma_chainage", 1),
             ("min bed pressure [kPa]", "min_bed_pressure", 1)]
    head = "| quantity | " + " | ".join(f"{r['Q']:.0f} m3/s" for r in rows) + " |"
    lines = [head, "|---|" + "---|" * len(rows)]
    for label, key, nd in items:
        vals = []
        for r in rows:
            v = r[key]
            if key in ("bucket_pressure", "min_bed_pressure"):
                v = v / 1000.0
            vals.append(f"{v:.{nd}f}")
        lines.append(f"| {label} | " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # pragma: no cover
    print(_geo.station_markdown())
    print(results_markdown())
    r = one_d_check(10.0)
    for row in design_report_values():
        print(row["row"], row["quantity"], row["design_report"], f"{r[row['key']]:.3f}")
