"""Compatibility shims for the pinned stack, kept in one place (JAX is imported only where it is used).

brax 0.14.2's SAC (`brax.training.agents.sac.train._init_training_state`) replicates its training
state with `jax.device_put_replicated`, which JAX removed in 0.10 (brax issue #671: accessing it
raises `AttributeError: jax.device_put_replicated is deprecated`). On the GPU machine only the
preinstalled jax 0.11.2 is usable, so rather than pin an old JAX we install JAX's documented drop-in
replacement (`jax.device_put` of the value stacked once per device, with a `NamedSharding` over a
1-D mesh of the devices), and only when the attribute is missing.

MuJoCo's `mujoco.mjx.warp` (imported by every `from mujoco import mjx`) prints `Failed to import warp: ...`
and `Failed to import mujoco_warp: ...` on stdout where the optional Warp backend is not installed; this
project runs MJX's JAX backend only, and its tools print JSON on stdout. `quiet_warp_notice` drops
those two lines (and only them) from that module's import; `jaxstep/__init__.py` installs it.
"""

from __future__ import annotations

import contextlib
import importlib.abc
import importlib.machinery
import io
import sys

WARP_MODULE = "mujoco.mjx.warp"
WARP_NOTICES = ("Failed to import warp:", "Failed to import mujoco_warp:")  # what WARP_MODULE prints without Warp


def device_put_replicated(x, devices):
    """Replicates pytree `x` over `devices`: each leaf gets a new leading axis of len(devices)."""
    import jax
    import jax.numpy as jnp
    import numpy as np
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    devices = list(devices)
    sharding = NamedSharding(Mesh(np.array(devices), ("replica",)), PartitionSpec("replica"))
    return jax.tree.map(lambda y: jax.device_put(jnp.stack([jnp.asarray(y)] * len(devices)), sharding), x)


def install() -> bool:
    """Installs `device_put_replicated` on the `jax` module if missing; True if it was installed."""
    import jax

    try:
        getattr(jax, "device_put_replicated")
        return False
    except AttributeError:
        jax.device_put_replicated = device_put_replicated
        return True


def drop_lines(text: str, prefixes=WARP_NOTICES) -> str:
    """`text` without its lines that start with one of `prefixes`."""
    return "".join(line for line in text.splitlines(keepends=True) if not line.startswith(tuple(prefixes)))


class _QuietLoader(importlib.abc.Loader):
    """Runs `loader`'s module with stdout captured, then passes on all of it but the `WARP_NOTICES` lines."""

    def __init__(self, loader):
        self.loader = loader

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module):
        buf, stdout = io.StringIO(), sys.stdout
        try:
            with contextlib.redirect_stdout(buf):
                self.loader.exec_module(module)
        finally:
            if stdout is not None:
                stdout.write(drop_lines(buf.getvalue()))


class _QuietWarpFinder(importlib.abc.MetaPathFinder):
    """Finds `WARP_MODULE` as the other finders do, behind a `_QuietLoader`."""

    def find_spec(self, name, path, target=None):
        if name != WARP_MODULE:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _QuietLoader(spec.loader)
        return spec


def quiet_warp_notice() -> None:
    """Drops `WARP_NOTICES` from the stdout of the (first) import of `mujoco.mjx`; a no-op once it is imported
    or the finder is installed."""
    if WARP_MODULE not in sys.modules and not any(isinstance(f, _QuietWarpFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _QuietWarpFinder())
