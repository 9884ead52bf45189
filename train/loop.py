"""The SAC training loop, assembled from Brax's own SAC pieces.

`brax.training.agents.sac.train.train` keeps its critic, optimiser states and alpha inside and hands
back only the policy, so a real resume is impossible through it. This loop uses the same Brax parts
- `sac.networks`, `sac.losses`, `gradients.gradient_update_fn`, `replay_buffers.UniformSamplingQueue`,
`acting.actor_step`, `running_statistics` and `sac.train.TrainingState` - in the same order as
`sac.train` (actor step, normaliser update, replay insert, `grad_updates_per_step` SGD steps of
alpha, critic, actor and the Polyak target update), on one device, and exposes the whole state.
No SAC maths is written here.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax
from brax.training import acting, gradients, replay_buffers, types
from brax.training.acme import running_statistics, specs
from brax.training.agents.sac import losses as sac_losses
from brax.training.agents.sac import networks as sac_networks
from brax.training.agents.sac.train import TrainingState
from flax import linen

from jaxstep import compat
from jaxstep.env import EnvConfig, StairClimbEnv, wrap_for_training
from train.config import TrainConfig

compat.install()


class RunState(NamedTuple):
    """Everything a resume needs: networks, optimisers, alpha, counters, envs, replay buffer, key."""

    training: TrainingState
    env: Any  # brax State of the batched, wrapped environments
    buffer: Any  # replay_buffers.ReplayBufferState
    key: jax.Array


@dataclasses.dataclass
class SacParts:
    """The Brax SAC components for one configuration (built once, pure functions inside)."""

    cfg: TrainConfig
    env: Any
    networks: sac_networks.SACNetworks
    make_policy: Any
    replay: replay_buffers.UniformSamplingQueue
    sgd_step: Any
    alpha_opt: Any
    policy_opt: Any
    q_opt: Any


def make_env(cfg: TrainConfig) -> StairClimbEnv:
    return StairClimbEnv(EnvConfig(height_min=cfg.height_min, height_max=cfg.height_max))


def make_networks(cfg: TrainConfig, obs_size: int, action_size: int) -> sac_networks.SACNetworks:
    """Actor and critic: `cfg.layers` hidden layers of `cfg.hidden`, ReLU (paper section 3.5)."""
    return sac_networks.make_sac_networks(
        observation_size=obs_size, action_size=action_size,
        preprocess_observations_fn=running_statistics.normalize,
        hidden_layer_sizes=(cfg.hidden,) * cfg.layers, activation=linen.relu)


def build(cfg: TrainConfig, base_env: StairClimbEnv | None = None) -> SacParts:
    base_env = base_env or make_env(cfg)
    env = wrap_for_training(base_env)
    nets = make_networks(cfg, env.observation_size, env.action_size)
    alpha_opt = optax.adam(learning_rate=3e-4)  # as sac.train
    policy_opt = optax.adam(learning_rate=cfg.learning_rate)
    q_opt = optax.adam(learning_rate=cfg.learning_rate)
    dummy_obs = jnp.zeros((env.observation_size,))
    dummy = types.Transition(observation=dummy_obs, action=jnp.zeros((env.action_size,)), reward=0.0,
                             discount=0.0, next_observation=dummy_obs,
                             extras={"state_extras": {"truncation": 0.0}, "policy_extras": {}})
    replay = replay_buffers.UniformSamplingQueue(
        max_replay_size=cfg.replay_size, dummy_data_sample=dummy,
        sample_batch_size=cfg.batch_size * cfg.grad_updates_per_step)
    alpha_loss, critic_loss, actor_loss = sac_losses.make_losses(
        sac_network=nets, reward_scaling=cfg.reward_scaling, discounting=cfg.discounting,
        action_size=env.action_size)
    alpha_update = gradients.gradient_update_fn(alpha_loss, alpha_opt, pmap_axis_name=None)
    critic_update = gradients.gradient_update_fn(critic_loss, q_opt, pmap_axis_name=None)
    actor_update = gradients.gradient_update_fn(actor_loss, policy_opt, pmap_axis_name=None)

    def sgd_step(carry, transitions):
        ts, key = carry
        key, k_alpha, k_critic, k_actor = jax.random.split(key, 4)
        a_loss, alpha_params, alpha_state = alpha_update(
            ts.alpha_params, ts.policy_params, ts.normalizer_params, transitions, k_alpha,
            optimizer_state=ts.alpha_optimizer_state)
        alpha = jnp.exp(ts.alpha_params)
        c_loss, q_params, q_state = critic_update(
            ts.q_params, ts.policy_params, ts.normalizer_params, ts.target_q_params, alpha, transitions,
            k_critic, optimizer_state=ts.q_optimizer_state)
        p_loss, policy_params, policy_state = actor_update(
            ts.policy_params, ts.normalizer_params, ts.q_params, alpha, transitions, k_actor,
            optimizer_state=ts.policy_optimizer_state)
        target = jax.tree.map(lambda x, y: x * (1 - cfg.tau) + y * cfg.tau, ts.target_q_params, q_params)
        ts = ts.replace(policy_optimizer_state=policy_state, policy_params=policy_params,
                        q_optimizer_state=q_state, q_params=q_params, target_q_params=target,
                        gradient_steps=ts.gradient_steps + 1, alpha_optimizer_state=alpha_state,
                        alpha_params=alpha_params)
        metrics = {"critic_loss": c_loss, "actor_loss": p_loss, "alpha_loss": a_loss, "alpha": jnp.exp(alpha_params)}
        return (ts, key), metrics

    return SacParts(cfg=cfg, env=env, networks=nets, make_policy=sac_networks.make_inference_fn(nets),
                    replay=replay, sgd_step=sgd_step, alpha_opt=alpha_opt, policy_opt=policy_opt, q_opt=q_opt)


def init_state(parts: SacParts, seed: int) -> RunState:
    """Fresh networks (as sac.train's `_init_training_state`, unreplicated), envs and buffer."""
    key = jax.random.PRNGKey(seed)
    key, k_policy, k_q, k_env, k_buffer = jax.random.split(key, 5)
    log_alpha = jnp.asarray(0.0, dtype=jnp.float32)
    policy_params = parts.networks.policy_network.init(k_policy)
    q_params = parts.networks.q_network.init(k_q)
    ts = TrainingState(
        policy_optimizer_state=parts.policy_opt.init(policy_params), policy_params=policy_params,
        q_optimizer_state=parts.q_opt.init(q_params), q_params=q_params,
        target_q_params=jax.tree.map(jnp.copy, q_params),  # own buffers: the chunk donates its input
        gradient_steps=types.UInt64(hi=0, lo=0), env_steps=types.UInt64(hi=0, lo=0),
        alpha_optimizer_state=parts.alpha_opt.init(log_alpha), alpha_params=log_alpha,
        normalizer_params=running_statistics.init_state(specs.Array((parts.env.observation_size,), jnp.dtype("float32"))))
    env_state = jax.jit(parts.env.reset)(jax.random.split(k_env, parts.cfg.num_envs))
    return RunState(training=ts, env=env_state, buffer=parts.replay.init(k_buffer), key=key)


def make_prefill(parts: SacParts, demo, steps: int):
    """jit(run_state) -> run_state with `steps` batched env steps of the scripted policy `demo`
    (`demo.actions(obs, episode_step)`) in the replay buffer and the normaliser, through Brax's
    `acting.actor_step`; the envs are then reset, so no training episode starts mid-demonstration."""
    env, replay = parts.env, parts.replay

    def one_step(rs: RunState, _):
        key, k_act = jax.random.split(rs.key)
        steps_in_episode = rs.env.info["ep_steps"]

        def policy(obs, _key):
            return demo.actions(obs, steps_in_episode), {}

        env_state, transitions = acting.actor_step(env, rs.env, policy, k_act, extra_fields=("truncation",))
        ts = rs.training.replace(normalizer_params=running_statistics.update(rs.training.normalizer_params,
                                                                             transitions.observation))
        return RunState(training=ts, env=env_state, buffer=replay.insert(rs.buffer, transitions), key=key), None

    def prefill(rs: RunState):
        rs, _ = jax.lax.scan(one_step, rs, None, length=steps)
        key, k_env = jax.random.split(rs.key)
        return rs._replace(env=env.reset(jax.random.split(k_env, parts.cfg.num_envs)), key=key)

    return jax.jit(prefill)


def make_chunk(parts: SacParts):
    """jit(run_state) -> (run_state, logs): `steps_per_chunk` batched env steps, each followed by
    `grad_updates_per_step` SGD steps once the buffer holds `min_replay` transitions."""
    cfg, env, replay = parts.cfg, parts.env, parts.replay

    def one_step(rs: RunState, _):
        key, k_act, k_sgd = jax.random.split(rs.key, 3)
        ts = rs.training
        policy = parts.make_policy((ts.normalizer_params, ts.policy_params))
        env_state, transitions = acting.actor_step(env, rs.env, policy, k_act, extra_fields=("truncation",))
        ts = ts.replace(normalizer_params=running_statistics.update(ts.normalizer_params, transitions.observation),
                        env_steps=ts.env_steps + cfg.num_envs)
        buffer = replay.insert(rs.buffer, transitions)
        ready = replay.size(buffer) >= cfg.min_replay

        def learn(args):
            ts, buffer = args
            buffer, batch = replay.sample(buffer)
            batch = jax.tree.map(lambda x: jnp.reshape(x, (cfg.grad_updates_per_step, -1) + x.shape[1:]), batch)
            (ts, _), m = jax.lax.scan(parts.sgd_step, (ts, k_sgd), batch)
            return ts, buffer, jax.tree.map(jnp.mean, m)

        def wait(args):
            ts, buffer = args
            zero = jnp.zeros(())
            return ts, buffer, {"critic_loss": zero, "actor_loss": zero, "alpha_loss": zero,
                                "alpha": jnp.exp(ts.alpha_params)}

        ts, buffer, sgd_metrics = jax.lax.cond(ready, learn, wait, (ts, buffer))
        logs = {"finished": env_state.info["finished"], "sgd": sgd_metrics, "learned": ready,
                "reward": jnp.mean(transitions.reward),
                "env": jax.tree.map(jnp.mean, env_state.metrics)}
        return RunState(training=ts, env=env_state, buffer=buffer, key=key), logs

    def chunk(rs: RunState):
        return jax.lax.scan(one_step, rs, None, length=cfg.steps_per_chunk)

    return jax.jit(chunk, donate_argnums=0)


def as_int(u: types.UInt64) -> int:
    """A Brax UInt64 counter as a Python int."""
    return int(u.hi) * 2**32 + int(u.lo)


def env_steps(rs: RunState) -> int:
    return as_int(rs.training.env_steps)
