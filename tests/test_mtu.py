"""Tests of ``myotendon.mtu``: element forces, the fibre velocity and the static equilibrium.

The residuals are computed here from the public curves of ``myotendon.curves`` (docs/model.md §1), not
from the kernels under test.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from conftest import ACTIVATIONS, FIBRE_NORMS
from myotendon import curves
from myotendon.errors import EquilibriumError, MyotendonError
from myotendon.mtu import (
    EQ_OK,
    FORMULATIONS,
    balance_residual,
    equilibrium,
    equilibrium_kernel,
    fiber_velocity,
    forces_array,
    mtu_forces,
)
from myotendon.params import MuscleSet

FORMS = ("gh2010", "geyer2003")


def static_residual(m, l_mtu, l_ce, a, formulation):
    """docs/model.md §1 static balance in units of F_max: ``f_SE + f_BE - (a f_L + f_PE)`` (no BE in 2003)."""
    x = np.asarray(l_ce) / m.l_opt
    f_se = curves.tendon_force((l_mtu - np.asarray(l_ce) - m.l_slack) / m.l_slack, eps_ref=m.eps_ref)
    drive = a * curves.force_length(x, w=m.w, c=m.c) + curves.parallel_force(x, eps_pe=m.eps_pe)
    if formulation == "gh2010":
        return f_se + curves.buffer_force(x, w=m.w, eps_be=m.eps_be) - drive
    return f_se - drive


def _sweep_cases(gh2010, l_mtu_for, formulation):
    for m in gh2010:
        for a in ACTIVATIONS:
            for x in FIBRE_NORMS:
                yield m, a, x, l_mtu_for(m, x, a, formulation)


# --- forces ------------------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", FORMS)
def test_forces_are_the_spec_products(gh2010, rng, formulation):
    n = len(gh2010)
    l_ce = gh2010.l_opt * rng.uniform(0.2, 1.9, n)
    l_mtu = l_ce + gh2010.l_slack * rng.uniform(0.97, 1.06, n)
    v_ce = gh2010.v_max * gh2010.l_opt * rng.uniform(-1.2, 1.2, n)
    a = rng.uniform(0.0, 1.0, n)
    f = mtu_forces(gh2010, l_mtu, l_ce, v_ce, a, formulation=formulation)
    x, v = l_ce / gh2010.l_opt, v_ce / (gh2010.v_max * gh2010.l_opt)
    fv = curves.force_velocity(v)
    np.testing.assert_allclose(f["f_ce"], a * gh2010.f_max * curves.force_length(x) * fv, rtol=1e-13)
    pe = gh2010.f_max * curves.parallel_force(x) * (fv if formulation == "gh2010" else 1.0)
    np.testing.assert_allclose(f["f_pe"], pe, rtol=1e-13)
    be = gh2010.f_max * curves.buffer_force(x) if formulation == "gh2010" else np.zeros(n)
    np.testing.assert_allclose(f["f_be"], be, rtol=1e-13)
    strain = (l_mtu - l_ce - gh2010.l_slack) / gh2010.l_slack
    np.testing.assert_allclose(f["f_se"], gh2010.f_max * curves.tendon_force(strain), rtol=1e-13)


@pytest.mark.parametrize("formulation", FORMS)
def test_forces_balance_at_the_explicit_fibre_velocity(gh2010, rng, formulation):
    # v_ce from the inverse force-velocity relation makes F_SE = F_CE + F_PE - F_BE (docs/model.md §1)
    checked = 0
    for _ in range(40):
        n = len(gh2010)
        l_ce = gh2010.l_opt * rng.uniform(0.3, 1.8, n)
        l_mtu = l_ce + gh2010.l_slack * rng.uniform(1.0, 1.05, n)
        a = rng.uniform(0.05, 1.0, n)
        v_ce = fiber_velocity(gh2010, l_mtu, l_ce, a, formulation=formulation)
        f = mtu_forces(gh2010, l_mtu, l_ce, v_ce, a, formulation=formulation)
        balance = f["f_se"] - (f["f_ce"] + f["f_pe"] - f["f_be"])
        v_norm = v_ce / (gh2010.v_max * gh2010.l_opt)
        if formulation == "geyer2003":
            # its argument is clamped to [0, N]: the balance holds only where it was not clamped
            inside = (v_norm > -1.0) & (v_norm < 1.0)
        else:
            inside = v_norm > -1.0
        assert np.all(np.abs(balance[inside]) <= 1e-9 * gh2010.f_max[inside])
        checked += inside.sum()
    assert checked > (150 if formulation == "gh2010" else 50)


def test_fiber_velocity_is_the_inverse_relation(gh2010, rng):
    n = len(gh2010)
    l_ce = gh2010.l_opt * rng.uniform(0.3, 1.8, n)
    l_mtu = l_ce + gh2010.l_slack * rng.uniform(0.99, 1.05, n)
    a = rng.uniform(0.05, 1.0, n)
    x = l_ce / gh2010.l_opt
    strain = (l_mtu - l_ce - gh2010.l_slack) / gh2010.l_slack
    y = (curves.tendon_force(strain) + curves.buffer_force(x)) / (a * curves.force_length(x) + curves.parallel_force(x))
    expected = gh2010.v_max * gh2010.l_opt * curves.force_velocity_inverse(y)
    np.testing.assert_allclose(fiber_velocity(gh2010, l_mtu, l_ce, a), expected, rtol=1e-13, atol=1e-15)
    # a slack tendon and a fibre in the plateau: maximum shortening speed, -v_max l_opt
    vas = gh2010.select(["VAS"])
    assert float(fiber_velocity(vas, 0.08 + 0.23, 0.08, 1.0)[0]) == pytest.approx(-12.0 * 0.08, rel=1e-15)


def test_forces_array_shape_matches_mtu_forces(gh2010, rng):
    rows, n = 5, len(gh2010)
    l_ce = gh2010.l_opt * rng.uniform(0.5, 1.5, (rows, n))
    l_mtu = l_ce + gh2010.l_slack * 1.02
    v_ce = np.zeros((rows, n))
    a = rng.uniform(0, 1, (rows, n))
    out = forces_array(gh2010.packed, FORMULATIONS["gh2010"], l_mtu, l_ce, v_ce, a)
    assert out.shape == (4, rows, n)
    f = mtu_forces(gh2010, l_mtu[2], l_ce[2], v_ce[2], a[2])
    for j, name in enumerate(("f_ce", "f_pe", "f_be", "f_se")):
        np.testing.assert_array_equal(out[j, 2], f[name])


# --- the balance residual's Jacobian (Newton's derivative) -------------------------------------


@pytest.mark.parametrize("formulation", FORMS)
@pytest.mark.parametrize("dt", [0.0, 1e-3, 1e-2], ids=["static", "dt=1ms", "dt=10ms"])
def test_balance_residual_derivative_matches_central_difference(vas, rng, formulation, dt):
    m = vas[0]
    form = FORMULATIONS[formulation]
    inv_h = 1.0 / (dt * m.v_max * m.l_opt) if dt else 0.0
    h = 1e-9
    checked = 0
    for _ in range(300):
        x = rng.uniform(0.2, 1.9)
        strain = rng.uniform(-0.02, 0.06)
        v_norm = rng.choice([rng.uniform(-0.999, -1e-3), rng.uniform(1e-3, 0.999), rng.uniform(1.001, 2.0)])
        # central differences across a kink of a curve are meaningless: skip those points
        if abs(strain) < 1e-5 or min(abs(x - 1.0), abs(x - (1.0 - m.w))) < 1e-5:
            continue
        l_ce = x * m.l_opt
        l_mtu = l_ce + m.l_slack * (1.0 + strain)
        l_old = l_ce - v_norm / inv_h if dt else l_ce
        a = rng.uniform(0.0, 1.0)
        r, dr = balance_residual(vas.packed, 0, form, l_mtu, a, l_ce, l_old, inv_h)
        rp, _ = balance_residual(vas.packed, 0, form, l_mtu, a, l_ce + h, l_old, inv_h)
        rm, _ = balance_residual(vas.packed, 0, form, l_mtu, a, l_ce - h, l_old, inv_h)
        numeric = (rp - rm) / (2.0 * h)
        assert dr == pytest.approx(numeric, rel=1e-5, abs=1e-4 * max(1.0, inv_h * 1e-3)), (x, strain, v_norm, a)
        if not dt:
            assert r == pytest.approx(float(static_residual(m, l_mtu, l_ce, a, formulation)), abs=1e-13)
        checked += 1
    assert checked > 250


# --- equilibrium -------------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", FORMS)
def test_equilibrium_residual_over_the_sweep(gh2010, l_mtu_for, formulation):
    worst = 0.0
    for m, a, x, l_mtu in _sweep_cases(gh2010, l_mtu_for, formulation):
        for stretch in (0.0, 0.01):
            L = l_mtu + stretch * m.l_slack
            l_ce = float(equilibrium(m, L, a, formulation=formulation)[0])
            assert l_ce > 0.0
            r = abs(float(static_residual(m, L, l_ce, a, formulation)))
            assert r <= 1e-9, (m.name, a, x, stretch, r)
            worst = max(worst, r)
    assert worst <= 1e-9


@pytest.mark.parametrize("formulation", FORMS)
def test_equilibrium_lands_on_the_fibre_length_the_sweep_asks_for(gh2010, l_mtu_for, formulation):
    # where the tendon carries force the equilibrium is unique, so it must be the x we built
    for m, a, x, l_mtu in _sweep_cases(gh2010, l_mtu_for, formulation):
        if l_mtu - x * m.l_opt - m.l_slack <= 1e-12 * m.l_slack:
            continue
        l_ce = float(equilibrium(m, l_mtu, a, formulation=formulation)[0])
        assert abs(l_ce / m.l_opt - x) <= 1e-6, (m.name, a, x, l_ce / m.l_opt)


def test_equilibrium_with_slack_tendon_gh2010_sits_on_the_buffer(gh2010):
    # l_mtu - l_slack = 0.3 l_opt: tendon slack, fibre held up by the buffer below 1 - w
    for m in gh2010:
        for a in (0.01, 0.5, 1.0):
            l_ce = float(equilibrium(m, 0.3 * m.l_opt + m.l_slack, a)[0])
            x = l_ce / m.l_opt
            assert 0.3 < x < 1.0 - m.w
            assert abs(float(curves.buffer_force(x)) - a * float(curves.force_length(x))) <= 1e-9


@pytest.mark.parametrize("formulation", FORMS)
def test_equilibrium_is_unique_on_a_fine_grid(gh2010, l_mtu_for, formulation):
    for m, a, x, l_mtu in _sweep_cases(gh2010, l_mtu_for, formulation):
        top = max(l_mtu - m.l_slack, m.l_opt) + 0.5 * m.l_opt
        grid = np.linspace(1e-4 * m.l_opt, top, 20_001)
        r = static_residual(m, l_mtu, grid, a, formulation)
        s = np.sign(r[r != 0.0])
        changes = np.count_nonzero(s[1:] != s[:-1])
        assert changes == 1, (m.name, a, x, changes)
        # the solver's root sits at that single sign change
        l_ce = float(equilibrium(m, l_mtu, a, formulation=formulation)[0])
        nz = grid[r != 0.0]
        j = np.flatnonzero(s[1:] != s[:-1])[0]
        assert nz[j] - 1e-9 <= l_ce <= nz[j + 1] + 1e-9, (m.name, a, x)


def test_equilibrium_at_zero_activation_is_the_small_a_limit(gh2010, l_mtu_for):
    small = (1e-6, 1e-8, 1e-10)
    for m in gh2010:
        for x in FIBRE_NORMS:
            for strain in (-0.02, 0.0, 0.01):
                l_mtu = x * m.l_opt + m.l_slack * (1.0 + strain)
                l0 = float(equilibrium(m, l_mtu, 0.0)[0])
                dist = [abs(float(equilibrium(m, l_mtu, a)[0]) - l0) / m.l_opt for a in small]
                # the a -> 0 branches move like sqrt(a): tendon strain eps_ref sqrt(a f_L),
                # buffer compression eps_be sqrt(a f_L)
                rate = m.eps_ref * m.l_slack / m.l_opt + m.eps_be
                for a, d in zip(small, dist):
                    assert d <= rate * math.sqrt(a) + 1e-9, (m.name, x, strain, a, d)
                assert dist[2] <= dist[1] + 1e-12 <= dist[0] + 2e-12


def test_equilibrium_solver_cost_is_bounded(gh2010, l_mtu_for):
    worst = 0
    for formulation in FORMS:
        form = FORMULATIONS[formulation]
        for m, a, x, l_mtu in _sweep_cases(gh2010, l_mtu_for, formulation):
            i = gh2010.index(m.name)
            l_ce, iterations, status = equilibrium_kernel(gh2010.packed, i, form, l_mtu, a)
            assert status == EQ_OK
            worst = max(worst, iterations)
    assert worst <= 60


@pytest.mark.parametrize("fraction", [0.5, 0.99, 1.0])
@pytest.mark.parametrize("a", [0.0, 0.5, 1.0])
def test_geyer2003_with_slack_tendon_fails_loudly(gh2010, fraction, a):
    # no buffer: with l_mtu <= l_slack no positive fibre length balances (docs/model.md §5)
    for m in gh2010:
        with pytest.raises(EquilibriumError, match=rf"muscle '{m.name}': no static equilibrium"):
            equilibrium(m, fraction * m.l_slack, a, formulation="geyer2003")


def test_equilibrium_error_names_the_failing_muscle_of_a_set(gh2010):
    pair = gh2010.select(["VAS", "SOL"])
    l_mtu = np.array([0.08 + 0.23 * 1.01, 0.2])   # SOL: 0.2 m < l_slack = 0.26 m
    with pytest.raises(EquilibriumError, match=r"muscle 'SOL'.*geyer2003.*l_mtu must be > l_slack = 0.26 m") as info:
        equilibrium(pair, l_mtu, 0.5, formulation="geyer2003")
    assert isinstance(info.value, MyotendonError) and isinstance(info.value, ValueError)
    # the same input is fine for gh2010, where the buffer holds the fibre
    assert np.all(equilibrium(pair, l_mtu, 0.5) > 0)


BAD_INPUTS = [
    ({"l_mtu": math.nan}, r"l_mtu must be finite, got nan"),
    ({"l_mtu": math.inf}, r"l_mtu must be finite, got inf"),
    ({"l_mtu": -0.1}, r"l_mtu must be in \(0, inf\], got -0\.1"),
    ({"l_mtu": 0.0}, r"l_mtu must be in \(0, inf\], got 0\.0"),
    ({"a": -0.01}, r"a must be in \[0, 1\], got -0\.01"),
    ({"a": 1.5}, r"a must be in \[0, 1\], got 1\.5"),
    ({"a": math.nan}, r"a must be finite, got nan"),
    ({"l_mtu": [0.3, 0.3]}, r"l_mtu must be a scalar or have shape \(7,\), got shape \(2,\)"),
    ({"a": np.full((7, 1), 0.5)}, r"a must be a scalar or have shape \(7,\), got shape \(7, 1\)"),
    ({"l_mtu": "long"}, r"l_mtu must be a number or an array of numbers, got 'long'"),
    ({"formulation": "hill"}, r"formulation must be one of \['geyer2003', 'gh2010'\], got 'hill'"),
]


@pytest.mark.parametrize(("change", "message"), BAD_INPUTS, ids=[m for _, m in BAD_INPUTS])
def test_equilibrium_rejects_bad_inputs(gh2010, change, message):
    args = {"l_mtu": gh2010.l_opt + gh2010.l_slack, "a": 0.5, **change}
    formulation = args.pop("formulation", "gh2010")
    with pytest.raises(ValueError, match=message):
        equilibrium(gh2010, args["l_mtu"], args["a"], formulation=formulation)


def test_forces_and_velocity_reject_bad_inputs(vas):
    with pytest.raises(ValueError, match=r"l_ce must be in \(0, inf\], got -0\.01"):
        mtu_forces(vas, 0.31, -0.01, 0.0, 0.5)
    with pytest.raises(ValueError, match=r"v_ce must be finite, got nan"):
        mtu_forces(vas, 0.31, 0.08, math.nan, 0.5)
    with pytest.raises(ValueError, match=r"a must be in \[0, 1\], got 2\.0"):
        fiber_velocity(vas, 0.31, 0.08, 2.0)
    with pytest.raises(ValueError, match=r"formulation must be one of"):
        fiber_velocity(vas, 0.31, 0.08, 0.5, formulation="GH2010")


def test_equilibrium_broadcasts_per_muscle_inputs(gh2010, l_mtu_for):
    x = np.linspace(0.5, 1.5, len(gh2010))
    a = np.linspace(0.1, 1.0, len(gh2010))
    l_mtu = np.array([l_mtu_for(m, xi, ai) for m, xi, ai in zip(gh2010, x, a)])
    got = equilibrium(gh2010, l_mtu, a)
    assert got.shape == (len(gh2010),)
    one_by_one = [float(equilibrium(MuscleSet([m]), L, ai)[0]) for m, L, ai in zip(gh2010, l_mtu, a)]
    np.testing.assert_array_equal(got, one_by_one)
    np.testing.assert_allclose(got / gh2010.l_opt, x, atol=1e-6)


# --- a fibre longer than the whole unit is no equilibrium (issue #9) -----------------------------


@pytest.mark.parametrize("a", [0.0, 0.5, 1.0])
def test_a_fibre_longer_than_the_unit_is_an_error_naming_the_muscle(gh2010, a):
    # the example: SOL at l_mtu = 1 mm was "balanced" with a fibre of 16 mm
    for m in gh2010:
        with pytest.raises(EquilibriumError, match=rf"^muscle '{m.name}': no static equilibrium at l_mtu=0.001 m, "
                                                   rf"a={a!r} \(gh2010\): the balanced fibre, l_ce = [0-9.e-]+ m, would "
                                                   r"be longer than the whole muscle-tendon unit; l_mtu must be >= "):
            equilibrium(m, 1e-3, a)


def test_every_equilibrium_fits_inside_its_unit(gh2010):
    # over units from far too short to stretched: an error, or a fibre no longer than the unit;
    # the bound the error names is where solutions start
    for m in gh2010:
        for a in (0.0, 0.3, 1.0):
            for l_mtu in np.geomspace(1e-4, 1.5 * (m.l_opt + m.l_slack), 40):
                try:
                    l_ce = float(equilibrium(m, l_mtu, a)[0])
                except EquilibriumError as e:
                    bound = float(re.search(r"l_mtu must be >= ([0-9.e-]+) m", str(e)).group(1))
                    assert l_mtu < bound
                    assert float(equilibrium(m, bound * (1 + 1e-6), a)[0]) <= bound * (1 + 1e-6)
                else:
                    assert 0.0 < l_ce <= l_mtu
