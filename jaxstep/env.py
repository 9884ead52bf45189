"""The stair-climbing Brax environment: one environment step is one stable step (MJX macro-step).

Observation (`task.OBS_LAYOUT`, 22 floats, world frame, blind: no stair height, no terrain map):
  [0:3]   goal position [m]
  [3:6]   whole-body CoM [m]
  [6:18]  foot-tip positions FR, FL, RR, RL, (x, y, z) each [m]
  [18:22] vertical foot forces, divided by the largest of the four (max-normalised, section 3.6)
Action (`task.ACTION_LAYOUT`) in [-1, 1]^4: leg bin, dx, dy, h mapped onto the paper's ranges.
Reward: eqs. 2-6 (`task.step_reward`; forward progress counts from the episode's furthest CoM x,
`TaskConfig.progress_from`), each term in `metrics`. Termination: fall, success, or a
physics blow-up (NaN/inf: counted in `metrics['blowup']`, ended as a fall); `EpisodeWrapper`
truncates at `TaskConfig.max_steps`.

Each episode draws its own stair height from [height_min, height_max]: the height lives in the
mocap bodies of `Data`, so nothing is recompiled. Brax's `AutoResetWrapper` would restart every
episode from the env's first state (same height forever); `wrap_for_training` uses
`FreshAutoResetWrapper`, which calls `reset` with a new key instead.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
from brax.envs import base as brax_base
from brax.envs.wrappers import training as brax_training
from mujoco import mjx

from jaxstep import gait, task
from jaxstep.stable_step import measure, stable_step
from models import stairs


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the training task."""

    height_min: float = 0.05  # [m] stair height range, drawn per episode
    height_max: float = 0.15  # [m]
    stairs: stairs.StairsConfig = stairs.StairsConfig()
    step: gait.StableStepConfig = gait.StableStepConfig()
    task: task.TaskConfig = task.TaskConfig()
    start_xy_noise: float = 0.02  # [m] uniform perturbation of the start position
    start_yaw_noise: float = 0.03  # [rad] uniform perturbation of the start heading

    def __post_init__(self):
        if not 0.0 <= self.height_min <= self.height_max <= self.stairs.max_height:
            raise ValueError(f"need 0 <= height_min <= height_max <= {self.stairs.max_height} m, "
                             f"got [{self.height_min}, {self.height_max}]")


METRIC_NAMES = task.METRIC_NAMES


class StairClimbEnv(brax_base.Env):
    """Brax environment of the stair task on MJX."""

    def __init__(self, cfg: EnvConfig = EnvConfig()):
        self.cfg = cfg
        self.mj_model = stairs.build_model(cfg.stairs)
        self.ids = stairs.SceneIds.from_model(self.mj_model, cfg.stairs.n_steps)
        self.mjx_model = mjx.put_model(self.mj_model)
        d = mujoco.MjData(self.mj_model)
        stairs.reset_standing(self.mj_model, d, 0.0, cfg.stairs)
        self._data0 = mjx.put_data(self.mj_model, d)

    @property
    def observation_size(self) -> int:
        return task.OBS_SIZE

    @property
    def action_size(self) -> int:
        return task.ACTION_SIZE

    @property
    def backend(self) -> str:
        return "mjx"

    def start_data(self, rng: jax.Array, height: jax.Array) -> mjx.Data:
        """Standing keyframe, perturbed by the random start noise, before a stair of `height` [m]."""
        cfg = self.cfg
        k_xy, k_yaw = jax.random.split(rng)
        xy = jax.random.uniform(k_xy, (2,), minval=-cfg.start_xy_noise, maxval=cfg.start_xy_noise)
        yaw = jax.random.uniform(k_yaw, (), minval=-cfg.start_yaw_noise, maxval=cfg.start_yaw_noise)
        return self.start_data_at(xy, yaw, height)

    def start_data_at(self, xy: jax.Array, yaw: jax.Array, height: jax.Array) -> mjx.Data:
        """Standing keyframe moved by xy (2,) [m] and turned by yaw [rad], before a stair of `height` [m]."""
        cfg = self.cfg
        d = self._data0
        quat = jnp.array([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)])
        qpos = d.qpos.at[:2].add(xy).at[3:7].set(_quat_mul(quat, d.qpos[3:7]))
        mocap = d.mocap_pos.at[self.ids.mocap_ids].set(
            stairs.stair_mocap_pos(height, jnp.float32(cfg.stairs.tread), cfg.stairs))
        return mjx.forward(self.mjx_model, d.replace(qpos=qpos, mocap_pos=mocap))

    def _observe(self, data, height):
        meas = measure(self.ids, data)
        goal = stairs.goal_position(height, self.cfg.stairs)
        return task.observation(goal, meas.com, meas.feet, meas.foot_fz), meas, goal

    def reset(self, rng: jax.Array) -> brax_base.State:
        rng, k_h, k_start = jax.random.split(rng, 3)
        height = jax.random.uniform(k_h, (), minval=self.cfg.height_min, maxval=self.cfg.height_max)
        return self.state_from(self.start_data(k_start, height), height, rng)

    def state_from(self, data: mjx.Data, height: jax.Array, rng: jax.Array) -> brax_base.State:
        """The first State of an episode that starts at `data` before a stair of `height` [m]."""
        obs, meas, _ = self._observe(data, height)
        metrics = {name: jnp.zeros(()) for name in METRIC_NAMES}
        metrics["height"] = height
        info = {"rng": rng, "height": height, "passed": jnp.array(False), "best_x": meas.com[0],
                "ep_steps": jnp.zeros((), jnp.int32)}
        return brax_base.State(pipeline_state=data, obs=obs, reward=jnp.zeros(()), done=jnp.zeros(()),
                               metrics=metrics, info=info)

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        cfg, height = self.cfg, state.info["height"]
        leg, dx, dy, h = task.action_to_step(action, cfg.step)
        com_before = measure(self.ids, state.pipeline_state).com
        data, res = stable_step(self.mjx_model, state.pipeline_state, leg, dx, dy, h, cfg.step, self.ids)
        obs, meas, goal = self._observe(data, height)
        obs, finite = task.finite_observation(obs, data.qpos, data.qvel)
        steps = state.info["ep_steps"] + 1
        v = task.judge_step(com_before, meas.com, meas.feet, goal, res.outcome == gait.FELL, finite,
                            state.info["passed"], state.info["best_x"], steps, cfg.stairs.last_riser_x, cfg.task)
        done = v.fell | v.success
        metrics = {f"reward/{n}": x for n, x in zip(task.StepReward._fields, v.terms)}
        metrics.update(success=v.success.astype(jnp.float32), fell=v.fell.astype(jnp.float32),
                       blowup=v.blowup.astype(jnp.float32), height=height, com_x=v.com[0],
                       physics_steps=res.physics_steps.astype(jnp.float32))
        info = {**state.info, "passed": v.passed, "best_x": v.best_x, "ep_steps": steps}
        return state.replace(pipeline_state=data, obs=obs, reward=v.reward, done=done.astype(jnp.float32),
                             metrics=metrics, info=info)


def _quat_mul(a, b):
    """Hamilton product of (w, x, y, z) quaternions."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return jnp.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                      w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


class FreshAutoResetWrapper(brax_training.Wrapper):
    """Auto-reset that starts each new episode from `reset(new key)`: a new stair height each time.

    Before resetting, the finished episode's summary goes to `info['finished']`
    (done, success, fell, return, length, height) for logging."""

    def reset(self, rng: jax.Array) -> brax_base.State:
        state = self.env.reset(rng)
        state.info["finished"] = _finished(state, jnp.zeros_like(state.done))
        return state

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        if "steps" in state.info:
            state.info.update(steps=jnp.where(state.done, jnp.zeros_like(state.info["steps"]), state.info["steps"]))
        state = state.replace(done=jnp.zeros_like(state.done))
        state = self.env.step(state, action)
        done = state.done
        finished = _finished(state, done)
        fresh = self.env.reset(jax.vmap(lambda k: jax.random.split(k)[1])(state.info["rng"]))

        def pick(new, old):
            return jnp.where(jnp.reshape(done, done.shape + (1,) * (old.ndim - done.ndim)) > 0, new, old)

        pipeline_state = jax.tree.map(pick, fresh.pipeline_state, state.pipeline_state)
        obs = pick(fresh.obs, state.obs)
        info = dict(state.info)
        for k in ("height", "passed", "best_x", "ep_steps"):
            info[k] = pick(fresh.info[k], state.info[k])
        info["rng"] = pick(fresh.info["rng"], jax.vmap(lambda k: jax.random.split(k)[0])(state.info["rng"]))
        info["finished"] = finished
        return state.replace(pipeline_state=pipeline_state, obs=obs, info=info)


def _finished(state, done):
    em = state.info.get("episode_metrics", {})
    zeros = jnp.zeros_like(done)
    return {"done": done, "success": state.metrics["success"] * done, "fell": state.metrics["fell"] * done,
            "blowup": state.metrics["blowup"] * done, "return": em.get("sum_reward", zeros) * done,
            "length": em.get("length", zeros) * done, "height": state.info["height"] * done}


def wrap_for_training(env: StairClimbEnv, episode_length: int | None = None) -> brax_training.Wrapper:
    """Vmap + episode limit + fresh auto-reset (new stair height per episode)."""
    env = brax_training.VmapWrapper(env)
    env = brax_training.EpisodeWrapper(env, episode_length or env.unwrapped.cfg.task.max_steps, 1)
    return FreshAutoResetWrapper(env)
