"""Export of the trained actor, its observation normaliser and the action mapping to one .npz file
(read by the NumPy-only `eval.policy.Policy`), and the way back: a policy file as the start of a run."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import brax
import jax
import mujoco
import numpy as np

import jaxstep
from eval.policy import FORMAT, GAIT_FIELDS, VERSION
from jaxstep import gait, task


def _layer_names(policy_params) -> list[str]:
    """The actor's Dense layers in order (flax names them hidden_0, hidden_1, ...)."""
    return sorted(policy_params["params"], key=lambda n: int(n.split("_")[-1]))


def _layers(policy_params) -> list[tuple[np.ndarray, np.ndarray]]:
    params = policy_params["params"]
    return [(np.asarray(params[n]["kernel"]), np.asarray(params[n]["bias"])) for n in _layer_names(policy_params)]


def export_policy(
    path: str | Path,
    normalizer_params,
    policy_params,
    train_cfg,
    seed: int,
    step_cfg: gait.StableStepConfig = gait.StableStepConfig(),
    extra: dict | None = None,
) -> Path:
    """Writes the policy file; returns its path."""
    layers = _layers(policy_params)
    footholds = bool(getattr(train_cfg, "obs_footholds", False))
    header = {
        "format": FORMAT,
        "version": VERSION,
        "name": "sac",
        "obs_layout": [list(x) for x in task.obs_layout(footholds)],
        "obs_size": task.obs_size(footholds),
        "action_layout": [list(x) for x in task.ACTION_LAYOUT],
        "action_size": task.ACTION_SIZE,
        "action_ranges": {"dx": list(step_cfg.dx_range), "dy": list(step_cfg.dy_range), "h": list(step_cfg.h_range)},
        "gait": {name: getattr(step_cfg, name) for name in GAIT_FIELDS},
        "policy_input": {
            "frame": getattr(train_cfg, "obs_frame", "world"),
            "goal_horizon": getattr(train_cfg, "goal_horizon", 0.5),
            "goal_rise": getattr(train_cfg, "goal_rise_cap", None),
        },
        "n_layers": len(layers),
        "activation": "relu",
        "output": "tanh(first action_size outputs)",
        "train_config": dataclasses.asdict(train_cfg) if dataclasses.is_dataclass(train_cfg) else dict(train_cfg),
        "seed": seed,
        "versions": {
            "jaxstep": jaxstep.__version__,
            "jax": jax.__version__,
            "brax": brax.__version__,
            "mujoco": mujoco.__version__,
        },
        **(extra or {}),
    }
    n = header["obs_size"]  # the actor's columns: a critic's course after them (--critic-privileged) stays out
    arrays = {
        "header": np.array(json.dumps(header)),
        "obs_mean": np.asarray(normalizer_params.mean, np.float32)[:n],
        "obs_std": np.asarray(normalizer_params.std, np.float32)[:n],
    }
    for i, (w, b) in enumerate(layers):
        arrays[f"w{i}"], arrays[f"b{i}"] = w.astype(np.float32), b.astype(np.float32)
    return _save(path, arrays)


def _save(path: str | Path, arrays: dict) -> Path:
    """np.savez to `path` through a temporary file and a rename (a reader never sees half a file)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.npz")  # hidden: no *.npz or policy_*.npz glob picks it up
    np.savez(tmp, **arrays)
    tmp.replace(path)
    return path


def rewrite_header(src: str | Path, dst: str | Path, fields: dict) -> Path:
    """Copies the policy file `src` to `dst` with `fields` added to (or replacing those of) its header."""
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(str(arrays["header"]))
    arrays["header"] = np.array(json.dumps({**header, **fields}))
    return _save(dst, arrays)


def git_commit(root: Path = Path(__file__).resolve().parents[1]) -> str | None:
    """The commit the code runs from ('+dirty' where tracked files differ from it); None outside git."""
    import subprocess

    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    if sha.returncode != 0:
        return None
    return sha.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def actor_from_file(policy_params, normalizer_params, train_cfg):
    """(policy_params, normalizer_params) shaped as the given ones (a fresh actor's and normaliser's) with the
    actor and observation normaliser of `train_cfg.init_policy` (`export_policy`'s inverse). The normaliser
    counts the file's `env_steps` (its training's; at least 1), so the statistics it was trained with move as
    slowly as they would have in that run."""
    from brax.training import types
    import jax.numpy as jnp

    pol = train_cfg.check_init_policy()  # layout, policy input and layer widths fit the actor being built
    dtype = normalizer_params.mean.dtype
    loaded = {
        name: {"kernel": jnp.asarray(w, dtype), "bias": jnp.asarray(b, dtype)}
        for name, w, b in zip(_layer_names(policy_params), pol.weights, pol.biases)
    }
    count = max(int(pol.header.get("env_steps", 1)), 1)
    std = jnp.asarray(pol.obs_std, dtype)
    norm = normalizer_params.replace(
        count=types.UInt64(hi=count >> 32, lo=count & 0xFFFFFFFF),
        mean=jnp.asarray(pol.obs_mean, dtype),
        std=std,
        summed_variance=std**2 * count,
    )
    return {**policy_params, "params": loaded}, norm


def load_actor(training_state, train_cfg):
    """`training_state` (a fresh Brax SAC `TrainingState`) with the actor and observation normaliser of
    `train_cfg.init_policy` (`actor_from_file`). Critic, targets, alpha and the optimiser states stay fresh
    (the file does not hold them)."""
    policy_params, norm = actor_from_file(training_state.policy_params, training_state.normalizer_params, train_cfg)
    return training_state.replace(policy_params=policy_params, normalizer_params=norm)  # Adam's state: zeros, fresh
