r"""Function-based muscle paths: the muscle-tendon length as a fitted function of coordinates.

Some paths cannot be built of MuJoCo's spatial tendons: OpenSim's *conditional* path points
(present only while a coordinate is in a range), *moving* path points (their location a function
of a coordinate) and several wrap objects on one stretch of path. For those the length itself is
represented, as OpenSim's ``FunctionBasedPath`` does: ``l = l(q)`` over the coordinates ``q``
the path spans, fitted to the lengths of the original path, and the moment arms are its
derivatives

.. math:: r_k(q) = -\frac{\partial l}{\partial q_k},

so that a tension ``F`` applies the generalized force ``F r_k`` on coordinate ``k`` and the
lengthening speed is ``dl/dt = \sum_k \partial l/\partial q_k \, \dot q_k`` (virtual work; the
sign convention of docs/model.md §6). Length [m], coordinates [rad or m], moment arms [m or 1].

The function (:class:`PolynomialPath`) is **piecewise polynomial**: each coordinate's range is cut
into intervals at its ``breaks`` (the ends of the range and, for a conditional point, the value
at which it switches, where the moment arm jumps), and on each cell of intervals the length is a
polynomial of total degree ``degree`` in Chebyshev polynomials ``T_n`` of the cell-normalized
coordinates ``x_k = 2 (q_k - a_k) / (b_k - a_k) - 1``:

.. math:: l(q) = \sum_t c_t \prod_k T_{e_{tk}}(x_k), \qquad \sum_k e_{tk} \le \text{degree}.

Outside a coordinate's range the length continues linearly (value and slope of the range's end),
so that a joint slightly past its limit gets finite, continuous lengths and moment arms.

:func:`fit_polynomial_path` fits the coefficients of each cell by linear least squares to
sampled lengths and, as extra rows, to sampled derivatives ``dl/dq`` (minus the moment arms),
both in metres. :func:`function_path_kernel` is the one place the function is evaluated: NumPy
(:meth:`PolynomialPath.evaluate`) and the coupled loop
(:class:`myotendon.mujoco.function_paths.FunctionPaths`) both call it.

>>> import numpy as np
>>> q = np.linspace(-1.0, 1.0, 21)[:, None]
>>> path = fit_polynomial_path(("knee",), [np.array([-1.0, 1.0])], 7, q,
...                            0.3 + 0.04 * np.sin(q[:, 0]), 0.04 * np.cos(q))
>>> length, dl_dq = path.evaluate([[0.5]])
>>> round(float(length[0]), 5), round(float(dl_dq[0, 0]), 4)
(0.31918, 0.0351)
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel
from myotendon.errors import ParameterError, bad

__all__ = ["PolynomialPath", "chebyshev_basis", "fit_polynomial_path", "function_path_kernel",
           "total_degree_exponents"]


def total_degree_exponents(n_coordinates: int, degree: int) -> NDArray[np.int64]:
    """Exponents ``(n_terms, n_coordinates)`` of every term of total degree ``<= degree``, in a
    fixed order (by total degree, then lexicographically).

    >>> total_degree_exponents(2, 1).tolist()
    [[0, 0], [0, 1], [1, 0]]
    """
    rows = [e for e in itertools.product(range(degree + 1), repeat=n_coordinates)
            if sum(e) <= degree]
    rows.sort(key=lambda e: (sum(e), e))
    return np.array(rows, dtype=np.int64).reshape(len(rows), n_coordinates)


def chebyshev_basis(x: ArrayLike, degree: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Chebyshev polynomials ``T_0..T_degree`` and their derivatives at ``x`` (shape
    ``(len(x), degree + 1)`` each): ``T_{n+1} = 2x T_n - T_{n-1}``,
    ``T'_{n+1} = 2 T_n + 2x T'_n - T'_{n-1}``.

    >>> T, dT = chebyshev_basis([0.5], 2)
    >>> T.tolist(), dT.tolist()
    ([[1.0, 0.5, -0.5]], [[0.0, 1.0, 2.0]])
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    T = np.zeros((x.size, degree + 1))
    dT = np.zeros_like(T)
    T[:, 0] = 1.0
    if degree >= 1:
        T[:, 1] = x
        dT[:, 1] = 1.0
    for n in range(1, degree):
        T[:, n + 1] = 2.0 * x * T[:, n] - T[:, n - 1]
        dT[:, n + 1] = 2.0 * T[:, n] + 2.0 * x * dT[:, n] - dT[:, n - 1]
    return T, dT


@kernel
def function_path_kernel(qpos, qpos_adr, c_from, n_c, brk, brk0, expo, t_from, n_t, coef,
                         cell_from, degree, T, dT, grad):
    """Length [m] of one function path, writing ``grad[:n_c]`` = ``dl/dq`` [m per rad or m].

    Its coordinate ``k < n_c`` is ``qpos[qpos_adr[c_from + k]]``, with breaks
    ``brk[brk0[c_from + k]:brk0[c_from + k + 1]]`` (ascending, first and last the range's ends);
    its terms are rows ``t_from .. t_from + n_t - 1`` of ``expo`` (exponents) and its cells rows
    ``cell_from ..`` of ``coef`` (C order over the coordinates' intervals; term ``t`` in column
    ``t - t_from``); ``T``, ``dT`` ``(>= n_c, >= degree + 1)`` and ``grad`` are scratch. Beyond
    a range's end the length continues linearly (module docstring). Several paths share the
    arrays through the offsets, so the coupled loop needs no slices.
    """
    cell = 0
    for k in range(n_c):
        c = c_from + k
        b0 = brk0[c]
        n_int = brk0[c + 1] - b0 - 1
        lo = brk[b0]
        hi = brk[b0 + n_int]
        qc = min(max(qpos[qpos_adr[c]], lo), hi)
        i = 0
        while i < n_int - 1 and qc >= brk[b0 + i + 1]:
            i += 1
        a = brk[b0 + i]
        s = 2.0 / (brk[b0 + i + 1] - a)
        x = (qc - a) * s - 1.0
        cell = cell * n_int + i
        T[k, 0] = 1.0
        dT[k, 0] = 0.0
        if degree >= 1:
            T[k, 1] = x
            dT[k, 1] = s
        for n in range(1, degree):
            T[k, n + 1] = 2.0 * x * T[k, n] - T[k, n - 1]
            dT[k, n + 1] = 2.0 * s * T[k, n] + 2.0 * x * dT[k, n] - dT[k, n - 1]
        grad[k] = 0.0
    value = 0.0
    row = cell_from + cell
    for t in range(n_t):
        coefficient = coef[row, t]
        if coefficient == 0.0:
            continue
        e = t_from + t
        prod = 1.0
        for k in range(n_c):
            prod *= T[k, expo[e, k]]
        value += coefficient * prod
        for k in range(n_c):
            part = coefficient * dT[k, expo[e, k]]
            for j in range(n_c):
                if j != k:
                    part *= T[j, expo[e, j]]
            grad[k] += part
    for k in range(n_c):
        c = c_from + k
        q = qpos[qpos_adr[c]]
        lo = brk[brk0[c]]
        hi = brk[brk0[c + 1] - 1]
        if q > hi:
            value += grad[k] * (q - hi)
        elif q < lo:
            value += grad[k] * (q - lo)
    return value


@kernel
def _evaluate_many(q, adr, brk, brk0, expo, coef, degree, T, dT, grad, out_l, out_g):
    d = q.shape[1]
    for r in range(q.shape[0]):
        out_l[r] = function_path_kernel(q[r], adr, 0, d, brk, brk0, expo, 0, expo.shape[0],
                                        coef, 0, degree, T, dT, grad)
        for k in range(d):
            out_g[r, k] = grad[k]


@dataclass(frozen=True)
class PolynomialPath:
    """A function path (module docstring): the ``coordinates`` it spans (names), their
    ``breaks`` (one ascending array per coordinate, the range's ends first and last), the total
    ``degree``, the ``exponents`` ``(n_terms, d)`` and the ``coef`` ``(n_cells, n_terms)`` of
    the Chebyshev terms of each cell (C order over the intervals); ``fit`` holds what the fit
    measured (the largest residuals [m], the number of samples)."""

    coordinates: tuple[str, ...]
    breaks: tuple[NDArray[np.float64], ...]
    degree: int
    exponents: NDArray[np.int64]
    coef: NDArray[np.float64]
    fit: dict[str, float]

    def __post_init__(self) -> None:
        d = len(self.coordinates)
        if d < 1:
            raise ParameterError("a function path spans at least one coordinate")
        if len(self.breaks) != d:
            raise bad("breaks", f"one array per coordinate ({d})", len(self.breaks))
        for name, b in zip(self.coordinates, self.breaks):
            if b.ndim != 1 or b.size < 2 or not np.all(np.isfinite(b)) or np.any(np.diff(b) <= 0):
                raise bad(f"breaks of {name!r}", "at least 2 finite values, ascending", b)
        n_cells = int(np.prod([b.size - 1 for b in self.breaks]))
        if self.exponents.shape[1] != d or self.coef.shape != (n_cells, self.exponents.shape[0]):
            raise bad("coef", f"shape ({n_cells}, {self.exponents.shape[0]})", self.coef.shape)
        if not np.all(np.isfinite(self.coef)):
            raise bad("coef", "finite", self.coef[~np.isfinite(self.coef)][0])

    @property
    def flat_breaks(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """``(brk, brk0)``: the breaks in one array and each coordinate's start in it."""
        brk0 = np.concatenate([[0], np.cumsum([b.size for b in self.breaks])]).astype(np.int64)
        return np.concatenate(self.breaks).astype(np.float64), brk0

    def evaluate(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lengths ``(n,)`` [m] and ``dl/dq`` ``(n, d)`` at coordinates ``q`` ``(n, d)``
        (the order of :attr:`coordinates`)."""
        q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=np.float64)))
        d = len(self.coordinates)
        if q.shape[1] != d:
            raise bad("q", f"shape (n, {d})", q.shape)
        if not np.all(np.isfinite(q)):
            raise bad("q", "finite", q[~np.isfinite(q)][0])
        brk, brk0 = self.flat_breaks
        T = np.empty((d, self.degree + 1))
        out_l, out_g = np.empty(q.shape[0]), np.empty(q.shape)
        _evaluate_many(q, np.arange(d, dtype=np.int64), brk, brk0,
                       np.ascontiguousarray(self.exponents), np.ascontiguousarray(self.coef),
                       self.degree, T, np.empty_like(T), np.empty(d), out_l, out_g)
        return out_l, out_g

    def to_dict(self) -> dict[str, Any]:
        """Plain lists and numbers (JSON); :meth:`from_dict` reads it back exactly."""
        return {"coordinates": list(self.coordinates),
                "breaks": [b.tolist() for b in self.breaks], "degree": self.degree,
                "exponents": self.exponents.tolist(), "coef": self.coef.tolist(),
                "fit": dict(self.fit)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PolynomialPath:
        try:
            coords = tuple(str(c) for c in data["coordinates"])
            return cls(coords, tuple(np.array(b, dtype=np.float64) for b in data["breaks"]),
                       int(data["degree"]),
                       np.array(data["exponents"], dtype=np.int64).reshape(-1, len(coords)),
                       np.array(data["coef"], dtype=np.float64), dict(data.get("fit", {})))
        except (KeyError, TypeError, ValueError) as e:
            raise ParameterError(f"not a function path: {e}") from None


def _design(x: NDArray, scale: NDArray, exponents: NDArray, degree: int
            ) -> tuple[NDArray, list[NDArray]]:
    """Values ``(n, n_terms)`` and d/dq_k of the terms at cell-normalized ``x`` ``(n, d)``."""
    n, d = x.shape
    bases = [chebyshev_basis(x[:, k], degree) for k in range(d)]
    value = np.ones((n, exponents.shape[0]))
    for k in range(d):
        value *= bases[k][0][:, exponents[:, k]]
    grads = []
    for k in range(d):
        g = bases[k][1][:, exponents[:, k]] * scale[k]
        for j in range(d):
            if j != k:
                g = g * bases[j][0][:, exponents[:, j]]
        grads.append(g)
    return value, grads


def fit_polynomial_path(coordinates: Sequence[str], breaks: Sequence[ArrayLike], degree: int,
                        q: ArrayLike, length: ArrayLike, dl_dq: ArrayLike | None = None, *,
                        slope_weight: float = 1.0) -> PolynomialPath:
    """Fit a :class:`PolynomialPath` to sampled lengths ``length`` ``(n,)`` [m] at coordinates
    ``q`` ``(n, d)``, and to ``dl_dq`` ``(n, d)`` [m per unit] (rows weighted by
    ``slope_weight``) where given: linear least squares per cell, on the samples inside it (a
    sample within 1e-6 of a cell's width of a break belongs to both cells: where the slope
    jumps at a break, sample each side a little off it). Each cell needs more rows than terms.
    """
    coordinates = tuple(coordinates)
    d = len(coordinates)
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    length = np.asarray(length, dtype=np.float64).ravel()
    if q.shape != (length.size, d):
        raise bad("q", f"shape ({length.size}, {d})", q.shape)
    slopes = None if dl_dq is None else np.asarray(dl_dq, dtype=np.float64).reshape(q.shape)
    brks = tuple(np.asarray(b, dtype=np.float64).ravel() for b in breaks)
    exponents = total_degree_exponents(d, degree)
    cells = list(itertools.product(*[range(b.size - 1) for b in brks]))
    coef = np.zeros((len(cells), exponents.shape[0]))
    worst_l = worst_g = 0.0
    for c, idx in enumerate(cells):
        lo = np.array([brks[k][i] for k, i in enumerate(idx)])
        hi = np.array([brks[k][i + 1] for k, i in enumerate(idx)])
        tol = 1e-6 * (hi - lo)
        inside = np.all((q >= lo - tol) & (q <= hi + tol), axis=1)
        if inside.sum() <= exponents.shape[0] // (d + 1 if slopes is not None else 1):
            raise ParameterError(f"function path over {coordinates}: cell {idx} has "
                                 f"{int(inside.sum())} samples for {exponents.shape[0]} terms")
        scale = 2.0 / (hi - lo)
        x = (q[inside] - lo) * scale - 1.0
        value, grads = _design(x, scale, exponents, degree)
        rows, rhs = [value], [length[inside]]
        if slopes is not None:
            for k in range(d):
                rows.append(slope_weight * grads[k])
                rhs.append(slope_weight * slopes[inside, k])
        A, y = np.vstack(rows), np.concatenate(rhs)
        sol = np.linalg.lstsq(A, y, rcond=None)[0]
        coef[c] = sol
        worst_l = max(worst_l, float(np.max(np.abs(value @ sol - length[inside]))))
        if slopes is not None:
            worst_g = max(worst_g, max(float(np.max(np.abs(g @ sol - slopes[inside, k])))
                                       for k, g in enumerate(grads)))
    fit = {"samples": int(q.shape[0]), "max_length_residual_m": worst_l,
           "max_slope_residual_m": worst_g}
    return PolynomialPath(coordinates, brks, int(degree), exponents, coef, fit)
