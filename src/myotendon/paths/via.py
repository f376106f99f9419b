r"""Via-point muscle paths: length, lengthening speed, point forces, moment arms and torques.

A path is an ordered array of points ``P_0 … P_{n-1}`` in world coordinates (m), each fixed on
a body, shape ``(n_points, 3)``; its segments are ``s_i = P_{i+1} - P_i`` and ``u_i`` are their
unit directions. This module is plain geometry (NumPy and Numba kernels); it does not know
MuJoCo, and agrees with MuJoCo's spatial tendons through sites (``ten_length``,
``ten_velocity``, ``ten_J``), which the tests check.

Sign convention (docs/model.md §6, DESIGN "Conventions")
-----------------------------------------------
* Tension ``F_M >= 0`` pulls. Lengthening speed is positive when the path lengthens.
* A joint ``k`` with centre ``j_k`` separates a proximal (parent) side from a distal (child)
  side. Points are ordered from the muscle's origin to its insertion, and the origin is on the
  proximal side of each joint the path crosses, so the crossing segment ``c`` runs from the
  proximal point ``P_c`` to the distal point ``P_{c+1}``
  (:func:`find_crossing_segment` checks this).
* ``s_c`` in eq. 9 is the direction in which the muscle pulls the distal side, from the
  distal point toward the origin: ``s_c = P_c - P_{c+1}``. Then

  .. math:: r_k = (P_c - j_k) \times s_c / |s_c|, \qquad \tau_k = F_M\, r_k

  is the torque (N·m, world frame) of the muscle on everything distal to the joint. For a
  hinge of unit axis ``e`` whose coordinate ``q`` turns the child about ``e`` (MuJoCo's
  convention), virtual work gives ``r_k · e = -dl_mtu/dq``: the moment arm is positive where
  tension increases ``q``, and ``F_M (r_k · e)`` is the generalized force.

A path that crosses the same joint more than once has no single crossing segment; it is refused.

References
----------
The path length and the moment arm of docs/model.md §6.

Examples
--------
>>> import numpy as np
>>> from myotendon.paths import path_length, moment_arm
>>> points = np.array([[-1.0, 0.1, 0.0], [1.0, 0.1, 0.0]])  # parent point, then child point
>>> path_length(points)
2.0
>>> moment_arm(points, joint_centre=[0.0, 0.0, 0.0], crossing_segment=0, axis=[0.0, 0.0, 1.0])
0.1
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel
from myotendon.errors import ParameterError, bad

__all__ = [
    "path_length",
    "path_velocity",
    "segment_directions",
    "point_forces",
    "moment_arm_vector",
    "find_crossing_segment",
    "joint_torque",
    "moment_arm",
    "path_length_kernel",
    "segment_lengths_kernel",
    "path_velocity_kernel",
    "segment_directions_kernel",
    "point_forces_kernel",
    "moment_arm_vector_kernel",
]


# --- kernels: one place per equation -----------------------------------------------------------


@kernel
def _norm3(x: float, y: float, z: float) -> float:
    # hypot, not sqrt(x² + y² + z²): the squares of a finite vector may overflow or underflow,
    # and then a nonzero segment would read as zero length (or a finite one as infinite).
    return math.hypot(math.hypot(x, y), z)


@kernel
def _segment_length(points: NDArray, i: int) -> float:
    return _norm3(
        points[i + 1, 0] - points[i, 0],
        points[i + 1, 1] - points[i, 1],
        points[i + 1, 2] - points[i, 2],
    )


@kernel
def path_length_kernel(points: NDArray, out: NDArray) -> None:
    """The path length ``l_mtu = sum_i |P_{i+1} - P_i|``: ``points (n_paths, n_points, 3)`` in m,
    writes ``out (n_paths,)`` in m."""
    for b in range(points.shape[0]):
        total = 0.0
        for i in range(points.shape[1] - 1):
            total += _segment_length(points[b], i)
        out[b] = total


@kernel
def segment_lengths_kernel(points: NDArray, out: NDArray) -> None:
    """``|s_i|`` for ``points (n_paths, n_points, 3)``, writes ``out (n_paths, n_points - 1)``."""
    for b in range(points.shape[0]):
        for i in range(points.shape[1] - 1):
            out[b, i] = _segment_length(points[b], i)


@kernel
def segment_directions_kernel(points: NDArray, out: NDArray) -> None:
    """Unit segment directions ``u_i = s_i / |s_i|``: ``points (n_points, 3)``, writes
    ``out (n_points - 1, 3)``. A zero-length segment gets ``u_i = 0`` (never NaN); the public
    functions refuse such paths before calling."""
    for i in range(points.shape[0] - 1):
        length = _segment_length(points, i)
        for k in range(3):
            out[i, k] = (points[i + 1, k] - points[i, k]) / length if length > 0.0 else 0.0


@kernel
def path_velocity_kernel(points: NDArray, velocities: NDArray, out: NDArray) -> None:
    """Time derivative of eq. 8, ``dl_mtu/dt = sum_i u_i · (v_{i+1} - v_i)``: points (m) and
    their velocities (m/s), both ``(n_paths, n_points, 3)``, writes ``out (n_paths,)`` in m/s."""
    u = np.empty((points.shape[1] - 1, 3))
    for b in range(points.shape[0]):
        segment_directions_kernel(points[b], u)
        total = 0.0
        for i in range(points.shape[1] - 1):
            for k in range(3):
                total += u[i, k] * (velocities[b, i + 1, k] - velocities[b, i, k])
        out[b] = total


@kernel
def point_forces_kernel(points: NDArray, tension: float, out: NDArray) -> None:
    """Force of the muscle on each point, ``F_i = F_M (u_i - u_{i-1})`` with ``u_{-1} = u_{n-1}
    = 0``: ``points (n_points, 3)`` in m, ``tension`` in N, writes ``out (n_points, 3)`` in N."""
    n = points.shape[0]
    u = np.empty((n - 1, 3))
    segment_directions_kernel(points, u)
    for k in range(3):
        out[0, k] = tension * u[0, k]
        out[n - 1, k] = -tension * u[n - 2, k]
        for i in range(1, n - 1):
            out[i, k] = tension * (u[i, k] - u[i - 1, k])


@kernel
def moment_arm_vector_kernel(p_c: NDArray, s_c: NDArray, centre: NDArray, out: NDArray) -> None:
    """The moment arm vector of docs/model.md §6, ``r_k = (P_c - j_k) x s_c / |s_c|``: all ``(3,)``
    in m, writes ``out (3,)`` in m. ``s_c = 0`` gives ``r_k = 0``."""
    length = _norm3(s_c[0], s_c[1], s_c[2])
    if not length > 0.0:
        out[:] = 0.0
        return
    ux = s_c[0] / length
    uy = s_c[1] / length
    uz = s_c[2] / length
    dx = p_c[0] - centre[0]
    dy = p_c[1] - centre[1]
    dz = p_c[2] - centre[2]
    out[0] = dy * uz - dz * uy
    out[1] = dz * ux - dx * uz
    out[2] = dx * uy - dy * ux


# --- validation at the boundary ----------------------------------------------------------------


def _bad(name: str, constraint: str, got: str) -> ParameterError:
    # ``bad``'s template, for a ``got`` that is a description rather than a value to repr
    return ParameterError(f"{name} must be {constraint}, got {got}")


def _finite(name: str, arr: NDArray) -> None:
    if not np.all(np.isfinite(arr)):
        where = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise _bad(name, "finite", f"{arr[where]} at index {where}")


def _path(name: str, value: ArrayLike, *, batched: bool = False) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    shape_ok = arr.ndim == 2 or (batched and arr.ndim > 2)
    if not shape_ok or arr.shape[-1] != 3 or arr.shape[-2] < 2:
        layout = "(..., n_points, 3)" if batched else "(n_points, 3)"
        raise bad(f"{name}.shape", f"{layout} with n_points >= 2", arr.shape)
    _finite(name, arr)
    return np.ascontiguousarray(arr)


def _vector(name: str, value: ArrayLike, *, nonzero: bool = False) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,):
        raise bad(f"{name}.shape", "(3,)", arr.shape)
    _finite(name, arr)
    if nonzero and not _norm3(arr[0], arr[1], arr[2]) > 0.0:
        raise bad(name, "a nonzero vector", arr.tolist())
    return np.ascontiguousarray(arr)


def _tension(value: float) -> float:
    tension = float(value)
    if not (math.isfinite(tension) and tension >= 0.0):
        raise bad("tension", "finite and >= 0 N", value)
    return tension


def _no_zero_segments(points: NDArray[np.float64], first: int = 0) -> None:
    flat = points.reshape(-1, *points.shape[-2:])
    lengths = np.empty((flat.shape[0], flat.shape[1] - 1))
    segment_lengths_kernel(flat, lengths)
    zero = np.argwhere(lengths == 0.0)
    if zero.size:
        b, i = (int(x) for x in zero[0])
        path = f" of path {np.unravel_index(b, points.shape[:-2])}" if points.ndim > 2 else ""
        raise _bad(
            f"segment {first + i}{path} (points {first + i} and {first + i + 1})",
            "of nonzero length (its direction is undefined)",
            f"both points at {flat[b, i].tolist()}",
        )


def _segment_index(value: int, n_points: int) -> int:
    try:
        c = operator.index(value)
    except TypeError:
        raise bad("crossing_segment", "an integer", value) from None
    if not 0 <= c <= n_points - 2:
        raise bad("crossing_segment", f"in [0, {n_points - 2}] for {n_points} points", value)
    return c


def _scalar_or_array(
    out: NDArray[np.float64], batch_shape: tuple[int, ...]
) -> float | NDArray[np.float64]:
    return float(out[0]) if not batch_shape else out.reshape(batch_shape)


# --- public functions --------------------------------------------------------------------------


def path_length(points: ArrayLike) -> float | NDArray[np.float64]:
    r"""Length of a via-point path, :math:`l_{mtu} = \sum_i |P_{i+1} - P_i|`.

    docs/model.md §6.

    Parameters
    ----------
    points : array_like, shape (n_points, 3) or (..., n_points, 3)
        Path points in world coordinates, m, ordered along the path; ``n_points >= 2``.
        Coincident points are allowed here (they add zero length).

    Returns
    -------
    float or ndarray, shape (...)
        Path length, m: a float for one path, an array over the leading axes for a batch.

    Examples
    --------
    >>> path_length([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 12.0]])
    17.0
    >>> path_length(np.zeros((2, 4, 3))).tolist()
    [0.0, 0.0]
    """
    pts = _path("points", points, batched=True)
    flat = pts.reshape(-1, *pts.shape[-2:])
    out = np.empty(flat.shape[0])
    path_length_kernel(flat, out)
    return _scalar_or_array(out, pts.shape[:-2])


def path_velocity(points: ArrayLike, point_velocities: ArrayLike) -> float | NDArray[np.float64]:
    r"""Lengthening speed of a path, :math:`\dot l_{mtu} = \sum_i u_i \cdot (v_{i+1} - v_i)`.

    The time derivative of the path length (docs/model.md §6), with :math:`u_i = s_i / |s_i|`. Positive when
    the path lengthens.

    Parameters
    ----------
    points : array_like, shape (n_points, 3) or (..., n_points, 3)
        Path points in world coordinates, m; no two consecutive points may coincide.
    point_velocities : array_like, same shape as ``points``
        World-frame velocities of the points, m/s.

    Returns
    -------
    float or ndarray, shape (...)
        ``d l_mtu / dt``, m/s.

    Raises
    ------
    ValueError
        If a segment has zero length (its direction, hence the derivative, is undefined).

    Examples
    --------
    >>> path_velocity([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]], [[0.0, 0.0, 0.0], [0.5, 1.0, 0.0]])
    0.5
    """
    pts = _path("points", points, batched=True)
    vel = np.ascontiguousarray(np.asarray(point_velocities, dtype=np.float64))
    if vel.shape != pts.shape:
        raise bad("point_velocities.shape", f"equal to points.shape {pts.shape}", vel.shape)
    _finite("point_velocities", vel)
    _no_zero_segments(pts)
    shape = pts.shape[-2:]
    out = np.empty(int(np.prod(pts.shape[:-2], dtype=np.int64)))
    path_velocity_kernel(pts.reshape(-1, *shape), vel.reshape(-1, *shape), out)
    return _scalar_or_array(out, pts.shape[:-2])


def segment_directions(points: ArrayLike) -> NDArray[np.float64]:
    r"""Unit directions of the segments, :math:`u_i = (P_{i+1} - P_i) / |P_{i+1} - P_i|`.

    docs/model.md §6 (the segments ``s_i`` of the path, normalized).

    Parameters
    ----------
    points : array_like, shape (n_points, 3)
        Path points in world coordinates, m.

    Returns
    -------
    ndarray, shape (n_points - 1, 3)
        Unit vectors (dimensionless), segment ``i`` pointing from point ``i`` to ``i + 1``.

    Raises
    ------
    ValueError
        If a segment has zero length; the message names the segment index.

    Examples
    --------
    >>> segment_directions([[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [3.0, 6.0, 0.0]]).round(12).tolist()
    [[0.0, 1.0, 0.0], [0.6, 0.8, 0.0]]
    """
    pts = _path("points", points)
    _no_zero_segments(pts)
    out = np.empty((pts.shape[0] - 1, 3))
    segment_directions_kernel(pts, out)
    return out


def point_forces(points: ArrayLike, tension: float) -> NDArray[np.float64]:
    r"""Force of the muscle on each path point, :math:`F_i = F_M (u_i - u_{i-1})`.

    The tension pulls every point toward its neighbours along the path (docs/model.md §6); the end
    points have one term each (:math:`F_0 = F_M u_0`, :math:`F_{n-1} = -F_M u_{n-2}`). The
    forces sum to zero and so does their torque about any point: the muscle is internal to
    the system. Summed over the points of one body they are the muscle's load on that body.

    Parameters
    ----------
    points : array_like, shape (n_points, 3)
        Path points in world coordinates, m.
    tension : float
        Muscle tension ``F_M``, N, ``>= 0``.

    Returns
    -------
    ndarray, shape (n_points, 3)
        Forces in the world frame, N.

    Examples
    --------
    >>> forces = point_forces([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]], 2.0)
    >>> forces[0].tolist(), forces[1].tolist()
    ([2.0, 0.0, 0.0], [-2.0, 2.0, 0.0])
    >>> forces.sum(axis=0).tolist()
    [0.0, 0.0, 0.0]
    """
    pts = _path("points", points)
    force = _tension(tension)
    _no_zero_segments(pts)
    out = np.empty_like(pts)
    point_forces_kernel(pts, force, out)
    return out


def moment_arm_vector(
    p_c: ArrayLike, s_c: ArrayLike, joint_centre: ArrayLike
) -> NDArray[np.float64]:
    r"""Moment-arm vector of a pull along ``s_c`` about a joint centre.

    .. math:: r_k = (P_c - j_k) \times \frac{s_c}{|s_c|}

    The torque of docs/model.md §6. ``s_c`` is the direction of the pull on the
    distal side of the joint (from the distal point of the crossing segment toward the
    proximal one); then ``F_M r_k`` is the torque on the distal side, and for a hinge of unit
    axis ``e``, ``r_k · e = -dl_mtu/dq``.

    Parameters
    ----------
    p_c : array_like, shape (3,)
        Any point on the line of the crossing segment, m (world).
    s_c : array_like, shape (3,)
        Direction of the pull on the distal side, any nonzero length (it is normalized).
    joint_centre : array_like, shape (3,)
        Joint centre ``j_k``, m (world).

    Returns
    -------
    ndarray, shape (3,)
        ``r_k``, m (world frame).

    Examples
    --------
    >>> moment_arm_vector([-1.0, 0.1, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, 0.0]).tolist()
    [0.0, 0.0, 0.1]
    """
    p = _vector("p_c", p_c)
    s = _vector("s_c", s_c, nonzero=True)
    centre = _vector("joint_centre", joint_centre)
    out = np.empty(3)
    moment_arm_vector_kernel(p, s, centre, out)
    return out


def find_crossing_segment(
    point_bodies: Sequence[int] | ArrayLike,
    child_body: int,
    body_parent: Sequence[int] | ArrayLike | None = None,
) -> int:
    """Index ``c`` of the segment that crosses the joint of ``child_body``.

    docs/model.md §6: the segment ``s_c`` of eq. 9 has one end on each side of the joint. The distal
    side is ``child_body`` and, if ``body_parent`` is given, every body below it in the tree;
    the proximal side is everything else.

    Parameters
    ----------
    point_bodies : sequence of int, length n_points
        The body each path point is fixed on (e.g. MuJoCo's ``model.site_bodyid`` of the sites).
    child_body : int
        The body the joint moves (MuJoCo's ``model.jnt_bodyid[j]``).
    body_parent : sequence of int, optional
        Parent of every body, the root being its own parent (MuJoCo's ``model.body_parentid``).
        Without it only points on ``child_body`` itself count as distal.

    Returns
    -------
    int
        ``c`` such that ``P_c`` is proximal and ``P_{c+1}`` distal.

    Raises
    ------
    ValueError
        If the path does not cross the joint, crosses it more than once, or crosses it from the
        distal to the proximal side (then reverse the points: they must run from the origin,
        proximal, to the insertion).

    Examples
    --------
    >>> parents = [0, 0, 1, 2]  # world, upper arm, forearm, hand
    >>> find_crossing_segment([0, 1, 1, 3], child_body=2, body_parent=parents)
    2
    >>> find_crossing_segment([0, 1, 1, 3], child_body=1, body_parent=parents)
    0
    """
    bodies = np.asarray(point_bodies)
    if bodies.ndim != 1 or bodies.size < 2 or not np.issubdtype(bodies.dtype, np.integer):
        raise bad("point_bodies", "a sequence of >= 2 body indices", point_bodies)
    try:
        child = operator.index(child_body)
    except TypeError:
        raise bad("child_body", "a body index", child_body) from None
    if body_parent is None:
        distal = bodies == child
    else:
        parent = np.asarray(body_parent)
        if parent.ndim != 1 or not np.issubdtype(parent.dtype, np.integer):
            raise bad("body_parent", "a sequence of body indices", body_parent)
        if not (0 <= child < parent.size and np.all((bodies >= 0) & (bodies < parent.size))):
            raise bad("point_bodies and child_body", f"body indices in [0, {parent.size})",
                      (bodies.tolist(), child))
        distal = np.array([_descends(int(b), child, parent) for b in bodies])
    crossings = np.flatnonzero(distal[:-1] != distal[1:])
    if crossings.size != 1:
        raise _bad(f"path crossing the joint of body {child}", "exactly once",
                   f"{crossings.size} crossing segments {crossings.tolist()}")
    c = int(crossings[0])
    if distal[c]:
        raise _bad(f"path crossing the joint of body {child}",
                   "ordered from the proximal to the distal side (reverse the points)",
                   f"segment {c} from distal body {int(bodies[c])} to body {int(bodies[c + 1])}")
    return c


def _descends(body: int, ancestor: int, parent: NDArray) -> bool:
    for _ in range(parent.size):
        if body == ancestor:
            return True
        if parent[body] == body:
            return False
        body = int(parent[body])
    raise bad("body_parent", "a tree (no cycles)", parent.tolist())


def joint_torque(
    points: ArrayLike,
    tension: float,
    joint_centre: ArrayLike,
    crossing_segment: int,
    axis: ArrayLike | None = None,
) -> NDArray[np.float64] | float:
    r"""Torque of the muscle on the body distal to a joint, :math:`\tau_k = F_M\, r_k`.

    The torque of docs/model.md §6, with :math:`r_k = (P_c - j_k) \times s_c / |s_c|`
    and :math:`s_c = P_c - P_{c+1}` (the pull on the distal side, toward the origin). About a
    hinge of axis ``e`` it returns :math:`F_M\, r_k \cdot e = -F_M\, dl_{mtu}/dq`, the
    generalized force on the joint coordinate.

    Parameters
    ----------
    points : array_like, shape (n_points, 3)
        Path points in world coordinates, m, from origin (proximal) to insertion (distal).
    tension : float
        Muscle tension ``F_M``, N, ``>= 0``.
    joint_centre : array_like, shape (3,)
        Joint centre ``j_k``, m (world; MuJoCo's ``data.xanchor[j]``).
    crossing_segment : int
        Index ``c`` of the segment from ``P_c`` (proximal) to ``P_{c+1}`` (distal) that crosses
        the joint; see :func:`find_crossing_segment`.
    axis : array_like, shape (3,), optional
        Hinge axis (world; MuJoCo's ``data.xaxis[j]``), normalized here. Without it the torque
        vector of a ball joint is returned.

    Returns
    -------
    ndarray, shape (3,), or float
        Torque in N·m: the world-frame vector, or its component along ``axis``.

    Examples
    --------
    >>> points = [[-1.0, 0.1, 0.0], [1.0, 0.1, 0.0]]
    >>> joint_torque(points, 10.0, [0.0, 0.0, 0.0], 0).round(12).tolist()
    [0.0, 0.0, 1.0]
    >>> round(joint_torque(points, 10.0, [0.0, 0.0, 0.0], 0, axis=[0.0, 0.0, 2.0]), 12)
    1.0
    """
    r = _moment_arm_vector(points, joint_centre, crossing_segment)
    tau = _tension(tension) * r
    if axis is None:
        return tau
    e = _vector("axis", axis, nonzero=True)
    return float(tau @ e) / _norm3(e[0], e[1], e[2])


def moment_arm(
    points: ArrayLike,
    joint_centre: ArrayLike,
    crossing_segment: int,
    axis: ArrayLike,
) -> float:
    r"""Moment arm of the path about a hinge, :math:`r_k \cdot e = -dl_{mtu}/dq`.

    The moment arm of docs/model.md §6 (see :func:`joint_torque` for ``r_k``); positive where
    tension increases the joint coordinate ``q`` (the rotation of the distal body about ``e``).

    Parameters
    ----------
    points : array_like, shape (n_points, 3)
        Path points in world coordinates, m, from origin (proximal) to insertion (distal).
    joint_centre : array_like, shape (3,)
        Joint centre, m (world).
    crossing_segment : int
        Index ``c`` of the segment crossing the joint (see :func:`find_crossing_segment`).
    axis : array_like, shape (3,)
        Hinge axis (world), normalized here.

    Returns
    -------
    float
        Moment arm, m.

    Examples
    --------
    >>> moment_arm([[-1.0, -0.2, 0.0], [1.0, -0.2, 0.0]], [0.0, 0.0, 0.0], 0, [0.0, 0.0, 1.0])
    -0.2
    """
    r = _moment_arm_vector(points, joint_centre, crossing_segment)
    e = _vector("axis", axis, nonzero=True)
    return float(r @ e) / _norm3(e[0], e[1], e[2])


def _moment_arm_vector(
    points: ArrayLike, joint_centre: ArrayLike, crossing_segment: int
) -> NDArray[np.float64]:
    pts = _path("points", points)
    c = _segment_index(crossing_segment, pts.shape[0])
    _no_zero_segments(pts[c : c + 2], first=c)
    centre = _vector("joint_centre", joint_centre)
    out = np.empty(3)
    moment_arm_vector_kernel(pts[c], pts[c] - pts[c + 1], centre, out)
    return out
