"""Tests of ``myotendon.geometry``: finite differences, and agreement with MuJoCo's tendons."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from myotendon.paths import (
    find_crossing_segment,
    joint_torque,
    moment_arm,
    moment_arm_vector,
    path_length,
    path_velocity,
    point_forces,
    segment_directions,
)

# Two-link planar arm, hinges about z. Flexor and biarticular tendon on +y, extensor on -y
# (its last site behind the elbow, an olecranon), so moment arms of both signs occur.
PLANAR_XML = """
<mujoco model="planar_arm">
  <compiler angle="radian"/>
  <option gravity="0 0 0"/>
  <worldbody>
    <site name="s0" pos="-0.02 0.12 0"/>
    <body name="upper" pos="0.01 0 0">
      <joint name="shoulder" type="hinge" axis="0 0 1" pos="0.005 0 0" range="-1.5 2.5"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
      <site name="u1" pos="0.08 0.04 0"/>
      <site name="u2" pos="0.22 0.035 0"/>
      <site name="u3" pos="0.15 -0.03 0"/>
      <body name="fore" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1" pos="0.004 0 0" range="0 2.6"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02"/>
        <site name="f1" pos="0.05 0.03 0"/>
        <site name="f2" pos="0.12 0.02 0"/>
        <site name="f3" pos="-0.03 -0.01 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="flexor"><site site="u1"/><site site="u2"/><site site="f1"/></spatial>
    <spatial name="biarticular">
      <site site="s0"/><site site="u1"/><site site="f1"/><site site="f2"/>
    </spatial>
    <spatial name="extensor"><site site="u3"/><site site="f3"/></spatial>
  </tendon>
  <actuator>
    <general tendon="flexor" gainprm="1" biasprm="0 0 0" ctrllimited="false"/>
    <general tendon="biarticular" gainprm="1" biasprm="0 0 0" ctrllimited="false"/>
    <general tendon="extensor" gainprm="1" biasprm="0 0 0" ctrllimited="false"/>
  </actuator>
</mujoco>
"""

# 3D arm: ball shoulder on a tilted upper arm, elbow hinge about an oblique axis, wrist hinge.
SPATIAL_XML = """
<mujoco model="spatial_arm">
  <compiler angle="radian"/>
  <option gravity="0 0 0"/>
  <worldbody>
    <site name="s0" pos="0.0 0.15 0.02"/>
    <body name="upper" pos="0.01 0 0" euler="0.2 0.3 0.5">
      <joint name="shoulder" type="ball" pos="0.005 0 0"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
      <site name="u1" pos="0.08 0.04 0.01"/>
      <site name="u2" pos="0.22 -0.035 0.02"/>
      <body name="fore" pos="0.3 0 0">
        <joint name="elbow" type="hinge" pos="0.01 0 0" axis="0.2 1 0.3" range="0 2.4"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.02"/>
        <site name="f1" pos="0.05 0.03 0.02"/>
        <site name="f2" pos="0.18 0.02 -0.01"/>
        <body name="hand" pos="0.25 0 0">
          <joint name="wrist" type="hinge" axis="0 0 1" range="-1 1"/>
          <geom type="box" size="0.04 0.02 0.01" pos="0.04 0 0"/>
          <site name="h1" pos="0.06 0.015 0.005"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="elbow_only"><site site="u1"/><site site="u2"/><site site="f1"/></spatial>
    <spatial name="three_joints">
      <site site="s0"/><site site="u1"/><site site="f2"/><site site="h1"/>
    </spatial>
  </tendon>
  <actuator>
    <general tendon="elbow_only" gainprm="1" biasprm="0 0 0" ctrllimited="false"/>
    <general tendon="three_joints" gainprm="1" biasprm="0 0 0" ctrllimited="false"/>
  </actuator>
</mujoco>
"""


# --- helpers shared by the MuJoCo tests (also used by the error report script) -----------------


def tendon_sites(m: mujoco.MjModel, t: int) -> np.ndarray:
    adr, num = m.tendon_adr[t], m.tendon_num[t]
    assert np.all(m.wrap_type[adr : adr + num] == mujoco.mjtWrap.mjWRAP_SITE)
    return m.wrap_objid[adr : adr + num]


def tendon_actuator(m: mujoco.MjModel, t: int) -> int:
    on_t = (m.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON) & (m.actuator_trnid[:, 0] == t)
    return int(np.flatnonzero(on_t)[0])


def dense_ten_J(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """MuJoCo's dL/dq, (ntendon, nv), whichever way this MuJoCo release stores it."""
    from myotendon.mujoco._compat import tendon_jacobian_dense
    return tendon_jacobian_dense(m, d)


def dof_axes(m: mujoco.MjModel, d: mujoco.MjData, j: int) -> np.ndarray:
    """World axes of joint j's rotational dofs: a hinge's axis, a ball's body-frame axes."""
    if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
        return d.xaxis[j][None, :]
    assert m.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL
    return d.xmat[m.jnt_bodyid[j]].reshape(3, 3).T


def crossing(m: mujoco.MjModel, t: int, j: int) -> int | None:
    bodies = m.site_bodyid[tendon_sites(m, t)]
    try:
        return find_crossing_segment(bodies, m.jnt_bodyid[j], m.body_parentid)
    except ValueError as err:
        assert "0 crossing segments" in str(err)
        return None


def our_moment_arms(m: mujoco.MjModel, d: mujoco.MjData, t: int) -> np.ndarray:
    """-dL/dq over all dofs from ``moment_arm``; zero for joints the path does not cross."""
    points = d.site_xpos[tendon_sites(m, t)]
    out = np.zeros(m.nv)
    for j in range(m.njnt):
        c = crossing(m, t, j)
        if c is not None:
            for k, axis in enumerate(dof_axes(m, d, j)):
                out[m.jnt_dofadr[j] + k] = moment_arm(points, d.xanchor[j], c, axis)
    return out


def our_generalized_force(m: mujoco.MjModel, d: mujoco.MjData, t: int, tension: float):
    """Generalized force of tendon t from ``joint_torque``, in MuJoCo's dof coordinates."""
    points = d.site_xpos[tendon_sites(m, t)]
    out = np.zeros(m.nv)
    for j in range(m.njnt):
        c = crossing(m, t, j)
        if c is None:
            continue
        adr = m.jnt_dofadr[j]
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            out[adr] = joint_torque(points, tension, d.xanchor[j], c, axis=d.xaxis[j])
        else:
            tau = joint_torque(points, tension, d.xanchor[j], c)
            out[adr : adr + 3] = dof_axes(m, d, j) @ tau
    return out


def fd_length_gradient(m: mujoco.MjModel, d: mujoco.MjData, t: int, h: float = 1e-6):
    """dL/dq by central differences of ``path_length`` on the sites after mj_kinematics."""
    qpos0 = d.qpos.copy()
    grad = np.zeros(m.nv)
    for k in range(m.nv):
        lengths = []
        for step in (h, -h):
            dq = np.zeros(m.nv)
            dq[k] = 1.0
            d.qpos[:] = qpos0
            mujoco.mj_integratePos(m, d.qpos, dq, step)
            mujoco.mj_kinematics(m, d)
            lengths.append(path_length(d.site_xpos[tendon_sites(m, t)]))
        grad[k] = (lengths[0] - lengths[1]) / (2 * h)
    d.qpos[:] = qpos0
    mujoco.mj_forward(m, d)
    return grad


def poses(m: mujoco.MjModel, rng: np.random.Generator, n_hinge: int = 7, n_ball: int = 4):
    """A grid over every hinge's range, crossed with random ball orientations."""
    hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    balls = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL]
    grids = np.meshgrid(*[np.linspace(*m.jnt_range[j], n_hinge) for j in hinges])
    for values in zip(*(g.ravel() for g in grids), strict=True):
        for _ in range(n_ball if balls else 1):
            qpos = m.qpos0.copy()
            for j, q in zip(hinges, values, strict=True):
                qpos[m.jnt_qposadr[j]] = q
            for j in balls:
                quat = rng.normal(size=4)
                qpos[m.jnt_qposadr[j] : m.jnt_qposadr[j] + 4] = quat / np.linalg.norm(quat)
            yield qpos


def mujoco_errors(xml: str, seed: int = 0, fd_every: int = 5) -> dict[str, float]:
    """Max absolute differences between geometry and MuJoCo over a sweep of poses."""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(seed)
    err = dict.fromkeys(["length", "velocity", "moment_arm", "moment_arm_fd", "torque",
                         "point_forces", "n_poses"], 0.0)
    for n, qpos in enumerate(poses(m, rng)):
        d.qpos[:] = qpos
        d.qvel[:] = rng.normal(size=m.nv)
        mujoco.mj_forward(m, d)
        ten_j = dense_ten_J(m, d)
        for t in range(m.ntendon):
            sites = tendon_sites(m, t)
            points = d.site_xpos[sites]
            err["length"] = max(err["length"], abs(path_length(points) - d.ten_length[t]))

            velocities = np.empty_like(points)
            v6 = np.empty(6)
            for i, s in enumerate(sites):
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, s, v6, 0)
                velocities[i] = v6[3:]
            vel_err = abs(path_velocity(points, velocities) - d.ten_velocity[t])
            err["velocity"] = max(err["velocity"], vel_err)

            arms = our_moment_arms(m, d, t)
            # MuJoCo's ten_J is dL/dq; the moment arm is -dL/dq
            err["moment_arm"] = max(err["moment_arm"], np.abs(arms + ten_j[t]).max())
            if n % fd_every == 0:
                fd_err = np.abs(arms + fd_length_gradient(m, d, t)).max()
                err["moment_arm_fd"] = max(err["moment_arm_fd"], fd_err)

            tension = 50.0 + 100.0 * rng.random()
            d.ctrl[:] = 0.0
            d.ctrl[tendon_actuator(m, t)] = -tension  # force = gain * ctrl, pulling is < 0
            mujoco.mj_fwdActuation(m, d)
            ours = our_generalized_force(m, d, t, tension)
            err["torque"] = max(err["torque"], np.abs(ours - d.qfrc_actuator).max())

            # the point forces, summed per body into a force and a torque about the world
            # origin, must give MuJoCo the same generalized force
            forces = point_forces(points, tension)
            qfrc = np.zeros(m.nv)
            bodies = m.site_bodyid[sites]
            for b in np.unique(bodies):
                on_b = bodies == b
                total_force = forces[on_b].sum(axis=0)
                total_torque = np.cross(points[on_b], forces[on_b]).sum(axis=0)
                mujoco.mj_applyFT(m, d, total_force, total_torque, np.zeros(3), int(b), qfrc)
            err["point_forces"] = max(err["point_forces"], np.abs(qfrc - d.qfrc_actuator).max())
        err["n_poses"] = n + 1
    return err


# --- 1. length and velocity against finite differences ------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_velocity_is_derivative_of_length(seed):
    rng = np.random.default_rng(seed)
    n = rng.integers(2, 7)
    p0, amp = rng.normal(size=(n, 3)), 0.3 * rng.normal(size=(n, 3))
    omega, phase = rng.uniform(0.5, 3.0, size=(n, 3)), rng.uniform(0, 2 * np.pi, size=(n, 3))

    def position(t):
        return p0 + amp * np.sin(omega * t + phase)

    def velocity(t):
        return amp * omega * np.cos(omega * t + phase)

    h = 1e-6
    for t in rng.uniform(0, 5, size=10):
        fd = (path_length(position(t + h)) - path_length(position(t - h))) / (2 * h)
        assert path_velocity(position(t), velocity(t)) == pytest.approx(fd, rel=1e-7, abs=1e-8)


def test_length_is_sum_of_segment_lengths_and_batches():
    rng = np.random.default_rng(1)
    batch = rng.normal(size=(4, 3, 6, 3))
    velocities = rng.normal(size=batch.shape)
    lengths, speeds = path_length(batch), path_velocity(batch, velocities)
    assert lengths.shape == speeds.shape == (4, 3)
    for idx in np.ndindex(4, 3):
        segments = np.diff(batch[idx], axis=0)
        assert lengths[idx] == pytest.approx(np.linalg.norm(segments, axis=1).sum(), rel=1e-14)
        assert speeds[idx] == path_velocity(batch[idx], velocities[idx])
    assert isinstance(path_length(batch[0, 0]), float)


def test_directions_forces_and_moment_arm_vector():
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0], [1.0, 2.0, 3.0]])
    u = segment_directions(points)
    np.testing.assert_allclose(u, [[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    np.testing.assert_allclose(point_forces(points, 2.0),
                               [[2, 0, 0], [-2, 2, 0], [0, -2, 2], [0, 0, -2]])
    # r = (P_c - j) x s_c/|s_c| does not depend on the point chosen on the line of s_c
    j = np.array([0.3, -0.2, 0.5])
    np.testing.assert_allclose(moment_arm_vector(points[1], -u[1], j),
                               moment_arm_vector(points[2] + 7.0 * u[1], -3.0 * u[1], j),
                               atol=1e-15)


# --- 2.-3. against MuJoCo: lengths, moment arms, finite differences, torques ---------------------


@pytest.mark.parametrize("xml", [PLANAR_XML, SPATIAL_XML], ids=["planar", "spatial"])
def test_agrees_with_mujoco(xml):
    err = mujoco_errors(xml)
    assert err["n_poses"] >= 49
    assert err["length"] < 1e-9
    assert err["velocity"] < 1e-9
    assert err["moment_arm"] < 1e-9
    assert err["moment_arm_fd"] < 1e-6
    assert err["torque"] < 1e-9
    assert err["point_forces"] < 1e-9


def test_mujoco_moment_arms_have_both_signs_and_cross_the_right_joints():
    m = mujoco.MjModel.from_xml_string(PLANAR_XML)
    d = mujoco.MjData(m)
    d.qpos[:] = [0.3, 1.0]
    mujoco.mj_forward(m, d)
    arms = np.array([our_moment_arms(m, d, t) for t in range(m.ntendon)])
    flexor, biarticular, extensor = arms
    assert flexor[0] == 0.0 and flexor[1] > 0.01
    assert biarticular[0] > 0.01 and biarticular[1] > 0.01
    assert extensor[0] == 0.0 and extensor[1] < -0.005
    # each joint of the biarticular path has its own crossing segment
    assert [crossing(m, 1, j) for j in range(m.njnt)] == [0, 1]


def test_point_forces_on_the_distal_side_give_the_joint_torque():
    m = mujoco.MjModel.from_xml_string(SPATIAL_XML)
    d = mujoco.MjData(m)
    d.qpos[:4] = [0.9, 0.1, -0.3, 0.2]
    d.qpos[:4] /= np.linalg.norm(d.qpos[:4])
    d.qpos[4:] = [0.8, -0.4]
    mujoco.mj_forward(m, d)
    t, tension = 1, 120.0
    sites = tendon_sites(m, t)
    points, bodies = d.site_xpos[sites], m.site_bodyid[sites]
    forces = point_forces(points, tension)
    np.testing.assert_allclose(forces.sum(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(points, forces).sum(axis=0), 0.0, atol=1e-12)
    for j in range(m.njnt):
        c = find_crossing_segment(bodies, m.jnt_bodyid[j], m.body_parentid)
        distal = np.arange(len(sites)) > c
        torque = np.cross(points[distal] - d.xanchor[j], forces[distal]).sum(axis=0)
        np.testing.assert_allclose(joint_torque(points, tension, d.xanchor[j], c), torque,
                                   atol=1e-12)


# --- 4. bad input ------------------------------------------------------------------------------


GOOD = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: segment_directions([[0, 0, 0], [1, 0, 0], [1, 0, 0]]), r"segment 1 \(points 1"),
        (lambda: point_forces([[0, 0, 0], [0, 0, 0], [1, 0, 0]], 1.0), r"segment 0 "),
        (lambda: path_velocity(np.zeros((2, 2, 3)), np.zeros((2, 2, 3))), r"segment 0 of path"),
        (lambda: joint_torque([[0, 0, 0], [1, 0, 0], [1, 0, 0]], 1.0, [0, 0, 0], 1),
         r"segment 1 "),
        (lambda: path_length([[0, 0, 0], [np.nan, 0, 0]]), r"points must be finite, got .*nan"),
        (lambda: path_velocity(GOOD, np.full((3, 3), np.inf)), r"point_velocities must be finite"),
        (lambda: path_length([[0, 0, 0]]), r"points.shape must be .*n_points >= 2, got \(1, 3\)"),
        (lambda: segment_directions(np.zeros((2, 4, 3))), r"points.shape must be \(n_points, 3\)"),
        (lambda: path_length(np.zeros((3, 2))), r"points.shape"),
        (lambda: path_velocity(GOOD, np.zeros((2, 3))), r"point_velocities.shape"),
        (lambda: point_forces(GOOD, -1.0), r"tension must be finite and >= 0 N, got -1.0"),
        (lambda: point_forces(GOOD, np.nan), r"tension must be finite"),
        (lambda: moment_arm(GOOD, [0, 0, 0], 2, [0, 0, 1]), r"crossing_segment must be in \[0, 1"),
        (lambda: moment_arm(GOOD, [0, 0, 0], 0.5, [0, 0, 1]), r"crossing_segment must be an integ"),
        (lambda: moment_arm(GOOD, [0, 0, 0], 0, [0, 0, 0]), r"axis must be a nonzero vector"),
        (lambda: moment_arm(GOOD, [0, 0], 0, [0, 0, 1]), r"joint_centre.shape must be \(3,\)"),
        (lambda: moment_arm_vector([0, 0, 0], [0, 0, 0], [0, 0, 1]), r"s_c must be a nonzero"),
        (lambda: find_crossing_segment([0, 1, 1], 2, [0, 0, 1]), r"exactly once, got .*0 crossing"),
        (lambda: find_crossing_segment([0, 2, 0], 2, [0, 0, 1]), r"exactly once, got .*2 crossing"),
        (lambda: find_crossing_segment([2, 1, 0], 1, [0, 0, 1]), r"reverse the points"),
        (lambda: find_crossing_segment([0.5, 1], 1), r"point_bodies must be"),
        (lambda: find_crossing_segment([0, 7], 1, [0, 0, 1]), r"body indices in \[0, 3\)"),
    ],
)
def test_bad_input_raises_value_error_naming_it(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# --- 5. properties -----------------------------------------------------------------------------


paths = st.integers(2, 8).flatmap(
    lambda n: arrays(np.float64, (n, 3), elements=st.floats(-10, 10, allow_subnormal=False))
).filter(lambda p: np.linalg.norm(np.diff(p, axis=0), axis=1).min() > 1e-6)


@settings(max_examples=200, deadline=None)
@given(points=paths, tension=st.floats(0, 1e4), centre=arrays(np.float64, 3,
       elements=st.floats(-10, 10)))
def test_random_paths_give_finite_consistent_outputs(points, tension, centre):
    length = path_length(points)
    assert np.isfinite(length)
    assert length >= np.linalg.norm(points[-1] - points[0]) * (1 - 1e-12)

    u = segment_directions(points)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, rtol=1e-12)
    speed = path_velocity(points, np.ones_like(points))  # a translation does not lengthen
    assert abs(speed) < 1e-9

    forces = point_forces(points, tension)
    assert np.all(np.isfinite(forces))
    np.testing.assert_allclose(forces.sum(axis=0), 0.0, atol=1e-9 * max(tension, 1.0))

    c = len(points) // 2 - 1
    tau = joint_torque(points, tension, centre, c)
    assert np.all(np.isfinite(tau))
    # |r_k| is the distance from the joint centre to the line of the crossing segment
    assert np.linalg.norm(tau) <= tension * np.linalg.norm(points[c] - centre) * (1 + 1e-12)


# --- GH2010 lever functions (docs/model.md §6) ------------------------------------------------------------


@pytest.mark.parametrize("phi_max", [None, 1.2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_lever_torque_is_virtual_work_when_rho_is_one(phi_max, sign):
    from myotendon.paths import lever_arm, lever_length_change, lever_torque

    phi = np.linspace(0.2, 2.5, 25)
    h = 1e-6
    dl = (lever_length_change(phi + h, 0.05, 1.0, 0.7, phi_max, sign)
          - lever_length_change(phi - h, 0.05, 1.0, 0.7, phi_max, sign)) / (2 * h)
    np.testing.assert_allclose(lever_torque(800.0, phi, 0.05, phi_max, sign), -800.0 * dl, atol=1e-7)
    # rho scales the length change only, not the lever
    half = lever_length_change(phi, 0.05, 0.5, 0.7, phi_max, sign)
    np.testing.assert_allclose(half, 0.5 * lever_length_change(phi, 0.05, 1.0, 0.7, phi_max, sign))
    assert np.all(lever_length_change(0.7, 0.05, 0.5, 0.7, phi_max, sign) == 0.0)
    if phi_max is not None:
        assert float(lever_arm(phi_max, 0.05, phi_max)) == 0.05


def test_lever_functions_reject_bad_arguments():
    from myotendon.paths import lever_length_change, lever_torque

    with pytest.raises(ValueError, match=r"r0 must be finite and > 0 \[m\], got -0.05"):
        lever_length_change(0.1, -0.05, 0.5, 0.0)
    with pytest.raises(ValueError, match=r"sign must be \+1 or -1, got 2"):
        lever_length_change(0.1, 0.05, 0.5, 0.0, sign=2)
    with pytest.raises(ValueError, match=r"tension must be finite and >= 0 \[N\]"):
        lever_torque(-1.0, 0.1, 0.05)
