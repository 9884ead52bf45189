"""Typed training configuration and its command line (`python -m train.sac --help`)."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

from jaxstep.cli import ArgumentParser, fail


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Brax SAC on the MJX stair task. Every field is a `--flag` of `python -m train.sac`."""

    num_envs: int = dataclasses.field(default=64, metadata={"help": "parallel environments"})
    num_timesteps: int = dataclasses.field(default=200_000, metadata={"help": "environment (macro-)steps to train for"})
    height_min: float = dataclasses.field(default=0.05, metadata={"help": "lowest stair height [m]"})
    height_max: float = dataclasses.field(default=0.15, metadata={"help": "highest stair height [m]"})
    seed: int = dataclasses.field(default=0, metadata={"help": "random seed"})
    out: str = dataclasses.field(default="runs/sac", metadata={"help": "run directory (checkpoints, events, policy, plots)"})
    resume: bool = dataclasses.field(default=False, metadata={"help": "continue from the latest checkpoint in --out"})
    hidden: int = dataclasses.field(default=512, metadata={"help": "width of each hidden layer (paper: 512)"})
    layers: int = dataclasses.field(default=4, metadata={"help": "hidden layers of actor and critic (paper: 4)"})
    learning_rate: float = dataclasses.field(default=3e-4, metadata={"help": "Adam learning rate of actor and critic"})
    discounting: float = dataclasses.field(default=0.97, metadata={"help": "discount factor"})
    batch_size: int = dataclasses.field(default=512, metadata={"help": "transitions per gradient update"})
    grad_updates_per_step: int = dataclasses.field(default=32, metadata={"help": "gradient updates per batched env step (num_envs transitions)"})
    reward_scaling: float = dataclasses.field(default=1.0, metadata={"help": "reward multiplier in the critic target"})
    tau: float = dataclasses.field(default=0.005, metadata={"help": "target-network averaging rate"})
    replay_size: int = dataclasses.field(default=1_000_000, metadata={"help": "replay buffer capacity [transitions]"})
    min_replay: int = dataclasses.field(default=4096, metadata={"help": "transitions collected before the first update"})
    steps_per_chunk: int = dataclasses.field(default=8, metadata={"help": "batched env steps per jitted chunk (one log line each)"})
    checkpoint_every: int = dataclasses.field(default=50_000, metadata={"help": "env steps between checkpoints"})
    keep_checkpoints: int = dataclasses.field(default=3, metadata={"help": "checkpoints kept on disk"})
    save_buffer: bool = dataclasses.field(default=True, metadata={"help": "include the replay buffer in checkpoints when it is under --max-buffer-mb"})
    max_buffer_mb: float = dataclasses.field(default=512.0, metadata={"help": "largest replay buffer saved with a checkpoint [MB]"})
    demo_steps: int = dataclasses.field(default=0, metadata={"help": "batched env steps of the scripted edge-aware crawl (eval.baseline.EdgeAwareCrawl) put into the replay buffer before a fresh run (a resume restores its buffer instead); 0: none (the paper's setup)"})
    max_minutes: float = dataclasses.field(default=0.0, metadata={"help": "stop (with a checkpoint) after this wall time; 0: no limit"})
    progress: bool = dataclasses.field(default=True, metadata={"help": "show a progress bar"})

    def validate(self) -> None:
        """Raises ValueError naming the first invalid field."""
        positive = ("num_envs", "num_timesteps", "hidden", "layers", "batch_size", "grad_updates_per_step",
                    "replay_size", "steps_per_chunk", "checkpoint_every", "keep_checkpoints")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {getattr(self, name)}")
        for name in ("height_min", "height_max", "learning_rate", "discounting", "tau", "max_minutes", "max_buffer_mb"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"--{name.replace('_', '-')} must be a finite number")
        if self.height_min < 0 or self.height_max < 0:
            raise ValueError(f"stair heights must be >= 0 m, got [{self.height_min}, {self.height_max}]")
        if self.height_min > self.height_max:
            raise ValueError(f"--height-min {self.height_min} is above --height-max {self.height_max}")
        if self.height_max > 0.25:
            raise ValueError(f"--height-max must be <= 0.25 m, got {self.height_max}")
        if not 0.0 < self.discounting <= 1.0:
            raise ValueError(f"--discounting must be in (0, 1], got {self.discounting}")
        if self.demo_steps < 0 or self.demo_steps * self.num_envs > self.replay_size:
            raise ValueError(f"--demo-steps x --num-envs must be in [0, --replay-size], got "
                             f"{self.demo_steps} x {self.num_envs}")
        if self.min_replay < 0 or self.min_replay > self.replay_size:
            raise ValueError(f"--min-replay must be in [0, --replay-size], got {self.min_replay}")
        if self.resume and not (Path(self.out) / "checkpoints").is_dir():
            raise ValueError(f"--resume: no checkpoints in {self.out}")


def _bool(text: str) -> bool:
    if text.lower() in ("1", "true", "yes", "on"):
        return True
    if text.lower() in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true/false, got {text!r}")


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="python -m train.sac",
                description="Train SAC (Brax) over the MJX stable step to climb randomised stairs.")
    for f in dataclasses.fields(TrainConfig):
        flag = "--" + f.name.replace("_", "-")
        if f.type in ("bool", bool):
            if f.default is False:
                p.add_argument(flag, action="store_true", help=f.metadata["help"])
            else:
                p.add_argument(flag, type=_bool, default=f.default, metavar="BOOL",
                               help=f"{f.metadata['help']} (default: {f.default})")
        else:
            kind = {"int": int, "float": float, "str": str}[f.type if isinstance(f.type, str) else f.type.__name__]
            p.add_argument(flag, type=kind, default=f.default, help=f"{f.metadata['help']} (default: {f.default})")
    return p


def parse_args(argv=None) -> TrainConfig:
    """CLI -> validated TrainConfig; bad input exits with status 2 and one line."""
    ns = build_parser().parse_args(argv)
    cfg = TrainConfig(**vars(ns))
    try:
        cfg.validate()
    except ValueError as e:
        raise SystemExit(fail(e))
    return cfg
