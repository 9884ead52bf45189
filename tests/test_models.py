"""The quadruped model, the stairs scenes and per-environment stair heights in batched MJX."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from jaxstep import kinematics as K
from models import stairs


def test_robot_is_go1_sized():
    m = mujoco.MjModel.from_xml_path(str(stairs.ROBOT_XML))
    assert m.nu == 12 and m.nq == 19
    assert 11.0 < m.body_subtreemass[m.body("trunk").id] < 14.0
    np.testing.assert_allclose(m.geom_size[m.geom("trunk_visual").id][:2] * 2, [0.38, 0.19])
    # only feet and trunk may collide, and never with each other
    colliding = {m.geom(g).name for g in range(m.ngeom) if m.geom_contype[g] | m.geom_conaffinity[g]}
    assert colliding == {"trunk_collision", "FR_foot", "FL_foot", "RR_foot", "RL_foot"}
    assert all(m.geom_contype[m.geom(n).id] == 0 for n in colliding)


def test_feet_stairs_and_floor_have_the_nominal_friction():
    m = stairs.build_model(stairs.StairsConfig(n_stairs=2))
    ids = stairs.SceneIds.from_model(m, 2)
    geoms = np.concatenate([ids.foot_geoms, ids.stair_geoms, [ids.floor_geom]])
    np.testing.assert_array_equal(m.geom_friction[geoms, 0], stairs.NOMINAL_FRICTION)


def test_keyframe_targets_are_the_ik_stance():
    m = stairs.build_model()
    key = m.key("stand")
    q, clipped = K.leg_ik(K.STANCE)
    assert not clipped.any()
    np.testing.assert_allclose(key.ctrl, q.ravel(), atol=1e-5)


def test_robot_stands_still_for_10s_on_flat_ground():
    cfg = stairs.StairsConfig()
    m = stairs.build_model(cfg)
    d = mujoco.MjData(m)
    stairs.reset_standing(m, d, 0.0, cfg)
    ids = stairs.SceneIds.from_model(m)
    trunk0 = d.xpos[ids.trunk_body].copy()
    feet0 = d.site_xpos[ids.foot_sites].copy()
    max_slip = 0.0
    for _ in range(int(round(10.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
        max_slip = max(max_slip, np.linalg.norm(d.site_xpos[ids.foot_sites, :2] - feet0[:, :2], axis=1).max())
    assert np.linalg.norm(d.xpos[ids.trunk_body] - trunk0) < 0.005
    assert max_slip < 0.002
    forces = d.sensordata[ids.foot_sensor_adr]
    # every foot carries load, and together they carry the robot's weight
    assert np.all(forces > 10.0)
    np.testing.assert_allclose(forces.sum(), m.body_subtreemass[ids.trunk_body] * 9.81, rtol=0.02)


def test_batched_mjx_envs_each_have_their_own_stair_height():
    # the robot starts fully over the first step (riser behind it) and is lowered onto it
    cfg = stairs.StairsConfig(riser_x=-1.0)
    m = stairs.build_model(cfg)
    ids = stairs.SceneIds.from_model(m)
    d = mujoco.MjData(m)
    stairs.reset_standing(m, d, 0.0, cfg)
    mx, d0 = mjx.put_model(m), mjx.put_data(m, d)
    heights = jnp.array([0.05, 0.10, 0.15])

    def drop(h):
        mocap = d0.mocap_pos.at[ids.mocap_ids].set(stairs.stair_mocap_pos(h, jnp.float32(cfg.tread), cfg))
        dd = d0.replace(mocap_pos=mocap, qpos=d0.qpos.at[2].add(h + 0.01))
        return jax.lax.fori_loop(0, 250, lambda _, x: mjx.step(mx, x), dd)

    out = jax.jit(jax.vmap(drop))(heights)
    feet_z = np.asarray(out.site_xpos[:, ids.foot_sites, 2])
    expected = np.asarray(heights)[:, None] + K.FOOT_RADIUS
    np.testing.assert_allclose(feet_z, np.broadcast_to(expected, feet_z.shape), atol=0.005)
    assert np.all(np.asarray(out.sensordata[:, ids.foot_sensor_adr]) > 10.0)


@pytest.mark.parametrize("n, tread", [(1, 0.3), (4, 0.25), (10, 0.4)])
def test_a_flight_of_n_steps_has_n_risers_at_its_tread_and_the_target_past_the_last(n, tread):
    cfg = stairs.StairsConfig(n_stairs=n, tread=tread, target_past=0.8)
    pos = stairs.stair_mocap_pos(np.float64(0.1), np.float64(tread), cfg)
    tops = pos[:-1, 2] + stairs.BOX_HALF_HEIGHT
    risers = pos[:-1, 0] - stairs.BOX_HALF_LENGTH
    np.testing.assert_allclose(risers, 0.5 + tread * np.arange(n))
    np.testing.assert_allclose(tops, 0.1 * np.arange(1, n + 1))
    goal = [0.5 + tread * (n - 1) + 0.8, 0.0, 0.1 * n]
    np.testing.assert_allclose(pos[-1], goal)
    np.testing.assert_allclose(stairs.goal_position(np.float64(0.1), cfg), goal)
    assert cfg.target_x == pytest.approx(goal[0])
    assert risers[-1] + 2 * stairs.BOX_HALF_LENGTH > cfg.target_x + 0.5  # the top platform reaches past the target
    m = stairs.build_model(cfg)  # and the compiled scene puts them there
    d = mujoco.MjData(m)
    stairs.set_stairs(m, d, 0.1, cfg)
    mujoco.mj_forward(m, d)
    ids = stairs.SceneIds.from_model(m)
    np.testing.assert_allclose(d.geom_xpos[ids.stair_geoms, 0] - stairs.BOX_HALF_LENGTH, risers)


def test_the_paper_single_stair_keeps_its_target_at_1_5_m():
    assert stairs.StairsConfig().target_x == pytest.approx(1.5)


def test_a_shorter_flight_in_a_longer_scene_parks_the_spare_boxes_under_the_floor():
    cfg = stairs.StairsConfig(n_stairs=4, tread=0.25)
    pos = stairs.stair_mocap_pos(np.array([0.1, 0.05]), np.array([0.25, 0.3]), cfg, np.array([2, 4]))
    np.testing.assert_allclose(pos[0, :-1, 0] - stairs.BOX_HALF_LENGTH, [0.5, 0.75, 0.75, 0.75])
    np.testing.assert_allclose(pos[0, :-1, 2] + stairs.BOX_HALF_HEIGHT, [0.1, 0.2, -1.0, -1.0])
    np.testing.assert_allclose(pos[1, :-1, 2] + stairs.BOX_HALF_HEIGHT, [0.05, 0.1, 0.15, 0.2])
    np.testing.assert_allclose(pos[0, -1], [0.75 + 1.0, 0.0, 0.2])
    np.testing.assert_allclose(pos[1, -1], [1.4 + 1.0, 0.0, 0.2])
    np.testing.assert_allclose(stairs.last_riser_x(np.array([0.25, 0.3]), cfg, np.array([2, 4])), [0.75, 1.4])


@pytest.mark.parametrize(
    "kw, words",
    [
        ({"n_stairs": 0}, "n_stairs"),
        ({"n_stairs": 11}, "n_stairs"),
        ({"tread": 0.1}, "tread"),
        ({"target_past": 0.2}, "target_past"),
    ],
)
def test_a_flight_that_cannot_be_built_is_refused(kw, words):
    with pytest.raises(ValueError, match=words):
        stairs.StairsConfig(**kw)


def test_set_stairs_rejects_bad_heights():
    cfg = stairs.StairsConfig()
    m = stairs.build_model(cfg)
    d = mujoco.MjData(m)
    for bad in (-0.01, 1.0, float("nan")):
        with pytest.raises(ValueError, match="stair height"):
            stairs.set_stairs(m, d, bad, cfg)


def test_stair_top_is_solid_on_cpu():
    # a foot pressed onto the step top by the whole robot stays at the step's height
    cfg = stairs.StairsConfig(riser_x=-1.0)
    m = stairs.build_model(cfg)
    d = mujoco.MjData(m)
    for h in (0.07, 0.13):
        stairs.reset_standing(m, d, h, cfg)
        d.qpos[2] += h + 0.01
        for _ in range(250):
            mujoco.mj_step(m, d)
        ids = stairs.SceneIds.from_model(m)
        np.testing.assert_allclose(d.site_xpos[ids.foot_sites, 2], h + K.FOOT_RADIUS, atol=0.005)
