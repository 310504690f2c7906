"""Kernel W(r) = (1 - r/re)^3, its 2D moments and the lattice constants n0 and lambda.

Closed forms (2D, polar coordinates, s = r/re):
    I0 = int W dA       = 2 pi re^2 int_0^1 (1-s)^3 s   ds = 2 pi re^2 B(2, 4) = pi re^2 / 10
    I2 = int r^2 W dA   = 2 pi re^4 int_0^1 (1-s)^3 s^3 ds = 2 pi re^4 B(4, 4) = pi re^4 / 70
    lambda_integral     = I2 / I0 = re^2 / 7
On a square lattice of spacing l0, n0 l0^2 -> I0 and lambda -> re^2/7 as re/l0 grows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from wcmps import _core
from wcmps import reference as R


# ---------------------------------------------------------------------------- values
def test_kernel_values() -> None:
    re = 0.031
    r = np.array([0.0, 0.25 * re, 0.5 * re, 0.75 * re, re, 1.5 * re, 10 * re])
    expected = np.array([1.0, 0.75**3, 0.125, 0.25**3, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(R.kernel(r, re), expected, rtol=1e-15, atol=0.0)
    np.testing.assert_allclose(_core.kernel(r, re), expected, rtol=1e-15, atol=0.0)


def test_kernel_zero_at_and_beyond_re() -> None:
    for re in (1e-4, 0.0123, 1.0, 37.0):
        assert R.kernel(re, re) == 0.0
        assert _core.kernel(np.array([re]), re)[0] == 0.0
        assert np.all(R.kernel(re * np.array([1.0, 1.0 + 1e-15, 2.0, 1e6]), re) == 0.0)


def test_kernel_continuous_at_re_and_monotone() -> None:
    re = 0.7
    # W(re (1 - d)) = d^3 -> 0: continuous (with continuous first and second derivative) at re
    for d in (1e-2, 1e-4, 1e-6):
        assert R.kernel(re * (1 - d), re) == pytest.approx(d**3, rel=1e-6)
    r = np.linspace(0.0, 1.2 * re, 2001)
    w = R.kernel(r, re)
    assert np.all(np.diff(w) <= 0.0)
    assert np.all(w >= 0.0) and w[0] == 1.0
    # no jump anywhere: successive values differ by at most max|W'| dr = 3/re dr
    assert np.max(np.abs(np.diff(w))) <= 3.0 / re * (r[1] - r[0]) * (1 + 1e-12)


@settings(max_examples=50, deadline=None)
@given(re=st.floats(1e-4, 1e3), s=st.lists(st.floats(0.0, 3.0), min_size=1, max_size=50))
def test_compiled_kernel_matches_reference(re: float, s: list[float]) -> None:
    r = np.asarray(s) * re
    np.testing.assert_array_equal(_core.kernel(r, re), R.kernel(r, re))


# ---------------------------------------------------------------------------- moments
@pytest.mark.parametrize("re", [0.01, 1.0, 3.1])
def test_radial_integrals_closed_form(re: float) -> None:
    I0, I2, lam = R.kernel_integrals(re)
    q0, _ = integrate.quad(lambda r: R.kernel(r, re) * 2 * math.pi * r, 0.0, re, epsabs=0, epsrel=1e-13)
    q2, _ = integrate.quad(lambda r: r * r * R.kernel(r, re) * 2 * math.pi * r, 0.0, re, epsabs=0,
                           epsrel=1e-13)
    assert I0 == pytest.approx(math.pi * re**2 / 10, rel=1e-15)
    assert I2 == pytest.approx(math.pi * re**4 / 70, rel=1e-15)
    assert lam == pytest.approx(re**2 / 7, rel=1e-15)
    assert q0 == pytest.approx(I0, rel=1e-12)
    assert q2 == pytest.approx(I2, rel=1e-12)
    assert q2 / q0 == pytest.approx(lam, rel=1e-12)


def test_cartesian_double_integral() -> None:
    """The same moments by a Cartesian 2D quadrature over the disc (independent of polar form)."""
    re = 1.0

    def over_disc(g):
        val, _ = integrate.dblquad(lambda y, x: g(x, y) * R.kernel(math.hypot(x, y), re),
                                   -re, re, lambda x: -math.sqrt(max(re * re - x * x, 0.0)),
                                   lambda x: math.sqrt(max(re * re - x * x, 0.0)), epsabs=1e-10, epsrel=1e-6)
        return val

    I0, I2, _ = R.kernel_integrals(re)
    assert over_disc(lambda x, y: 1.0) == pytest.approx(I0, rel=1e-6)
    assert over_disc(lambda x, y: x * x + y * y) == pytest.approx(I2, rel=1e-6)
    # isotropy: int x^2 W = int y^2 W = I2 / 2 (used by the gradient/Laplacian normalisation)
    assert over_disc(lambda x, y: x * x) == pytest.approx(I2 / 2, rel=1e-6)


# ---------------------------------------------------------------------------- lattice sums
def test_lattice_constants_by_hand_re_2_1() -> None:
    """re = 2.1 l0 reaches the 12 nearest lattice points: |r| = 1 (4), sqrt 2 (4), 2 (4)."""
    l0, q = 0.01, 2.1
    w1, w2, w4 = (1 - 1 / q) ** 3, (1 - math.sqrt(2) / q) ** 3, (1 - 2 / q) ** 3
    n0 = 4 * (w1 + w2 + w4)
    lam = 4 * (1 * w1 + 2 * w2 + 4 * w4) / n0 * l0**2
    for f in (R.lattice_constants, _core.lattice_constants):
        a, b = f(q * l0, l0)
        assert a == pytest.approx(n0, rel=1e-14)
        assert b == pytest.approx(lam, rel=1e-14)


def test_lattice_constants_scale_invariance() -> None:
    n0a, lama = R.lattice_constants(3.1, 1.0)
    n0b, lamb = R.lattice_constants(3.1e-3, 1e-3)
    assert n0b == pytest.approx(n0a, rel=1e-13)
    assert lamb == pytest.approx(lama * 1e-6, rel=1e-13)


def test_lattice_n0_tends_to_integral() -> None:
    ratios = [5.0, 10.0, 20.0, 40.0]
    err, err_with_self = [], []
    for q in ratios:
        n0, _ = R.lattice_constants(q, 1.0)
        I0, _, _ = R.kernel_integrals(q)
        err.append(abs(n0 / I0 - 1))
        # the lattice sum including the origin (W(0) = 1) is the midpoint-like quadrature of I0
        err_with_self.append(abs((n0 + 1.0) / I0 - 1))
    assert all(b < a for a, b in zip(err, err[1:]))
    assert all(b < a for a, b in zip(err_with_self, err_with_self[1:]))
    assert err[-1] < 2.5e-3  # ~ 3 (l0/re)^2: the missing origin term, 1 / (I0/l0^2)
    for a, b in zip(err, err[1:]):  # second order in l0/re
        assert a / b == pytest.approx(4.0, rel=0.1)
    assert err_with_self[-1] < 1e-4


def test_lattice_lambda_tends_to_integral_form() -> None:
    errs = []
    for q in [5.0, 10.0, 20.0, 40.0]:
        n0, lam = R.lattice_constants(q, 1.0)
        I0, I2, lam_int = R.kernel_integrals(q)
        errs.append(abs(lam / lam_int - 1))
        # the second moment itself converges much faster (r^2 W is smooth at the origin)
        assert abs(n0 * lam / I2 - 1) < 3e-3
    assert all(b < a for a, b in zip(errs, errs[1:]))
    assert errs[-1] < 2.5e-3
    # the usual re = 3.1 l0 lattice: lambda is well above re^2/7 (finite-resolution effect)
    _, lam31 = R.lattice_constants(3.1, 1.0)
    assert 1.3 < lam31 / (3.1**2 / 7) < 1.4


@settings(max_examples=50, deadline=None)
@given(q=st.floats(1.0, 8.0), l0=st.floats(1e-4, 1.0))
def test_compiled_lattice_constants_equal_reference(q: float, l0: float) -> None:
    re = q * l0
    n0c, lamc = _core.lattice_constants(re, l0)
    n0r, lamr = R.lattice_constants(re, l0)
    assert n0c == pytest.approx(n0r, rel=1e-13, abs=1e-300)
    assert lamc == pytest.approx(lamr, rel=1e-13, abs=1e-300)


def test_compiled_lattice_constants_usual_values() -> None:
    for q in (2.1, 2.5, 3.1, 4.0):
        assert _core.lattice_constants(q * 0.01, 0.01) == pytest.approx(R.lattice_constants(q * 0.01, 0.01),
                                                                         rel=1e-14)
    # re <= l0: no neighbour inside re
    assert _core.lattice_constants(1.0, 1.0) == (0.0, 0.0)
    assert R.lattice_constants(1.0, 1.0) == (0.0, 0.0)


@pytest.mark.parametrize("re, l0", [(1e4, 1.0), (1.0, 1e-300)])
def test_reference_lattice_constants_refuse_a_ratio_beyond_any_run(re: float, l0: float) -> None:
    """An audit: re/l0 = 1e4 summed over 4e8 points for minutes and gigabytes, and 1e300 raised
    NumPy's 'Maximum allowed size exceeded'. The compiled core's own bound is re/l0 <= 8."""
    with pytest.raises(ValueError, match="re / l0 .* is beyond"):
        R.lattice_constants(re, l0)
    n0, lam = R.lattice_constants(R.MAX_LATTICE_RATIO, 1.0)  # the bound itself still sums
    assert n0 > 0 and lam > 0


def test_reference_kernel_keeps_nan_and_refuses_a_negative_distance() -> None:
    """An audit: kernel(nan) read 0 (a distance nobody knows as no neighbour) and kernel(-1, 1)
    read 8, outside the kernel's range [0, 1]."""
    w = R.kernel(np.array([0.0, np.nan, 0.5, 2.0]), 1.0)
    assert w[0] == 1.0 and math.isnan(w[1]) and w[2] == 0.125 and w[3] == 0.0
    with pytest.raises(ValueError, match="distances r must be >= 0"):
        R.kernel(-1.0, 1.0)


def test_reference_operators_refuse_a_zero_constant_with_a_message() -> None:
    """An audit: n0 = 0, lam = 0, rho = 0 or gamma = 0 raised a bare ZeroDivisionError, and a
    text roughness a TypeError."""
    x, y = np.meshgrid(np.arange(5.0), np.arange(5.0))
    x, y, f = x.ravel(), y.ravel(), x.ravel() * 2.0
    calls = {
        "n0": lambda: R.gradient(x, y, f, 3.1, 0.0),
        "lam": lambda: R.laplacian(x, y, f, 3.1, 10.0, 0.0),
        "rho": lambda: R.pressure_acceleration(x, y, f, 3.1, 10.0, 0.0),
        "gamma": lambda: R.tait_pressure([1.0], 1.0, 1000.0, 20.0, 0.0),
        "ks": lambda: R.wall_friction_acceleration(x, y, f, f, y == 0, 3.1, 1.0, "rough"),  # type: ignore[arg-type]
    }
    for name, call in calls.items():
        with pytest.raises(ValueError, match=f"{name} must be a positive finite number"):
            call()
    with pytest.raises(ValueError, match="n0 must be"):
        R.divergence(x, y, f, f, 3.1, True)  # type: ignore[arg-type]
