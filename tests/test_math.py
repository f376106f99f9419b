"""The vectorizable ``exp`` and ``sin_cos`` of ``myotendon._math`` against the C library's."""

from __future__ import annotations

import math

import numba
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from myotendon._jit import FASTMATH
from myotendon._math import SIN_COS_X_MAX, exp, sin_cos, sin_cos_any

TINY = 2.2250738585072014e-308
"""Smallest normal double."""


@numba.njit(fastmath=set(FASTMATH))
def _exp_loop(x, out):
    for i in range(x.shape[0]):
        out[i] = exp(x[i])


def exp_array(x: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    _exp_loop(np.ascontiguousarray(x, dtype=np.float64), out)
    return out


def ulps(got: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.abs(got - ref) / np.spacing(ref)


def test_within_two_ulp_over_the_normal_range():
    rng = np.random.default_rng(7)
    x = np.concatenate([
        np.linspace(-708.3, 709.7, 1_000_001),
        rng.uniform(-1.0, 1.0, 200_000),
        rng.uniform(-30.0, 0.0, 200_000),         # the force-length relation's arguments
        rng.uniform(-1e-6, 1e-6, 10_000),
    ])
    ref = np.exp(x)
    assert ref.min() >= TINY
    assert ulps(exp_array(x), ref).max() <= 2.0


def test_subnormal_results_within_one_subnormal_step():
    x = np.linspace(-745.0, -708.5, 100_001)
    ref = np.exp(x)
    got = exp_array(x)
    assert np.max(np.abs(got - ref)) <= 5e-324
    assert np.all(got >= 0.0)


def test_special_values():
    x = np.array([0.0, -0.0, 1.0, -np.inf, np.inf, np.nan, -746.0, -1e4, 709.79, 1e4])
    got = exp_array(x)
    assert got[0] == 1.0 and got[1] == 1.0
    assert got[2] == math.exp(1.0)
    assert got[3] == 0.0 and got[4] == np.inf
    assert np.isnan(got[5])
    assert got[6] == 0.0 and got[7] == 0.0
    assert got[8] == np.inf and got[9] == np.inf


def test_scalar_call_and_loop_agree_bitwise():
    # the loop above is vectorized; a scalar call is not: both must give the same numbers
    x = np.random.default_rng(3).uniform(-40.0, 5.0, 1001)
    got = exp_array(x)
    assert all(exp(float(xi)) == gi for xi, gi in zip(x, got))


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=-708.0, max_value=709.0, allow_nan=False))
def test_random_arguments_within_two_ulp(x):
    ref = math.exp(x)
    assert abs(exp(x) - ref) <= 2.0 * math.ulp(ref)


@numba.njit(fastmath=set(FASTMATH))
def _sin_cos_loop(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sin_cos(x[i])


def test_sin_cos_within_two_ulp_of_the_c_library_one_over_a_hundred_radians():
    rng = np.random.default_rng(3)
    x = np.concatenate([
        np.linspace(-100.0, 100.0, 2_000_001),
        rng.uniform(-4.0, 4.0, 500_000),           # the lever paths' arguments
        np.arange(-400, 401) * (np.pi / 4.0),      # the quadrants' edges
        rng.uniform(-SIN_COS_X_MAX, SIN_COS_X_MAX, 100_000),
    ])
    s, c = np.empty_like(x), np.empty_like(x)
    _sin_cos_loop(x, s, c)
    near = np.abs(x) <= 100.0
    for got, ref in ((s, np.sin(x)), (c, np.cos(x))):
        ulp = np.abs(got - ref) / np.spacing(np.abs(ref))
        assert ulp.max() <= 2.0
        assert ulp[near].max() <= 1.0


def test_sin_cos_special_values():
    assert sin_cos(0.0) == (0.0, 1.0)
    assert all(math.isnan(v) for v in sin_cos(math.nan))
    assert all(math.isnan(v) for v in sin_cos_any(math.inf))
    big = 1e7  # beyond SIN_COS_X_MAX: the C library's
    assert sin_cos_any(big) == (math.sin(big), math.cos(big))
    assert sin_cos_any(1.0) == sin_cos(1.0)


@given(st.floats(-SIN_COS_X_MAX, SIN_COS_X_MAX))
@settings(max_examples=300, deadline=None)
def test_sin_cos_any_argument_in_range(x):
    s, c = sin_cos(x)
    assert abs(s - math.sin(x)) <= 2.0 * math.ulp(math.sin(x))
    assert abs(c - math.cos(x)) <= 2.0 * math.ulp(math.cos(x))
