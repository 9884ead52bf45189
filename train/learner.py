"""The SAC learner, assembled from Brax's own SAC pieces: networks, replay, the jitted training step and its state.

`brax.training.agents.sac.train.train` keeps its critic, optimiser states and alpha inside and hands
back only the policy, so a real resume is impossible through it. This loop uses the same Brax parts
- `sac.networks`, `sac.losses`, `gradients.gradient_update_fn`, `replay_buffers.UniformSamplingQueue`,
`acting.actor_step`, `running_statistics` and `sac.train.TrainingState` - in the same order as
`sac.train` (actor step, normaliser update, replay insert, `grad_updates_per_step` SGD steps of
alpha, critic, actor and the Polyak target update), and exposes the whole state. No SAC maths is
written here.

On one device (`build(..., devices=1)`) everything is jitted for that device. Over several (`devices` local
devices in each of `processes` processes) it is Brax's data parallelism: `jax.pmap` over the local devices,
every leaf of the `RunState` with a leading device axis; the training state replicated, the envs and replay
buffers sharded (num_envs / shards and replay_size / shards on each), gradients and the observation
normaliser averaged over all devices by `pmap_axis_name=AXIS`, the logged metrics by `pmean`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
from brax.training import acting, gradients, replay_buffers, types
from brax.training.acme import running_statistics, specs
from brax.training.agents.sac import losses as sac_losses
from brax.training.agents.sac import networks as sac_networks
from brax.training.agents.sac.train import TrainingState
from flax import linen

from jaxstep import compat
from jaxstep.env import EnvConfig, StairClimbEnv, wrap_for_training
from jaxstep import task
from jaxstep.task import TaskConfig
from models.stairs import StairsConfig
from train import nstep
from train.config import TrainConfig

compat.install()

AXIS = "devices"  # the pmap axis of a run over several devices


class RunState(NamedTuple):
    """Everything a resume needs: networks, optimisers, alpha, counters, envs, replay buffers, key."""

    training: TrainingState
    env: Any  # brax State of the batched, wrapped environments
    buffer: Any  # replay_buffers.ReplayBufferState: online transitions (FIFO)
    demo: Any  # replay_buffers.ReplayBufferState of the demonstrations (never overwritten), or None
    key: jax.Array


@dataclasses.dataclass
class SacParts:
    """The Brax SAC components for one configuration (built once, pure functions inside)."""

    cfg: TrainConfig
    env: Any
    networks: sac_networks.SACNetworks
    make_policy: Any
    replay: replay_buffers.UniformSamplingQueue
    demo_replay: replay_buffers.UniformSamplingQueue | None  # only with cfg.demo_ratio > 0
    sgd_step: Any
    alpha_opt: Any
    policy_opt: Any
    q_opt: Any
    losses: Any = None  # (alpha, critic, actor) losses as the gradient updates take them (`sgd_gradients`)
    unflatten: Any = None  # the buffers' flat rows -> transitions (`nstep.unflatten_fn`); None unless --n-step > 1
    devices: int = 1  # local devices the state is spread over (pmap)
    processes: int = 1  # JAX processes (hosts) running the same training

    @property
    def shards(self) -> int:
        """Devices over all processes: the envs and replay buffer are split `shards` ways."""
        return self.devices * self.processes

    @property
    def axis(self) -> str | None:
        """The pmap axis the gradients and statistics are averaged over; None on one device (no pmap)."""
        return AXIS if self.shards > 1 else None

    @property
    def local_envs(self) -> int:
        """Envs on each device."""
        return self.cfg.num_envs // self.shards


def env_config(cfg: TrainConfig) -> EnvConfig:
    """The training task of `cfg` (stair heights, treads, flights, physics and start noise; eq. 2's fall reward
    and how eq. 6 pays on a flight)."""
    return EnvConfig(
        height_min=cfg.height_min,
        height_max=cfg.height_max,
        stairs=StairsConfig(n_stairs=cfg.stairs_max, tread=cfg.tread_min),
        tread_range=(cfg.tread_min, cfg.tread_max),
        stairs_range=(cfg.stairs_min, cfg.stairs_max),
        physics=cfg.physics,
        start_xy_noise=cfg.start_xy_noise,
        start_yaw_noise=cfg.start_yaw_noise,
        step=cfg.step,
        curriculum_levels=cfg.curriculum_levels,
        curriculum_height_share=cfg.curriculum_height_share,
        curriculum_full_share=cfg.curriculum_full_share,
        curriculum_per_axis=cfg.curriculum_per_axis,
        curriculum_demote_progress=cfg.curriculum_demote_progress,
        curriculum_init_level=cfg.curriculum_init_level,
        curriculum_whole_stairs=cfg.curriculum_whole_stairs,
        **focus_config(cfg),
        task=dataclasses.replace(
            TaskConfig(),
            r_fall=cfg.r_fall,
            stair_bonus=cfg.stair_bonus,
            footholds=cfg.obs_footholds,
            privileged=cfg.critic_privileged,
        ),
    )


def focus_config(cfg: TrainConfig) -> dict:
    """The EnvConfig fields of `cfg`'s focus courses (`stairs.Courses`); none without a focus share."""
    if cfg.focus_share == 0:
        return {}
    return {
        "focus_share": cfg.focus_share,
        "focus_height": (cfg.focus_height_min, cfg.focus_height_max),
        "focus_stairs": (cfg.focus_stairs_min, cfg.focus_stairs_max),
        "focus_tread": cfg.focus_treads,
    }


def make_env(cfg: TrainConfig) -> StairClimbEnv:
    return StairClimbEnv(env_config(cfg))


def obs_width(cfg: TrainConfig) -> int:
    """Width of the env's observation, the critic's input: the actor's (`actor_width`), and the course after
    it with `cfg.critic_privileged`."""
    return task.obs_size(cfg.obs_footholds, cfg.critic_privileged)


def actor_width(cfg: TrainConfig) -> int:
    """Width of the actor's input, the first columns of the observation (of every exported policy's)."""
    return task.obs_size(cfg.obs_footholds)


def policy_input(cfg: TrainConfig, obs):
    """The observation in the frame the networks read (`task.policy_input` with `cfg.obs_frame` on the actor's
    columns; the critic's course after them, with `cfg.critic_privileged`, as it is)."""
    n = actor_width(cfg)
    seen = task.policy_input(obs[..., :n], cfg.obs_frame, cfg.goal_horizon, cfg.goal_rise_cap)
    return jnp.concatenate([seen, obs[..., n:]], axis=-1) if cfg.critic_privileged else seen


def update_normalizer(cfg: TrainConfig, normalizer_params, obs, axis: str | None = None):
    """Brax's running statistics, over the networks' input (`policy_input`); over every device of the pmap
    axis `axis` (None: this one)."""
    return running_statistics.update(normalizer_params, policy_input(cfg, obs), pmap_axis_name=axis)


def make_networks(cfg: TrainConfig, action_size: int) -> sac_networks.SACNetworks:
    """Actor and critic: `cfg.layers` hidden layers of `cfg.hidden` (the critic's of `cfg.critic_hidden`
    when set), ReLU (paper section 3.5); LayerNorm in the critic with `cfg.critic_layer_norm`. Both read the
    observation in `cfg.obs_frame`, normalised; with `cfg.critic_privileged` the actor reads its first
    `actor_width` columns and the critic the course after them too (an asymmetric actor-critic)."""
    n_actor = actor_width(cfg)

    def preprocess(obs, normalizer_params):
        return running_statistics.normalize(policy_input(cfg, obs), normalizer_params)

    def preprocess_actor(obs, normalizer_params):
        return preprocess(obs, normalizer_params)[..., :n_actor]

    def networks(width: int, obs_size: int, prep) -> sac_networks.SACNetworks:
        return sac_networks.make_sac_networks(
            observation_size=obs_size,
            action_size=action_size,
            preprocess_observations_fn=prep,
            hidden_layer_sizes=(width,) * cfg.layers,
            activation=linen.relu,
            q_network_layer_norm=cfg.critic_layer_norm,
        )

    nets = networks(cfg.hidden, n_actor, preprocess_actor)
    if cfg.critic_width == cfg.hidden and not cfg.critic_privileged:
        return nets
    return dataclasses.replace(nets, q_network=networks(cfg.critic_width, obs_width(cfg), preprocess).q_network)


def demo_policy(cfg: TrainConfig):
    """The scripted crawls of `cfg.demo_policies`, side by side over the envs (`eval.baseline.SplitDemo`);
    the edge-aware crawl is told the risers of each episode's course."""
    from eval import baseline

    layout = env_config(cfg).stairs
    crawls = {"baseline": baseline.BaselinePolicy, "edge-aware": lambda: baseline.EdgeAwareCrawl(stairs_cfg=layout)}
    return baseline.SplitDemo(tuple(crawls[n]() for n in cfg.demo_policies.split(",") if n))


def build(
    cfg: TrainConfig, base_env: StairClimbEnv | None = None, with_env: bool = True, devices: int = 1, processes: int = 1
) -> SacParts:
    """The SAC parts of `cfg`; `with_env=False` leaves out the MJX env (`parts.env` is None) for a run
    whose envs step elsewhere (`--backend cpu`). Over `devices` local devices x `processes` processes (more
    than one in all: pmapped, see the module's doc) each device holds 1 / shards of the envs and the replay
    buffer and draws 1 / shards of every batch."""
    shards = devices * processes
    axis = AXIS if shards > 1 else None
    env = wrap_for_training(base_env or make_env(cfg)) if with_env else None
    obs_size = obs_width(cfg)
    nets = make_networks(cfg, task.ACTION_SIZE)
    alpha_opt = optax.adam(learning_rate=3e-4)  # as sac.train
    policy_opt = optax.adam(learning_rate=cfg.actor_lr)
    q_opt = optax.adam(learning_rate=cfg.learning_rate)
    dummy_obs = jnp.zeros((obs_size,))
    dummy = types.Transition(
        observation=dummy_obs,
        action=jnp.zeros((task.ACTION_SIZE,)),
        reward=0.0,
        discount=0.0,
        next_observation=dummy_obs,
        extras={"state_extras": {"truncation": 0.0}, "policy_extras": {}},
    )
    replay = replay_buffers.UniformSamplingQueue(
        max_replay_size=cfg.replay_size // shards,
        dummy_data_sample=dummy,
        sample_batch_size=draw_sizes(cfg, shards)[0],
    )
    demo_replay = None
    if cfg.demo_ratio > 0:
        demo_replay = replay_buffers.UniformSamplingQueue(
            max_replay_size=cfg.demo_steps * cfg.num_envs // shards,
            dummy_data_sample=dummy,
            sample_batch_size=draw_sizes(cfg, shards)[1],
        )
    alpha_loss, critic_loss, actor_loss = sac_losses.make_losses(
        sac_network=nets, reward_scaling=cfg.reward_scaling, discounting=cfg.discounting, action_size=task.ACTION_SIZE
    )
    anchor = anchor_actor(cfg, nets) if cfg.bc_weight > 0 else None
    losses = (
        retargeted_alpha_loss(alpha_loss, cfg.target_entropy),
        critic_loss,
        anchored_actor_loss(actor_loss, nets, anchor),
    )
    alpha_update = gradients.gradient_update_fn(losses[0], alpha_opt, pmap_axis_name=axis)
    critic_update = gradients.gradient_update_fn(losses[1], q_opt, pmap_axis_name=axis)
    actor_update = gradients.gradient_update_fn(losses[2], policy_opt, pmap_axis_name=axis, has_aux=True)

    def sgd_step(carry, transitions):
        ts, key = carry
        key, k_alpha, k_critic, k_actor = jax.random.split(key, 4)
        if cfg.fixed_alpha:  # static: no temperature to tune (its loss is logged as 0)
            alpha = jnp.float32(cfg.fixed_alpha)
            a_loss, alpha_params, alpha_state = jnp.zeros(()), ts.alpha_params, ts.alpha_optimizer_state
        else:
            a_loss, alpha_params, alpha_state = alpha_update(
                ts.alpha_params,
                ts.policy_params,
                ts.normalizer_params,
                transitions,
                k_alpha,
                optimizer_state=ts.alpha_optimizer_state,
            )
            alpha = jnp.exp(ts.alpha_params)
        c_loss, q_params, q_state = critic_update(
            ts.q_params,
            ts.policy_params,
            ts.normalizer_params,
            ts.target_q_params,
            alpha,
            transitions,
            k_critic,
            optimizer_state=ts.q_optimizer_state,
        )
        (p_loss, bc_gap), policy_params, policy_state = actor_update(
            ts.policy_params,
            ts.normalizer_params,
            ts.q_params,
            alpha,
            transitions,
            k_actor,
            bc_weight(cfg, ts.gradient_steps),
            optimizer_state=ts.policy_optimizer_state,
        )
        if cfg.actor_hold:  # static: the first `actor_hold` updates keep the actor and alpha
            # The actor's Adam moments go on learning its gradients' scale, so that its first free updates are
            # not Adam's cold start (steps of the full rate along the gradient's sign) against a young critic.
            held = actor_held(ts.gradient_steps, cfg.actor_hold)
            policy_params, alpha_params, alpha_state = jax.tree.map(
                lambda old, new: jnp.where(held, old, new),
                (ts.policy_params, ts.alpha_params, ts.alpha_optimizer_state),
                (policy_params, alpha_params, alpha_state),
            )
        if cfg.fixed_alpha:  # after the hold, so that a resumed state's own alpha gives way to the flag's
            alpha_params = jnp.log(alpha)
        target = jax.tree.map(lambda x, y: x * (1 - cfg.tau) + y * cfg.tau, ts.target_q_params, q_params)
        ts = ts.replace(
            policy_optimizer_state=policy_state,
            policy_params=policy_params,
            q_optimizer_state=q_state,
            q_params=q_params,
            target_q_params=target,
            gradient_steps=ts.gradient_steps + 1,
            alpha_optimizer_state=alpha_state,
            alpha_params=alpha_params,
        )
        metrics = {
            "critic_loss": c_loss,
            "actor_loss": p_loss,
            "alpha_loss": a_loss,
            "alpha": jnp.exp(alpha_params),
            "bc_gap": bc_gap,
        }
        return (ts, key), metrics

    return SacParts(
        cfg=cfg,
        env=env,
        networks=nets,
        make_policy=sac_networks.make_inference_fn(nets),
        replay=replay,
        demo_replay=demo_replay,
        sgd_step=sgd_step,
        alpha_opt=alpha_opt,
        policy_opt=policy_opt,
        q_opt=q_opt,
        losses=losses,
        unflatten=nstep.unflatten_fn(dummy) if cfg.n_step > 1 else None,
        devices=devices,
        processes=processes,
    )


def sgd_gradients(parts: SacParts, ts: TrainingState, transitions, key):
    """The gradients of the first of `sgd_step`'s updates on the batch `transitions` [batch, ...] (on this device:
    its share of the batch): {"alpha", "critic", "actor"} from the losses and keys of `sgd_step`, through
    Brax's `gradients.loss_and_pgrad` (averaged over the devices with `pmap_axis_name`, as the updates are).
    Inside a pmap over `AXIS` where `parts.axis` is set."""
    cfg = parts.cfg
    alpha_loss, critic_loss, actor_loss = parts.losses
    _, k_alpha, k_critic, k_actor = jax.random.split(key, 4)
    alpha = jnp.exp(ts.alpha_params) if not cfg.fixed_alpha else jnp.float32(cfg.fixed_alpha)
    grads = {
        "critic": gradients.loss_and_pgrad(critic_loss, parts.axis)(
            ts.q_params, ts.policy_params, ts.normalizer_params, ts.target_q_params, alpha, transitions, k_critic
        )[1],
        "actor": gradients.loss_and_pgrad(actor_loss, parts.axis, has_aux=True)(
            ts.policy_params,
            ts.normalizer_params,
            ts.q_params,
            alpha,
            transitions,
            k_actor,
            bc_weight(cfg, ts.gradient_steps),
        )[1],
    }
    if not cfg.fixed_alpha:
        grads["alpha"] = gradients.loss_and_pgrad(alpha_loss, parts.axis)(
            ts.alpha_params, ts.policy_params, ts.normalizer_params, transitions, k_alpha
        )[1]
    return grads


BRAX_TARGET_ENTROPY = -0.5  # [nats per action dimension] the target of brax.training.agents.sac.losses' alpha loss


def retargeted_alpha_loss(alpha_loss, target_entropy: float):
    """Brax's alpha loss, mean(alpha * sg(-log pi - T0)) with T0 = -0.5 x |A|, moved to the target
    `target_entropy` x |A| [nats]: the two differ by alpha x (T0 - T), so the gradient of log alpha then
    steers the policy's entropy estimate towards T. Brax's own loss where `target_entropy` is its -0.5."""
    if target_entropy == BRAX_TARGET_ENTROPY:
        return alpha_loss
    shift = (BRAX_TARGET_ENTROPY - target_entropy) * task.ACTION_SIZE

    def loss(log_alpha, policy_params, normalizer_params, transitions, key):
        return alpha_loss(log_alpha, policy_params, normalizer_params, transitions, key) + jnp.exp(log_alpha) * shift

    return loss


def fresh_normalizer(cfg: TrainConfig):
    """Brax's running statistics of the observation, before any is seen. Its `std_eps` is a float32 array, as
    a restored checkpoint holds it (Brax's default is a Python float), so that a run and its resume trace the
    same training step."""
    state = running_statistics.init_state(specs.Array((obs_width(cfg),), jnp.dtype("float32")))
    return state.replace(std_eps=jnp.float32(state.std_eps))


def anchor_actor(cfg: TrainConfig, nets: sac_networks.SACNetworks):
    """(normalizer_params, policy_params) of `cfg.init_policy`'s actor, the anchor of `anchored_actor_loss`."""
    from train.export import actor_from_file

    policy_params, norm = actor_from_file(nets.policy_network.init(jax.random.PRNGKey(0)), fresh_normalizer(cfg), cfg)
    return norm, policy_params


def anchored_actor_loss(actor_loss, nets: sac_networks.SACNetworks, anchor):
    """Brax's SAC actor loss plus `weight` x the mean squared distance (summed over the action's components) of
    the actor's mean action from the anchor actor's on the batch's observations (TD3+BC's behaviour cloning,
    towards a loaded policy): fn(..., key, weight) -> (loss, distance). `anchor`: (normalizer_params,
    policy_params), or None (the loss is Brax's, the distance 0)."""

    def loss(policy_params, normalizer_params, q_params, alpha, transitions, key, weight):
        sac = actor_loss(policy_params, normalizer_params, q_params, alpha, transitions, key)
        if anchor is None:
            return sac, jnp.zeros(())
        mode = nets.parametric_action_distribution.mode
        own = mode(nets.policy_network.apply(normalizer_params, policy_params, transitions.observation))
        ref = mode(nets.policy_network.apply(*anchor, transitions.observation))
        gap = jnp.mean(jnp.sum(jnp.square(own - ref), axis=-1))
        return sac + weight * gap, gap

    return loss


def bc_weight(cfg: TrainConfig, gradient_steps: types.UInt64) -> jax.Array:
    """`cfg.bc_weight`, falling linearly to 0 over the `cfg.bc_decay` updates after the actor hold (0: it stays)."""
    if not cfg.bc_decay:
        return jnp.float32(cfg.bc_weight)
    free = gradient_steps.lo.astype(jnp.float32) + 2.0**32 * gradient_steps.hi.astype(jnp.float32) - cfg.actor_hold
    return cfg.bc_weight * jnp.clip(1.0 - free / cfg.bc_decay, 0.0, 1.0)


def actor_held(gradient_steps: types.UInt64, hold: int) -> jax.Array:
    """Whether an update at `gradient_steps` (updates so far) is one of the first `hold`: bool scalar."""
    return (gradient_steps.hi == 0) & (gradient_steps.lo < hold)


def init_state(parts: SacParts, seed: int, env_state=None) -> RunState:
    """Fresh networks (as sac.train's `_init_training_state`), envs and buffer; over several devices the
    training state replicated, the envs and buffers sharded (`sharded_state`).
    `env_state`: the envs' first state where they step outside JAX (the CPU backend: observations)."""
    key = jax.random.PRNGKey(seed)
    key, k_policy, k_q, k_env, k_buffer, k_demo = jax.random.split(key, 6)
    log_alpha = jnp.asarray(math.log(parts.cfg.fixed_alpha or parts.cfg.init_alpha), dtype=jnp.float32)
    policy_params = parts.networks.policy_network.init(k_policy)
    q_params = parts.networks.q_network.init(k_q)
    ts = TrainingState(
        policy_optimizer_state=parts.policy_opt.init(policy_params),
        policy_params=policy_params,
        q_optimizer_state=parts.q_opt.init(q_params),
        q_params=q_params,
        target_q_params=jax.tree.map(jnp.copy, q_params),  # own buffers: the chunk donates its input
        gradient_steps=types.UInt64(hi=0, lo=0),
        env_steps=types.UInt64(hi=0, lo=0),
        alpha_optimizer_state=parts.alpha_opt.init(log_alpha),
        alpha_params=log_alpha,
        normalizer_params=fresh_normalizer(parts.cfg),
    )
    if parts.axis is not None:
        assert env_state is None, "several devices: the envs are MJX's"
        return sharded_state(parts, ts, key, k_env, k_buffer, k_demo)
    if env_state is None:
        env_state = jax.jit(parts.env.reset)(jax.random.split(k_env, parts.cfg.num_envs))
    demo = parts.demo_replay.init(k_demo) if parts.demo_replay is not None else None
    return RunState(training=ts, env=env_state, buffer=parts.replay.init(k_buffer), demo=demo, key=key)


def local_devices(parts: SacParts) -> list | None:
    """The devices of this process that the pmap runs on; None where they are all of them (pmap's default, which
    over several processes spans every process's devices)."""
    if parts.devices == jax.local_device_count():
        return None
    return jax.local_devices()[: parts.devices]


def replicate(parts: SacParts, tree):
    """`tree` copied onto each of `local_devices` (leading axis: the device), as Brax's replicated state;
    `tree` itself on one device."""
    if parts.axis is None:
        return tree
    n = parts.devices
    stacked = jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + jnp.shape(x)), tree)
    return jax.pmap(lambda x: x, axis_name=AXIS, devices=local_devices(parts))(stacked)


def unreplicate(parts: SacParts, tree):
    """Device 0's copy of a replicated `tree` (as Brax's `_unpmap`); `tree` itself on one device."""
    if parts.axis is None:
        return tree
    return jax.tree.map(lambda x: x.addressable_shards[0].data.squeeze(0), tree)


def device_keys(parts: SacParts, key, count: int):
    """`count` keys split from `key` for each shard of all processes, this process's:
    [devices, count, 2] (`count` 0: [devices, 2], a key each). Shard-major, so env i of the run gets the
    i-th of `split(key, num_envs)` as on one device."""
    keys = jax.random.split(key, parts.shards * max(count, 1))
    keys = jnp.reshape(keys, (parts.processes, parts.devices) + ((count,) if count else ()) + keys.shape[1:])
    return keys[jax.process_index() if parts.processes > 1 else 0]


def sharded_state(parts: SacParts, ts: TrainingState, key, k_env, k_buffer, k_demo) -> RunState:
    """The `RunState` over several devices: `ts` replicated, each device's envs (reset), replay buffer, demo
    buffer and PRNG key its own (every leaf: [devices, ...]). Every pmap names `AXIS`, so that the leaves' sharding
    is the chunk's own (another mesh axis name would make its second call compile again)."""
    pmap = functools.partial(jax.pmap, axis_name=AXIS, devices=local_devices(parts))
    env = pmap(parts.env.reset)(device_keys(parts, k_env, parts.local_envs))
    buffer = pmap(parts.replay.init)(device_keys(parts, k_buffer, 0))
    demo = pmap(parts.demo_replay.init)(device_keys(parts, k_demo, 0)) if parts.demo_replay is not None else None
    return RunState(
        training=replicate(parts, ts),
        env=env,
        buffer=buffer,
        demo=demo,
        key=pmap(lambda k: k)(device_keys(parts, key, 0)),
    )


def merge_device_logs(logs: dict) -> dict:
    """The logs of a pmapped chunk ([device, step, ...]) as one device's ([step, ...]), on the host: the
    per-env arrays ("finished", "level") side by side, device-major (env i as on one device), the rest (averaged
    over the devices in the chunk) device 0's."""

    def per_env(x):
        x = np.asarray(x)
        return np.moveaxis(x, 0, 1).reshape((x.shape[1], -1) + x.shape[3:])

    merged = {k: jax.tree.map(lambda x: np.asarray(x)[0], v) for k, v in logs.items()}
    merged.update(finished=jax.tree.map(per_env, logs["finished"]), level=per_env(logs["level"]))
    return merged


def store_demonstrations(parts: SacParts, rs: RunState, transitions) -> RunState:
    """Demonstration transitions into the normaliser and into the demo buffer (or, without one, the
    online replay buffer)."""
    ts = rs.training.replace(
        normalizer_params=update_normalizer(
            parts.cfg, rs.training.normalizer_params, transitions.observation, parts.axis
        )
    )
    if parts.demo_replay is not None:
        return rs._replace(training=ts, demo=parts.demo_replay.insert(rs.demo, transitions))
    return rs._replace(training=ts, buffer=parts.replay.insert(rs.buffer, transitions))


def make_prefill(parts: SacParts, demo, steps: int):
    """jit(run_state) -> run_state with `steps` batched env steps of the scripted policy `demo`
    (`demo.actions(obs, episode_step, (tread, steps))`) stored by `store_demonstrations`, through Brax's
    `acting.actor_step`; the envs are then reset, so no training episode starts mid-demonstration. Over several
    devices pmapped: each device's envs demonstrate (`demo` split over them)."""
    env = parts.env

    def one_step(rs: RunState, _):
        key, k_act = jax.random.split(rs.key)
        info = rs.env.info
        steps_in_episode, course = info["ep_steps"], (info["tread"], info["stairs"])

        def policy(obs, _key):
            return demo.actions(obs, steps_in_episode, course), {}

        env_state, transitions = acting.actor_step(env, rs.env, policy, k_act, extra_fields=("truncation",))
        return store_demonstrations(parts, rs._replace(env=env_state, key=key), transitions), None

    def prefill(rs: RunState):
        rs, _ = jax.lax.scan(one_step, rs, None, length=steps)
        key, k_env = jax.random.split(rs.key)
        return rs._replace(env=env.reset(jax.random.split(k_env, parts.local_envs)), key=key)

    if parts.axis is not None:
        return jax.pmap(prefill, axis_name=AXIS, devices=local_devices(parts))
    return jax.jit(prefill)


def draw(parts: SacParts, replay, buffer, batch: int):
    """(buffer, transitions): `batch` transitions from `replay`'s state `buffer`; with `cfg.n_step` > 1, n-step
    transitions (`nstep`) over this device's envs."""
    n = parts.cfg.n_step
    if n == 1:
        return replay.sample(buffer)
    buffer, chains = nstep.sample(buffer, parts.unflatten, batch, n, parts.local_envs)
    return buffer, nstep.fold(chains, parts.cfg.discounting)


def draw_sizes(cfg: TrainConfig, shards: int) -> tuple[int, int]:
    """(online, demo): transitions one device draws from each buffer per batched step, for all
    `grad_updates_per_step` updates (each batch holds `cfg.demo_batch` demonstrations)."""
    updates = cfg.grad_updates_per_step
    return (cfg.batch_size - cfg.demo_batch) * updates // shards, cfg.demo_batch * updates // shards


def draw_batches(parts: SacParts, buffer, demo):
    """(buffer, demo, batches): `grad_updates_per_step` batches of `batch_size` transitions, leading
    axis the update; with a demo buffer, each batch holds `cfg.demo_batch` demonstrations."""
    cfg = parts.cfg
    updates = cfg.grad_updates_per_step

    def per_update(batch):
        return jax.tree.map(lambda x: jnp.reshape(x, (updates, -1) + x.shape[1:]), batch)

    online, demos = draw_sizes(cfg, parts.shards)
    buffer, batch = draw(parts, parts.replay, buffer, online)
    batch = per_update(batch)
    if parts.demo_replay is not None:
        demo, demo_batch = draw(parts, parts.demo_replay, demo, demos)
        batch = jax.tree.map(lambda a, b: jnp.concatenate([a, b], axis=1), batch, per_update(demo_batch))
    return buffer, demo, batch


def update(parts: SacParts, ts: TrainingState, buffer, demo, key):
    """`grad_updates_per_step` SGD steps on batches drawn from the buffers (`draw_batches`).
    Returns (training_state, buffer, demo, mean SGD metrics)."""
    buffer, demo, batch = draw_batches(parts, buffer, demo)
    (ts, _), m = jax.lax.scan(parts.sgd_step, (ts, key), batch)
    return ts, buffer, demo, jax.tree.map(jnp.mean, m)


def observe(parts: SacParts, rs: RunState, transitions) -> RunState:
    """One batched env step's transitions into the normaliser and the replay buffer."""
    ts = rs.training.replace(
        normalizer_params=update_normalizer(
            parts.cfg, rs.training.normalizer_params, transitions.observation, parts.axis
        ),
        env_steps=rs.training.env_steps + parts.cfg.num_envs,
    )  # all devices' steps, as Brax's sac.train counts
    return rs._replace(training=ts, buffer=parts.replay.insert(rs.buffer, transitions))


def learn(parts: SacParts, rs: RunState, key):
    """`grad_updates_per_step` SGD steps once the buffer holds `min_replay` transitions (over several devices: all
    their buffers, which fill alike). Returns (run_state, sgd_metrics, learned)."""
    ready = parts.replay.size(rs.buffer) * parts.shards >= parts.cfg.min_replay

    def go(args):
        return update(parts, *args, key)

    def wait(args):
        ts, buffer, demo = args
        zero = jnp.zeros(())
        return (
            ts,
            buffer,
            demo,
            {
                "critic_loss": zero,
                "actor_loss": zero,
                "alpha_loss": zero,
                "alpha": jnp.exp(ts.alpha_params),
                "bc_gap": zero,
            },
        )

    ts, buffer, demo, sgd_metrics = jax.lax.cond(ready, go, wait, (rs.training, rs.buffer, rs.demo))
    return rs._replace(training=ts, buffer=buffer, demo=demo), sgd_metrics, ready


def observe_and_learn(parts: SacParts, rs: RunState, transitions, key):
    """`observe`, then `learn` (the order of Brax's `sac.train`). Returns (run_state, sgd_metrics, learned)."""
    return learn(parts, observe(parts, rs, transitions), key)


def make_chunk(parts: SacParts):
    """jit(run_state) -> (run_state, logs): `steps_per_chunk` batched env steps, each followed by
    `observe_and_learn`. Over several devices pmapped, the metrics averaged over the devices and the logs
    merged on the host (`merge_device_logs`), so that they read as one device's."""
    cfg, env, axis = parts.cfg, parts.env, parts.axis

    def one_step(rs: RunState, _):
        key, k_act, k_sgd = jax.random.split(rs.key, 3)
        ts = rs.training
        policy = parts.make_policy((ts.normalizer_params, ts.policy_params))
        env_state, transitions = acting.actor_step(env, rs.env, policy, k_act, extra_fields=("truncation",))
        rs, sgd_metrics, ready = observe_and_learn(parts, rs._replace(env=env_state, key=key), transitions, k_sgd)
        means = {
            "sgd": sgd_metrics,
            "reward": jnp.mean(transitions.reward),
            "env": jax.tree.map(jnp.mean, env_state.metrics),
        }
        if axis is not None:
            means = jax.lax.pmean(means, axis_name=axis)
        logs = {
            "finished": env_state.info["finished"],
            "learned": ready,
            "level": env_state.info.get("levels", env_state.info.get("level", jnp.zeros(parts.local_envs))),
            **means,
        }
        return rs, logs

    def chunk(rs: RunState):
        return jax.lax.scan(one_step, rs, None, length=cfg.steps_per_chunk)

    if axis is None:
        return jax.jit(chunk, donate_argnums=0)
    pchunk = jax.pmap(chunk, axis_name=AXIS, devices=local_devices(parts), donate_argnums=0)

    def merged(rs: RunState):
        rs, logs = pchunk(rs)
        return rs, merge_device_logs(logs)

    return merged


def as_int(u: types.UInt64) -> int:
    """A Brax UInt64 counter (replicated over devices: device 0's) as a Python int."""
    return int(np.ravel(u.hi)[0]) * 2**32 + int(np.ravel(u.lo)[0])


def env_steps(rs: RunState) -> int:
    return as_int(rs.training.env_steps)


# --- the CPU backend: envs step in worker processes (train.cpu_envs), the learner stays jitted ----------


def cpu_transitions(obs, actions, out) -> types.Transition:
    """Brax transitions of one batched step of `train.cpu_envs.CpuEnvPool` (as `acting.actor_step`)."""
    f32 = jnp.float32
    return types.Transition(
        observation=jnp.asarray(obs, f32),
        action=jnp.asarray(actions, f32),
        reward=jnp.asarray(out.reward, f32),
        discount=jnp.asarray(1.0 - out.done, f32),
        next_observation=jnp.asarray(out.obs, f32),
        extras={"state_extras": {"truncation": jnp.asarray(out.truncation, f32)}, "policy_extras": {}},
    )


def make_cpu_prefill(parts: SacParts, pool, demo, steps: int):
    """As `make_prefill`, with the envs of `pool` (a `CpuEnvPool`); `demo.actions` runs in NumPy. The envs are
    then reset at the curriculum levels they started at, as `make_prefill` resets them at fresh initial levels:
    the demonstrations' episodes do not move the levels."""
    store = jax.jit(lambda rs, tr: store_demonstrations(parts, rs, tr), donate_argnums=0)

    def prefill(rs: RunState) -> RunState:
        start = pool.level.copy()
        obs = np.asarray(rs.env)
        for _ in range(steps):
            actions = np.asarray(demo.actions(obs, pool.ep_steps, pool.course.T), dtype=np.float32)
            out = pool.step(actions)
            rs = store(rs, cpu_transitions(obs, actions, out))
            obs = out.obs
        return rs._replace(env=jnp.asarray(pool.reset(start), jnp.float32))

    return prefill


def make_cpu_chunk(parts: SacParts, pool):
    """run_state -> (run_state, logs) as `make_chunk`, with the envs of `pool` stepping on the host
    between a jitted policy step and the jitted learner; `run_state.env` holds the envs' current
    observations. With `cfg.overlap`, each batched step's SGD updates run (JAX dispatches them
    asynchronously) while the workers step, so they draw from the buffer before that step's
    transitions arrive; without it, as `make_chunk`: `observe`, then `learn`, after the step."""
    cfg = parts.cfg

    @jax.jit
    def act(ts, obs, key):
        return parts.make_policy((ts.normalizer_params, ts.policy_params))(obs, key)[0]

    learn_now = jax.jit(lambda rs, key: learn(parts, rs, key), donate_argnums=0)
    store = jax.jit(lambda rs, tr: observe(parts, rs, tr), donate_argnums=0)

    def chunk(rs: RunState):
        logs = []
        for _ in range(cfg.steps_per_chunk):
            key, k_act, k_sgd = jax.random.split(rs.key, 3)
            obs = np.asarray(rs.env)  # a host copy: `learn_now` donates rs, rs.env included
            actions = np.asarray(act(rs.training, obs, k_act))
            rs = rs._replace(key=key)
            pool.send(actions)
            if cfg.overlap:
                rs, sgd_metrics, ready = learn_now(rs, k_sgd)  # returns at once; runs while the workers step
            out = pool.recv()
            transitions = cpu_transitions(obs, actions, out)
            rs = store(rs._replace(env=jnp.asarray(out.obs, jnp.float32)), transitions)  # own buffer: rs is donated
            if not cfg.overlap:
                rs, sgd_metrics, ready = learn_now(rs, k_sgd)
            logs.append(
                {
                    "finished": out.finished,
                    "sgd": sgd_metrics,
                    "learned": ready,
                    "reward": np.mean(out.reward),
                    "level": out.level,
                    "env": {k: np.mean(v) for k, v in out.metrics.items()},
                }
            )
        return rs, jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *logs)

    return chunk
