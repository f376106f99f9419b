"""Muscle paths: where a muscle runs and how its length and lever follow the skeleton.

- :mod:`myotendon.paths.via`: via-point paths in world coordinates (length, lengthening
  speed, point forces, moment arms, joint torques), agreeing with MuJoCo's spatial tendons.
- :mod:`myotendon.paths.lever`: Geyer & Herr 2010's joint-angle lever functions.

Both are plain geometry and know nothing of MuJoCo; the coupled loop (:mod:`myotendon.mujoco`)
builds on them.

>>> from myotendon.paths import path_length
>>> path_length([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0]])
0.5
"""

from myotendon.paths.lever import lever_arm, lever_kernel, lever_length_change, lever_torque
from myotendon.paths.via import (
    find_crossing_segment,
    joint_torque,
    moment_arm,
    moment_arm_vector,
    moment_arm_vector_kernel,
    path_length,
    path_length_kernel,
    path_velocity,
    path_velocity_kernel,
    point_forces,
    point_forces_kernel,
    segment_directions,
    segment_directions_kernel,
    segment_lengths_kernel,
)

__all__ = [
    "find_crossing_segment", "joint_torque", "lever_arm", "lever_kernel", "lever_length_change",
    "lever_torque", "moment_arm", "moment_arm_vector", "moment_arm_vector_kernel", "path_length",
    "path_length_kernel", "path_velocity", "path_velocity_kernel", "point_forces",
    "point_forces_kernel", "segment_directions", "segment_directions_kernel",
    "segment_lengths_kernel",
]
