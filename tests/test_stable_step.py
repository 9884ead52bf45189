"""The stable step: gait maths, MJX macro-step, its CPU twin, their parity, and the outcome codes."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from jaxstep import cpu_step
from jaxstep import gait
from jaxstep.stable_step import stable_step
from models import stairs

CFG = gait.StableStepConfig()
SCENE_CFG = stairs.StairsConfig(riser_x=0.3, max_height=0.35)

# A fixed sequence: all four legs, the front feet step onto the 10 cm stair at steps 2 and 4.
SEQUENCE = [
    (2, 0.10, 0.0, 0.12),
    (0, 0.16, 0.0, 0.15),
    (3, 0.10, 0.01, 0.12),
    (1, 0.16, 0.0, 0.15),
    (2, 0.08, -0.01, 0.10),
    (0, 0.06, 0.0, 0.12),
    (3, 0.08, 0.0, 0.10),
    (1, 0.06, 0.0, 0.12),
    (2, 0.10, 0.0, 0.15),
    (0, 0.10, 0.0, 0.15),
]


@pytest.fixture(scope="module")
def scene():
    m = stairs.build_model(SCENE_CFG)
    ids = stairs.SceneIds.from_model(m)
    return m, ids, mjx.put_model(m)


def cpu_start(scene, height):
    m, ids, _ = scene
    d = mujoco.MjData(m)
    stairs.reset_standing(m, d, height, SCENE_CFG)
    return d


def mjx_start(scene, height):
    m, _, _ = scene
    return mjx.put_data(m, cpu_start(scene, height))


@pytest.fixture(scope="module")
def step1(scene):
    m, ids, mx = scene
    return jax.jit(lambda d, leg, dx, dy, h: stable_step(mx, d, leg, dx, dy, h, CFG, ids))


@pytest.fixture(scope="module")
def step_batch(scene):
    m, ids, mx = scene
    return jax.jit(jax.vmap(lambda d, leg, dx, dy, h: stable_step(mx, d, leg, dx, dy, h, CFG, ids)))


def stack(datas):
    return jax.tree.map(lambda *x: jnp.stack(x), *datas)


# --- gait maths ----------------------------------------------------------------------------------


def test_stability_margin_of_a_hand_computed_triangle():
    tri = np.array([[0.0, 0.0], [0.4, 0.0], [0.0, 0.3]])  # right triangle, hypotenuse 0.5
    # centroid (0.4/3, 0.1): distances 0.1 (x axis), 0.4/3 (y axis), (0.12 - 0.3*0.4/3 - 0.4*0.1)/0.5 to hyp.
    c = np.array([0.4 / 3, 0.1])
    hyp = (0.12 - 0.3 * c[0] - 0.4 * c[1]) / 0.5
    assert gait.stability_margin(tri, c) == pytest.approx(min(0.1, 0.4 / 3, hyp))
    assert gait.stability_margin(tri[::-1], c) == pytest.approx(min(0.1, 0.4 / 3, hyp))  # any orientation
    assert gait.stability_margin(tri, np.array([0.5, 0.5])) < 0  # outside
    assert gait.stability_margin(tri, np.array([0.2, 0.0])) == pytest.approx(0.0)  # on an edge
    np.testing.assert_allclose(gait.polygon_centre(tri), c)
    got = jax.jit(gait.stability_margin)(jnp.asarray(tri), jnp.asarray(c))
    assert float(got) == pytest.approx(min(0.1, 0.4 / 3, hyp), abs=1e-6)


def test_support_triangle_excludes_the_swing_leg():
    feet = np.arange(12.0).reshape(4, 3)
    for leg in range(4):
        tri = gait.support_triangle(feet, leg)
        assert tri.shape == (3, 2)
        assert not any(np.allclose(row, feet[leg, :2]) for row in tri)


def test_swing_parabola_reaches_apex_and_end():
    start, end = np.array([0.0, 0.0, 0.02]), np.array([0.15, 0.03, 0.02])
    np.testing.assert_allclose(gait.swing_point(start, end, 0.1, 0.0, 0.0), start)
    np.testing.assert_allclose(gait.swing_point(start, end, 0.1, 0.5, 0.0), [0.075, 0.015, 0.12])
    np.testing.assert_allclose(gait.swing_point(start, end, 0.1, 1.0, 0.0), end)
    np.testing.assert_allclose(gait.swing_point(start, end, 0.1, 1.3, 0.05), end - [0, 0, 0.05])


def test_foot_normal_z_is_the_most_upright_active_contact_of_each_foot():
    geoms = np.array([[0, 5], [9, 6], [0, 7], [6, 0]])  # foot 5 on a tread, foot 6 on a riser and a nose
    nz = np.array([1.0, 0.05, 1.0, -0.6])  # foot 7's contact is inactive; foot 8 has none
    out = gait.foot_normal_z(np.array([5, 6, 7, 8]), geoms, nz, np.array([True, True, False, True]))
    np.testing.assert_allclose(out, [1.0, 0.6, 0.0, 0.0])


def test_the_trunk_pitches_with_the_feet_slope_within_its_bound():
    feet = np.array([[0.2, -0.1, 0.2], [0.2, 0.1, 0.2], [-0.2, -0.1, 0.0], [-0.2, 0.1, 0.0]])  # front 0.2 m up
    slope = np.arctan2(0.2, 0.4)
    assert gait.feet_pitch(feet, gait.StableStepConfig()) == 0.0  # the default trunk stays level
    pitched = gait.StableStepConfig(pitch_gain=0.5, max_pitch=0.5)
    assert gait.feet_pitch(feet, pitched) == pytest.approx(0.5 * slope)
    down = feet.copy()
    down[:, 2] = [0.0, 0.0, 0.2, 0.2]  # the front feet lower: nose down
    assert gait.feet_pitch(down, pitched) == pytest.approx(-0.5 * slope)
    assert gait.feet_pitch(feet, gait.StableStepConfig(pitch_gain=1.0, max_pitch=0.3)) == pytest.approx(0.3)
    # the orientation: yaw, then nose up in the trunk frame (MuJoCo's quaternion product)
    q = gait.trunk_quat(np.float64(0.1), np.float64(0.2))
    want = np.zeros(4)
    mujoco.mju_mulQuat(want, np.array([np.cos(0.1), 0, 0, np.sin(0.1)]), np.array([np.cos(0.2), 0, -np.sin(0.2), 0]))
    np.testing.assert_allclose(q, want, atol=1e-12)
    nose = np.zeros(3)
    mujoco.mju_rotVecQuat(nose, np.array([1.0, 0, 0]), q)
    assert nose[2] == pytest.approx(np.sin(0.4))  # the trunk's x axis rises by the pitch of 0.4 rad
    got = jax.jit(gait.feet_pitch, static_argnums=1)(jnp.asarray(feet), pitched)
    assert float(got) == pytest.approx(0.5 * slope, abs=1e-6)


def test_the_trunk_lowers_with_the_front_feet_rise_down_to_its_floor():
    feet = np.array([[0.2, -0.1, 0.2], [0.2, 0.1, 0.2], [-0.2, -0.1, 0.0], [-0.2, 0.1, 0.0]])  # front 0.2 m up
    mean_z = 0.1
    assert gait.stand_z(feet, gait.StableStepConfig()) == pytest.approx(mean_z + 0.27)  # the default: no drop
    dropping = gait.StableStepConfig(stand_drop=0.2)
    assert gait.stand_z(feet, dropping) == pytest.approx(mean_z + 0.27 - 0.2 * 0.2)
    flat = feet.copy()
    flat[:, 2] = 0.1
    assert gait.stand_z(flat, dropping) == pytest.approx(0.1 + 0.27)  # flat ground: the nominal height
    down = feet.copy()
    down[:, 2] = [0.0, 0.0, 0.2, 0.2]  # the front feet lower (going down): no drop
    assert gait.stand_z(down, dropping) == pytest.approx(mean_z + 0.27)
    steep = gait.StableStepConfig(stand_drop=0.5)
    assert gait.stand_z(feet, steep) == pytest.approx(mean_z + gait.MIN_STAND_HEIGHT)  # 0.1 m down: the floor, 0.22
    low = gait.StableStepConfig(stand_height=0.21, stand_drop=0.5)
    assert gait.stand_z(feet, low) == pytest.approx(mean_z + 0.21)  # already under the floor: never raised
    got = jax.jit(gait.stand_z, static_argnums=1)(jnp.asarray(feet), dropping)
    assert float(got) == pytest.approx(mean_z + 0.27 - 0.04, abs=1e-6)


def test_bad_actions_are_clipped_before_the_physics():
    leg, dx, dy, h = gait.clip_action(np.int64(7), np.float64(np.nan), np.float64(1.0), np.float64(-np.inf), CFG)
    assert leg == 3 and dx == CFG.dx_range[0] and dy == CFG.dy_range[1] and h == CFG.h_range[0]


# --- CPU twin and MJX macro-step -----------------------------------------------------------------


def test_cpu_and_mjx_agree_over_a_stair_sequence(scene, step1):
    m, ids, _ = scene
    d_cpu, d_mjx = cpu_start(scene, 0.10), mjx_start(scene, 0.10)
    for leg, dx, dy, h in SEQUENCE:
        r_cpu = cpu_step.stable_step(m, d_cpu, leg, dx, dy, h, CFG, ids)
        d_mjx, r_mjx = step1(d_mjx, leg, dx, dy, h)
        assert int(r_mjx.outcome) == r_cpu.outcome == gait.TOUCHDOWN
        feet_mjx = np.asarray(d_mjx.site_xpos[ids.foot_sites])
        # measured on the CPU: 1.3 um (feet), 0.7 um (trunk), 0.007 degrees over the sequence
        np.testing.assert_allclose(feet_mjx, d_cpu.site_xpos[ids.foot_sites], atol=1e-4)
        np.testing.assert_allclose(np.asarray(d_mjx.xpos[ids.trunk_body]), d_cpu.xpos[ids.trunk_body], atol=1e-4)
        q_mjx, q_cpu = np.asarray(d_mjx.xquat[ids.trunk_body]), d_cpu.xquat[ids.trunk_body]
        angle = 2 * np.arccos(min(1.0, abs(float(np.dot(q_mjx, q_cpu)))))
        assert np.degrees(angle) < 0.1
    # the front feet really are on the 10 cm stair top
    np.testing.assert_allclose(d_cpu.site_xpos[ids.foot_sites[:2], 2], 0.10 + 0.02, atol=0.005)
    assert np.all(d_cpu.site_xpos[ids.foot_sites[:2], 0] > SCENE_CFG.riser_x + 0.02)


def _ledge_start(scene):
    """Robot on a 30 cm platform whose far edge is 6 cm in front of the front feet."""
    m, ids, _ = scene
    d = cpu_start(scene, 0.30)
    d.mocap_pos[ids.mocap_ids[0], 0] = 0.25 - stairs.BOX_HALF_LENGTH
    d.qpos[2] += 0.30
    mujoco.mj_forward(m, d)
    for _ in range(100):
        mujoco.mj_step(m, d)
    return d


def _shoved_start(scene):
    m, _, _ = scene
    d = cpu_start(scene, 0.0)
    d.qvel[1] = 1.5  # 1.5 m/s sideways
    d.qvel[3] = 4.0  # and rolling
    return d


def test_each_outcome_code_from_a_constructed_case_cpu(scene):
    m, ids, _ = scene
    r = cpu_step.stable_step(m, cpu_start(scene, 0.0), 2, 0.1, 0.0, 0.12, CFG, ids)
    assert r.outcome == gait.TOUCHDOWN and r.touch_force > CFG.force_threshold and r.stability_margin > 0.02
    r = cpu_step.stable_step(m, _ledge_start(scene), 0, 0.15, 0.0, 0.08, CFG, ids)
    assert r.outcome == gait.NO_CONTACT and r.physics_steps == CFG.max_ticks * CFG.substeps
    r = cpu_step.stable_step(m, _shoved_start(scene), 2, 0.1, 0.0, 0.12, CFG, ids)
    assert r.outcome == gait.FELL
    # without the CoM shift the CoM sits on the support triangle's diagonal and leaves it
    no_shift = gait.StableStepConfig(com_gain=0.0)
    r = cpu_step.stable_step(m, cpu_start(scene, 0.0), 0, 0.1, 0.0, 0.12, no_shift, ids)
    assert r.outcome == gait.COM_OUTSIDE and r.stability_margin < 0


def test_outcomes_and_vmap_match_single_env_runs(scene, step1, step_batch):
    m, ids, _ = scene
    starts = [
        mjx_start(scene, 0.0),
        mjx.put_data(m, _ledge_start(scene)),
        mjx.put_data(m, _shoved_start(scene)),
        mjx_start(scene, 0.15),
    ]
    legs, dxs = jnp.array([2, 0, 2, 1]), jnp.array([0.1, 0.15, 0.1, 0.12])
    dys, hs = jnp.array([0.0, 0.0, 0.0, 0.02]), jnp.array([0.12, 0.08, 0.12, 0.1])
    d_b, r_b = step_batch(stack(starts), legs, dxs, dys, hs)
    assert [int(o) for o in r_b.outcome] == [gait.TOUCHDOWN, gait.NO_CONTACT, gait.FELL, gait.TOUCHDOWN]
    for i, start in enumerate(starts):
        d_i, r_i = step1(start, legs[i], dxs[i], dys[i], hs[i])
        assert int(r_i.outcome) == int(r_b.outcome[i])
        assert int(r_i.physics_steps) == int(r_b.physics_steps[i])
        np.testing.assert_allclose(np.asarray(d_i.qpos), np.asarray(d_b.qpos[i]), atol=1e-4)


def test_no_nan_after_20_random_steps(scene, step_batch):
    m, ids, _ = scene
    rng = np.random.default_rng(0)
    d = stack([mjx_start(scene, h) for h in (0.0, 0.05, 0.10, 0.15)])
    for _ in range(20):
        legs = jnp.asarray(rng.integers(0, 4, size=4))
        dx, dy, h = (
            jnp.asarray(rng.uniform(*r, size=4), jnp.float32) for r in (CFG.dx_range, CFG.dy_range, CFG.h_range)
        )
        d, r = step_batch(d, legs, dx, dy, h)
        for leaf in (d.qpos, d.qvel, d.ctrl, r.touch_force):
            assert np.all(np.isfinite(np.asarray(leaf)))
        # +inf only where a step ended (fell) before its swing began
        margin = np.asarray(r.stability_margin)
        assert np.all(np.isfinite(margin) | (np.isposinf(margin) & (np.asarray(r.outcome) == gait.FELL)))


# --- the scripted baseline -----------------------------------------------------------------------


def test_baseline_walks_and_climbs_on_cpu():
    from jaxstep import cpu_episode
    from eval import baseline

    for height in (0.0, 0.10):
        cfg = cpu_episode.EpisodeConfig(height=height)
        rec = cpu_episode.run_episode(baseline.BaselinePolicy(), cpu_episode.Scene(cfg.stairs), cfg, seed=0)
        assert rec["success"] and not rec["fell"], rec
        assert rec["final_x"] >= 1.5


def test_baseline_walks_and_climbs_in_mjx(scene, step_batch):
    from eval import baseline
    from jaxstep import task

    m, ids, _ = scene
    layout = stairs.StairsConfig()  # the default scene: riser at 0.5 m, target at 1.5 m
    heights = (0.0, 0.10, 0.05, 0.10)
    starts = []
    for i, height in enumerate(heights):
        d = cpu_start(scene, 0.0)
        d.mocap_pos[ids.mocap_ids] = stairs.stair_mocap_pos(np.float64(height), np.float64(layout.tread), layout)
        d.qpos[1] += 0.01 * i  # envs differ
        mujoco.mj_forward(m, d)
        starts.append(mjx.put_data(m, d))
    d = stack(starts)
    policy = baseline.BaselinePolicy()
    fell, reached = np.zeros(4, bool), np.zeros(4, bool)
    full = lambda v: jnp.full(4, v, jnp.float32)  # noqa: E731
    for k in range(90):
        leg = policy.order[k % 4]
        d, r = step_batch(d, jnp.full(4, leg), full(policy.dx), full(policy.dy), full(policy.h))
        fell |= (np.asarray(r.outcome) == gait.FELL) & ~reached
        com = np.asarray(d.subtree_com[:, ids.trunk_body])
        feet = np.asarray(d.site_xpos[:, ids.foot_sites])
        on_top = np.array([bool(task.feet_on_top(feet[i], layout.riser_x, h)) for i, h in enumerate(heights)])
        reached |= (com[:, 0] >= 1.5) & on_top
        if reached.all():
            break
    assert not fell.any()
    assert reached.all(), com[:, 0]


def test_the_shift_holds_the_trunk_at_the_stand_height_over_the_feet(scene):
    m, ids, _ = scene
    meas = cpu_step.measure(ids, m, cpu_start(scene, 0.10))
    args = (np.int64(2), np.float64(0.1), np.float64(0.0), np.float64(0.1))
    mean_z = gait.commanded_feet(meas)[:, 2].mean()
    for stand in (0.27, 0.23):
        plan = gait.plan_step(meas, *args, gait.StableStepConfig(stand_height=stand))
        assert plan.trunk1[2] == pytest.approx(mean_z + stand)
    plan = gait.plan_step(meas, *args, gait.StableStepConfig(stand_drop=0.5))
    assert plan.trunk1[2] == pytest.approx(
        gait.stand_z(gait.commanded_feet(meas), gait.StableStepConfig(stand_drop=0.5))
    )
    assert CFG.stand_height == 0.27  # the default: the nominal stance (`kinematics.STAND_HEIGHT`)


# --- the edge re-placement (`edge_nz`) -------------------------------------------------------------

EDGE = gait.StableStepConfig(edge_nz=0.9)
NOSE_STEP = (0, 0.13, 0.0, 0.15)  # from the standing start, the front right foot lands on the 10 cm stair's nose


def _contact(meas, leg, nz):
    """`meas` with the swing foot `leg` loaded past the threshold on a contact normal of z `nz`."""
    fz, foot_nz = meas.foot_fz.copy(), meas.foot_nz.copy()
    fz[leg], foot_nz[leg] = 20.0, nz
    return meas._replace(foot_fz=fz, foot_nz=foot_nz)


def test_a_touchdown_on_an_edge_lifts_the_foot_on_along_the_swing_once(scene):
    m, ids, _ = scene
    meas = cpu_step.measure(ids, m, cpu_start(scene, 0.10))
    leg = np.int64(0)
    plan = gait.plan_step(meas, leg, np.float64(0.12), np.float64(0.04), np.float64(0.1), EDGE)
    st = gait.init_tick_state(plan, EDGE)._replace(tick=np.int64(EDGE.swing_start + EDGE.n_swing - 1))
    q, foot, clipped = gait.tick_targets(plan, st, EDGE)
    # the default gait takes the first contact as the touchdown, whatever its normal
    assert gait.tick_update(plan, st, _contact(meas, 0, 0.5), foot, clipped, CFG).touched
    st = gait.tick_update(plan, st, _contact(meas, 0, 0.5), foot, clipped, EDGE)
    assert not st.touched and st.replace_tick == st.tick
    np.testing.assert_allclose(st.replace_pos, foot)
    way = np.array([0.12, 0.04, 0.0]) / np.hypot(0.12, 0.04)
    mid = st._replace(tick=st.replace_tick + EDGE.n_replace // 2 - 1)  # phase (n_replace // 2) / n_replace
    end = st._replace(tick=st.replace_tick + EDGE.n_replace - 1)  # phase 1: the arc's end
    np.testing.assert_allclose(gait.tick_targets(plan, end, EDGE)[1], foot + EDGE.edge_shift * way, atol=1e-12)
    s = EDGE.n_replace // 2 / EDGE.n_replace
    np.testing.assert_allclose(gait.tick_targets(plan, mid, EDGE)[1][2], foot[2] + 4 * EDGE.edge_lift * s * (1 - s))
    # a contact before the arc's apex is not a touchdown; after it, any contact is, edge or not
    early = gait.tick_update(plan, st._replace(tick=st.replace_tick), _contact(meas, 0, 1.0), foot, clipped, EDGE)
    assert not early.touched
    late = gait.tick_update(plan, end, _contact(meas, 0, 0.5), foot + 0.01, clipped, EDGE)
    assert late.touched and late.replace_tick == st.replace_tick
    np.testing.assert_allclose(late.hold_pos, foot + 0.01)
    assert (
        gait.result_of(late, EDGE).edge_replaced
        and not gait.result_of(gait.init_tick_state(plan, EDGE), EDGE).edge_replaced
    )
    assert EDGE.max_ticks == CFG.max_ticks + EDGE.n_replace + EDGE.n_extend


def test_a_foot_set_on_a_nose_ends_on_the_tread_in_the_twin_and_in_mjx(scene):
    m, ids, mx = scene
    top = 0.10 + 0.02  # foot centre on the 10 cm tread
    d = cpu_start(scene, 0.10)
    r = cpu_step.stable_step(m, d, *NOSE_STEP, CFG, ids)
    nose = d.site_xpos[ids.foot_sites[0]].copy()
    assert r.outcome == gait.TOUCHDOWN and not r.edge_replaced
    assert nose[2] < top - 0.005 and cpu_step.measure(ids, m, d).foot_nz[0] < EDGE.edge_nz  # hangs on the nose
    d = cpu_start(scene, 0.10)
    r = cpu_step.stable_step(m, d, *NOSE_STEP, EDGE, ids)
    foot = d.site_xpos[ids.foot_sites[0]].copy()
    assert r.outcome == gait.TOUCHDOWN and r.edge_replaced
    assert foot[2] == pytest.approx(top, abs=0.003) and foot[0] > SCENE_CFG.riser_x + 0.01
    assert cpu_step.measure(ids, m, d).foot_nz[0] > 0.99
    d_mjx, r_mjx = jax.jit(lambda d: stable_step(mx, d, *NOSE_STEP, EDGE, ids))(mjx_start(scene, 0.10))
    assert int(r_mjx.outcome) == gait.TOUCHDOWN and bool(r_mjx.edge_replaced)
    np.testing.assert_allclose(np.asarray(d_mjx.site_xpos[ids.foot_sites]), d.site_xpos[ids.foot_sites], atol=0.01)
