"""A coupled model ready to run: ``reset()``, ``step(n)``, ``run(n_steps)``, snapshots.

:class:`Simulator` holds the structures of one run (:mod:`myotendon.mujoco.stages`): a private
copy of the MuJoCo model and its data, the muscle model and state, the paths, the controller,
the applied forces, the termination conditions and the counters. Every run of
:meth:`~myotendon.mujoco.model.MusculoskeletalModel.simulate` goes through one; users who drive
the model from their own loop use it directly:

>>> import myotendon.mujoco as mm
>>> sim = mm.load_builtin("hanging_mass").simulator()
>>> sim.reset(excitation=0.3)
>>> sim.step(100)                    # 0.1 s at the model's 1 ms step, nothing recorded: status
0
>>> sim.excitation = 0.0             # held over the following steps
>>> sim.step(100), round(sim.time, 6)
(0, 0.2)

A :meth:`Simulator.snapshot` is the whole state of a run (MuJoCo's integration state, the
muscles, the controller's memory, the counters); a run restored from it continues bitwise as if
it had not stopped.
"""

from __future__ import annotations

import copy
import logging
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from myotendon._jit import kernel
from myotendon.checks import column, count, positive
from myotendon.energy.meter import energy_meter, meter_result
from myotendon.energy.params import MetabolicParams
from myotendon.energy.rates import model_name
from myotendon.energy.result import EnergyResult
from myotendon.meter import NoMeter, meter_rows, new_meter_state
from myotendon.errors import ParameterError, bad
from myotendon.integrate import SPECS
from myotendon.mtu import equilibrium, formulation_code, tension
from myotendon.mujoco import loop as _loop
from myotendon.mujoco._capi import timer_off
from myotendon.mujoco._compat import tendon_jacobian, time_view
from myotendon.mujoco.controllers import (
    CompiledController,
    ControlContext,
    Controller,
    ModelState,
)
from myotendon.mujoco.stages import (
    C_CLAMPED,
    C_INFO,
    C_ROW,
    C_STATUS,
    C_STEP,
    C_TERM_STEP,
    FULL_STEP_FORCES,
    N_COUNTERS,
    RUNNING,
    STATUS_NAMES,
    TERMINATED,
    WARNED,
    Engine,
    MuscleModel,
    MuscleState,
    NoForces,
    NoTermination,
    Recorder,
    Schedule,
    control,
    force_kinds,
    path_speeds,
    sense_paths,
)
from myotendon.simulate import CHUNK_ELEMENTS, InputSignal, check_excitation, progress_bar

_log = logging.getLogger(__name__)

__all__ = ["LOOPS", "PIPELINES", "RunState", "Simulator", "copy_kind", "engine_for", "slack_reasons"]

LOOPS = ("compiled", "python")
"""Time loops: ``"compiled"`` (Numba, no Python per step) and ``"python"`` (the reference)."""

_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)
_WARNING_NAMES = {int(v): k for k, v in mujoco.mjtWarning.__members__.items()
                  if k != "mjNWARNING"}


def copy_kind(kind: Any) -> Any:
    """A copy of a stage kind whose arrays are new (NamedTuples and tuples copied through)."""
    if isinstance(kind, np.ndarray):
        return kind.copy()
    if isinstance(kind, tuple) and hasattr(kind, "_fields"):
        return type(kind)(*(copy_kind(v) for v in kind))
    if isinstance(kind, tuple):
        return tuple(copy_kind(v) for v in kind)
    return kind


def _copy_into(dst: Any, src: Any) -> None:
    if isinstance(dst, np.ndarray):
        dst[...] = src
    elif isinstance(dst, tuple):
        for a, b in zip(dst, src):
            _copy_into(a, b)


@dataclass(frozen=True)
class RunState:
    """The whole state of a run at step ``step`` (``time = step * dt``), as copies.

    ``physics`` is MuJoCo's integration state (``mj_getState`` with ``mjSTATE_INTEGRATION``);
    ``muscles`` the :class:`~myotendon.mujoco.stages.MuscleState` arrays; ``controller`` the
    compiled controller's kind (its memory), or ``None``; ``counters`` the run's counters.
    """

    step: int
    dt: float
    method: str
    formulation: str
    physics: NDArray[np.float64]
    muscles: MuscleState
    controller: Any
    counters: NDArray[np.int64]

    @property
    def time(self) -> float:
        return self.step * self.dt


@dataclass
class _Source:
    """Where the excitations come from: a held row, an open-loop signal (``value`` as given,
    ``signal`` resolved for one run), a Python controller (its output ``held`` between calls)
    or a compiled one (its ``kind``)."""

    held: NDArray[np.float64] | None = None
    value: Any = None
    signal: InputSignal | None = None
    python: Controller | None = None
    compiled: CompiledController | None = None
    kind: Any = None
    describe: str = ""
    asked_at: int = -1


class Simulator:
    """The structures of one coupled run and the loop that steps them.

    Parameters
    ----------
    model : MusculoskeletalModel
        The model; its MuJoCo model is copied (the simulator may change the step and, for
        soft limits, the joints' damping).
    dt : float, optional
        Step [s], shared by MuJoCo and the muscles; default the model's ``timestep``.
    method, formulation : str
        Muscle integrator (``"implicit"``, ``"bdf2"``, ``"euler"``, ``"rk4"``) and formulation
        (``"gh2010"``, ``"geyer2003"``); ``docs/model.md`` §1, §4.
    forces : stage kind, optional
        Applied forces besides the muscles' (:class:`~myotendon.mujoco.stages.SoftLimits`,
        :func:`~myotendon.mujoco.stages.force_list`, ...); default none.
    termination : stage kind, optional
        Conditions that end a run (:class:`~myotendon.mujoco.stages.QposBounds`); default none.
    termination_names : sequence of str, optional
        A name per termination condition, for the result's message.
    loop : str
        ``"compiled"`` (default) or ``"python"`` (the reference; bitwise the same).
    energy : str or energy model kind, optional
        Accumulate metabolic energy in the loop with this model of :mod:`myotendon.energy`
        (``"wang2012"``, ``"bhargava2004"``, ``"umberger2010"`` or a kind with options);
        :meth:`energy_result` reads it. Default none (the stage then costs nothing).
    energy_params : MetabolicParams, optional
        Per-muscle metabolic parameters; default
        :meth:`MetabolicParams.for_muscles <myotendon.energy.MetabolicParams.for_muscles>`.
    pipeline : str
        How MuJoCo is stepped: ``"mujoco"`` (default), its ``mj_step1``/``mj_step2``;
        ``"lean"``, only the stages a model whose forces all come as generalized forces needs
        (:func:`myotendon.mujoco.loop.lean_reasons` says which models qualify; the applied
        forces must not need MuJoCo's whole step, :data:`~myotendon.mujoco.stages.FULL_STEP_FORCES`).
        The results are the same bits; the lean one is cheaper (``benchmarks/walker.py``).
    """

    def __init__(self, model, dt: float | None = None, *, method: str = "implicit",
                 formulation: str = "gh2010", forces: Any = None, termination: Any = None,
                 termination_names: tuple[str, ...] | None = None, loop: str = "compiled",
                 energy: Any = None, energy_params: MetabolicParams | None = None,
                 pipeline: str = "mujoco"):
        if method not in SPECS:
            raise bad("method", f"one of {sorted(SPECS)}", method)
        if loop not in LOOPS:
            raise bad("loop", f"one of {list(LOOPS)}", loop)
        self.model = model
        self.method, self.formulation, self.loop = method, formulation, loop
        self.slack_at_start: dict[str, str] = {}  # set by reset(): see slack_reasons()
        form = formulation_code(formulation)
        m = copy.copy(model.mj_model)
        if dt is not None:
            m.opt.timestep = positive("dt", dt)
        self.dt = float(m.opt.timestep)
        self.m, self.d = m, mujoco.MjData(m)
        d = self.d
        self.forces = NoForces() if forces is None else forces
        self.pipeline = _pipeline(pipeline, m, self.forces)
        self.engine = engine_for(m, d, lean=self.pipeline == "lean")
        self.paths = model.paths_kind()
        p = model.muscles.packed
        self.spec = SPECS[method]
        self.meter = self._meter(energy, energy_params)
        self.energy_model = None if isinstance(self.meter, NoMeter) else self.meter.model
        meter = self.meter
        self.muscle_model = MuscleModel(p, form, self.spec.kind(p, self.dt), meter)
        self.termination = NoTermination() if termination is None else termination
        self.termination_names = tuple(termination_names or ())
        self.counters = np.zeros(N_COUNTERS, dtype=np.int64)
        self.state: MuscleState | None = None
        self._source = _Source()
        self._no_record = self._recorder(0, 1, False)

    # --- state ------------------------------------------------------------------------------

    @property
    def n_muscles(self) -> int:
        return self.model.n_muscles

    @property
    def step_index(self) -> int:
        """Index of the next step (the number of steps taken since ``reset``)."""
        return int(self.counters[C_STEP])

    @property
    def time(self) -> float:
        """Simulated time [s]: ``step_index * dt``."""
        return self.step_index * self.dt

    @property
    def status(self) -> int:
        """``0`` while running or done, ``1`` ended by a termination condition, ``< 0`` failed
        (see :data:`myotendon.mujoco.stages.STATUS_NAMES`)."""
        return int(self.counters[C_STATUS])

    @property
    def excitation(self) -> NDArray[np.float64]:
        """The excitation held over the coming steps (a copy); set it between :meth:`step` calls
        (a scalar or ``(n_muscles,)``, clamped to [0, 1])."""
        self._need_state()
        return self._source.held.copy() if self._source.held is not None else self.state.u.copy()

    @excitation.setter
    def excitation(self, value: ArrayLike) -> None:
        self._need_state()
        u = column("excitation", value, self.n_muscles)
        self._source = _Source(held=check_excitation("excitation", u[None, :])[0],
                               describe="set between steps")

    # --- reset --------------------------------------------------------------------------------

    def reset(self, excitation: Any = 0.0, *, qpos0: ArrayLike | None = None,
              qvel0: ArrayLike | None = None, key: str | None = None,
              a0: ArrayLike | None = None) -> None:
        """Start at ``t = 0``: the pose (``qpos0``/``qvel0``, a keyframe ``key``, or the model's
        defaults), every muscle in static equilibrium (``docs/model.md`` §5) at the length MuJoCo
        gives there, at activation ``a0`` (default: the excitation at ``t = 0``).

        ``excitation`` is what :meth:`~myotendon.mujoco.model.MusculoskeletalModel.simulate`
        takes: a scalar or ``(n_muscles,)`` array (held), an ``(n_steps + 1, n_muscles)`` array
        (for the next :meth:`run`), a callable ``t -> u``, a
        :class:`~myotendon.mujoco.controllers.Controller` or a
        :class:`~myotendon.mujoco.controllers.CompiledController`.
        """
        m, d, n = self.m, self.d, self.n_muscles
        mujoco.mj_resetData(m, d)
        q_default, v_default = m.qpos0, np.zeros(m.nv)
        if key is not None:
            if qpos0 is not None or qvel0 is not None:
                raise ParameterError("give either key or qpos0/qvel0, not both")
            kid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, str(key))
            if kid < 0:
                keys = [m.key(i).name for i in range(m.nkey)]
                raise bad("key", f"a keyframe of the model ({', '.join(keys) or 'none'})", key)
            q_default, v_default = m.key_qpos[kid], m.key_qvel[kid]
        d.qpos[:] = _initial("qpos0", qpos0, q_default, m.nq)
        d.qvel[:] = _initial("qvel0", qvel0, v_default, m.nv)
        mujoco.mj_step1(m, d)  # positions and velocities current: lengths for the equilibrium
        self.counters[:] = 0
        l_used = np.empty(n)
        self._sense(l_used)
        bad_len = ~(np.isfinite(l_used) & (l_used > 0.0))
        if bad_len.any():
            j = int(np.flatnonzero(bad_len)[0])
            raise bad(f"length of the path of muscle {self.model.names[j]!r} at the initial pose",
                      "finite and > 0 [m]", float(l_used[j]))
        v_ce = np.zeros(n)
        source = self._resolve(excitation)
        if source.python is not None or source.compiled is not None:
            if a0 is None:
                # the controller's answer to the passive state (a = 0, in equilibrium) at t = 0
                passive = np.zeros(n)
                l_passive = equilibrium(self.model.muscles, l_used, passive,
                                        formulation=self.formulation)
                self.state = self._new_state(passive, l_passive, v_ce, l_used)
                a = self._ask(source, 0).copy()
            else:
                a = column("a0", a0, n, low=0.0, high=1.0).copy()
        else:
            u0 = self._ask(source, 0)
            a = u0.copy() if a0 is None else column("a0", a0, n, low=0.0, high=1.0).copy()
        l_ce = equilibrium(self.model.muscles, l_used, a, formulation=self.formulation).copy()
        self.state = self._new_state(a, l_ce, v_ce, l_used)
        self.slack_at_start = slack_reasons(self.model.muscles, l_used, l_ce, a)
        if self.slack_at_start:
            _log.info("muscles that start slack: %s", "; ".join(
                f"{k}: {why}" for k, why in self.slack_at_start.items()))
        if source.compiled is not None:
            source.kind = source.compiled.kind(self._context())
            source.compiled.prime(source.kind, self.state, self._context())
        self._source = source
        self.state.u[:] = self._ask(source, 0)
        if source.python is not None:
            source.held, source.asked_at = self.state.u.copy(), 0
        self.engine.warning_base[:] = self.engine.warning

    def _new_state(self, a, l_ce, v_ce, l_used) -> MuscleState:
        n = self.n_muscles
        return MuscleState(np.array(a, dtype=np.float64), np.array(l_ce, dtype=np.float64),
                           v_ce.copy(), self.spec.history(self.dt, l_ce, v_ce),
                           np.array(l_used, dtype=np.float64), np.zeros(n), np.empty(n),
                           new_meter_state(meter_rows(self.meter), n))

    def _meter(self, energy: Any, params: MetabolicParams | None) -> Any:
        if energy is None:
            if params is not None:
                raise ParameterError("energy_params given without an energy model: pass energy="
                                     "'wang2012', 'bhargava2004' or 'umberger2010' too")
            return NoMeter()
        return energy_meter(energy, self.model.muscles, self.dt, params)

    @property
    def body_mass(self) -> float:
        """Mass of the model's bodies [kg] (MuJoCo's ``body_mass``, the world excluded): the
        mass a metabolic model's basal rate scales with."""
        return float(np.sum(self.m.body_mass[1:]))

    def energy_result(self) -> EnergyResult | None:
        """The metabolic energy spent since :meth:`reset` (carried through :meth:`restore`),
        per term and per muscle, with the basal rate of :attr:`body_mass` over the metered
        time; ``None`` without an energy model. Its ``rates`` are empty and its ``t`` is the
        start and the last metered time: the rates are integrated as the run goes."""
        if self.energy_model is None:
            return None
        self._need_state()
        return meter_result(self.meter, self.state.acc, self.model.names, self.body_mass)

    def _context(self) -> ControlContext:
        mod = self.model
        return ControlContext(mod.muscles, self.dt, mod.names, mod.joint_names, mod.dof_names)

    def _sense(self, out: NDArray[np.float64]) -> None:
        scratch = np.empty_like(out)
        _sense_now(self.paths, self.engine, 0.0, out, scratch)

    def _resolve(self, excitation: Any) -> _Source:
        if isinstance(excitation, CompiledController):
            return _Source(compiled=excitation, describe=f"controller {type(excitation).__name__}")
        if isinstance(excitation, Controller):
            if excitation.period is not None:
                positive("period", excitation.period)
            return _Source(python=excitation, describe=f"controller {type(excitation).__name__}")
        if callable(excitation):
            name = getattr(excitation, "__name__", type(excitation).__name__)
            return _Source(value=excitation, describe=f"callable {name}")
        n = self.n_muscles
        shape = np.shape(excitation)
        rows = shape[0] - 1 if len(shape) == 2 and shape[0] >= 1 else 0
        signal = InputSignal("excitation", excitation, n, rows, self.dt, check_excitation)
        if signal.const is not None:
            values = np.unique(signal.const)
            text = f"constant {values[0]:g}" if len(values) == 1 else "constant per muscle"
            return _Source(held=signal.const[0].copy(), describe=text)
        return _Source(value=excitation, signal=signal, describe="table at step times")

    def _signal(self, source: _Source, n_steps: int) -> InputSignal:
        """The open-loop signal for a run of ``n_steps`` from the current step: a table must
        have a row per step time of the run; a callable is asked at absolute times."""
        return InputSignal("excitation", source.value, self.n_muscles, n_steps, self.dt,
                           check_excitation, offset=self.step_index)

    def _ask(self, source: _Source, k: int) -> NDArray[np.float64]:
        """The excitation at step ``k`` from a source, asked from Python (at the start)."""
        if source.python is not None:
            return self._call_python(source.python, k)
        if source.compiled is not None:
            kind = source.kind
            if kind is None:  # before reset has built it: a throw-away one for the passive state
                kind = source.compiled.kind(self._context())
                source.compiled.prime(kind, self.state, self._context())
            return self._call_compiled(kind, k)
        if source.held is not None:
            return source.held
        if source.signal is not None:
            return source.signal.at(0)
        return InputSignal("excitation", source.value, self.n_muscles, 0, self.dt,
                           check_excitation, offset=k).at(0)

    def _call_compiled(self, kind: Any, k: int) -> NDArray[np.float64]:
        _control_now(kind, k, self.engine, self.muscle_model, self.state)
        return self.state.u.copy()

    def _call_python(self, controller: Controller, k: int) -> NDArray[np.float64]:
        d, st = self.d, self.state
        mod = self.model
        f_se = np.array([tension(mod.muscles.packed, i, st.l_mtu[i], st.l_ce[i])
                         for i in range(self.n_muscles)])
        l_now, v_now, scratch = (np.empty(self.n_muscles) for _ in range(3))
        _sense_now(self.paths, self.engine, 0.0, l_now, scratch)
        _speeds_now(self.paths, self.engine, v_now)
        t = k * self.dt
        state = ModelState(
            t=t, qpos=d.qpos.copy(), qvel=d.qvel.copy(), l_mtu=l_now, v_mtu=v_now,
            a=st.a.copy(), l_ce=st.l_ce.copy(), v_ce=st.v_ce.copy(), f_se=f_se,
            names=mod.names, joint_names=mod.joint_names, muscles=mod.muscles)
        try:
            u = np.asarray(controller(state), dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ParameterError(f"controller at t={t!r} must return numbers: {e}") from None
        try:
            u = np.broadcast_to(u, (self.n_muscles,)).copy()
        except ValueError:
            raise ParameterError(f"controller at t={t!r} must return a number or shape "
                                 f"({self.n_muscles},), got shape {u.shape}") from None
        return check_excitation(f"controller(t={t!r})", u)

    def source_description(self, excitation: Any = None) -> str:
        """The excitation source in words (for a result's metadata)."""
        return self._source.describe

    def _need_state(self) -> None:
        if self.state is None:
            raise ParameterError("the simulator has no state yet: call reset() first")

    # --- running --------------------------------------------------------------------------------

    def step(self, n_steps: int = 1) -> int:
        """Advance ``n_steps`` steps with nothing recorded; returns the status (0 while all is
        well). The excitation is the held one (:attr:`excitation`), the open-loop signal or the
        controller given to :meth:`reset`."""
        self._need_state()
        n_steps = count("n_steps", n_steps)
        if self.status != RUNNING:
            return self.status
        if self._source.value is not None:
            if self._source.signal is not None and not callable(self._source.value):
                raise ParameterError("a table of excitations at step times is for run(); "
                                     "between step() calls set .excitation or give a callable")
            self._source.signal = self._signal(self._source, n_steps)
        self._advance(n_steps, self._no_record, final=False, progress=False)
        return self.status

    def _use(self, source: _Source) -> None:
        """Make ``source`` the excitation from the current step on."""
        if source.compiled is not None:
            source.kind = source.compiled.kind(self._context())
            source.compiled.prime(source.kind, self.state, self._context())
        if source.python is not None:
            source.held = self._call_python(source.python, self.step_index)
            source.asked_at = self.step_index
        self._source = source

    def run(self, n_steps: int, excitation: Any = None, *, every: int = 1,
            moment_arms: bool = True, progress: bool = False) -> Recorder:
        """Advance ``n_steps`` steps and record every ``every``-th state (global step index),
        the state after the last step included; returns the :class:`Recorder`, cut to the rows
        written (a run that stops early records up to where it stopped)."""
        self._need_state()
        n_steps = count("n_steps", n_steps)
        every = count("every", every)
        if excitation is not None:
            self._use(self._resolve(excitation))
        if self._source.value is not None:
            self._source.signal = self._signal(self._source, n_steps)
        k_start = self.step_index
        first = -(-k_start // every) * every
        n_rec = len(range(first, k_start + n_steps + 1, every)) + 1  # + a termination row
        rec = self._recorder(n_rec, every, moment_arms)
        self._advance(n_steps, rec, final=True, progress=progress)
        rows = int(self.counters[C_ROW])
        self.counters[C_ROW] = 0
        return Recorder(every, *(a[:rows] if a.shape[0] else a for a in rec[1:]))

    def _recorder(self, n_rec: int, every: int, moment_arms: bool) -> Recorder:
        n, m = self.n_muscles, self.m
        arm_rows = n_rec if moment_arms else 0
        if moment_arms and arm_rows * n * m.nv * 8 > ARM_BYTES_MAX:
            raise ParameterError(
                f"recording moment arms would take {arm_rows * n * m.nv * 8 / 2**30:.1f} GiB "
                f"({arm_rows} rows x {n} muscles x {m.nv} dofs); pass every > {every} or "
                f"moment_arms=False")
        return Recorder(every, np.zeros(n_rec, dtype=np.int64), np.empty((n_rec, m.nq)),
                        np.empty((n_rec, m.nv)), np.empty((n_rec, n)),
                        np.empty((arm_rows, n, m.nv)), np.empty((n_rec, n)),
                        np.empty((n_rec, n)), np.empty((n_rec, n)), np.empty((n_rec, n)),
                        np.empty((n_rec, n)), np.empty((n_rec, m.nuserdata)),
                        np.zeros((n_rec if self.energy_model is not None else 0, n)))

    def _chunk(self, n_steps: int, progress: bool) -> int:
        src = self._source
        if src.python is not None:
            period = src.python.period
            return 1 if period is None else max(1, round(period / self.dt))
        if src.value is not None:
            return max(1, CHUNK_ELEMENTS // max(self.n_muscles, 1))
        return max(1, n_steps // 100) if progress else n_steps

    def _advance(self, n_steps: int, rec: Recorder, *, final: bool, progress: bool) -> None:
        src = self._source
        k_start = self.step_index
        chunk = self._chunk(n_steps, progress)
        bar = progress_bar(progress, n_steps)
        self.engine.warning_base[:] = self.engine.warning
        for c0 in range(0, n_steps, chunk):
            c1 = min(n_steps, c0 + chunk)
            k0 = k_start + c0
            last = final and c1 == n_steps
            if src.compiled is not None:
                ctrl = src.kind
            elif src.python is not None:
                if src.asked_at != k0:
                    mujoco.mj_step1(self.m, self.d)  # lengths and velocities current at t
                    src.held, src.asked_at = self._call_python(src.python, k0), k0
                ctrl = Schedule(src.held[None, :], k0)
            elif src.held is not None:
                ctrl = Schedule(src.held[None, :], k0)
            else:
                rows = src.signal.rows(c0, c1 + 1 if last else c1)
                ctrl = Schedule(np.ascontiguousarray(rows), k0)
            self._run(ctrl, rec, c1 - c0, last)
            if bar is not None:
                bar.update(c1 - c0)
            if self.status != RUNNING:
                break
        if bar is not None:
            bar.close()

    def _run(self, ctrl: Any, rec: Recorder, n: int, final: bool) -> None:
        if self.engine.lean and np.any(self.d.xfrc_applied != 0.0):
            raise ParameterError("xfrc_applied is set, and the lean pipeline does not apply it: "
                                 "give the force as an applied-force kind (e.g. SitePushes) "
                                 "or use pipeline='mujoco'")
        args = (self.engine, self.paths, self.muscle_model, self.state, ctrl, self.forces,
                self.termination, rec, self.counters, n, self.dt, final)
        with timer_off():  # nothing reads MuJoCo's stage timers; their clock reads cost (_capi)
            if self.loop == "compiled":
                _loop.run_steps(*args)
            else:
                _loop.run_steps_python(self.m, self.d, *args)

    # --- status -------------------------------------------------------------------------------

    def message(self) -> str:
        """What the status means, in words, with the time and what caused it."""
        status, info = self.status, int(self.counters[C_INFO])
        t = int(self.counters[C_TERM_STEP]) * self.dt
        if status == RUNNING:
            return f"reached t = {self.time:g} s"
        if status == TERMINATED:
            names = self.termination_names
            name = names[info] if 0 <= info < len(names) else f"condition {info}"
            return f"terminated at t = {t:g} s: {name}"
        remedy = (f"reduce dt (now {self.dt:g} s)" + ("" if self.method in ("implicit", "bdf2")
                  else " or use method='implicit'"))
        if status == WARNED:
            return (f"diverged at t = {t:g} s: MuJoCo raised {_WARNING_NAMES.get(info, info)} "
                    f"(unstable simulation); {remedy}")
        if info >= 0:
            return (f"diverged at t = {t:g} s: the tension of muscle "
                    f"{self.model.names[info]!r} became non-finite or absurd (over 100 F_max); "
                    f"{remedy}")
        return f"diverged at t = {t:g} s: non-finite or huge body state; {remedy}"

    # --- snapshots ------------------------------------------------------------------------------

    def snapshot(self) -> RunState:
        """The whole state now, as copies (see :class:`RunState`)."""
        self._need_state()
        size = mujoco.mj_stateSize(self.m, _INTEGRATION)
        physics = np.empty(size)
        mujoco.mj_getState(self.m, self.d, physics, _INTEGRATION)
        kind = self._source.kind if self._source.compiled is not None else None
        return RunState(self.step_index, self.dt, self.method, self.formulation, physics,
                        copy_kind(self.state), copy_kind(kind), self.counters.copy())

    def restore(self, snapshot: RunState, excitation: Any = None) -> None:
        """Continue from ``snapshot`` (same model, ``dt``, method and formulation); the
        excitation source is ``excitation``, or a compiled controller's kind from the snapshot
        when the current source is that controller."""
        for name in ("dt", "method", "formulation"):
            if getattr(snapshot, name) != getattr(self, name):
                raise ParameterError(f"the snapshot was taken with {name}="
                                     f"{getattr(snapshot, name)!r}, this simulator has "
                                     f"{getattr(self, name)!r}")
        size = mujoco.mj_stateSize(self.m, _INTEGRATION)
        if snapshot.physics.shape != (size,) or snapshot.muscles.a.shape != (self.n_muscles,):
            raise ParameterError("the snapshot belongs to another model")
        rows = meter_rows(self.meter)
        if snapshot.muscles.acc.energy.shape[0] != rows:
            raise ParameterError(
                "the snapshot was taken " + ("without" if rows else "with") + " an energy model"
                + (f", this simulator meters {model_name(self.energy_model)}" if rows else
                   ", this simulator has none: pass the same energy= to continue it"))
        mujoco.mj_resetData(self.m, self.d)
        mujoco.mj_setState(self.m, self.d, snapshot.physics, _INTEGRATION)
        self.state = copy_kind(snapshot.muscles)
        self.counters[:] = snapshot.counters
        self.counters[C_STATUS] = RUNNING
        self.counters[C_ROW] = 0
        mujoco.mj_step1(self.m, self.d)
        source = self._resolve(self._source_of(excitation))
        if source.compiled is not None and snapshot.controller is not None:
            source.kind = copy_kind(snapshot.controller)
            self._source = source
        else:
            self._use(source)
        self.engine.warning_base[:] = self.engine.warning

    def _source_of(self, excitation: Any) -> Any:
        if excitation is not None:
            return excitation
        src = self._source
        for value in (src.compiled, src.python, src.value):
            if value is not None:
                return value
        if src.held is not None:
            return src.held
        raise ParameterError("restore() needs an excitation: this simulator has none yet")


ARM_BYTES_MAX = 2 << 30
"""Largest moment-arm record (bytes) a run allocates before asking for ``every``."""


def engine_for(m: mujoco.MjModel, d: mujoco.MjData, *, lean: bool = False) -> Engine:
    """The :class:`~myotendon.mujoco.stages.Engine` of a MuJoCo model and its data: their
    pointers and NumPy views on their memory (valid while both live); ``lean``: stepped by the
    loop's lean pipeline (the caller has checked :func:`~myotendon.mujoco.loop.lean_reasons`)."""
    return Engine(
        m._address, d._address, d.qpos, d.qvel, d.ctrl, d.qfrc_applied, d.ten_length,
        d.ten_velocity, *tendon_jacobian(m, d),
        m.dof_damping, d.warning.number, d.warning.number.copy(), d.site_xpos, d.userdata,
        d.qfrc_bias, d.qfrc_passive, d.sensordata, d.qLDiagInv, d.qacc, time_view(d),
        bool(lean))


PIPELINES = ("mujoco", "lean")
"""The ways a :class:`Simulator` steps MuJoCo (its ``pipeline`` argument)."""


def _pipeline(pipeline: str, m: mujoco.MjModel, forces: Any) -> str:
    if pipeline not in PIPELINES:
        raise bad("pipeline", f"one of {list(PIPELINES)}", pipeline)
    if pipeline == "mujoco":
        return pipeline
    reasons = _loop.lean_reasons(m)
    reasons += [f"the applied forces include {type(k).__name__}, which needs MuJoCo's whole step"
                for k in force_kinds(forces) if type(k) in FULL_STEP_FORCES]
    if reasons:
        raise ParameterError("pipeline='lean' needs a model whose forces all come as generalized "
                             "forces; this one cannot: " + "; ".join(reasons))
    return pipeline


def slack_reasons(muscles: Any, l_mtu: NDArray[np.float64], l_ce: NDArray[np.float64],
                  a: NDArray[np.float64]) -> dict[str, str]:
    """Muscles whose tendon carries no tension in a static equilibrium, and why (name ->
    reason), for states ``(l_mtu, l_ce, a)`` [m, m, 1] from
    :func:`~myotendon.mtu.equilibrium` (docs/model.md §5).

    A unit in equilibrium is slack (``F_SE = 0``) either because nothing pulls (``a = 0`` and
    the fibre at or below ``l_opt``: the parallel element is off) or because the path is too
    short (``l_mtu - l_slack`` is below the fibre length at which the active fibre and the buffer
    balance, so even an active fibre cannot take the tendon's slack up).

    >>> from myotendon.presets import geyer_herr_2010
    >>> from myotendon.mtu import equilibrium
    >>> vas = geyer_herr_2010().select(["VAS"])
    >>> l = np.array([0.28]); a = np.array([0.0])
    >>> slack_reasons(vas, l, equilibrium(vas, l, a), a)["VAS"][:35]
    'inactive (a = 0) and the path, 0.28'
    """
    p = muscles.packed
    out: dict[str, str] = {}
    for i, name in enumerate(muscles.names):
        if tension(p, i, float(l_mtu[i]), float(l_ce[i])) > 0.0:
            continue
        l_slack, l_opt = float(muscles.l_slack[i]), float(muscles.l_opt[i])
        if a[i] == 0.0 and l_mtu[i] <= l_slack + l_opt:
            out[name] = (f"inactive (a = 0) and the path, {l_mtu[i]:.4g} m, is no longer than "
                         f"l_slack + l_opt = {l_slack + l_opt:.4g} m: the parallel element is "
                         f"not stretched")
        else:
            out[name] = (f"the path, {l_mtu[i]:.4g} m, is shorter than l_slack "
                         f"({l_slack:.4g} m) plus the fibre at which the active fibre and "
                         f"the buffer balance ({l_ce[i]:.4g} m = {l_ce[i] / l_opt:.3g} l_opt): "
                         f"the tendon cannot be taken up at this pose (l_slack too long for "
                         f"this path?)")
    return out


def _initial(name: str, value: ArrayLike | None, default: NDArray, size: int) -> NDArray:
    if value is None:
        return default
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (size,):
        raise ParameterError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise bad(name, "finite", arr[~np.isfinite(arr)][0].item())
    return arr


@kernel
def _sense_now(paths, engine, dt, l_now, l_new):
    sense_paths(paths, engine, dt, l_now, l_new)


@kernel
def _speeds_now(paths, engine, v_mtu):
    path_speeds(paths, engine, v_mtu)


@kernel
def _control_now(ctrl, k, engine, muscles, state):
    return control(ctrl, k, engine, muscles, state)


def status_fields(sim: Simulator) -> dict[str, Any]:
    """``success``, ``status``, ``message`` and the counters of a simulator's run, for a
    result."""
    status = sim.status
    return {
        "success": status >= 0, "status": status, "status_name": STATUS_NAMES[status],
        "message": sim.message(),
        "t_end": (int(sim.counters[C_TERM_STEP]) if status != RUNNING else sim.step_index)
        * sim.dt,
        "counters": {"steps": sim.step_index, "clamped_excitations": int(sim.counters[C_CLAMPED])},
    }

