"""The Brax stair environment and the shared task definition."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxstep import gait, task
from jaxstep.env import METRIC_NAMES, EnvConfig, StairClimbEnv, wrap_for_training
from models import stairs

STEP = gait.StableStepConfig()
TASK = task.TaskConfig()


@pytest.fixture(scope="module")
def env():
    return StairClimbEnv()


@pytest.fixture(scope="module")
def wrapped(env):
    w = wrap_for_training(env, episode_length=2)
    return w, jax.jit(w.reset), jax.jit(w.step)


def test_action_mapping_at_the_bin_edges():
    def leg(a0):
        return int(task.action_to_step(np.array([a0, 0.0, 0.0, 0.0]), STEP)[0])

    assert [leg(-1.0), leg(-0.5 - 1e-6), leg(-0.5), leg(-1e-6), leg(0.0), leg(0.5 - 1e-6), leg(0.5), leg(1.0)] == [
        0,
        0,
        1,
        1,
        2,
        2,
        3,
        3,
    ]
    _, dx, dy, h = task.action_to_step(np.array([0.0, -1.0, -1.0, -1.0]), STEP)
    assert (dx, dy, h) == (0.05, -0.05, 0.05)
    _, dx, dy, h = task.action_to_step(np.array([0.0, 1.0, 1.0, 1.0]), STEP)
    assert (dx, dy, h) == pytest.approx((0.2, 0.05, 0.2))
    # out of range and NaN are clipped, never passed on
    legn, dx, dy, h = task.action_to_step(np.array([np.nan, 7.0, -7.0, np.inf]), STEP)
    assert (int(legn), dx, dy, h) == (0, 0.2, -0.05, 0.05)  # non-finite -> -1
    # the inverse used by the baseline lands in the bin's centre
    for leg_id in range(4):
        a = task.step_to_action(leg_id, np.float64(0.1), np.float64(0.01), np.float64(0.15), STEP)
        got = task.action_to_step(a, STEP)
        assert int(got[0]) == leg_id and got[1:] == pytest.approx((0.1, 0.01, 0.15))


def test_each_reward_term_on_constructed_states():
    goal = np.array([1.5, 0.0, 0.1])
    still = np.array([0.3, 0.0, 0.27])
    r = task.step_reward(0.3, still, goal, False, False, 10, TASK)
    assert r.fall == 0 and r.lateral == 0 and r.stair == 0
    assert r.no_move == -0.1  # eq. 5: moved less than 1.5 cm
    assert r.forward == 0.0  # standing still earns no r_x
    literal = task.TaskConfig(progress_from="previous", forward_needs_progress=False)
    assert task.step_reward(0.3, still, goal, False, False, 10, literal).forward == pytest.approx(
        10 * np.exp(5 * (0.3 / 1.5 - 1))
    )  # eq. 4 on every step (the literal reading)
    moved = still + [0.02, 0.3, 0.0]
    r = task.step_reward(0.3, moved, goal, True, True, 40, TASK)
    assert r.forward == pytest.approx(10 * np.exp(5 * (0.32 / 1.5 - 1)))  # eq. 4
    assert r.fall == -0.3  # eq. 2
    assert r.lateral == -0.3  # eq. 3: |y - y_target| = 0.3 > 0.25
    assert r.no_move == 0.0
    assert r.stair == pytest.approx(200 / 40)  # eq. 6
    at_goal = np.array([1.5, 0.0, 0.37])
    assert task.step_reward(0.3, at_goal, goal, False, False, 1, TASK).forward == pytest.approx(10.0)
    assert float(r.total()) == pytest.approx(sum(float(v) for v in r))


def test_progress_counts_from_the_furthest_x_so_rocking_earns_nothing():
    """CoM x over five steps: 0.30 -> 0.40 -> 0.30 -> 0.40 -> 0.45. Only new ground pays r_x."""
    goal, feet = np.array([1.5, 0.0, 0.1]), np.zeros((4, 3))
    xs = [0.30, 0.40, 0.30, 0.40, 0.45]

    def run(cfg):
        best, paid = xs[0], []
        for k in range(1, len(xs)):
            v = task.judge_step(
                np.array([xs[k - 1], 0, 0.27]),
                np.array([xs[k], 0, 0.27]),
                feet,
                goal,
                False,
                True,
                0,
                best,
                k,
                stairs.flight_edges(0.1, 0.3, stairs.StairsConfig()),
                cfg,
            )
            best = float(v.best_x)
            paid.append((float(v.terms.forward) > 0, float(v.terms.no_move)))
        return paid, best

    paid, best = run(TASK)
    assert paid == [(True, 0.0), (False, -0.1), (False, -0.1), (True, 0.0)] and best == 0.45
    per_step, _ = run(task.TaskConfig(progress_from="previous"))
    assert per_step == [(True, 0.0), (False, -0.1), (True, 0.0), (True, 0.0)]  # rocking pays per step
    with pytest.raises(ValueError, match="progress_from"):
        task.TaskConfig(progress_from="start")


def test_observation_layout():
    feet = np.arange(12.0).reshape(4, 3)
    obs = task.observation(np.array([1.5, 0, 0.1]), np.array([0.1, 0.2, 0.3]), feet, np.array([10.0, 20, 40, 0]))
    assert obs.shape == (task.OBS_SIZE,) == (22,)
    np.testing.assert_allclose(obs[6:18], feet.ravel())
    np.testing.assert_allclose(obs[18:], [0.25, 0.5, 1.0, 0.0])  # max-normalised
    assert task.obs_slice("feet") == slice(6, 18) and task.obs_slice("foot_forces") == slice(18, 22)
    with pytest.raises(KeyError, match="terrain"):
        task.obs_slice("terrain")
    assert np.all(task.observation(obs[:3], obs[3:6], feet, np.zeros(4))[18:] == 0)  # no force: no NaN


def test_the_body_frame_is_the_same_anywhere_on_the_course_and_the_world_frame_is_the_observation():
    rng = np.random.default_rng(0)
    feet = np.array([[0.2, -0.1, 0.0], [0.2, 0.1, 0.02], [-0.2, -0.1, 0.0], [-0.2, 0.1, 0.0]])
    com = np.array([0.01, 0.0, 0.25])
    forces = rng.uniform(1, 50, 4)
    obs = task.observation(np.array([2.55, 0.0, 0.6]), com, feet, forces)
    shift = np.array([0.6, 0.05, 0.3])  # two stairs further up the flight, the goal as far as ever
    moved = task.observation(np.array([2.55, 0.0, 0.6]) + np.array([0.0, 0.05, 0.0]), com + shift, feet + shift, forces)
    body, body_moved = task.policy_input(obs, "body", 0.5), task.policy_input(moved, "body", 0.5)
    assert body.shape == obs.shape
    np.testing.assert_allclose(body[3:], body_moved[3:], atol=1e-12)  # CoM over the feet, feet, forces
    np.testing.assert_allclose(body[:3], [0.5, 0.0, 0.35])  # goal - CoM, x clipped to the horizon
    np.testing.assert_allclose(body[3:6], com - feet.mean(axis=0))
    np.testing.assert_allclose(body[6:18], (feet - com).ravel())
    near = task.observation(com + np.array([0.2, -0.7, 0.05]), com, feet, forces)
    np.testing.assert_allclose(task.policy_input(near, "body", 0.5)[:3], [0.2, -0.5, 0.05])
    capped = task.policy_input(obs, "body", 0.5, goal_rise=0.1)  # only the goal's rise is capped, from above
    np.testing.assert_allclose(capped[:3], [0.5, 0.0, 0.1])
    np.testing.assert_allclose(capped[3:], body[3:])
    below = task.observation(com + np.array([0.2, -0.7, -0.3]), com, feet, forces)
    np.testing.assert_allclose(task.policy_input(below, "body", 0.5, goal_rise=0.1)[:3], [0.2, -0.5, -0.3])
    assert task.policy_input(obs, "world") is obs
    with pytest.raises(ValueError, match="frame"):
        task.policy_input(obs, "robot")


def test_reset_and_step_jit_with_documented_shapes(env):
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    assert state.obs.shape == (env.observation_size,) == (22,)
    assert env.action_size == 4 and env.backend == "mjx"
    assert set(METRIC_NAMES) <= set(state.metrics)
    nxt = jax.jit(env.step)(state, jnp.array([0.3, 0.0, 0.0, 0.2]))  # RL (bin 2), mid dx, h
    assert nxt.obs.shape == (22,) and nxt.reward.shape == () and nxt.done.shape == ()
    assert np.all(np.isfinite(np.asarray(nxt.obs)))
    np.testing.assert_allclose(
        float(nxt.reward), sum(float(nxt.metrics[f"reward/{n}"]) for n in task.StepReward._fields), rtol=1e-5
    )
    assert float(nxt.metrics["physics_steps"]) > 0
    assert EnvConfig().height_min <= float(state.info["height"]) <= EnvConfig().height_max


def test_heights_differ_across_envs_and_episodes(wrapped):
    w, reset, step = wrapped
    state = reset(jax.random.split(jax.random.PRNGKey(1), 4))
    seen = [np.asarray(state.info["height"])]
    action = jnp.tile(jnp.array([[0.3, 0.0, 0.0, 0.2]]), (4, 1))
    for _ in range(6):  # episode_length=2: every second step starts new episodes
        state = step(state, action)
        seen.append(np.asarray(state.info["height"]))
    heights = np.unique(np.round(np.concatenate(seen), 6))
    assert len(np.unique(np.round(seen[0], 6))) == 4  # across envs
    assert len(heights) >= 4 * 4  # 4 envs x (first + 3 new episodes)
    assert np.all((heights >= 0.05) & (heights <= 0.15))
    finished = np.asarray(state.info["finished"]["done"])
    assert finished.all()  # step 6 ended every env's third episode


def test_blowup_in_one_env_ends_it_and_the_others_carry_on(wrapped):
    w, reset, step = wrapped
    state = reset(jax.random.split(jax.random.PRNGKey(2), 4))  # as many envs as above: the same compiled programs
    ps = state.pipeline_state
    state = state.replace(pipeline_state=ps.replace(qvel=ps.qvel.at[1, 0].set(jnp.nan)))
    nxt = step(state, jnp.tile(jnp.array([[0.3, 0.0, 0.0, 0.2]]), (4, 1)))
    done, blowup = np.asarray(nxt.info["finished"]["done"]), np.asarray(nxt.metrics["blowup"])
    assert blowup.tolist() == [0.0, 1.0, 0.0, 0.0]
    assert done.tolist() == [0.0, 1.0, 0.0, 0.0]
    assert float(nxt.reward[1]) == pytest.approx(TASK.r_fall)
    for leaf in (nxt.obs, nxt.reward, nxt.pipeline_state.qpos, nxt.pipeline_state.qvel):
        assert np.all(np.isfinite(np.asarray(leaf)))  # the blown-up env was reset, nothing non-finite left
