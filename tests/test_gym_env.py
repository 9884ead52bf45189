"""The Gymnasium env (CPU twin): env_checker, parity with the Brax env, seeding, rendering."""

import os

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import jaxstep  # noqa: F401  (registers jaxstep/StairClimb-v0)
from eval.baseline import BaselinePolicy
from eval.gym_env import StairClimbGymEnv
from jaxstep import task
from jaxstep.env import EnvConfig, StairClimbEnv

HEIGHT = 0.10
POS_TOL = 0.01  # [m] the CPU/MJX parity tolerance of the stable-step tests
FORCE_TOL = 0.15  # max-normalised foot forces (contact forces differ more than positions)


def test_registered_and_passes_env_checker():
    env = gymnasium.make("jaxstep/StairClimb-v0", height_range=(0.05, 0.15))
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (task.OBS_SIZE,) and env.action_space.shape == (task.ACTION_SIZE,)
    env.close()


def test_bad_arguments_fail_clearly():
    with pytest.raises(ValueError, match="height_range"):
        gymnasium.make("jaxstep/StairClimb-v0", height_range=(0.2, 0.1))
    with pytest.raises(ValueError, match="render_mode"):
        StairClimbGymEnv(render_mode="human")
    with pytest.raises(ValueError, match="pitch_gain"):
        StairClimbGymEnv(pitch_gain=2.0)
    with pytest.raises(ValueError, match="stand_height"):
        StairClimbGymEnv(stand_height=0.5)
    with pytest.raises(ValueError, match="stand_drop"):
        StairClimbGymEnv(stand_drop=-0.1)
    step = StairClimbGymEnv(
        pitch_gain=0.7, max_pitch=0.3, stand_height=0.23, stand_drop=0.2
    ).task.cfg.step  # the stable step it runs
    assert (step.pitch_gain, step.max_pitch, step.stand_height, step.stand_drop) == (0.7, 0.3, 0.23, 0.2)


def _rollout(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [(obs, info["height"])]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info["height"]))
        if term or trunc:
            break
    return out


def test_seeding_is_reproducible():
    env = gymnasium.make("jaxstep/StairClimb-v0").unwrapped
    actions = np.random.default_rng(0).uniform(-1, 1, size=(4, 4)).astype(np.float32)
    a, b = _rollout(env, 7, actions), _rollout(env, 7, actions)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:] == y[1:]
    heights = {env.reset(seed=s)[1]["height"] for s in range(5)}
    assert len(heights) == 5 and all(0.05 <= h <= 0.15 for h in heights)
    assert env.reset(seed=1, options={"height": 0.07})[1]["height"] == 0.07


def test_same_rewards_terminations_observations_as_brax_env():
    """The baseline crawl's first 8 steps on a 10 cm stair, from the unperturbed stand, in both envs."""
    policy = BaselinePolicy()
    gym_env = gymnasium.make("jaxstep/StairClimb-v0", start_xy_noise=0.0, start_yaw_noise=0.0).unwrapped
    g_obs, _ = gym_env.reset(seed=0, options={"height": HEIGHT})
    benv = StairClimbEnv(EnvConfig(height_min=HEIGHT, height_max=HEIGHT))
    state = jax.jit(
        lambda: benv.state_from(
            benv.start_data_at(jnp.zeros(2), jnp.zeros(()), jnp.float32(HEIGHT)),
            jnp.float32(HEIGHT),
            jax.random.PRNGKey(0),
        )
    )()  # compiled: run op by op, the MJX start is several times slower
    step = jax.jit(benv.step)

    def close(go, bo):
        np.testing.assert_allclose(go[:18], bo[:18], atol=POS_TOL)
        np.testing.assert_allclose(go[18:], bo[18:], atol=FORCE_TOL)

    close(g_obs, np.asarray(state.obs))
    for k in range(8):
        action = np.asarray(policy.act(g_obs, k), dtype=np.float32)
        g_obs, g_r, g_term, g_trunc, info = gym_env.step(action)
        state = step(state, jnp.asarray(action))
        close(g_obs, np.asarray(state.obs))
        assert g_term == bool(state.done)
        assert not g_trunc
        for name in task.StepReward._fields:
            assert info["reward_terms"][name] == pytest.approx(float(state.metrics[f"reward/{name}"]), abs=1e-3), name
        assert g_r == pytest.approx(float(state.reward), abs=1e-3)


def _offscreen_gl_error() -> str | None:
    """Why no offscreen OpenGL context can be made on this machine (None: one can)."""
    if os.environ.get("MUJOCO_GL") not in ("egl", "osmesa"):
        return f"MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}, not egl or osmesa"
    try:
        import mujoco

        ctx = mujoco.GLContext(16, 16)
        ctx.make_current()
        ctx.free()
    except Exception as e:  # no EGL/OSMesa library or device
        return f"{type(e).__name__}: {e}"
    return None


def test_rgb_array_render():
    missing = _offscreen_gl_error()
    if missing:  # only a machine without a GL backend skips; a render error past this point fails the test
        pytest.skip(f"needs an offscreen GL backend: {missing}")
    env = gymnasium.make("jaxstep/StairClimb-v0", render_mode="rgb_array", width=160, height=90)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (90, 160, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()
