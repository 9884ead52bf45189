"""The jax.device_put_replicated bridge for brax 0.14.2's SAC."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxstep import compat


def test_replacement_stacks_each_leaf_once_per_device():
    devices = jax.local_devices()
    tree = {"a": jnp.arange(3.0), "b": (jnp.float32(2.0), jnp.ones((2, 2)))}
    out = compat.device_put_replicated(tree, devices)
    assert out["a"].shape == (len(devices), 3)
    assert out["b"][0].shape == (len(devices),)
    np.testing.assert_array_equal(np.asarray(out["b"][1][0]), np.ones((2, 2)))
    # what brax's _unpmap reads back
    np.testing.assert_array_equal(np.asarray(out["a"].addressable_shards[0].data.squeeze(0)), [0.0, 1.0, 2.0])


def test_install_only_when_missing():
    compat.install()
    assert jax.device_put_replicated is not None
    assert compat.install() is False  # already present now: left alone
