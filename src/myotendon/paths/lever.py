r"""Geyer & Herr 2010's joint-angle lever functions, an alternative to via-point paths.

A muscle crossing a joint of Geyer angle ``phi`` [rad] changes its length by (``docs/model.md``
§6)

.. math::
    \Delta l = s\,\rho\,r_0\,[\sin(\varphi - \varphi_{max}) - \sin(\varphi_{ref} - \varphi_{max})]
    \quad\text{(ankle, knee)}, \qquad
    \Delta l = s\,\rho\,r_0\,(\varphi - \varphi_{ref}) \quad\text{(hip)},

with the lever :math:`r = r_0 \cos(\varphi - \varphi_{max})` (ankle, knee) or :math:`r_0` (hip).
``r0`` [m] is the maximum lever, ``rho`` the fraction of the path change that reaches the
muscle-tendon unit (it scales the length change only, not the lever: GH2010's model does not
conserve virtual work by that factor, and it is reproduced as published), and ``s = ±1`` says
whether growing ``phi`` lengthens (+1) or shortens (-1) the muscle. A tension ``F`` applies the
torque ``-s F r`` on ``phi``. At GH2010's reference posture ``l_mtu = l_opt + l_slack + Σ Δl``.

:func:`lever_from_term` is the one place of these equations, in one branch-free form for both
kinds of link; :func:`lever_kernel_at` (and through it :func:`lever_kernel` and the NumPy
functions below) and the compiled coupled loop (:class:`myotendon.mujoco.stages.LeverPaths`)
call it.

>>> round(float(lever_length_change(0.1, r0=0.05, rho=0.5, phi_ref=0.0)), 6)
0.0025
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel
from myotendon._math import sin_cos_any
from myotendon.errors import bad

__all__ = ["lever_arm", "lever_from_sin_cos", "lever_from_term", "lever_kernel",
           "lever_kernel_at", "lever_length_change", "lever_sin_ref", "lever_torque"]


@kernel(inline="always")
def lever_kernel(phi: float, r0: float, rho: float, phi_ref: float, phi_max: float,
                 has_max: bool, sign: float) -> tuple[float, float, float]:
    """Length change ``dl`` [m], lever [m] and ``d(dl)/dphi`` [m/rad] of one muscle-joint link
    at Geyer angle ``phi`` [rad] (the module's equations; ``phi_max`` is ignored when
    ``has_max`` is false, the hip's constant lever).

    >>> dl, lever, dl_dphi = lever_kernel(1.0, 0.05, 0.5, 1.0, 1.2, True, -1.0)
    >>> abs(dl), round(lever, 6), round(dl_dphi, 6)
    (0.0, 0.049003, -0.024502)
    """
    sin_ref = sin_cos_any(phi_ref - phi_max)[0] if has_max else 0.0
    return lever_kernel_at(phi, r0, rho, phi_ref, sin_ref, phi_max, has_max, sign)


@kernel(inline="always")
def lever_kernel_at(phi: float, r0: float, rho: float, phi_ref: float, sin_ref: float,
                    phi_max: float, has_max: bool, sign: float) -> tuple[float, float, float]:
    """:func:`lever_kernel` with the link's constant ``sin_ref = sin(phi_ref - phi_max)`` given
    (a loop over the same links every step computes it once, :func:`lever_sin_ref`).

    >>> lever_kernel_at(1.0, 0.05, 0.5, 1.0, lever_sin_ref(1.0, 1.2), 1.2, True, -1.0) == (
    ...     lever_kernel(1.0, 0.05, 0.5, 1.0, 1.2, True, -1.0))
    True
    """
    s, c = sin_cos_any(phi - phi_max)
    return lever_from_sin_cos(phi, s, c, r0, rho, phi_ref, sin_ref, has_max, sign)


@kernel(inline="always")
def lever_from_sin_cos(phi: float, s: float, c: float, r0: float, rho: float, phi_ref: float,
                       sin_ref: float, has_max: bool,
                       sign: float) -> tuple[float, float, float]:
    """The module's equations, :func:`lever_kernel_at`'s result, from ``s = sin(phi - phi_max)``
    and ``c = cos(phi - phi_max)`` (by :func:`myotendon._math.sin_cos`; unused without
    ``has_max``): a loop over many links can take all their sines and cosines in one vector
    pass first.

    >>> import math
    >>> lever_from_sin_cos(1.0, math.sin(-0.2), math.cos(-0.2), 0.05, 0.5, 1.0,
    ...                    math.sin(-0.2), True, 1.0)[0]
    0.0
    """
    if has_max:
        return lever_from_term(s, c, sign * rho * r0, sin_ref, r0)
    return lever_from_term(phi, 1.0, sign * rho * r0, phi_ref, r0)


@kernel(inline="always")
def lever_from_term(value: float, cos: float, gain: float, ref: float,
                    r0: float) -> tuple[float, float, float]:
    """The module's equations in one form for every link: length change ``gain (value - ref)``
    [m], lever ``r0 cos`` [m] and ``d(dl)/dphi = gain cos`` [m/rad], with ``gain = s rho r0``
    [m]; ``value = sin(phi - phi_max)``, ``cos = cos(phi - phi_max)`` and ``ref = sin(phi_ref -
    phi_max)`` for a link with a maximum (ankle, knee), ``value = phi``, ``cos = 1`` and ``ref =
    phi_ref`` for the hip's constant lever. Branch-free: a loop over links of both kinds
    compiles to straight code.

    >>> lever_from_term(0.5, 1.0, -0.5, 0.25, 0.5)
    (-0.125, 0.5, -0.5)
    """
    return gain * (value - ref), r0 * cos, gain * cos


def lever_sin_ref(phi_ref: ArrayLike, phi_max: ArrayLike) -> NDArray[np.float64]:
    """``sin(phi_ref - phi_max)`` of links, by the ``sin`` compiled code calls
    (:func:`myotendon._math.sin_cos_any`), so that :func:`lever_kernel_at` gives
    :func:`lever_kernel`'s very bits and the length change is exactly 0 at ``phi_ref``."""
    ref = np.asarray(phi_ref, dtype=np.float64)
    top = np.broadcast_to(np.asarray(phi_max, dtype=np.float64), ref.shape)
    out = np.empty(ref.size)
    _sin_of_differences(np.ascontiguousarray(ref).ravel(), np.ascontiguousarray(top).ravel(), out)
    return out.reshape(ref.shape)


@kernel
def _sin_of_differences(a, b, out):
    for i in range(out.shape[0]):
        out[i] = sin_cos_any(a[i] - b[i])[0]


@kernel
def _lever_array(phi, r0, rho, phi_ref, phi_max, has_max, sign, dl, lever):
    for i in range(phi.size):
        dl[i], lever[i], _ = lever_kernel(phi[i], r0, rho, phi_ref, phi_max, has_max, sign)


def _evaluate(phi: ArrayLike, r0: float, rho: float, phi_ref: float, phi_max: float | None,
              sign: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    _lever_args(r0, rho, sign)
    phi = np.asarray(phi, dtype=np.float64)
    flat = np.ascontiguousarray(phi).ravel()
    dl, lever = np.empty_like(flat), np.empty_like(flat)
    has_max = phi_max is not None
    _lever_array(flat, float(r0), float(rho), float(phi_ref), float(phi_max) if has_max else 0.0,
                 has_max, float(sign), dl, lever)
    return dl.reshape(phi.shape)[()], lever.reshape(phi.shape)[()]


def lever_length_change(phi: ArrayLike, r0: float, rho: float, phi_ref: float,
                        phi_max: float | None = None, sign: float = 1.0) -> NDArray[np.float64]:
    """MTU length change [m] of a GH2010 muscle at Geyer angle ``phi`` [rad] (the module's
    equations; ``phi_max=None`` for the hip's constant lever).

    >>> round(float(lever_length_change(0.1, r0=0.05, rho=0.5, phi_ref=0.0)), 6)
    0.0025
    """
    return _evaluate(phi, r0, rho, phi_ref, phi_max, sign)[0]


def lever_arm(phi: ArrayLike, r0: float, phi_max: float | None = None) -> NDArray[np.float64]:
    """GH2010 lever [m] at Geyer angle ``phi`` [rad]: ``r0 cos(phi - phi_max)``, or ``r0`` for
    the hip (``phi_max=None``).

    >>> float(lever_arm(0.3, r0=0.05, phi_max=0.3))
    0.05
    """
    return _evaluate(phi, r0, 1.0, 0.0, phi_max, 1.0)[1]


def lever_torque(tension: ArrayLike, phi: ArrayLike, r0: float, phi_max: float | None = None,
                 sign: float = 1.0) -> NDArray[np.float64]:
    """Joint torque [N·m] of a GH2010 muscle of tension ``tension`` [N]: ``-s F r(phi)``.

    The muscle pulls against the direction that lengthens it; with ``rho = 1`` this is the
    virtual-work torque ``-F d(Δl)/dphi``, and with ``rho < 1`` the lever, not the length
    change, sets it.

    >>> float(lever_torque(1000.0, 0.0, r0=0.05, sign=1.0))
    -50.0
    """
    f = np.asarray(tension, dtype=np.float64)
    if not np.all(np.isfinite(f) & (f >= 0.0)):
        raise bad("tension", "finite and >= 0 [N]", f)
    return -sign * f * lever_arm(phi, r0, phi_max)


def _lever_args(r0: float, rho: float, sign: float) -> None:
    if not (math.isfinite(r0) and r0 > 0.0):
        raise bad("r0", "finite and > 0 [m]", r0)
    if not (math.isfinite(rho) and rho > 0.0):
        raise bad("rho", "finite and > 0", rho)
    if sign not in (1.0, -1.0):
        raise bad("sign", "+1 or -1", sign)
