"""What differs between the MuJoCo releases myotendon runs on (3.4 and later 3.x, and 4.x).

Every use of a MuJoCo API that not all of them have goes through this module, so the
differences are in one place (docs/interop.md §0).

- **The tendon Jacobian** ``ten_J``: newer releases store it sparse always, with its sparsity
  structure in ``mjModel`` (``ten_J_rownnz``, ``ten_J_rowadr``, ``ten_J_colind``); older ones
  (3.4) store it dense (``ntendon x nv``) unless the model's Jacobians are sparse, and then
  with the structure in ``mjData``. :func:`tendon_jacobian` gives the sparse form in every
  case, as views on MuJoCo's memory, so the compiled loop reads one layout.
- **``mjData.time`` as an array**: the bindings give ``d.time`` as a Python float, and the
  compiled loop's lean pipeline must advance it in place. In every release ``time`` is the
  ``mjData`` field just before ``energy[2]``, whose view the bindings do give; :func:`time_view`
  makes the one-element view there and checks it against ``d.time`` before it hands it out.
- **``MjsActuator`` fields added after 3.4** (``damping``, ``armature``, ``delay``,
  ``nsample``, ``interp``, ``velrange``, ``ffrange``): a release without a field has no such
  behaviour, so there is nothing to switch off; :func:`set_fields` sets the ones it has.

>>> import mujoco
>>> act = mujoco.MjSpec().add_actuator()
>>> set_fields(act, {"gear": [2.0, 0, 0, 0, 0, 0], "no_such_field": 1.0})
['no_such_field']
>>> float(act.gear[0])
2.0
"""

from __future__ import annotations

import ctypes
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = ["set_fields", "tendon_jacobian", "tendon_jacobian_dense", "time_view"]


def set_fields(obj: Any, values: dict[str, Any]) -> list[str]:
    """Set each field of a MuJoCo spec element that this MuJoCo release has; returns the names
    it lacks (left unset)."""
    missing = []
    for name, value in values.items():
        if hasattr(obj, name):
            setattr(obj, name, value)
        else:
            missing.append(name)
    return missing


def time_view(d: mujoco.MjData) -> NDArray[np.float64]:
    """A one-element float64 view of ``d.time`` (valid while ``d`` lives): writing it sets the
    simulation time. Raises ``RuntimeError`` where this MuJoCo's ``mjData`` is laid out otherwise
    (the view is checked against ``d.time`` with two test values, and ``d.time`` restored).

    >>> d = mujoco.MjData(mujoco.MjModel.from_xml_string("<mujoco/>"))
    >>> t = time_view(d); t[0] = 0.25
    >>> d.time
    0.25
    """
    wrong = RuntimeError(f"mujoco {mujoco.__version__}: mjData.time is not where myotendon "
                         "expects it (just before mjData.energy)")
    if d.energy.flags.owndata:  # a copy, not MuJoCo's memory
        raise wrong
    address = d.energy.ctypes.data - np.dtype(np.float64).itemsize
    view = np.ctypeslib.as_array((ctypes.c_double * 1).from_address(address))
    saved = d.time
    ok = True
    for probe in (0.1234567890123, -9.87654321e-300):
        d.time = probe
        ok = ok and view[0] == probe
    d.time = saved
    if not ok:
        raise wrong
    return view


def tendon_jacobian(m: mujoco.MjModel, d: mujoco.MjData) -> tuple[NDArray[np.float64],
                                                                  NDArray[np.int32],
                                                                  NDArray[np.int32],
                                                                  NDArray[np.int32]]:
    """``(values, rownnz, rowadr, colind)``: the tendon Jacobian ``dL/dq`` in sparse row form,
    row ``t`` holding ``values[rowadr[t] + k]`` at dof ``colind[rowadr[t] + k]`` for ``k <
    rownnz[t]``. ``values`` (and, where MuJoCo keeps the structure in ``mjData``, the structure)
    are views on ``d``'s memory, current after each ``mj_fwdPosition`` or ``mj_step1``."""
    values = d.ten_J.reshape(-1)  # a view: MjData's arrays are contiguous
    if hasattr(m, "ten_J_rownnz"):
        return values, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind
    if mujoco.mj_isSparse(m):
        return values, d.ten_J_rownnz, d.ten_J_rowadr, d.ten_J_colind
    # dense rows: every dof of every row
    nt, nv = m.ntendon, m.nv
    return (values, np.full(nt, nv, dtype=np.int32), np.arange(nt, dtype=np.int32) * nv,
            np.tile(np.arange(nv, dtype=np.int32), nt))


def tendon_jacobian_dense(m: mujoco.MjModel, d: mujoco.MjData,
                          out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """The tendon Jacobian ``dL/dq`` as a dense ``(ntendon, nv)`` array (into ``out``)."""
    out = np.zeros((m.ntendon, m.nv)) if out is None else out
    values, rownnz, rowadr, colind = tendon_jacobian(m, d)
    mujoco.mju_sparse2dense(out, values, rownnz, rowadr, colind)
    return out
