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


def test_install_only_when_missing(monkeypatch):
    monkeypatch.delattr(jax, "device_put_replicated", raising=False)  # as in JAX >= 0.10 (or an earlier install())
    assert compat.install() is True
    assert jax.device_put_replicated is compat.device_put_replicated
    assert compat.install() is False  # already present now: left alone
    native = object()
    monkeypatch.setattr(jax, "device_put_replicated", native, raising=False)
    assert compat.install() is False and jax.device_put_replicated is native  # a JAX that has it keeps its own


def test_the_warp_notice_of_an_mjx_import_is_off_stdout_and_other_output_stays():
    import subprocess
    import sys

    from tests.test_train import ROOT

    code = "import jaxstep.env; print('after')"
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout == "after\n" and "warp" not in res.stderr
    assert compat.drop_lines("Failed to import warp: x\nkept\nFailed to import mujoco_warp: y\nalso kept") == (
        "kept\nalso kept"
    )
