"""Function paths fitted to OpenSim's own path lengths (docs/interop.md §3).

A muscle whose OpenSim path MuJoCo's spatial tendons cannot reproduce (conditional or moving
path points, an ellipsoid, two wraps on one segment) gets a function path
(:class:`myotendon.paths.function.PolynomialPath`): its length as a piecewise polynomial of the
coordinates it spans, fitted to the lengths **and moment arms OpenSim computes** on a grid over
those coordinates' ranges, as OpenSim's own ``PolynomialPathFitter`` does for its
``FunctionBasedPath``. Here:

- **coordinates spanned**: the model's independent coordinates (those with a MuJoCo joint of
  their own; a coupled coordinate follows its independent one and is part of the function)
  along which OpenSim's length changes by more than :data:`SPAN_TOL` over the range, every
  other coordinate at its default, root translations excepted;
- **breaks**: each coordinate's range ends, and the values inside it at which a conditional
  point of the path switches on or off (there the moment arm jumps and the length has a kink:
  a cell boundary reproduces it, one polynomial could not), and where OpenSim's length itself
  jumps (a wrap object engaging at once: arm26's TRIlong by 8 mm at a shoulder elevation of
  2.53 rad) or its moment arm jumps (a wrap that starts to touch), so that the function jumps
  or bends there as OpenSim's path does rather than smearing it over its neighbourhood (found
  along each coordinate with the others at their defaults: where the place moves with another
  coordinate, the cell boundary catches it only near there);
- **samples**: Chebyshev-Lobatto points in each interval, :data:`GRID` per interval by number
  of coordinates (each interval at most :data:`MAX_INTERVAL` long), their full tensor grid; at each, OpenSim's ``getLength`` and
  ``computeMomentArm`` for each spanned coordinate (the coupled coordinates set through their
  constraints' functions);
- **degree**: :data:`DEGREE` by number of coordinates (total degree per cell).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from myotendon.paths.function import PolynomialPath, fit_polynomial_path

__all__ = ["DEGREE", "GRID", "JUMP_RATIO", "JUMP_TOL", "KINK_TOL", "MAX_INTERVAL", "SPAN_TOL", "breaks_of", "fit_function_path", "osim_samples",
           "spanned_coordinates"]

SPAN_TOL = 1e-6
"""A coordinate is spanned by a path when OpenSim's length changes by more than this [m] along
its range (the other coordinates at their defaults)."""

GRID = {1: 25, 2: 13, 3: 8, 4: 6}
"""Samples per interval of each coordinate, by the number of coordinates a path spans."""

DEGREE = {1: 12, 2: 8, 3: 6, 4: 4}
"""Total degree of each cell's polynomial, by the number of coordinates a path spans."""


def _lobatto(a: float, b: float, n: int) -> NDArray[np.float64]:
    return 0.5 * (a + b) - 0.5 * (b - a) * np.cos(np.pi * np.arange(n) / (n - 1))


def osim_evaluate(imp: Any, muscle: str, poses: list[dict[str, float]],
                  arms_for: tuple[str, ...] = ()) -> tuple[NDArray, NDArray]:
    """OpenSim's length ``(n,)`` [m] of ``muscle`` and its moment arms ``(n, len(arms_for))``
    [m] about ``arms_for`` at the ``poses`` (independent coordinates; the rest at defaults)."""
    lengths = np.empty(len(poses))
    arms = np.empty((len(poses), len(arms_for)))

    def at(pose):
        model, state = imp.osim_model, imp.osim_state()
        coord_set = model.getCoordinateSet()
        mu = model.getMuscles().get(muscle)
        for k, v in imp.coordinate_values(pose).items():
            coord_set.get(k).setValue(state, v, False)
        model.realizePosition(state)
        return mu.getLength(state), [mu.computeMomentArm(state, coord_set.get(c))
                                     for c in arms_for]

    for r, pose in enumerate(poses):
        length, arm = at(pose)
        if not np.all(np.isfinite([length, *arm])):
            # once OpenSim's wrapping has failed (NaN) it can stay failed at every later pose:
            # the model read anew, and the pose again
            imp.reload_osim_model()
            length, arm = at(pose)
            if not np.all(np.isfinite([length, *arm])):
                imp.reload_osim_model()
        lengths[r] = length
        arms[r] = arm
    return lengths, arms


def spanned_coordinates(imp: Any, muscle: str, n: int = 201
                        ) -> tuple[tuple[str, ...], dict[str, list[float]]]:
    """The independent coordinates along which OpenSim's length of ``muscle`` changes by more
    than :data:`SPAN_TOL` (module docstring), in the model's order, and for each the values at
    which OpenSim's length or moment arm jumps (:func:`_jumps`), each coordinate swept over
    ``n`` points with the others at their defaults."""
    out, jumps = [], {}
    for c in imp.sweepable_coordinates():
        lo, hi = imp.ranges[c]
        xs = np.linspace(lo, hi, n)
        lengths, arms = osim_evaluate(imp, muscle, [{c: float(x)} for x in xs], (c,))
        if np.ptp(lengths) > SPAN_TOL:
            out.append(c)
            jumps[c] = sorted(_jumps(imp, muscle, c, xs, lengths, None, JUMP_TOL)
                              + _jumps(imp, muscle, c, xs, arms[:, 0], c, KINK_TOL))
    return tuple(out), jumps


JUMP_TOL = 1e-3
"""A step of OpenSim's length by more than this [m] between two sweep points, and more than
:data:`JUMP_RATIO` times the steps beside it, is a jump of the path (a wrap that engages or
lets go at once)."""

JUMP_RATIO = 10.0
"""How many times the steps beside it a step must be to count as a jump (or a kink)."""

KINK_TOL = 5e-3
"""A step of OpenSim's moment arm by more than this [m] between two sweep points, and more than
:data:`JUMP_RATIO` times the steps beside it, is a kink of the path (a wrap that starts to touch: arm26's
BIClong, whose moment arm about the shoulder jumps from -11 to +18 mm near -1.39 rad)."""


def _jumps(imp: Any, muscle: str, c: str, xs: NDArray, values: NDArray, arm_of: str | None,
           tol: float) -> list[float]:
    """Where ``values`` (OpenSim's length of ``muscle``, or its moment arm about ``arm_of``)
    jump along ``c`` (bisected to 1e-7 of the range). An isolated outlier (a step there and
    back) is not a jump."""
    steps = np.diff(values)
    size = np.abs(steps)
    out = []
    for i in range(steps.size):
        beside = np.concatenate([size[max(0, i - 2):i], size[i + 1:i + 3]])
        if not (size[i] > tol and size[i] > JUMP_RATIO * np.max(beside, initial=0.0)):
            continue
        back = ((i + 2 < values.size and abs(values[i + 2] - values[i]) < 0.5 * size[i])
                or (i >= 1 and abs(values[i + 1] - values[i - 1]) < 0.5 * size[i]))
        if back:
            continue  # there and back: an isolated outlier, not a jump
        a, b = float(xs[i]), float(xs[i + 1])
        va = values[i]
        while b - a > 1e-7 * (xs[-1] - xs[0]):
            m = 0.5 * (a + b)
            length, arm = osim_evaluate(imp, muscle, [{c: m}], (arm_of,) if arm_of else ())
            vm = arm[0, 0] if arm_of else length[0]
            if abs(vm - va) < 0.5 * size[i]:
                a = m
            else:
                b = m
        out.append(0.5 * (a + b))
    return out


MAX_INTERVAL = 1.0
"""Longest interval [rad, or m for a translation] of one polynomial piece: longer stretches of
a range are cut into equal intervals."""


def breaks_of(imp: Any, muscle: str, coordinate: str, jumps: list[float] = ()
              ) -> NDArray[np.float64]:
    """``coordinate``'s range ends, the switching values of ``muscle``'s conditional points on
    it and the values where its length jumps (``jumps``), strictly inside the range, with
    stretches longer than :data:`MAX_INTERVAL` cut into equal intervals."""
    osim = imp.opensim
    lo, hi = imp.ranges[coordinate]
    cuts = [lo, hi, *jumps]
    ps = imp.osim_model.getMuscles().get(muscle).getGeometryPath().getPathPointSet()
    span = hi - lo
    for i in range(ps.getSize()):
        cond = osim.ConditionalPathPoint.safeDownCast(ps.get(i))
        if cond is None or cond.getCoordinate().getName() != coordinate:
            continue
        # a switch OpenSim's length jumps at was located by bisection: that value wins
        cuts += [v for v in (float(cond.get_range(0)), float(cond.get_range(1)))
                 if all(abs(v - j) > 1e-3 * span for j in jumps)]
    inside = sorted(v for v in cuts if lo + 1e-3 * span < v < hi - 1e-3 * span)
    merged = []  # a jump and a kink at one switch are one break
    for v in inside:
        if not merged or v - merged[-1] > 1e-3 * span:
            merged.append(v)
    cuts = np.array([lo, *merged, hi])
    out = [cuts[0]]
    for a, b in zip(cuts[:-1], cuts[1:]):
        n = int(np.ceil((b - a) / MAX_INTERVAL - 1e-9))
        out += list(np.linspace(a, b, n + 1)[1:])
    return np.array(out, dtype=np.float64)


def osim_samples(imp: Any, muscle: str, coordinates: tuple[str, ...],
                 breaks: list[NDArray[np.float64]]) -> tuple[NDArray, NDArray, NDArray]:
    """The fitting grid (module docstring): coordinates ``(n, d)``, OpenSim's lengths ``(n,)``
    and ``dl/dq`` ``(n, d)`` (minus its moment arms)."""
    d = len(coordinates)
    per = GRID.get(d, 5)
    # each interval's points stay a hair inside it, so that at a jump each side's cell gets
    # that side's lengths
    axes = [np.concatenate([_lobatto(b[i] + 1e-5 * (b[-1] - b[0]),
                                     b[i + 1] - 1e-5 * (b[-1] - b[0]), per)
                            for i in range(b.size - 1)]) for b in breaks]
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
    poses = [dict(zip(coordinates, map(float, row))) for row in mesh]
    lengths, arms = osim_evaluate(imp, muscle, poses, coordinates)
    return mesh, lengths, -arms


def fit_function_path(imp: Any, muscle: str) -> PolynomialPath:
    """Fit ``muscle``'s function path to OpenSim's lengths and moment arms (module docstring).
    ``fit`` records the grid's size and the largest residuals."""
    coordinates, jumps = spanned_coordinates(imp, muscle)
    if not coordinates:
        # a path no coordinate changes: a constant on the first coordinate's range
        coordinates = imp.sweepable_coordinates()[:1]
    breaks = [breaks_of(imp, muscle, c, jumps.get(c, [])) for c in coordinates]
    q, lengths, slopes = osim_samples(imp, muscle, coordinates, breaks)
    # OpenSim's wrapping can also give no number at all (NaN) at a pose: left out, and counted
    finite = np.isfinite(lengths) & np.all(np.isfinite(slopes), axis=1)
    q, lengths, slopes = q[finite], lengths[finite], slopes[finite]
    degree = DEGREE.get(len(coordinates), 4)
    path = fit_polynomial_path(coordinates, breaks, degree, q, lengths, slopes)
    # OpenSim's wrapping now and then returns a length far off its neighbours' at an isolated
    # pose (arm26's BIClong: 424 mm at one shoulder angle among 337 mm ones): such samples are
    # left out and the fit repeated once
    residual = np.abs(path.evaluate(q)[0] - lengths)
    outlier = residual > max(OUTLIER_TOL, 20.0 * float(np.median(residual)))
    if outlier.any():
        path = fit_polynomial_path(coordinates, breaks, degree, q[~outlier], lengths[~outlier],
                                   slopes[~outlier])
    path.fit["outliers_left_out"] = int(outlier.sum()) + int((~finite).sum())
    return path


OUTLIER_TOL = 5e-3
"""A sample whose OpenSim length is this far [m] (and 20 times the median residual) from the
first fit is an outlier of OpenSim's wrapping, left out of the second fit."""
