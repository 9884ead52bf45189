"""Export of the trained actor, its observation normaliser and the action mapping to one .npz file
(read by the NumPy-only `eval.policy.Policy`)."""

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


def _layers(policy_params) -> list[tuple[np.ndarray, np.ndarray]]:
    params = policy_params["params"]
    names = sorted(params, key=lambda n: int(n.split("_")[-1]))
    return [(np.asarray(params[n]["kernel"]), np.asarray(params[n]["bias"])) for n in names]


def export_policy(path: str | Path, normalizer_params, policy_params, train_cfg, seed: int,
                  step_cfg: gait.StableStepConfig = gait.StableStepConfig(), extra: dict | None = None) -> Path:
    """Writes the policy file; returns its path."""
    layers = _layers(policy_params)
    footholds = bool(getattr(train_cfg, "obs_footholds", False))
    header = {
        "format": FORMAT, "version": VERSION, "name": "sac",
        "obs_layout": [list(x) for x in task.obs_layout(footholds)], "obs_size": task.obs_size(footholds),
        "action_layout": [list(x) for x in task.ACTION_LAYOUT], "action_size": task.ACTION_SIZE,
        "action_ranges": {"dx": list(step_cfg.dx_range), "dy": list(step_cfg.dy_range), "h": list(step_cfg.h_range)},
        "gait": {name: getattr(step_cfg, name) for name in GAIT_FIELDS},
        "policy_input": {"frame": getattr(train_cfg, "obs_frame", "world"),
                         "goal_horizon": getattr(train_cfg, "goal_horizon", 0.5),
                         "goal_rise": getattr(train_cfg, "goal_rise_cap", None)},
        "n_layers": len(layers), "activation": "relu", "output": "tanh(first action_size outputs)",
        "train_config": dataclasses.asdict(train_cfg) if dataclasses.is_dataclass(train_cfg) else dict(train_cfg),
        "seed": seed,
        "versions": {"jaxstep": jaxstep.__version__, "jax": jax.__version__, "brax": brax.__version__,
                     "mujoco": mujoco.__version__},
        **(extra or {}),
    }
    arrays = {"header": np.array(json.dumps(header)),
              "obs_mean": np.asarray(normalizer_params.mean, np.float32),
              "obs_std": np.asarray(normalizer_params.std, np.float32)}
    for i, (w, b) in enumerate(layers):
        arrays[f"w{i}"], arrays[f"b{i}"] = w.astype(np.float32), b.astype(np.float32)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)
    return path
