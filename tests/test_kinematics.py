"""Leg kinematics: IK/FK round trip, clipping, and agreement with MuJoCo in NumPy and JAX."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from jaxstep import kinematics as K
from models import stairs


def _working_joint_samples(rng, n):
    """(n, 4, 3) joint angles in the leg's working branch (foot clearly below the hip)."""
    q = rng.uniform([-0.6, -0.5, -2.6], [0.6, 2.0, -0.7], size=(4 * n, 4, 3))
    zl = -K.THIGH * np.cos(q[..., 1]) - K.CALF * np.cos(q[..., 1] + q[..., 2])
    keep = np.all(zl < -0.08, axis=-1)
    return q[keep][:n]


def test_ik_inverts_fk_for_every_leg():
    rng = np.random.default_rng(0)
    q = _working_joint_samples(rng, 2000)
    p = K.leg_fk(q)
    q_ik, clipped = K.leg_ik(p)
    assert not clipped.any()
    np.testing.assert_allclose(K.leg_fk(q_ik), p, atol=1e-6)


def test_ik_inverts_fk_in_jax():
    q = _working_joint_samples(np.random.default_rng(1), 500)
    p = K.leg_fk(jnp.asarray(q, dtype=jnp.float32))
    q_ik, clipped = jax.jit(K.leg_ik)(p)
    assert isinstance(q_ik, jax.Array)
    assert not bool(clipped.any())
    # float32 arithmetic: 1e-6 m is at the edge of its resolution at 0.3 m, allow 5e-6
    np.testing.assert_allclose(np.asarray(K.leg_fk(q_ik)), np.asarray(p), atol=5e-6)


@pytest.mark.parametrize("leg", range(4))
def test_unreachable_targets_are_clipped_and_flagged_never_nan(leg):
    hip = K.HIP_OFFSETS[leg]
    targets = np.array(
        [
            hip + [0.0, 0.0, -1.0],  # too far below
            hip + [0.6, 0.0, -0.1],  # too far ahead
            hip + [0.0, 0.0, 0.0],  # inside the hip
            hip + [0.0, K.SIDE[leg] * 0.5, -0.1],  # far out sideways: abduction limit
            hip + [0.0, K.SIDE[leg] * K.ABD_OFFSET, -0.05],  # knee would have to fold past its limit
        ]
    )
    q, clipped = K.leg_ik(targets, leg=np.full(len(targets), leg))
    assert np.all(np.isfinite(q))
    assert clipped.all()
    assert np.all(q >= K.JOINT_LOWER - 1e-12) and np.all(q <= K.JOINT_UPPER + 1e-12)


def _mujoco_feet(q):
    m = stairs.build_model()
    d = mujoco.MjData(m)
    ids = stairs.SceneIds.from_model(m)
    out = []
    for qi in q:
        d.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
        d.qpos[7:] = qi.ravel()
        mujoco.mj_kinematics(m, d)
        out.append(d.site_xpos[ids.foot_sites].copy())
    return np.array(out)


def test_fk_matches_mujoco_sites_numpy_and_jax():
    rng = np.random.default_rng(2)
    q = rng.uniform(K.JOINT_LOWER, K.JOINT_UPPER, size=(50, 4, 3))
    ref = _mujoco_feet(q)
    np.testing.assert_allclose(K.leg_fk(q), ref, atol=1e-6)
    with jax.enable_x64(True):
        got = jax.jit(K.leg_fk)(jnp.asarray(q))
        np.testing.assert_allclose(np.asarray(got), ref, atol=1e-6)


def test_model_constants_match_mujoco():
    m = stairs.build_model()
    lo = np.array([m.jnt_range[m.joint(f"FR_{j}").id][0] for j in ("hip_x", "hip_y", "knee")])
    hi = np.array([m.jnt_range[m.joint(f"FR_{j}").id][1] for j in ("hip_x", "hip_y", "knee")])
    np.testing.assert_allclose(lo, K.JOINT_LOWER)
    np.testing.assert_allclose(hi, K.JOINT_UPPER)
    np.testing.assert_allclose(m.geom_size[m.geom("FR_foot").id][0], K.FOOT_RADIUS)


def test_world_trunk_transforms_round_trip_and_match_mujoco():
    m = stairs.build_model()
    d = mujoco.MjData(m)
    ids = stairs.SceneIds.from_model(m)
    rng = np.random.default_rng(3)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    d.qpos[:3] = [0.3, -0.2, 0.4]
    d.qpos[3:7] = quat
    d.qpos[7:] = rng.uniform(K.JOINT_LOWER, K.JOINT_UPPER, size=(4, 3)).ravel()
    mujoco.mj_kinematics(m, d)
    mat = K.quat_to_mat(quat)
    np.testing.assert_allclose(mat, d.xmat[ids.trunk_body].reshape(3, 3), atol=1e-12)
    feet_trunk = K.leg_fk(d.qpos[7:].reshape(4, 3))
    world = K.trunk_to_world(feet_trunk, d.qpos[:3], mat)
    np.testing.assert_allclose(world, d.site_xpos[ids.foot_sites], atol=1e-9)
    np.testing.assert_allclose(K.world_to_trunk(world, d.qpos[:3], mat), feet_trunk, atol=1e-12)
    q, clipped = K.body_ik(world, d.qpos[:3], mat)
    np.testing.assert_allclose(K.leg_fk(q.reshape(4, 3)), feet_trunk, atol=1e-6)


def test_kinematics_imports_without_jax():
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['jax'] = None\n"
        "from jaxstep import kinematics as K\n"
        "q, c = K.leg_ik(K.STANCE); assert not c.any()\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok"
