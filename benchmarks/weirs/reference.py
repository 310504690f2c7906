"""Reference discharge relations for the weir benchmarks.

Broad-crested weir (Bos 1989)
-----------------------------
Bos, M.G. (1989) *Discharge Measurement Structures*, 3rd ed., ILRI Publication 20,
Wageningen, ch. 4 (broad-crested weirs with a rectangular control section):

    Q = C Cv (2/3) sqrt((2/3) g) b h^1.5

with ``h`` the upstream head over the crest (piezometric), ``b`` the crest width,
``C`` the discharge coefficient (a function of ``H1/L``, ``H1`` the upstream total
energy head over the crest and ``L`` the crest length in the flow direction) and
``Cv`` the approach-velocity coefficient, a function of ``C A*/A`` with ``A* = b h``
(crest width times head) and ``A`` the wetted area of the approach section,
``A = B (h + P)`` (``B = b`` here: the 2D flume has the crest across its full width).
Bos' limits: ``0.08 <= H1/L <= 1.5`` (the digitised curve covers 0.0695..1.5335),
``h/(h + P) <= 0.35``, free flow for tailwater ``ht/h < 0.66``.

The curves come from the digitisation by W. Miller (2010) in the CRAN package
``weirs`` 0.25 (W. Asquith), copied with their ``#`` source headers into ``data/``.

For a rectangular control section ``Cv = (H1/h)^1.5``, and energy conservation in the
approach section gives the closed form behind Bos' ``Cv`` figure

    Cv^(2/3) = 1 + (4/27) (C A*/A)^2 Cv^2,

which :func:`bos_Cv_theory` solves; the digitised curve follows it within 0.1 % for
``C A*/A <= 0.4`` (Bos' range of use) and lies up to 1.1 % above it at 0.765.

WES ogee crest (USBR / USACE)
-----------------------------
:func:`ogee_design_coefficient` gives ``C`` in ``q = C He^1.5`` (SI, m^0.5/s) for the
WES standard crest with a vertical upstream face, from the USBR *Design of Small
Dams*, 3rd ed. (1987): Fig. 9-23 (``C0`` at the design head against ``P/Hd``) times
Fig. 9-24 (``C/C0`` against ``He/Hd``), the USBR design procedure; ``He`` is the total
head including the approach velocity head. :func:`hager_standard_crest_coefficient` is
an independent closed form (Hager 1991; Vischer & Hager 1998) for a cross-check.

This module imports only NumPy and pandas, and reads its data relative to this file.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = [
    "DATA_DIR",
    "BOS_C_FILE",
    "BOS_CV_FILE",
    "FT_TO_SI_C",
    "USBR_C0_P_OVER_HD",
    "USBR_C0_FT",
    "USBR_RATIO_HE_OVER_HD",
    "USBR_RATIO_C_OVER_C0",
    "bos_C_table",
    "bos_Cv_table",
    "bos_C",
    "bos_Cv",
    "bos_Cv_theory",
    "broad_crested_discharge",
    "broad_crested_C_from_measurement",
    "ogee_design_coefficient",
    "hager_standard_crest_coefficient",
]

DATA_DIR = Path(__file__).parent / "data"
BOS_C_FILE = DATA_DIR / "bos1989_broadcrested_C_vs_h_over_L.csv"
BOS_CV_FILE = DATA_DIR / "bos1989_broadcrested_Cv.csv"

#: 1 ft^0.5/s in m^0.5/s: C_SI = C_ft * sqrt(0.3048).
FT_TO_SI_C = math.sqrt(0.3048)

# ---------------------------------------------------------------------------
# USBR Design of Small Dams (1987) ogee-crest design charts, vertical upstream face.
# The points below are readings of the chart curves (Fig. 9-23 and Fig. 9-24), taken
# as approximate values of the published curves (about +-0.01 in C0 and +-0.005 in
# C/C0), NOT a digitisation of a scanned figure and not an official tabulation.
# Cross-checks: C0 -> 3.95 ft^0.5/s for a deep approach is the value quoted in the
# text of Design of Small Dams; the C/C0 points agree with Hager's closed form
# (hager_standard_crest_coefficient) within 0.5 % over 0.05..1.6. Compare them with
# the printed figures before tightening any benchmark tolerance that rests on them.
# ---------------------------------------------------------------------------
#: Fig. 9-23: P/Hd (approach depth over design head) ...
USBR_C0_P_OVER_HD = np.array(
    [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.33, 1.5, 2.0, 3.0])
#: ... and C0 [ft^0.5/s] at He = Hd; flat at 3.95 beyond P/Hd = 3 (deep approach).
USBR_C0_FT = np.array(
    [3.08, 3.46, 3.60, 3.69, 3.75, 3.79, 3.82, 3.87, 3.90, 3.93, 3.94, 3.95, 3.95])
#: Fig. 9-24: He/Hd (actual over design head) ...
USBR_RATIO_HE_OVER_HD = np.array(
    [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.33, 1.4, 1.5, 1.6])
#: ... and C/C0.
USBR_RATIO_C_OVER_C0 = np.array(
    [0.80, 0.815, 0.845, 0.87, 0.89, 0.91, 0.93, 0.95, 0.966, 0.984, 1.00, 1.014,
     1.027, 1.042, 1.049, 1.058, 1.066])


# ---------------------------------------------------------------------------
# data loading
# ---------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _load(path: Path) -> tuple[np.ndarray, np.ndarray]:
    df = pd.read_csv(path, comment="#")
    x = df.iloc[:, 0].to_numpy(dtype=float)
    y = df.iloc[:, 1].to_numpy(dtype=float)
    if len(x) < 2 or np.any(np.diff(x) <= 0.0):
        raise ValueError(f"{path.name}: abscissa must be strictly increasing")
    x.setflags(write=False)
    y.setflags(write=False)
    return x, y


def bos_C_table() -> pd.DataFrame:
    """The digitised Bos (1989) curve ``C`` against ``H1/L`` (columns ``h_over_L, C``)."""
    return pd.read_csv(BOS_C_FILE, comment="#")


def bos_Cv_table() -> pd.DataFrame:
    """The digitised Bos (1989) curve ``Cv`` against ``C A*/A`` (``CAstar_over_A, Cv``)."""
    return pd.read_csv(BOS_CV_FILE, comment="#")


def _scalar_or_array(values: np.ndarray, like):
    return float(values) if np.ndim(like) == 0 else values


def _finite_array(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {x!r}")
    return a


def _positive(x, name: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {x!r}") from None
    if not (v > 0.0) or math.isnan(v):
        raise ValueError(f"{name} must be > 0, got {x!r}")
    return v


# ---------------------------------------------------------------------------
# Bos (1989) coefficients
# ---------------------------------------------------------------------------
def bos_C(h_over_L, *, extrapolate: bool = False):
    """Bos (1989) discharge coefficient ``C`` of a broad-crested weir against ``H1/L``.

    Linear interpolation in the digitised curve (0.0695 <= H1/L <= 1.5335; ``C`` is
    0.848 up to about 0.35 and rises to 1.055). Outside that range a ``ValueError`` is
    raised unless ``extrapolate=True``, which holds the end values (as ``approx(rule=2)``
    in the ``weirs`` package).
    """
    x = _finite_array(h_over_L, "h_over_L")
    xs, ys = _load(BOS_C_FILE)
    if not extrapolate and (np.any(x < xs[0]) or np.any(x > xs[-1])):
        raise ValueError(
            f"h_over_L outside the Bos (1989) data range {xs[0]:.4f}..{xs[-1]:.4f} "
            f"(got {x!r}); pass extrapolate=True to hold the end values")
    return _scalar_or_array(np.interp(x, xs, ys), h_over_L)


def bos_Cv_theory(CAstar_over_A):
    """Approach-velocity coefficient from ``Cv^(2/3) = 1 + (4/27) (C A*/A)^2 Cv^2``.

    The subcritical root, ``1 <= Cv < 1.5^1.5 = 1.837`` (the bound is reached at
    ``C A*/A = 1``, where the approach flow becomes critical); ``ValueError`` for
    ``C A*/A`` outside [0, 1).
    Rectangular control section (``u = 1.5``), velocity distribution coefficient 1.
    """
    x = _finite_array(CAstar_over_A, "CAstar_over_A")
    if np.any(x < 0.0) or np.any(x >= 1.0):
        raise ValueError(f"CAstar_over_A must be in [0, 1), got {CAstar_over_A!r}")
    a = (4.0 / 27.0) * np.atleast_1d(x) ** 2
    out = np.ones_like(a)
    for i, ai in enumerate(a):
        if ai == 0.0:
            continue
        lo, hi = 1.0, (1.0 / (3.0 * ai)) ** 0.75  # f(Cv) = Cv^(2/3) - ai Cv^2 - 1 peaks at hi
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid ** (2.0 / 3.0) - ai * mid * mid - 1.0 < 0.0:
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-15 * hi:
                break
        out[i] = 0.5 * (lo + hi)
    return _scalar_or_array(out.reshape(x.shape), CAstar_over_A)


def bos_Cv(CAstar_over_A, *, extrapolate: bool = False):
    """Bos (1989) approach-velocity coefficient ``Cv`` against ``C A*/A``.

    Linear interpolation in the digitised curve (0.0006..0.765); between 0 and the first
    point it interpolates to ``Cv(0) = 1`` (no approach velocity, exact by definition).
    Above 0.765 a ``ValueError`` is raised unless ``extrapolate=True``, which uses
    :func:`bos_Cv_theory`. Negative values always raise.
    """
    x = _finite_array(CAstar_over_A, "CAstar_over_A")
    if np.any(x < 0.0):
        raise ValueError(f"CAstar_over_A must be >= 0, got {CAstar_over_A!r}")
    xs, ys = _load(BOS_CV_FILE)
    xs = np.concatenate([[0.0], xs])
    ys = np.concatenate([[1.0], ys])
    above = x > xs[-1]
    if np.any(above) and not extrapolate:
        raise ValueError(
            f"CAstar_over_A above the Bos (1989) data range (max {xs[-1]:.4f}, got "
            f"{CAstar_over_A!r}); pass extrapolate=True to use the closed form")
    out = np.interp(x, xs, ys)
    if np.any(above):
        out = np.where(above, bos_Cv_theory(np.where(above, x, 0.0)), out)
    return _scalar_or_array(np.asarray(out, dtype=float), CAstar_over_A)


_BOS_K = 2.0 / 3.0  # (2/3) in (2/3) sqrt((2/3) g)


def _bos_factor(g: float) -> float:
    return _BOS_K * math.sqrt(_BOS_K * g)


def _check_P(P) -> float:
    p = float(P)
    if math.isnan(p) or p <= 0.0:
        raise ValueError(f"P must be > 0 (math.inf for a deep approach), got {P!r}")
    return p


def _bos_solve(h: float, L: float, P: float, *, head: str, extrapolate: bool,
               check_limits: bool, tol: float, max_iter: int) -> dict:
    if head not in ("energy", "static"):
        raise ValueError(f"head must be 'energy' or 'static', got {head!r}")
    a = 0.0 if math.isinf(P) else h / (h + P)  # A*/A for B = b
    if check_limits and a > 0.35:
        raise ValueError(
            f"h/(h+P) = {a:.3f} exceeds Bos' limit 0.35 (approach velocity too high); "
            "pass check_limits=False to compute anyway")
    H1 = h
    C = Cv = float("nan")
    for it in range(1, max_iter + 1):
        C = bos_C((H1 if head == "energy" else h) / L, extrapolate=extrapolate)
        Cv = bos_Cv(C * a, extrapolate=extrapolate)
        H1_new = h * Cv ** (2.0 / 3.0)  # Cv = (H1/h)^1.5
        done = abs(H1_new - H1) <= tol * h
        H1 = H1_new
        if done:
            break
    else:  # pragma: no cover - the map is a strong contraction for a <= 0.35
        raise RuntimeError("broad_crested_discharge: Cv iteration did not converge")
    return {"C": C, "Cv": Cv, "H1": H1, "H1_over_L": H1 / L, "h_over_L": h / L,
            "CAstar_over_A": C * a, "iterations": it}


def broad_crested_discharge(h, L: float, b: float = 1.0, P: float = math.inf,
                            g: float = 9.81, *, head: str = "energy",
                            extrapolate: bool = False, check_limits: bool = True,
                            full_output: bool = False, tol: float = 1e-13,
                            max_iter: int = 100):
    """Discharge over a broad-crested weir by Bos (1989): ``Q = C Cv (2/3) sqrt(2/3 g) b h^1.5``.

    Parameters
    ----------
    h : upstream (piezometric) head over the crest [m], scalar or array.
    L : crest length in the flow direction [m].
    b : crest width [m]; ``b = 1`` gives the discharge per metre ``q`` [m^2/s].
    P : crest height above the approach floor [m] (approach section ``A = b (h + P)``);
        ``math.inf`` for a deep approach (``Cv = 1``).
    head : ``"energy"`` (default) evaluates ``C`` at ``H1/L``, the abscissa of Bos'
        figure, with ``H1 = h Cv^(2/3)``; ``"static"`` at ``h/L`` (as the ``weirs``
        package does). ``Cv`` depends on ``C`` and ``C`` on ``H1``, so both are found by
        fixed-point iteration from ``H1 = h``: ``C = C(H1/L)``, ``Cv = Cv(C A*/A)``,
        ``H1 = h Cv^(2/3)``, until ``H1`` changes by less than ``tol h``.
    extrapolate : passed to :func:`bos_C` and :func:`bos_Cv`.
    check_limits : raise ``ValueError`` if ``h/(h + P) > 0.35`` (Bos' limit).
    full_output : also return a dict with ``C, Cv, H1, H1_over_L, h_over_L,
        CAstar_over_A, iterations, Q`` (scalar ``h`` only).

    Returns ``Q`` [m^3/s] (float for scalar ``h``, array otherwise), or ``(Q, info)``.
    """
    L = _positive(L, "L")
    b = _positive(b, "b")
    g = _positive(g, "g")
    P = _check_P(P)
    hs = _finite_array(h, "h")
    if np.any(hs <= 0.0):
        raise ValueError(f"h must be > 0, got {h!r}")
    if full_output and hs.ndim != 0:
        raise ValueError("full_output=True needs a scalar h")
    k = _bos_factor(g)
    out = np.empty(hs.shape)
    info = None
    for idx, hv in np.ndenumerate(hs):
        info = _bos_solve(float(hv), L, P, head=head, extrapolate=extrapolate,
                          check_limits=check_limits, tol=tol, max_iter=max_iter)
        out[idx] = k * info["C"] * info["Cv"] * b * float(hv) ** 1.5
    Q = _scalar_or_array(out, h)
    if full_output:
        info["Q"] = Q  # type: ignore[index]  # info is the last head's dict here (the loop ran)
        return Q, info
    return Q


def broad_crested_C_from_measurement(q: float, h: float, L: float, P: float = math.inf,
                                     g: float = 9.81, *, extrapolate: bool = False,
                                     full_output: bool = False, tol: float = 1e-14,
                                     max_iter: int = 200):
    """The Bos discharge coefficient ``C`` implied by a measured pair ``(q, h)``.

    ``q`` is the discharge per metre of crest width [m^2/s] and ``h`` the upstream
    piezometric head over the crest [m]. The measurement gives the product
    ``C Cv = q / ((2/3) sqrt(2/3 g) h^1.5)``. ``Cv`` is the same function of
    ``C A*/A = C h / (h + P)`` as in :func:`broad_crested_discharge` (:func:`bos_Cv`,
    digitised curve), so ``C`` solves ``C Cv(C h/(h+P)) = K``; it is found by the
    fixed-point iteration ``C <- K / Cv(C h/(h+P))`` (a contraction: ``Cv`` varies
    slowly), which makes the round trip ``broad_crested_discharge -> this`` exact to
    round-off. ``P = math.inf`` (deep approach) gives ``C = K``.

    ``L`` (crest length) does not enter ``C``; with ``full_output`` it gives the
    returned ``H1_over_L`` and ``C_bos``, the Bos value at that ``H1/L`` (``None`` outside
    the data range unless ``extrapolate``), for comparing a measured ``C`` with Bos.
    """
    q = _positive(q, "q")
    h = _positive(h, "h")
    L = _positive(L, "L")
    g = _positive(g, "g")
    P = _check_P(P)
    K = q / (_bos_factor(g) * h ** 1.5)
    a = 0.0 if math.isinf(P) else h / (h + P)
    C = K
    for it in range(1, max_iter + 1):
        C_new = K / bos_Cv(C * a, extrapolate=extrapolate)
        done = abs(C_new - C) <= tol * K
        C = C_new
        if done:
            break
    else:  # pragma: no cover
        raise RuntimeError("broad_crested_C_from_measurement: iteration did not converge")
    if not full_output:
        return float(C)
    Cv = float(bos_Cv(C * a, extrapolate=extrapolate))
    H1 = h * Cv ** (2.0 / 3.0)
    try:
        C_bos = float(bos_C(H1 / L, extrapolate=extrapolate))
    except ValueError:
        C_bos = None
    return float(C), {"C": float(C), "Cv": Cv, "CCv": K, "H1": H1, "H1_over_L": H1 / L,
                      "h_over_L": h / L, "CAstar_over_A": C * a, "C_bos": C_bos,
                      "iterations": it}


# ---------------------------------------------------------------------------
# WES ogee crest
# ---------------------------------------------------------------------------
def ogee_design_coefficient(He_over_Hd, P_over_Hd=math.inf, *, extrapolate: bool = False,
                            units: str = "SI"):
    """Discharge coefficient ``C`` of the WES ogee crest (vertical upstream face), ``q = C He^1.5``.

    ``C = C0(P/Hd) * (C/C0)(He/Hd)``: ``C0`` from USBR Design of Small Dams (1987)
    Fig. 9-23 (3.95 ft^0.5/s = 2.18 m^0.5/s for a deep approach, P/Hd >= 2-3; 3.93 ft^0.5/s
    = 2.17 m^0.5/s at P/Hd = 1.33, the USACE "high dam" limit of HDC 111-3/111-4) and
    ``C/C0`` from Fig. 9-24 (about 0.91 at He/Hd = 0.5, 1.042 at 1.33). ``He`` and ``Hd``
    are total heads (including the approach velocity head). The chart points are in
    :data:`USBR_C0_FT`/:data:`USBR_RATIO_C_OVER_C0` (read from the charts, see there);
    linear interpolation between them.

    ``He/Hd`` outside 0.05..1.6 (the chart) raises ``ValueError`` unless ``extrapolate``
    (end values held). ``P/Hd`` above 3 uses the deep-approach value (the chart is flat);
    ``P/Hd < 0`` raises. ``units``: ``"SI"`` (m^0.5/s, default) or ``"ft"`` (ft^0.5/s).
    """
    if units not in ("SI", "ft"):
        raise ValueError(f"units must be 'SI' or 'ft', got {units!r}")
    r = np.asarray(He_over_Hd, dtype=float)
    p = np.asarray(P_over_Hd, dtype=float)
    if np.any(np.isnan(r)) or np.any(np.isnan(p)):
        raise ValueError("He_over_Hd and P_over_Hd must not be NaN")
    if np.any(r <= 0.0) or np.any(~np.isfinite(r)):
        raise ValueError(f"He_over_Hd must be finite and > 0, got {He_over_Hd!r}")
    if np.any(p < 0.0):
        raise ValueError(f"P_over_Hd must be >= 0, got {P_over_Hd!r}")
    rx, ry = USBR_RATIO_HE_OVER_HD, USBR_RATIO_C_OVER_C0
    if not extrapolate and (np.any(r < rx[0]) or np.any(r > rx[-1])):
        raise ValueError(
            f"He_over_Hd outside the USBR chart range {rx[0]}..{rx[-1]} (got "
            f"{He_over_Hd!r}); pass extrapolate=True to hold the end values")
    c0 = np.interp(np.minimum(p, USBR_C0_P_OVER_HD[-1]), USBR_C0_P_OVER_HD, USBR_C0_FT)
    c = c0 * np.interp(r, rx, ry)
    if units == "SI":
        c = c * FT_TO_SI_C
    if np.ndim(c) == 0:
        return float(c)
    return np.asarray(c, dtype=float)


def hager_standard_crest_coefficient(He_over_Hd, g: float = 9.81):
    """Closed form for the WES standard crest, deep approach: ``C = Cd sqrt(2g)`` [m^0.5/s].

    ``Cd = (2 / (3 sqrt 3)) (1 + 4 X / (9 + 5 X))``, ``X = He/Hd`` (Hager 1991, "Experiments
    on standard spillway flow", Proc. ICE 91; Vischer & Hager 1998, *Dam Hydraulics*).
    ``Cd = 0.495`` (``C = 2.19 m^0.5/s``) at ``X = 1``; ``X = 0`` gives critical flow over
    a broad crest. An independent cross-check of :func:`ogee_design_coefficient`.
    """
    x = _finite_array(He_over_Hd, "He_over_Hd")
    if np.any(x < 0.0):
        raise ValueError(f"He_over_Hd must be >= 0, got {He_over_Hd!r}")
    g = _positive(g, "g")
    cd = 2.0 / (3.0 * math.sqrt(3.0)) * (1.0 + 4.0 * x / (9.0 + 5.0 * x))
    return _scalar_or_array(cd * math.sqrt(2.0 * g), He_over_Hd)
