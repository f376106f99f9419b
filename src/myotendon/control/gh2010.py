r"""Geyer & Herr 2010's reflex law for walking: sensors, delays, stance and swing, compiled.

:class:`GH2010Reflex` is a :class:`~myotendon.mujoco.controllers.CompiledController`: its whole
law runs inside the compiled loop as the control stage. Per leg, from the sensors (forces ``F``
in ``F_max``, lengths ``L = l_ce / l_opt``, ``[x]+ = max(x, 0)``), each delayed by a pure
transport delay (:mod:`myotendon.control.delay`; 20 ms for the ankle's ``F_SOL``, ``F_GAS``,
``L_TA``; 10 ms for the knee's ``F_VAS``, knee angle and rate, and the stance signal; 5 ms for
the hip's ``F_HAM``, ``F_GLU``, ``L_HAM``, ``L_HFL``, the leg load and the trunk lean and rate):

stance ::

    SOL = S0 + G_SOL F_SOL                 GAS = S0 + G_GAS F_GAS
    TA  = S0 + G_TA [L_TA - l_off_TA]+ - G_SOLTA F_SOL
    VAS = S0_VAS + G_VAS F_VAS - k_phi dphi_k - DS L_ld,other
    P   = k_p (theta - theta_ref) + k_d theta_dot
    HAM = clip((S0_BAL + [P]+) L_ld, 0, 1)
    GLU = 0.7 (clip((S0_BAL + [P]+) L_ld, 0, 1) - dS DS)
    HFL = clip((S0_BAL + [-P]+) L_ld, 0, 1) + dS DS

swing ::

    SOL = GAS = 0.01    VAS = 0     TA = S0 + G_TA [L_TA - l_off_TA]+
    HFL = S0 + k_lean (theta_TO - theta_ref) + G_HFL [L_HFL - l_off_HFL]+
              - G_HAMHFL [L_HAM - l_off_HAM]+
    HAM = S0 + G_HAM F_HAM       GLU = S0 + G_GLU F_GLU

and every excitation clamped to [0.01, 1]. The sensors:

- **stance**: a contact point (heel or ball) of the leg is in the ground, ``z <= 0`` (Geyer's
  definition; a force threshold chatters at toe-off);
- **leg load** ``L_ld = [(F_z,leg - m_leg g) / (m_HAT g)]+``, low-passed with 20 ms: the load
  the leg carries above itself in units of the HAT's weight (Geyer measured it with a stiff
  pressure sheet in the thigh; the leg's vertical ground force over body weight is about 20 %
  weaker and made the published gains fall); ``F_z,leg`` is the ground's solved vertical force
  on the leg's points, which :class:`~myotendon.mujoco.ground.GeyerGround` keeps in userdata;
- **knee overextension** ``dphi_k = phi23 - phi_k_off`` while ``phi23 > phi_k_off`` and the knee
  extends (``phi23_dot > 0``), else 0;
- **trunk lean** ``theta`` and its rate: the trunk's pitch (both hips sit at one point on the
  trunk's axis, so the lean of the HAT's centre of mass over the hips is the pitch);
- **double support** ``DS`` (this leg trailing): set when the other leg's stance begins while
  this one is in stance, reset when double support ends; ``theta_TO`` is the delayed lean held
  from this leg's last stance sample.

The law is idempotent per step (asked twice for one step it answers the same), and its
memory (delay lines, filter, flags) is in its kind's arrays, so a snapshot resumes it exactly.
The sensed signals of each step are also written to MuJoCo's userdata (:data:`OUT_FIELDS`),
so a run records them.

>>> g = load_gains("2006")
>>> g["k_p"], round(g["theta_ref_deg"], 1)
(1.9099, 6.0)
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from myotendon._jit import kernel
from myotendon.control.delay import DelayLine, delay_line_step, delay_steps, new_delay_line
from myotendon.errors import ParameterError
from myotendon.mtu import tendon_force
from myotendon.mujoco.controllers import CompiledController, ControlContext
from myotendon.mujoco.stages import CONTROLLERS
from myotendon.params import P_F_MAX, P_L_OPT
from myotendon.presets import check_keys, read_toml

__all__ = [
    "GAIN_NAMES", "GAIN_SETS", "GH2010Layout", "GH2010Law", "GH2010Reflex", "OUT_FIELDS",
    "gains_array", "load_gains",
]

GAIN_NAMES = (
    "S0", "S0_VAS", "G_VAS", "G_SOL", "G_GAS", "G_SOLTA", "G_TA", "l_off_TA", "k_phi",
    "phi_k_off_deg", "k_p", "k_d", "S0_BAL", "theta_ref_deg", "dS", "G_HFL", "l_off_HFL",
    "k_lean", "G_HAMHFL", "l_off_HAM", "G_HAM", "G_GLU",
)
"""The law's gains by name, in the order of :attr:`GH2010Law.gains` (angles ending ``_deg`` are
in degrees in files and converted to radians in the array)."""
(_S0, _S0_VAS, _G_VAS, _G_SOL, _G_GAS, _G_SOLTA, _G_TA, _LOFF_TA, _K_PHI, _PHI_K_OFF, _K_P,
 _K_D, _S0_BAL, _THETA_REF, _DS, _G_HFL, _LOFF_HFL, _K_LEAN, _G_HAMHFL, _LOFF_HAM, _G_HAM,
 _G_GLU) = range(len(GAIN_NAMES))

GAIN_SETS = {"2006": "gh2010_2006.toml", "paper": "gh2010_paper.toml",
             "tuned": "gh2010_tuned.toml"}
"""The shipped gain sets: H. Geyer's 2006 control script, the paper's values, and the set the
shipped scenario ``walker_tuned`` found from the 2006 one with CMA-ES (``docs/walker.md`` §13)."""

SIGNED = {"theta_ref_deg"}
"""Gains that may be negative (every other one must be >= 0)."""

DELAYS = {"ankle": 0.020, "knee": 0.010, "hip": 0.005}
"""The pure transport delays [s] of the ankle's, the knee's and the hip's signals."""

LOAD_TAU = 0.020
"""Time constant [s] of the leg load's low-pass filter."""

U_MIN = 0.01
"""The smallest excitation the law gives."""

OUT_FIELDS = ("stance", "DS", "L_ld", "theta_TO")
"""Per leg, the signals written to userdata at ``out_adr + 4 leg + i``: the delayed stance
flag, the double-support flag, the delayed leg load [m_HAT g] and the held take-off lean [rad]."""


def load_gains(source: str | os.PathLike[str] | dict[str, Any] = "2006") -> dict[str, float]:
    """A gain set by name (``"2006"``, ``"paper"``, ``"tuned"``), from a TOML file, or from a
    parsed document; every gain is checked by name.

    A file has a ``[gains]`` table and, optionally, ``base = "2006"`` (or ``"paper"``) to start
    from a shipped set and change only some gains; without a base every gain must be given.
    Unknown names are errors that suggest the nearest known one.

    >>> load_gains({"base": "paper", "gains": {"G_SOL": 1.3}})["G_SOL"]
    1.3
    >>> load_gains({"base": "2006", "gains": {"G_SLO": 1.3}})
    Traceback (most recent call last):
        ...
    myotendon.errors.ParameterError: <dict>: [gains] has unknown gain(s) ['G_SLO']; allowed: ['G_GAS', 'G_GLU', 'G_HAM', 'G_HAMHFL', 'G_HFL', 'G_SOL', 'G_SOLTA', 'G_TA', 'G_VAS', 'S0', 'S0_BAL', 'S0_VAS', 'dS', 'k_d', 'k_lean', 'k_p', 'k_phi', 'l_off_HAM', 'l_off_HFL', 'l_off_TA', 'phi_k_off_deg', 'theta_ref_deg'] (did you mean 'G_SOL' for 'G_SLO'?)
    """
    if isinstance(source, dict):
        doc, where = source, "<dict>"
    elif str(source) in GAIN_SETS:
        name = GAIN_SETS[str(source)]
        text = resources.files("myotendon.control.gains").joinpath(name).read_text("utf-8")
        doc, where = tomllib.loads(text), name
    else:
        path = Path(source)
        if not path.exists():
            near = difflib.get_close_matches(str(source), list(GAIN_SETS), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ParameterError(f"gains {str(source)!r} is neither a shipped set "
                                 f"({', '.join(GAIN_SETS)}) nor a file{hint}")
        doc, where = read_toml(path, "gain file"), str(path)
    check_keys(where, "top-level key(s)", doc, ("base", "gains"))
    table = doc.get("gains", {})
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: [gains] must be a table, got {table!r}")
    check_keys(f"{where}: [gains]", "gain(s)", table, GAIN_NAMES)
    gains: dict[str, float] = {}
    if "base" in doc:
        base = doc["base"]
        if base not in GAIN_SETS:
            raise ParameterError(f"{where}: base must be one of {list(GAIN_SETS)}, got {base!r}")
        gains.update(load_gains(base))
    for key, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{where}: gain {key} must be a number, got {value!r}")
        if not math.isfinite(value) or (key not in SIGNED and value < 0):
            allowed = "finite" if key in SIGNED else "finite and >= 0"
            raise ParameterError(f"{where}: gain {key} must be {allowed}, got {value!r}")
        gains[key] = float(value)
    missing = [n for n in GAIN_NAMES if n not in gains]
    if missing:
        raise ParameterError(f"{where}: missing gain(s) {missing} (give them, or start from a "
                             f"shipped set with base = \"2006\" or \"paper\")")
    return {n: gains[n] for n in GAIN_NAMES}


def gains_array(gains: dict[str, float]) -> NDArray[np.float64]:
    """The gains in :data:`GAIN_NAMES` order, angles in radians."""
    return np.array([math.radians(gains[n]) if n.endswith("_deg") else gains[n]
                     for n in GAIN_NAMES])


class GH2010Layout(NamedTuple):
    """Where the law finds its sensors in a model (built by :mod:`myotendon.walker`), per leg
    ``0, 1`` (left, right): ``muscle[leg]`` the indices of SOL, TA, GAS, VAS, HAM, GLU, HFL;
    ``knee[leg]`` the knee's (qpos, dof) address, ``knee_map`` its Geyer angle ``offset + sign
    q``; ``trunk`` the trunk pitch's (qpos, dof); ``sites[leg]`` the heel and ball site ids;
    ``fz_adr[leg]`` their vertical ground forces' userdata slots; ``m_leg``, ``m_hat`` [kg],
    ``g`` [m/s^2]; ``out_adr`` the first userdata slot of :data:`OUT_FIELDS`."""

    muscle: NDArray[np.int64]
    knee: NDArray[np.int64]
    knee_map: tuple[float, float]
    trunk: tuple[int, int]
    sites: NDArray[np.int64]
    fz_adr: NDArray[np.int64]
    m_leg: float
    m_hat: float
    g: float
    out_adr: int


class GH2010Law(NamedTuple):
    """:class:`GH2010Reflex` as the compiled loop runs it. ``consts``: knee offset, knee sign,
    leg weight [N], HAT weight [N], the load filter's factor; ``line20``, ``line10``, ``line5``
    the delay lines; ``mem`` the memory after the current step and ``mem0`` before it
    (:data:`_M_LOAD` ...), ``k_last`` the step ``mem0`` belongs to, ``primed`` whether the delay
    lines hold the start."""

    gains: NDArray[np.float64]
    muscle: NDArray[np.int64]
    knee: NDArray[np.int64]
    trunk: NDArray[np.int64]
    sites: NDArray[np.int64]
    fz_adr: NDArray[np.int64]
    consts: NDArray[np.float64]
    out_adr: int
    line20: DelayLine
    line10: DelayLine
    line5: DelayLine
    mem: NDArray[np.float64]
    mem0: NDArray[np.float64]
    k_last: NDArray[np.int64]
    primed: NDArray[np.int64]
    buf: NDArray[np.float64]


_BUF_SIZE = 61
"""Scratch slots of the law per step: signals now and delayed (52), both legs' load, one leg's
excitations."""

# memory per leg (4 slots each): filtered load, held take-off lean, DS flag, delayed stance
_M_LOAD, _M_THETA_TO, _M_DS, _M_STANCE = range(4)
# muscles within a leg
_SOL, _TA, _GAS, _VAS, _HAM, _GLU, _HFL = range(7)
# delay-line signals per leg: line20 (3): F_SOL, F_GAS, L_TA; line10 (4): F_VAS, phi_k,
# phi_k_dot, stance; line5 (5 per leg, then theta, theta_dot): F_HAM, F_GLU, L_HAM, L_HFL, L_ld


class GH2010Reflex(CompiledController):
    """Geyer & Herr 2010's stance/swing reflex law (module docstring) for a model laid out as
    ``layout`` says, with ``gains`` (a name, a file or a dict for :func:`load_gains`)."""

    def __init__(self, layout: GH2010Layout, gains: str | os.PathLike[str] | dict = "2006"):
        self.layout = layout
        self.gains = load_gains(gains) if not _is_full(gains) else dict(gains)

    def kind(self, context: ControlContext) -> GH2010Law:
        lay, dt = self.layout, context.dt
        lag = {j: delay_steps(f"{j} delay", d, dt) for j, d in DELAYS.items()}
        alpha = 1.0 - math.exp(-dt / LOAD_TAU)
        consts = np.array([lay.knee_map[0], lay.knee_map[1], lay.m_leg * lay.g,
                           lay.m_hat * lay.g, alpha])
        return GH2010Law(
            gains_array(self.gains), np.asarray(lay.muscle, dtype=np.int64).reshape(2, 7),
            np.asarray(lay.knee, dtype=np.int64).reshape(2, 2),
            np.asarray(lay.trunk, dtype=np.int64).reshape(2),
            np.asarray(lay.sites, dtype=np.int64).reshape(2, 2),
            np.asarray(lay.fz_adr, dtype=np.int64).reshape(2, 2), consts, int(lay.out_adr),
            new_delay_line(lag["ankle"], 6, np.zeros(6)),
            new_delay_line(lag["knee"], 8, np.zeros(8)),
            new_delay_line(lag["hip"], 12, np.zeros(12)),
            np.zeros(8), np.zeros(8), np.array([-1], dtype=np.int64),
            np.zeros(1, dtype=np.int64), np.zeros(_BUF_SIZE))


def _is_full(gains: Any) -> bool:
    return isinstance(gains, dict) and "gains" not in gains and set(gains) == set(GAIN_NAMES)


@kernel(inline="always")
def _fill(line, values):
    for r in range(line.buffer.shape[0]):
        for j in range(values.shape[0]):
            line.buffer[r, j] = values[j]


@kernel(inline="always")
def _force_sensor(p, state, i):
    """Muscle ``i``'s force sensor ``F = F_SE / F_max`` (dimensionless), its tension at the
    state's ``(l_mtu, l_ce)`` (:func:`myotendon.mtu.tendon_force`, inlined)."""
    return tendon_force(p, i, state.l_mtu[i], state.l_ce[i]) / p[P_F_MAX, i]


@kernel(inline="always")
def _length_sensor(p, state, i):
    """Muscle ``i``'s length sensor ``L = l_ce / l_opt`` (dimensionless)."""
    return state.l_ce[i] / p[P_L_OPT, i]


def _gh2010(ctrl, k, engine, muscles, state):
    if ctrl.k_last[0] != k:
        for i in range(ctrl.mem.shape[0]):
            ctrl.mem0[i] = ctrl.mem[i]
        ctrl.k_last[0] = k
    p = muscles.p
    c = ctrl.consts
    b = ctrl.buf  # scratch: no allocation per step
    s20, s10, s5 = b[0:6], b[6:14], b[14:26]
    d20, d10, d5 = b[26:32], b[32:40], b[40:52]
    load_now, u = b[52:54], b[54:61]
    for leg in range(2):
        mus = ctrl.muscle[leg]
        # sensors now: only the forces and lengths the law reads
        s20[3 * leg + 0] = _force_sensor(p, state, mus[_SOL])
        s20[3 * leg + 1] = _force_sensor(p, state, mus[_GAS])
        s20[3 * leg + 2] = _length_sensor(p, state, mus[_TA])
        s10[4 * leg + 0] = _force_sensor(p, state, mus[_VAS])
        s5[5 * leg + 0] = _force_sensor(p, state, mus[_HAM])
        s5[5 * leg + 1] = _force_sensor(p, state, mus[_GLU])
        s5[5 * leg + 2] = _length_sensor(p, state, mus[_HAM])
        s5[5 * leg + 3] = _length_sensor(p, state, mus[_HFL])
        phi_k = c[0] + c[1] * engine.qpos[ctrl.knee[leg, 0]]
        phi_k_dot = c[1] * engine.qvel[ctrl.knee[leg, 1]]
        stance = 0.0
        for s in range(2):
            if engine.site_xpos[ctrl.sites[leg, s], 2] <= 0.0:
                stance = 1.0
        f_z = engine.userdata[ctrl.fz_adr[leg, 0]] + engine.userdata[ctrl.fz_adr[leg, 1]]
        raw = max((f_z - c[2]) / c[3], 0.0)
        if ctrl.primed[0] == 0:
            load = raw
        else:
            load = ctrl.mem0[4 * leg + _M_LOAD] + c[4] * (raw - ctrl.mem0[4 * leg + _M_LOAD])
        load_now[leg] = load
        s10[4 * leg + 1] = phi_k
        s10[4 * leg + 2] = phi_k_dot
        s10[4 * leg + 3] = stance
        s5[5 * leg + 4] = load
    s5[10] = engine.qpos[ctrl.trunk[0]]
    s5[11] = engine.qvel[ctrl.trunk[1]]
    if ctrl.primed[0] == 0:  # the past at rest, as now
        _fill(ctrl.line20, s20)
        _fill(ctrl.line10, s10)
        _fill(ctrl.line5, s5)
        for leg in range(2):
            ctrl.mem0[4 * leg + _M_STANCE] = s10[4 * leg + 3]
            ctrl.mem0[4 * leg + _M_THETA_TO] = s5[10]
        ctrl.primed[0] = 1
    delay_line_step(ctrl.line20, k, s20, d20)
    delay_line_step(ctrl.line10, k, s10, d10)
    delay_line_step(ctrl.line5, k, s5, d5)
    g = ctrl.gains
    theta = d5[10]
    theta_dot = d5[11]
    clamped = 0
    for leg in range(2):
        other = 1 - leg
        st = d10[4 * leg + 3] > 0.5
        st_other = d10[4 * other + 3] > 0.5
        other_began = st_other and not (ctrl.mem0[4 * other + _M_STANCE] > 0.5)
        ds = ctrl.mem0[4 * leg + _M_DS]
        if st and st_other:
            if other_began and ctrl.mem0[4 * leg + _M_STANCE] > 0.5:
                ds = 1.0
        else:
            ds = 0.0
        theta_to = theta if st else ctrl.mem0[4 * leg + _M_THETA_TO]
        ctrl.mem[4 * leg + _M_LOAD] = load_now[leg]
        ctrl.mem[4 * leg + _M_THETA_TO] = theta_to
        ctrl.mem[4 * leg + _M_DS] = ds
        ctrl.mem[4 * leg + _M_STANCE] = 1.0 if st else 0.0
        f_sol, f_gas, l_ta = d20[3 * leg], d20[3 * leg + 1], d20[3 * leg + 2]
        f_vas, phi_k, phi_k_dot = d10[4 * leg], d10[4 * leg + 1], d10[4 * leg + 2]
        f_ham, f_glu, l_ham, l_hfl = d5[5 * leg], d5[5 * leg + 1], d5[5 * leg + 2], d5[5 * leg + 3]
        l_ld = d5[5 * leg + 4]
        l_ld_other = d5[5 * other + 4]
        ta_len = g[_G_TA] * max(l_ta - g[_LOFF_TA], 0.0)
        if st:
            u[_SOL] = g[_S0] + g[_G_SOL] * f_sol
            u[_GAS] = g[_S0] + g[_G_GAS] * f_gas
            u[_TA] = g[_S0] + ta_len - g[_G_SOLTA] * f_sol
            dphi = phi_k - g[_PHI_K_OFF] if (phi_k > g[_PHI_K_OFF] and phi_k_dot > 0.0) else 0.0
            u[_VAS] = g[_S0_VAS] + g[_G_VAS] * f_vas - g[_K_PHI] * dphi - ds * l_ld_other
            pd = g[_K_P] * (theta - g[_THETA_REF]) + g[_K_D] * theta_dot
            ext = min(max((g[_S0_BAL] + max(pd, 0.0)) * l_ld, 0.0), 1.0)
            u[_HAM] = ext
            u[_GLU] = 0.7 * (ext - g[_DS] * ds)
            u[_HFL] = min(max((g[_S0_BAL] + max(-pd, 0.0)) * l_ld, 0.0), 1.0) + g[_DS] * ds
        else:
            u[_SOL] = U_MIN
            u[_GAS] = U_MIN
            u[_VAS] = 0.0
            u[_TA] = g[_S0] + ta_len
            u[_HFL] = (g[_S0] + g[_K_LEAN] * (theta_to - g[_THETA_REF])
                       + g[_G_HFL] * max(l_hfl - g[_LOFF_HFL], 0.0)
                       - g[_G_HAMHFL] * max(l_ham - g[_LOFF_HAM], 0.0))
            u[_HAM] = g[_S0] + g[_G_HAM] * f_ham
            u[_GLU] = g[_S0] + g[_G_GLU] * f_glu
        for j in range(7):
            clamped += 1 if (u[j] < 0.0) | (u[j] > 1.0) else 0  # a count, not a branch
            state.u[ctrl.muscle[leg, j]] = min(max(u[j], U_MIN), 1.0)
        out = ctrl.out_adr + 4 * leg
        engine.userdata[out] = 1.0 if st else 0.0
        engine.userdata[out + 1] = ds
        engine.userdata[out + 2] = l_ld
        engine.userdata[out + 3] = theta_to
    return clamped


CONTROLLERS[GH2010Law] = _gh2010
