"""Leg kinematics of the jaxstep quadruped: pure array functions for NumPy and JAX alike.

This module is the single source of truth for the gait maths used by both the MJX macro-step
(`jaxstep.stable_step`) and the CPU MuJoCo twin (`jaxstep.cpu_step`). It never imports JAX: every
function picks its array namespace from its inputs (`jax.numpy` for JAX arrays and tracers,
NumPy otherwise), so the CPU path runs without JAX installed.

Conventions: leg order FR, FL, RR, RL; per leg the joints are hip abduction (about trunk x),
hip flexion (about y) and knee (about y); foot positions are the centre of the foot sphere.
Geometry constants mirror `models/quadruped.xml`; `tests/test_kinematics.py` checks them
against MuJoCo.
"""

from __future__ import annotations

import numpy as np

LEG_NAMES = ("FR", "FL", "RR", "RL")
JOINTS_PER_LEG = 3

HIP_OFFSETS = np.array(
    [[0.1881, -0.04675, 0.0], [0.1881, 0.04675, 0.0], [-0.1881, -0.04675, 0.0], [-0.1881, 0.04675, 0.0]]
)  # (4, 3) abduction-joint positions in the trunk frame [m]
SIDE = np.array([-1.0, 1.0, -1.0, 1.0])  # (4,) +1 for left legs, -1 for right legs
ABD_OFFSET = 0.08  # lateral hip-x -> hip-y joint offset [m]
THIGH = 0.213  # hip-y -> knee [m]
CALF = 0.213  # knee -> foot centre [m]
FOOT_RADIUS = 0.02  # [m]
JOINT_LOWER = np.array([-0.8, -1.0, -2.7])  # (3,) per-leg joint lower limits [rad]
JOINT_UPPER = np.array([0.8, 3.0, -0.6])  # (3,) per-leg joint upper limits [rad]
STAND_HEIGHT = 0.27  # nominal trunk height above the feet centres [m]
STANCE_WIDTH = 0.13  # nominal |y| of the feet in the trunk frame [m]
STANCE = np.array(
    [[h[0], s * STANCE_WIDTH, -STAND_HEIGHT] for h, s in zip(HIP_OFFSETS, SIDE)]
)  # (4, 3) nominal standing foot positions in the trunk frame [m]


def xp_of(*arrays):
    """Array namespace of the inputs: `jax.numpy` if any is a JAX array or tracer, else NumPy."""
    for a in arrays:
        if type(a).__module__.startswith("jax"):
            import jax.numpy as jnp  # only reached when JAX is already in use

            return jnp
    return np


def _leg_constants(xp, leg):
    """hip: (..., 3) [m] and side: (...,) for leg indices `leg` (int or int array), or all four."""
    if leg is None:
        return xp.asarray(HIP_OFFSETS), xp.asarray(SIDE)
    leg = xp.asarray(leg)
    return xp.asarray(HIP_OFFSETS)[leg], xp.asarray(SIDE)[leg]


def leg_fk(q, leg=None):
    """Foot centres in the trunk frame.

    q: (..., 3) joint angles [rad] of one leg per row (all four legs when q is (4, 3), leg=None);
    leg: leg index/indices matching q's leading shape, or None for the (4, 3) FR, FL, RR, RL case.
    Returns (..., 3) foot positions [m].
    """
    xp = xp_of(q)
    hip, side = _leg_constants(xp, leg)
    q0, q1, q2 = q[..., 0], q[..., 1], q[..., 2]
    x = -THIGH * xp.sin(q1) - CALF * xp.sin(q1 + q2)
    zl = -THIGH * xp.cos(q1) - CALF * xp.cos(q1 + q2)
    yl = side * ABD_OFFSET
    y = xp.cos(q0) * yl - xp.sin(q0) * zl
    z = xp.sin(q0) * yl + xp.cos(q0) * zl
    return hip + xp.stack([x, y, z], axis=-1)


def leg_ik(p, leg=None):
    """Analytic inverse kinematics (knee-backward branch), clipped to reach and joint limits.

    p: (..., 3) foot targets in the trunk frame [m]; leg as in `leg_fk`.
    Returns (q, clipped): q (..., 3) joint angles [rad] inside the limits, never NaN;
    clipped (...,) bool, True where the target was out of reach or a joint limit was applied.
    """
    xp = xp_of(p)
    hip, side = _leg_constants(xp, leg)
    r = p - hip
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    # Abduction: the leg plane holds the lateral offset; L is the leg's length in that plane.
    d_yz2 = y * y + z * z
    yz_short = d_yz2 < (ABD_OFFSET**2 + 1e-9)
    big_l = xp.sqrt(xp.maximum(d_yz2 - ABD_OFFSET**2, 1e-9))
    q0 = xp.arctan2(z, y) - xp.arctan2(-big_l, side * ABD_OFFSET)
    q0 = xp.arctan2(xp.sin(q0), xp.cos(q0))  # wrap to (-pi, pi]
    # Sagittal two-link problem on (x, -L).
    d2 = x * x + big_l * big_l
    cos_q2 = (d2 - THIGH**2 - CALF**2) / (2.0 * THIGH * CALF)
    out_of_reach = (cos_q2 < -1.0) | (cos_q2 > 1.0) | yz_short
    q2 = -xp.arccos(xp.clip(cos_q2, -1.0, 1.0))
    a = THIGH + CALF * xp.cos(q2)
    b = CALF * xp.sin(q2)
    q1 = xp.arctan2(-x, big_l) - xp.arctan2(b, a)
    q = xp.stack([q0, q1, q2], axis=-1)
    lo, hi = xp.asarray(JOINT_LOWER), xp.asarray(JOINT_UPPER)
    q_clip = xp.clip(q, lo, hi)
    limited = xp.any(xp.abs(q_clip - q) > 1e-9, axis=-1)
    return q_clip, out_of_reach | limited


def quat_to_mat(quat):
    """quat: (..., 4) unit quaternion (w, x, y, z) -> (..., 3, 3) rotation matrix."""
    xp = xp_of(quat)
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return xp.stack([xp.stack(r, axis=-1) for r in rows], axis=-2)


def trunk_to_world(p, trunk_pos, trunk_mat):
    """p: (..., N, 3) points in the trunk frame [m]; trunk_pos: (..., 3) [m]; trunk_mat: (..., 3, 3)
    -> (..., N, 3) world [m]. Leading dimensions are batch dimensions (one trunk pose each)."""
    xp = xp_of(p, trunk_pos, trunk_mat)
    return p @ xp.swapaxes(trunk_mat, -1, -2) + trunk_pos[..., None, :]


def world_to_trunk(p, trunk_pos, trunk_mat):
    """p: (..., N, 3) world points [m]; trunk_pos: (..., 3) [m]; trunk_mat: (..., 3, 3) -> (..., N, 3) trunk frame [m]."""
    return (p - trunk_pos[..., None, :]) @ trunk_mat


def yaw_mat(yaw):
    """yaw: () heading [rad] -> (3, 3) rotation about world z."""
    xp = xp_of(yaw)
    c, s = xp.cos(yaw), xp.sin(yaw)
    zero, one = xp.zeros_like(c), xp.ones_like(c)
    return xp.stack([xp.stack([c, -s, zero]), xp.stack([s, c, zero]), xp.stack([zero, zero, one])])


def body_ik(feet_world, trunk_pos, trunk_mat):
    """Joint angles that put the four feet at given world points for a desired trunk pose.

    feet_world: (..., 4, 3) foot targets [m]; trunk_pos: (..., 3) [m]; trunk_mat: (..., 3, 3) desired trunk
    pose. Returns (q, clipped): q (..., 12) joint angles [rad] in actuator order, clipped (..., 4) bool per leg.
    """
    xp = xp_of(feet_world, trunk_pos, trunk_mat)
    q, clipped = leg_ik(world_to_trunk(feet_world, trunk_pos, trunk_mat))
    return xp.reshape(q, q.shape[:-2] + (12,)), clipped
