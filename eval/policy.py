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


def _read_arrays(path: Path) -> dict:
    """The arrays of the .npz archive `path` as {name: array}; PolicyFileError naming what is wrong."""
    if not path.is_file():
        raise PolicyFileError(f"policy file not found: {path}")
    if not zipfile.is_zipfile(path):
        raise PolicyFileError(f"{path}: not a readable .npz policy file (not a zip archive)")
    arrays, name = {}, None
    try:
        with np.load(path, allow_pickle=False) as z:
            for name in z.files:
                arrays[name] = z[name]
                if not isinstance(arrays[name], np.ndarray):  # a member that is not a .npy file
                    raise PolicyFileError(f"{path}: archive member {name!r} is not a NumPy array")
    except ValueError as e:
        if "allow_pickle" in str(e):  # an object array: not something an exported policy holds
            raise PolicyFileError(f"{path}: array {name!r} holds Python objects, not numbers") from None
        raise PolicyFileError(f"{path}: not a readable .npz policy file (array {name!r}: {e})") from None
    except (OSError, zipfile.BadZipFile, EOFError, KeyError) as e:
        raise PolicyFileError(f"{path}: not a readable .npz policy file ({type(e).__name__}: {e})") from None
    return arrays


def _read_header(path: Path, arrays: dict) -> dict:
    """The JSON object of the archive's `header` array, of this format and version; PolicyFileError otherwise."""
    if "header" not in arrays:
        raise PolicyFileError(f"{path}: no header: not a {FORMAT} file")
    text = arrays["header"]
    if text.dtype.kind not in "US" or text.ndim != 0:
        raise PolicyFileError(f"{path}: header: expected a JSON string, got an array of {text.dtype} {text.shape}")
    try:
        header = json.loads(str(text.item().decode() if text.dtype.kind == "S" else text.item()))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise PolicyFileError(f"{path}: corrupt header ({e})") from None
    if not isinstance(header, dict):
        raise PolicyFileError(f"{path}: header: expected a JSON object, got a {type(header).__name__}")
    if header.get("format") != FORMAT:
        raise PolicyFileError(f"{path}: format {header.get('format')!r}, expected {FORMAT!r}")
    if header.get("version") != VERSION:
        raise PolicyFileError(f"{path}: format version {header.get('version')}, this jaxstep reads {VERSION}")
    return header


def _number(value) -> bool:
    """True for a finite JSON number (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)


def _field(header: dict, name: str, default):
    """header[name], or `default` where it is absent or null."""
    value = header.get(name)
    return default if value is None else value


def _check_header_fields(path: Path, header: dict) -> None:
    """PolicyFileError naming the header field that `Policy` cannot run on: `name`, `n_layers`,
    `policy_input` (frame, goal_horizon > 0 m as `--goal-horizon`, goal_rise), `gait` (`GAIT_LIMITS`, as the
    gait flags), `train_config` (an object; its height range numbers)."""

    def bad(field, problem):
        return PolicyFileError(f"{path}: header field {field}: {problem}")

    if not isinstance(header.get("name", ""), str):
        raise bad("name", f"expected a string, got {header['name']!r}")
    n = header.get("n_layers")
    if not (isinstance(n, int) and not isinstance(n, bool) and n > 0):
        raise bad("n_layers", f"expected an integer > 0, got {n!r}")
    spec = _field(header, "policy_input", {"frame": "world"})  # absent (older files): the world frame
    if not isinstance(spec, dict):
        raise bad("policy_input", f"expected a JSON object, got {spec!r}")
    if spec.get("frame") not in task.POLICY_FRAMES:
        raise PolicyFileError(
            f"{path}: policy input frame {spec.get('frame')!r}, this jaxstep reads {task.POLICY_FRAMES}"
        )
    horizon = spec.get("goal_horizon", 0.5)
    if not (_number(horizon) and horizon > 0):
        raise bad("policy_input.goal_horizon", f"must be > 0 m, got {horizon!r}")
    if not (spec.get("goal_rise") is None or _number(spec["goal_rise"])):
        raise bad("policy_input.goal_rise", f"expected a number of metres or null, got {spec['goal_rise']!r}")
    spec = _field(header, "gait", {})  # absent (older files): the default gait
    if not isinstance(spec, dict):
        raise bad("gait", f"expected a JSON object, got {spec!r}")
    for name in GAIT_FIELDS:
        if name in spec and not _number(spec[name]):
            raise bad(f"gait.{name}", f"expected a number, got {spec[name]!r}")
    try:
        gait.check_gait(step_config(header), flags=False)
    except ValueError as e:
        raise bad("gait", e) from None
    tc = _field(header, "train_config", {})
    if not isinstance(tc, dict):
        raise bad("train_config", f"expected a JSON object, got {tc!r}")
    for name in ("height_min", "height_max"):
        if name in tc and not _number(tc[name]):
            raise bad(f"train_config.{name}", f"expected a number, got {tc[name]!r}")


def _mlp_arrays(path: Path, arrays: dict, n: int, obs_size: int, out_size: int):
    """(weights, biases, obs_mean, obs_std) of an `n`-layer MLP obs_size -> out_size, in float64; PolicyFileError
    naming the array that is missing, not numeric, not finite or of the wrong shape, or an obs_std not > 0."""

    def get(name, ndim):
        if name not in arrays:
            raise PolicyFileError(f"{path}: missing array '{name}'")
        a = arrays[name]
        if a.dtype.kind not in "biuf" or a.ndim != ndim:
            raise PolicyFileError(
                f"{path}: array {name}: expected a {ndim}-D array of numbers, got {a.dtype} {a.shape}"
            )
        a = a.astype(np.float64)
        if not np.all(np.isfinite(a)):
            raise PolicyFileError(f"{path}: array {name}: non-finite parameters")
        return a

    weights, biases = [get(f"w{i}", 2) for i in range(n)], [get(f"b{i}", 1) for i in range(n)]
    mean, std = get("obs_mean", 1), get("obs_std", 1)
    width = obs_size
    for i, (w, b) in enumerate(zip(weights, biases)):
        want = (width, out_size if i == n - 1 else w.shape[1])
        if w.shape != want or b.shape != (w.shape[1],):
            raise PolicyFileError(
                f"{path}: arrays w{i} {w.shape} and b{i} {b.shape}: array shapes do not form a "
                f"{obs_size} -> {out_size} MLP (w{i} should be {want}, b{i} ({want[1]},))"
            )
        width = w.shape[1]
    for name, a in (("obs_mean", mean), ("obs_std", std)):
        if a.shape != (obs_size,):
            raise PolicyFileError(f"{path}: array {name}: shape {a.shape}, expected ({obs_size},) (the observation)")
    if not np.all(std > 0):
        raise PolicyFileError(f"{path}: array obs_std: must be > 0, got {std.min():g} at index {int(np.argmin(std))}")
    return weights, biases, mean, std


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
        """The policy of file `path`; PolicyFileError (one line naming the file and what is wrong with it) for
        anything this version cannot run: not a .npz archive, a header that is not a JSON object of this
        format, fields out of the limits their flags have (the gait: `jaxstep.gait.GAIT_LIMITS`;
        goal_horizon > 0), arrays that are missing, not finite or do not chain into an obs -> 2 x action
        MLP, an `obs_std` that is not > 0."""
        path = Path(path)
        arrays = _read_arrays(path)
        header = _read_header(path, arrays)
        layouts = [[list(x) for x in task.obs_layout(f)] for f in (False, True)]
        expect_action_size = expect_action_size or task.ACTION_SIZE
        if header.get("obs_layout") not in ([expect_obs_layout] if expect_obs_layout else layouts):
            raise PolicyFileError(
                f"{path}: observation layout {header.get('obs_layout')} is none of "
                f"this jaxstep's {expect_obs_layout or layouts}"
            )
        if header.get("action_size") != expect_action_size:
            raise PolicyFileError(f"{path}: action size {header.get('action_size')}, expected {expect_action_size}")
        _check_header_fields(path, header)
        obs_size = sum(w for _, w, _ in header["obs_layout"])
        weights, biases, mean, std = _mlp_arrays(path, arrays, header["n_layers"], obs_size, 2 * expect_action_size)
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
