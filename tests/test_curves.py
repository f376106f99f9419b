"""Tests of ``myotendon.curves`` against the closed forms and check values of docs/model.md §2."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from myotendon import curves
from myotendon.curves import (
    buffer_force,
    buffer_force_derivative,
    force_length,
    force_length_derivative,
    force_velocity,
    force_velocity_derivative,
    force_velocity_inverse,
    parallel_force,
    parallel_force_derivative,
    tendon_force,
    tendon_force_derivative,
)

# docs/model.md §2 constants, written out here rather than read from the module under test.
W, C, N, K = 0.56, math.log(0.05), 1.5, 5.0
EPS_REF, EPS_PE, EPS_BE = 0.04, 0.56, 0.28
SINGULAR = N + (N - 1.0) / (7.56 * K)
"""Where the closed eccentric inverse blows up: 1.51323 (docs/model.md §2)."""


def fv_closed(v: float, n: float = N, k: float = K) -> float:
    """docs/model.md §2 force-velocity, branch by branch."""
    if v < 0.0:
        return 0.0 if v <= -1.0 else (1.0 + v) / (1.0 - k * v)
    if v <= 1.0:
        return n + (n - 1.0) * (v - 1.0) / (7.56 * k * v + 1.0)
    return n + 100.0 * (v - 1.0)


def fv_inv_closed(y: float, n: float = N, k: float = K) -> float:
    """docs/model.md §2 inverse force-velocity, branch by branch."""
    if y <= 1.0:
        return (y - 1.0) / (1.0 + k * y)
    if y <= n:
        return (y - 1.0) / (n - 1.0 - 7.56 * k * (y - n))
    return 1.0 + 0.01 * (y - n)


# --- check values and key points ---------------------------------------------------------------

INV_CHECK = [(0.0, -1.0), (0.5, -0.142857), (1.0, 0.0), (1.1, 0.006402), (1.25, 0.025126),
             (1.4, 0.093458), (1.5, 1.0)]
FV_CHECK = [(0.05, 1.3356), (0.1, 1.4059), (0.2, 1.4533), (0.5, 1.4874)]


@pytest.mark.parametrize(("y", "spec_value"), INV_CHECK)
def test_force_velocity_inverse_check_values(y, spec_value):
    exact = fv_inv_closed(y)
    # the closed form reproduces SPEC's printed (6-digit) number...
    assert exact == pytest.approx(spec_value, abs=5e-7)
    # ...and the implementation reproduces the closed form to 1e-12
    assert abs(float(force_velocity_inverse(y)) - exact) <= 1e-12


@pytest.mark.parametrize(("v", "spec_value"), FV_CHECK)
def test_force_velocity_check_values(v, spec_value):
    exact = fv_closed(v)
    assert exact == pytest.approx(spec_value, abs=5e-5)
    assert abs(float(force_velocity(v)) - exact) <= 1e-12


def test_force_length_key_points():
    assert float(force_length(1.0)) == 1.0
    assert abs(float(force_length(1.0 + W)) - 0.05) <= 1e-12
    assert abs(float(force_length(1.0 - W)) - 0.05) <= 1e-12
    # c is stored as ln(0.05): taking the log twice would give exp(ln(ln 0.05)) = nan or garbage
    assert curves.C == pytest.approx(math.log(0.05), rel=0, abs=1e-15)
    x = np.linspace(0.0, 2.5, 101)
    np.testing.assert_allclose(force_length(x), np.exp(C * np.abs((x - 1.0) / W) ** 3), rtol=1e-13, atol=0)


def test_force_velocity_key_points():
    assert float(force_velocity(0.0)) == 1.0
    assert float(force_velocity(-1.0)) == 0.0
    assert float(force_velocity(1.0)) == N
    # clamped to 0 beyond maximum shortening; linear extension beyond v = 1
    assert float(force_velocity(-1.5)) == 0.0
    assert float(force_velocity(-50.0)) == 0.0
    assert abs(float(force_velocity(1.2)) - (N + 100.0 * 0.2)) <= 1e-12


def test_force_velocity_closed_form_dense():
    v = np.linspace(-1.5, 2.0, 3501)
    expected = np.array([fv_closed(x) for x in v])
    assert np.max(np.abs(force_velocity(v) - expected)) <= 1e-12


def test_force_velocity_inverse_closed_form_dense():
    y = np.linspace(0.0, N + 1.0, 2501)
    expected = np.array([fv_inv_closed(x) for x in y])
    assert np.max(np.abs(force_velocity_inverse(y) - expected)) <= 1e-12


def test_force_velocity_slopes_at_zero_are_the_models():
    # docs/model.md §2: the slope jumps at v = 0, 1 + K = 6 from the left, (N - 1)(1 + 7.56 K) = 19.4 right
    h = 1e-7
    left = (float(force_velocity(0.0)) - float(force_velocity(-h))) / h
    right = (float(force_velocity(h)) - float(force_velocity(0.0))) / h
    assert left == pytest.approx(1.0 + K, rel=1e-5)
    assert right == pytest.approx((N - 1.0) * (1.0 + 7.56 * K), rel=1e-5)
    assert float(force_velocity_derivative(0.0)) == pytest.approx(19.4, rel=1e-12)


def test_tendon_force_key_points():
    assert float(tendon_force(EPS_REF)) == 1.0
    for strain in (0.0, -1e-12, -0.01, -1.0):
        assert float(tendon_force(strain)) == 0.0
    assert abs(float(tendon_force(0.02)) - 0.25) <= 1e-12


def test_parallel_force_key_points():
    assert float(parallel_force(1.0)) == 0.0
    assert float(parallel_force(0.5)) == 0.0
    assert abs(float(parallel_force(1.0 + EPS_PE)) - 1.0) <= 1e-12
    assert abs(float(parallel_force(1.28)) - (0.28 / EPS_PE) ** 2) <= 1e-12


def test_buffer_force_key_points():
    assert float(buffer_force(1.0 - W)) == 0.0
    assert float(buffer_force(0.8)) == 0.0
    assert abs(float(buffer_force(1.0 - W - EPS_BE)) - 1.0) <= 1e-12
    assert abs(float(buffer_force(0.0)) - ((1.0 - W) / EPS_BE) ** 2) <= 1e-12


# --- the inverse -------------------------------------------------------------------------------


def test_force_velocity_of_inverse_is_identity_on_0_to_n_plus_1():
    y = np.linspace(0.0, N + 1.0, 250_001)
    back = force_velocity(force_velocity_inverse(y))
    assert np.max(np.abs(back - y)) <= 1e-12


def test_inverse_of_force_velocity_is_identity_on_its_range():
    v = np.linspace(-1.0, 2.0, 300_001)
    back = force_velocity_inverse(force_velocity(v))
    # on the eccentric branch the slope of f_V is as small as 0.013, which magnifies rounding
    assert np.max(np.abs(back - v)) <= 1e-11


def test_inverse_never_uses_the_closed_form_above_n():
    # between N and the closed form's pole (1.51323) and far beyond, the inverse is the linear
    # extension 1 + (y - N)/100: finite, just above 1, never the pole's huge values
    y = np.concatenate([np.linspace(N, SINGULAR + 0.5, 20_001), [SINGULAR], [10.0, 1e3, 1e6]])
    v = force_velocity_inverse(y)
    assert np.all(np.isfinite(v))
    np.testing.assert_allclose(v, 1.0 + (y - N) / 100.0, rtol=0, atol=1e-13)
    assert float(force_velocity_inverse(SINGULAR)) < 1.001


def test_inverse_is_continuous_and_monotone():
    y = np.linspace(0.0, 5.0, 500_001)
    v = force_velocity_inverse(y)
    assert np.all(np.diff(v) > 0.0)
    # continuity at the branch points 1 and N
    for y0 in (1.0, N):
        assert abs(float(force_velocity_inverse(y0 + 1e-12)) - float(force_velocity_inverse(y0))) < 1e-9
    # below zero force the inverse stays at maximum shortening
    assert float(force_velocity_inverse(-0.5)) == -1.0


@settings(max_examples=60, deadline=None)
@given(n=st.floats(1.01, 3.0), k=st.floats(0.5, 12.0), s=st.floats(0.0, 1.0))
def test_inverse_round_trip_for_any_shape_constants(n, k, s):
    y = s * (n + 1.0)
    v = float(force_velocity_inverse(y, n=n, k=k))
    assert math.isfinite(v)
    assert abs(float(force_velocity(v, n=n, k=k)) - y) <= 1e-12
    # the pole of the eccentric closed form moves with n and k; it is never reached
    pole = n + (n - 1.0) / (7.56 * k)
    assert float(force_velocity_inverse(pole, n=n, k=k)) == pytest.approx(1.0 + (pole - n) / 100.0, abs=1e-13)


# --- derivatives -------------------------------------------------------------------------------

H = 1e-6


def _central(f, x):
    return (f(x + H) - f(x - H)) / (2.0 * H)


def _away_from(x, kinks, gap=1e-4):
    keep = np.ones_like(x, dtype=bool)
    for k in kinks:
        keep &= np.abs(x - k) > gap
    return x[keep]


DERIVATIVE_CASES = [
    ("force_length", force_length, force_length_derivative, (-0.5, 2.5), ()),
    ("force_length_w", lambda x: force_length(x, w=0.4, c=math.log(0.1)),
     lambda x: force_length_derivative(x, w=0.4, c=math.log(0.1)), (-0.5, 2.5), ()),
    ("force_velocity", force_velocity, force_velocity_derivative, (-1.5, 2.0), (-1.0, 0.0, 1.0)),
    ("force_velocity_nk", lambda v: force_velocity(v, n=1.8, k=3.0),
     lambda v: force_velocity_derivative(v, n=1.8, k=3.0), (-1.5, 2.0), (-1.0, 0.0, 1.0)),
    ("tendon_force", tendon_force, tendon_force_derivative, (-0.05, 0.12), (0.0,)),
    ("tendon_force_ref", lambda e: tendon_force(e, eps_ref=0.06),
     lambda e: tendon_force_derivative(e, eps_ref=0.06), (-0.05, 0.12), (0.0,)),
    ("parallel_force", parallel_force, parallel_force_derivative, (0.0, 2.5), (1.0,)),
    ("parallel_force_eps", lambda x: parallel_force(x, eps_pe=0.3),
     lambda x: parallel_force_derivative(x, eps_pe=0.3), (0.0, 2.5), (1.0,)),
    ("buffer_force", buffer_force, buffer_force_derivative, (0.0, 1.5), (1.0 - W,)),
    ("buffer_force_w", lambda x: buffer_force(x, w=0.4, eps_be=0.1),
     lambda x: buffer_force_derivative(x, w=0.4, eps_be=0.1), (0.0, 1.5), (0.6,)),
]


@pytest.mark.parametrize(("name", "f", "df", "span", "kinks"), DERIVATIVE_CASES,
                         ids=[c[0] for c in DERIVATIVE_CASES])
def test_derivative_matches_central_difference(name, f, df, span, kinks):
    x = _away_from(np.linspace(*span, 4001), kinks)
    numeric = _central(f, x)
    analytic = df(x)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-6)


def test_derivative_of_log_force_length_kernel():
    x = np.linspace(0.0, 2.5, 501)
    for xi in x:
        ratio = curves.dlog_f_l(xi, W, C)
        assert ratio * curves.f_l(xi, W, C) == pytest.approx(float(force_length_derivative(xi)), rel=1e-13, abs=1e-15)


# --- keyword shape constants, broadcasting, kernels vs ufuncs ----------------------------------


def test_shape_constants_as_keywords_move_the_key_points():
    assert abs(float(force_length(1.4, w=0.4, c=math.log(0.1))) - 0.1) <= 1e-12
    assert abs(float(force_length(0.6, w=0.4, c=math.log(0.1))) - 0.1) <= 1e-12
    assert float(force_velocity(1.0, n=1.8, k=3.0)) == pytest.approx(1.8, abs=1e-15)
    assert float(force_velocity_inverse(1.8, n=1.8, k=3.0)) == pytest.approx(1.0, abs=1e-15)
    assert abs(float(force_velocity(-0.5, n=1.8, k=3.0)) - 0.5 / 2.5) <= 1e-15
    assert abs(float(tendon_force(0.05, eps_ref=0.05)) - 1.0) <= 1e-12
    assert abs(float(parallel_force(1.3, eps_pe=0.3)) - 1.0) <= 1e-12
    assert abs(float(buffer_force(0.4, w=0.4, eps_be=0.2)) - 1.0) <= 1e-12
    assert float(buffer_force(0.6, w=0.4, eps_be=0.2)) == 0.0


def test_shape_constants_broadcast_against_the_argument():
    x = np.linspace(0.2, 1.9, 7)[:, None]
    w = np.array([0.3, 0.56, 0.8])
    got = force_length(x, w=w)
    assert got.shape == (7, 3)
    for j, wj in enumerate(w):
        np.testing.assert_array_equal(got[:, j], force_length(x[:, 0], w=float(wj)))
    n = np.array([1.2, 1.5, 2.0])
    y = force_velocity(np.array([[0.3], [1.0]]), n=n)
    assert y.shape == (2, 3)
    np.testing.assert_array_equal(y[1], n)
    eps = np.array([0.02, 0.04, 0.08])
    np.testing.assert_allclose(tendon_force(eps[:, None], eps_ref=eps), (eps[:, None] / eps) ** 2, rtol=1e-15)


def test_public_functions_keep_shapes_and_return_scalars_for_scalars():
    grid = np.linspace(0.1, 1.9, 12).reshape(3, 4)
    for f in (force_length, force_velocity, force_velocity_inverse, tendon_force, parallel_force,
              buffer_force, force_length_derivative, force_velocity_derivative):
        assert f(grid).shape == (3, 4)
        assert np.ndim(f(0.7)) == 0


def test_ufuncs_are_the_scalar_kernels():
    x = np.linspace(-1.2, 2.2, 341)
    for xi in x:
        assert force_length(xi) == curves.f_l(xi, W, C)
        assert force_velocity(xi) == curves.f_v(xi, N, K)
        assert force_velocity_inverse(xi + 1.0) == curves.f_v_inv(xi + 1.0, N, K)
        assert tendon_force(xi / 10.0) == curves.f_se(xi / 10.0, EPS_REF)
        assert parallel_force(xi) == curves.f_pe(xi, EPS_PE)
        assert buffer_force(xi) == curves.f_be(xi, W, EPS_BE)


# --- the reciprocal forms against the division they replace ------------------------------------

ULP = 2.0 ** -52


def _ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance in units in the last place between float64 arrays of one sign (or zero)."""
    assert np.all((a >= 0.0) == (b >= 0.0)) and np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    return np.abs(a.view(np.int64) - b.view(np.int64))


def _divided(l: np.ndarray, strain: np.ndarray, w: float, c: float, eps_ref: float, eps_pe: float,
             eps_be: float) -> dict[str, np.ndarray]:
    """The element curves with the division by each constant written out (in NumPy)."""
    z = c * np.abs((l - 1.0) / w) ** 3
    return {
        "f_l": np.exp(z),
        "f_se": np.where(strain > 0.0, (strain / eps_ref) ** 2, 0.0),
        "f_pe": np.where(l > 1.0, ((l - 1.0) / eps_pe) ** 2, 0.0),
        "f_be": np.where(l < 1.0 - w, ((l - (1.0 - w)) / eps_be) ** 2, 0.0),
    }


@pytest.mark.parametrize("w, eps_ref", [(W, EPS_REF), (0.4, 0.033), (0.7, 0.07), (0.99, 0.01)])
def test_reciprocal_forms_match_the_division_within_a_few_ulp(w, eps_ref):
    # A multiplication by the correctly rounded reciprocal is within 1 ulp of the division; the
    # squares double that and round once more (3 ulp); f_L = exp(z) carries the argument's
    # error times |z| = |ln f_L|, three ulp of it per ulp of (l - 1)/w, plus exp's own rounding.
    rng = np.random.default_rng(7)
    l = np.concatenate([np.linspace(0.0, 2.5, 25001), rng.uniform(0.0, 2.5, 25000)])
    strain = np.concatenate([np.linspace(-0.02, 0.3, 25001), rng.uniform(-0.02, 0.3, 25000)])
    eps_pe, eps_be = w, w / 2.0
    ref = _divided(l, strain, w, C, eps_ref, eps_pe, eps_be)
    got = {
        "f_l": curves.force_length(l, w=w, c=C),
        "f_se": curves.tendon_force(strain, eps_ref=eps_ref),
        "f_pe": curves.parallel_force(l, eps_pe=eps_pe),
        "f_be": curves.buffer_force(l, w=w, eps_be=eps_be),
    }
    for name in ("f_se", "f_pe", "f_be"):
        assert _ulps(got[name], ref[name]).max() <= 3, name
    z = np.abs(np.log(ref["f_l"]))
    rel = np.abs(got["f_l"] - ref["f_l"]) / ref["f_l"]
    assert np.all(rel <= (2.0 + 3.0 * z) * 3.0 * ULP)
    assert np.abs(got["f_l"] - ref["f_l"]).max() <= 1e-15  # f |ln f| <= 1/e


def test_reciprocal_kernels_are_the_public_kernels():
    # one equation per curve: the public kernel is the _r kernel at 1.0 / constant, bit for bit
    for xi in np.linspace(-0.2, 2.2, 241):
        s = xi / 10.0 - 0.05
        assert curves.f_l(xi, W, C) == curves.f_l_r(xi, 1.0 / W, C)
        assert curves.dlog_f_l(xi, W, C) == curves.dlog_f_l_r(xi, 1.0 / W, C)
        assert curves.f_se(s, EPS_REF) == curves.f_se_r(s, 1.0 / EPS_REF)
        assert curves.df_se(s, EPS_REF) == curves.df_se_r(s, 1.0 / EPS_REF)
        assert curves.f_pe(xi, EPS_PE) == curves.f_pe_r(xi, 1.0 / EPS_PE)
        assert curves.df_pe(xi, EPS_PE) == curves.df_pe_r(xi, 1.0 / EPS_PE)
        assert curves.f_be(xi, W, EPS_BE) == curves.f_be_r(xi, W, 1.0 / EPS_BE)
        assert curves.df_be(xi, W, EPS_BE) == curves.df_be_r(xi, W, 1.0 / EPS_BE)
