"""Compatibility shims for the pinned stack, kept in one place.

brax 0.14.2's SAC (`brax.training.agents.sac.train._init_training_state`) replicates its training
state with `jax.device_put_replicated`, which JAX removed in 0.10 (brax issue #671: accessing it
raises `AttributeError: jax.device_put_replicated is deprecated`). On the GPU machine only the
preinstalled jax 0.11.2 is usable, so rather than pin an old JAX we install JAX's documented drop-in
replacement (`jax.device_put` of the value stacked once per device, with a `NamedSharding` over a
1-D mesh of the devices), and only when the attribute is missing.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def device_put_replicated(x, devices):
    """Replicates pytree `x` over `devices`: each leaf gets a new leading axis of len(devices)."""
    devices = list(devices)
    sharding = NamedSharding(Mesh(np.array(devices), ("replica",)), PartitionSpec("replica"))
    return jax.tree.map(lambda y: jax.device_put(jnp.stack([jnp.asarray(y)] * len(devices)), sharding), x)


def install() -> bool:
    """Installs `device_put_replicated` on the `jax` module if missing; True if it was installed."""
    try:
        getattr(jax, "device_put_replicated")
        return False
    except AttributeError:
        jax.device_put_replicated = device_put_replicated
        return True
