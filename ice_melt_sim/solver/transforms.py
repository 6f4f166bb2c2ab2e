"""Host-side quaternion and pose maths (float64 numpy), the one place for it.

Quaternions are (x, y, z, w), the order ROS and Warp use; rotations act on column vectors in the
world frame. The device side uses Warp's own ``wp.quat_*`` functions.
"""

from __future__ import annotations

import math

import numpy as np


def qmul(a, b) -> np.ndarray:
    """The Hamilton product a b (apply b, then a)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def qinv(q) -> np.ndarray:
    """The inverse of a unit quaternion (its conjugate)."""
    return np.array([-q[0], -q[1], -q[2], q[3]], dtype=float)


def quat_rotate(q_xyzw, v) -> np.ndarray:
    """R(q) v."""
    q = np.asarray(q_xyzw, float)
    u, w = q[:3], q[3]
    v = np.asarray(v, float)
    return 2 * np.dot(u, v) * u + (w * w - np.dot(u, u)) * v + 2 * w * np.cross(u, v)


def quat_rotate_inv(q_xyzw, v) -> np.ndarray:
    """R(q)^T v: world axes -> the frame's axes."""
    return quat_rotate(qinv(np.asarray(q_xyzw, float)), v)


def rotation_matrix(q_xyzw) -> np.ndarray:
    """The 3x3 matrix R(q) of a unit quaternion."""
    x, y, z, w = (float(c) for c in q_xyzw)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def axis_z(q_xyzw) -> np.ndarray:
    """R(q) e_z: where a frame's +z axis points (a heat source's facing)."""
    return rotation_matrix(q_xyzw)[:, 2]


def compose(t_xyz, r_xyzw, p_xyz, q_xyzw) -> tuple[np.ndarray, np.ndarray]:
    """The pose (p, q) given in a frame whose pose is (t, r), in the outer frame: (t + R(r) p, r q)."""
    q = qmul(np.asarray(r_xyzw, float), np.asarray(q_xyzw, float))
    return np.asarray(t_xyz, float) + quat_rotate(r_xyzw, p_xyz), q / np.linalg.norm(q)


def rotation_between(q0, q1) -> tuple[np.ndarray, float]:
    """(axis, angle in [0, pi]) of the world-frame rotation q1 q0^-1."""
    r = qmul(np.asarray(q1, float), qinv(np.asarray(q0, float)))
    if r[3] < 0:
        r = -r
    s = math.sqrt(max(0.0, r[0] ** 2 + r[1] ** 2 + r[2] ** 2))
    angle = 2.0 * math.atan2(s, r[3])
    axis = r[:3] / s if s > 1e-12 else np.array([1.0, 0.0, 0.0])
    return axis, angle


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    """The quaternion of a rotation by `angle` [rad] about the unit `axis`."""
    h = 0.5 * angle
    return np.array([*(np.asarray(axis, float) * math.sin(h)), math.cos(h)])
