"""Shared fixtures: the core muscle-tendon tests (issue #2) and the MuJoCo models (issue #4)."""

from __future__ import annotations

import numpy as np
import pytest

from myotendon.params import MuscleSet
from myotendon.presets import geyer_herr_2010

SEED = 20100263
"""Seed of every random draw in the tests (GH2010 is IEEE TNSRE 18:263)."""

ACTIVATIONS = (0.0, 1e-6, 0.01, 0.5, 1.0)
"""The issue's activation sweep: exactly zero, near-singular, the GH2010 floor, mid, full."""

FIBRE_NORMS = (0.3, 0.44, 0.5, 0.8, 1.0, 1.3, 1.56, 1.8)
"""Fibre lengths [l_opt] the sweeps put the equilibrium at (0.44 = the BE onset, 1.56 = 1 + w)."""


@pytest.fixture
def rng() -> np.random.Generator:
    """A freshly seeded generator per test, so every test draws the same numbers every run."""
    return np.random.default_rng(SEED)


@pytest.fixture(scope="session")
def gh2010() -> MuscleSet:
    """The seven GH2010 leg muscles."""
    return geyer_herr_2010()


@pytest.fixture(scope="session")
def vas(gh2010: MuscleSet) -> MuscleSet:
    """Vasti alone (the issue's step-excitation muscle)."""
    return gh2010.select(["VAS"])


def l_mtu_at_fibre(muscle, l_ce_norm: float, a: float, formulation: str = "gh2010") -> float:
    """MTU length [m] whose static equilibrium puts the fibre at ``l_ce_norm`` [l_opt] (docs/model.md §1).

    The tendon strain carries the fibre's static force: ``f_SE = a f_L + f_PE - f_BE`` (no BE in
    ``geyer2003``), so ``eps = eps_ref sqrt(f_SE)``. Where that force is not positive (a slack
    tendon) the tendon is put exactly at its slack length.
    """
    from myotendon import curves

    x = l_ce_norm
    force = a * float(curves.force_length(x, w=muscle.w, c=muscle.c))
    force += float(curves.parallel_force(x, eps_pe=muscle.eps_pe))
    if formulation == "gh2010":
        force -= float(curves.buffer_force(x, w=muscle.w, eps_be=muscle.eps_be))
    strain = muscle.eps_ref * np.sqrt(max(force, 0.0))
    return x * muscle.l_opt + muscle.l_slack * (1.0 + strain)


@pytest.fixture(scope="session")
def l_mtu_for():
    """:func:`l_mtu_at_fibre`, as a fixture so test modules need not import conftest."""
    return l_mtu_at_fibre


@pytest.fixture(scope="module")
def arm():
    """The shipped planar arm (:func:`myotendon.mujoco.load_builtin`), one per test module."""
    import myotendon.mujoco as mm  # imported here: the core tests need no MuJoCo

    return mm.load_builtin("planar_arm")


@pytest.fixture(scope="module")
def mass():
    """The shipped hanging mass (one muscle lifting a 20 kg slider), one per test module."""
    import myotendon.mujoco as mm

    return mm.load_builtin("hanging_mass")
