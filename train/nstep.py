"""n-step transitions drawn from Brax's replay buffer, for Brax's own SAC critic loss.

`replay_buffers.UniformSamplingQueue` keeps its rows in the order they were inserted, and every insert is one
batched env step of `stride` envs (on a device: its share). Row `i + k * stride` is therefore the same env `k`
batched steps after row `i`. `sample` draws `n` such successive rows and `fold` turns them into one transition
whose reward is the discounted sum of the chain and whose discount carries `discounting ** (m - 1)` for a chain
of `m` steps, so that Brax's target `reward + discount * discounting * V(next_observation)` is the n-step target
(the entropy of the intermediate steps is left out, as in FastSAC and FastTD3's n-step buffers).

A chain stops after a step that ends its episode (discount 0: its reward is kept, nothing is bootstrapped),
before a step that the time limit cut (truncation: Brax masks those out, so the chain ends on the step before,
whose next observation is sound), and wherever a row's next observation is not the following row's observation
(an env reset without either flag: after the demonstrations, or on a CPU resume).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.training import types
from jax.flatten_util import ravel_pytree


def unflatten_fn(dummy: types.Transition):
    """Rows of the buffer's flat data [k, size] -> a batch of transitions (as the buffer's own unflatten)."""
    return jax.vmap(ravel_pytree(dummy)[1])


def sample(buffer_state, unflatten, batch: int, n: int, stride: int):
    """(buffer_state, chains): `batch` chains of `n` successive transitions of one env, leaves [batch, n, ...],
    uniformly over the chains that lie wholly in the buffer (its newest `n - 1` batched steps start none).
    The buffer's key advances as in `UniformSamplingQueue.sample`."""
    key, k = jax.random.split(buffer_state.key)
    last = buffer_state.insert_position - (n - 1) * stride
    start = jax.random.randint(k, (batch,), minval=buffer_state.sample_position, maxval=last)
    rows = start[:, None] + stride * jnp.arange(n)[None, :]
    flat = jnp.take(buffer_state.data, rows.reshape(-1), axis=0, mode="wrap")
    chains = jax.tree.map(lambda x: x.reshape((batch, n) + x.shape[1:]), unflatten(flat))
    return buffer_state.replace(key=key), chains


def fold(chains: types.Transition, discounting: float) -> types.Transition:
    """Chains [batch, n, ...] -> n-step transitions [batch, ...] (see the module's doc); n = 1 returns them as
    they are."""
    truncation = chains.extras["state_extras"]["truncation"]  # [batch, n]
    joined = jnp.all(chains.next_observation[:, :-1] == chains.observation[:, 1:], axis=-1)
    goes_on = chains.discount[:, :-1] * (1.0 - truncation[:, :-1]) * joined * (1.0 - truncation[:, 1:])
    first = jnp.ones_like(chains.discount[:, :1])
    kept = jnp.cumprod(jnp.concatenate([first, goes_on], axis=1), axis=1)  # the steps summed, [batch, n]
    n = kept.shape[1]
    powers = discounting ** jnp.arange(n, dtype=kept.dtype)
    last = jnp.sum(kept, axis=1).astype(jnp.int32) - 1  # the chain's last step, [batch]
    at_last = jax.vmap(lambda x, i: x[i])
    return types.Transition(
        observation=chains.observation[:, 0],
        action=chains.action[:, 0],
        reward=jnp.sum(kept * powers * chains.reward, axis=1),
        discount=powers[last] * at_last(chains.discount, last),
        next_observation=at_last(chains.next_observation, last),
        extras={"state_extras": {"truncation": truncation[:, 0]}, "policy_extras": {}},
    )
