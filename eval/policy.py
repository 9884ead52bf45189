"""NumPy-only policy: loads an exported SAC actor (.npz) and acts without JAX.

File layout (written by `train.export.export_policy`): arrays `w0, b0, ..., wK, bK` (the actor MLP,
ReLU between layers), `obs_mean`, `obs_std` (Brax's running observation normaliser) and `header`,
a JSON string: format name and version, observation/action layouts and sizes (the observation's:
`jaxstep.task.obs_layout`, with or without the footholds), the stable-step
action ranges, the frame the actor reads the observation in (`policy_input`: `jaxstep.task.policy_input`;
absent in older files: the world frame), the stable step's trunk pitch and height it was trained with (`gait`:
`GAIT_FIELDS` of `jaxstep.gait.StableStepConfig`; absent in older files or fields: the defaults, a level trunk
at 0.27 m), the training configuration, seed and package versions. The deterministic action is
tanh of the first `action_size` outputs (the mode of Brax's tanh-normal).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from jaxstep import gait, task  # NumPy array functions: neither imports JAX

FORMAT = "jaxstep-policy"
VERSION = 1
GAIT_FIELDS = tuple(gait.GAIT_LIMITS)  # the stable step's settings a policy file records: those a user may set


def step_config(header: dict) -> gait.StableStepConfig:
    """The stable step a policy-file header was trained with (`GAIT_FIELDS`; a field an older file lacks:
    its default)."""
    spec = header.get("gait") or {}
    return gait.StableStepConfig(**{k: float(spec[k]) for k in GAIT_FIELDS if k in spec})


def input_frame(header: dict) -> tuple[object, float, float | None]:
    """(frame, goal_horizon [m], goal_rise [m] or None) the actor of a policy-file header reads the
    observation in (`jaxstep.task.policy_input`); a header without `policy_input` (older files): the
    world frame; without `goal_rise`: no cap."""
    spec = header.get("policy_input") or {"frame": "world"}
    rise = spec.get("goal_rise")
    return spec.get("frame"), float(spec.get("goal_horizon", 0.5)), None if rise is None else float(rise)


class PolicyFileError(ValueError):
    """The file is not a policy this version can run (missing, corrupt, or of another layout)."""


class Policy:
    """Deterministic actor: `act(obs, step)` -> action (4,) in [-1, 1]."""

    def __init__(self, weights, biases, obs_mean, obs_std, header: dict):
        self.weights, self.biases = weights, biases
        self.obs_mean, self.obs_std = obs_mean, obs_std
        self.header = header
        self.action_size = int(header["action_size"])
        self.name = header.get("name", "sac")
        self.frame, self.goal_horizon, self.goal_rise = input_frame(header)
        self.step_cfg = step_config(header)  # the gait it runs on, as the scripted crawls' `step_cfg`
        self.footholds = task.FOOTHOLDS_FIELD[0] in [f[0] for f in header["obs_layout"]]  # its observation's

    @classmethod
    def load(cls, path: str | Path, expect_obs_layout=None, expect_action_size=None) -> "Policy":
        layouts = [[list(x) for x in task.obs_layout(f)] for f in (False, True)]
        expect_action_size = expect_action_size or task.ACTION_SIZE
        path = Path(path)
        if not path.is_file():
            raise PolicyFileError(f"policy file not found: {path}")
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
            raise PolicyFileError(f"{path}: not a readable .npz policy file ({type(e).__name__}: {e})") from None
        if "header" not in arrays:
            raise PolicyFileError(f"{path}: no header: not a {FORMAT} file")
        try:
            header = json.loads(str(arrays["header"]))
        except json.JSONDecodeError as e:
            raise PolicyFileError(f"{path}: corrupt header ({e})") from None
        if header.get("format") != FORMAT:
            raise PolicyFileError(f"{path}: format {header.get('format')!r}, expected {FORMAT!r}")
        if header.get("version") != VERSION:
            raise PolicyFileError(f"{path}: format version {header.get('version')}, this jaxstep reads {VERSION}")
        if header.get("obs_layout") not in ([expect_obs_layout] if expect_obs_layout else layouts):
            raise PolicyFileError(f"{path}: observation layout {header.get('obs_layout')} is none of "
                                  f"this jaxstep's {expect_obs_layout or layouts}")
        if header.get("action_size") != expect_action_size:
            raise PolicyFileError(f"{path}: action size {header.get('action_size')}, expected {expect_action_size}")
        frame = input_frame(header)[0]
        if frame not in task.POLICY_FRAMES:
            raise PolicyFileError(f"{path}: policy input frame {frame!r}, this jaxstep reads {task.POLICY_FRAMES}")
        n = int(header.get("n_layers", -1))
        try:
            weights = [arrays[f"w{i}"].astype(np.float64) for i in range(n)]
            biases = [arrays[f"b{i}"].astype(np.float64) for i in range(n)]
            mean, std = arrays["obs_mean"].astype(np.float64), arrays["obs_std"].astype(np.float64)
        except KeyError as e:
            raise PolicyFileError(f"{path}: missing array {e}") from None
        obs_size = sum(w for _, w, _ in header["obs_layout"])
        shapes_ok = n > 0 and weights[0].shape[0] == obs_size and weights[-1].shape[1] == 2 * expect_action_size
        shapes_ok &= all(w.shape[1] == b.shape[0] for w, b in zip(weights, biases))
        shapes_ok &= all(a.shape[1] == b.shape[0] for a, b in zip(weights[:-1], weights[1:]))
        shapes_ok &= mean.shape == (obs_size,) and std.shape == (obs_size,)
        if not shapes_ok:
            raise PolicyFileError(f"{path}: array shapes do not form a {obs_size} -> {2 * expect_action_size} MLP")
        if not all(np.all(np.isfinite(a)) for a in weights + biases + [mean, std]):
            raise PolicyFileError(f"{path}: non-finite parameters")
        return cls(weights, biases, mean, std, header)

    def with_goal_horizon(self, horizon: float) -> "Policy":
        """The same actor reading its body-frame goal - CoM clipped to +-`horizon` [m] instead of the
        horizon it was trained with (zero-shot: e.g. a flight longer than its training, whose far goal it
        never read; docs/RESULTS.md), its header saying so and its name ending in `_h<horizon>`;
        ValueError for a world-frame actor (it reads the goal unclipped) or a horizon that is not > 0."""
        if self.frame != "body":
            raise ValueError(f"--goal-horizon needs a body-frame policy; {self.name} reads the {self.frame} frame")
        if not (np.isfinite(horizon) and horizon > 0):
            raise ValueError(f"--goal-horizon must be > 0 m, got {horizon}")
        header = {**self.header, "policy_input": {**self.header["policy_input"], "goal_horizon": float(horizon)}}
        other = type(self)(self.weights, self.biases, self.obs_mean, self.obs_std, header)
        other.name = f"{self.name}_h{horizon:g}"
        return other

    def features(self, obs: np.ndarray) -> np.ndarray:
        """The world-frame observation (..., obs_size) in the actor's frame (`jaxstep.task.policy_input`)."""
        return task.policy_input(np.asarray(obs, dtype=np.float64), self.frame, self.goal_horizon, self.goal_rise)

    def logits(self, obs: np.ndarray) -> np.ndarray:
        x = (self.features(obs) - self.obs_mean) / self.obs_std
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = x @ w + b
            if i < len(self.weights) - 1:
                x = np.maximum(x, 0.0)
        return x

    def act(self, obs: np.ndarray, step: int = 0) -> np.ndarray:
        return np.tanh(self.logits(obs)[..., : self.action_size])
