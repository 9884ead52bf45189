"""Typed training configuration and its command line (`python -m train.sac --help`)."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

from jaxstep.cli import ArgumentParser, check_writable, fail, parse_bool
from jaxstep.gait import GAIT_LIMITS, StableStepConfig, check_gait
from jaxstep.task import POLICY_FRAMES, STAIR_BONUSES, obs_layout
from models.stairs import FRICTION_LIMITS, MAX_FLIGHT, MAX_TREAD, MIN_TREAD, PAYLOAD_LIMITS, Physics


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Brax SAC on the stair task. Every field is a `--flag` of `python -m train.sac`, in the groups of `GROUPS`.

    These defaults are the `base` preset; the command line starts from a named preset (train/presets.py,
    default `stairs`) or from a policy file's recorded config (`--like`), and the given flags override it."""

    # --- run ---
    preset: str = dataclasses.field(
        default="", metadata={"help": "the named recipe (train/presets.py) whose fields the given flags override"}
    )
    backend: str = dataclasses.field(
        default="auto",
        metadata={
            "help": "where the envs step: mjx (on the JAX device), cpu (the CPU MuJoCo twin in worker processes) or auto"
        },
    )
    workers: int = dataclasses.field(
        default=0, metadata={"help": "worker processes of --backend cpu (0: one per core, at most --num-envs)"}
    )
    num_envs: int = dataclasses.field(default=64, metadata={"help": "parallel environments"})
    num_timesteps: int = dataclasses.field(default=200_000, metadata={"help": "environment (macro-)steps to train for"})
    seed: int = dataclasses.field(default=0, metadata={"help": "random seed"})
    out: str = dataclasses.field(
        default="runs/sac", metadata={"help": "run directory (checkpoints, events, policy, plots)"}
    )
    resume: bool = dataclasses.field(default=False, metadata={"help": "continue from the latest checkpoint in --out"})
    force: bool = dataclasses.field(
        default=False,
        metadata={
            "help": "start afresh in an --out that holds another run, removing its checkpoints, policies, events and records"
        },
    )
    steps_per_chunk: int = dataclasses.field(
        default=8, metadata={"help": "batched env steps per jitted chunk (one log line each)"}
    )
    overlap: bool = dataclasses.field(
        default=True,
        metadata={"help": "with --backend cpu, run each batched step's gradient updates while the workers step"},
    )
    checkpoint_every: int = dataclasses.field(default=50_000, metadata={"help": "env steps between checkpoints"})
    checkpoint_minutes: float = dataclasses.field(
        default=5.0, metadata={"help": "wall time between checkpoints besides --checkpoint-every [min] (0: off)"}
    )
    keep_checkpoints: int = dataclasses.field(default=3, metadata={"help": "checkpoints kept on disk"})
    save_buffer: bool = dataclasses.field(
        default=True, metadata={"help": "include the replay buffer in checkpoints when it is under --max-buffer-mb"}
    )
    max_buffer_mb: float = dataclasses.field(
        default=512.0, metadata={"help": "largest replay buffer saved with a checkpoint [MB]"}
    )
    max_minutes: float = dataclasses.field(
        default=0.0, metadata={"help": "wall time after which the run stops with a checkpoint [min] (0: no limit)"}
    )
    progress: bool = dataclasses.field(default=True, metadata={"help": "show a progress bar"})
    devices: int = dataclasses.field(
        default=0,
        metadata={"help": "local JAX devices a --backend mjx run spreads its envs, replay and gradients over (0: all)"},
    )
    coordinator: str = dataclasses.field(
        default="",
        metadata={
            "help": "HOST:PORT of process 0 in a run over several hosts (jax.distributed; with --num-processes > 1)"
        },
    )
    num_processes: int = dataclasses.field(
        default=1,
        metadata={
            "help": "processes (hosts) training together, each started with the same flags and its own --process-id"
        },
    )
    process_id: int = dataclasses.field(
        default=0, metadata={"help": "this process's index in [0, --num-processes); only process 0 writes files"}
    )
    # --- course ---
    height_min: float = dataclasses.field(default=0.05, metadata={"help": "lowest stair height [m]"})
    height_max: float = dataclasses.field(default=0.15, metadata={"help": "highest stair height [m]"})
    stairs_min: int = dataclasses.field(
        default=1, metadata={"help": "fewest stairs of a flight, drawn per episode (1: a single stair)"}
    )
    stairs_max: int = dataclasses.field(
        default=1, metadata={"help": f"most stairs of a flight, drawn per episode (<= {MAX_FLIGHT})"}
    )
    tread_min: float = dataclasses.field(
        default=0.3, metadata={"help": "shortest tread of a flight, drawn per episode [m]"}
    )
    tread_max: float = dataclasses.field(
        default=0.3, metadata={"help": "longest tread of a flight, drawn per episode [m]"}
    )
    curriculum_levels: int = dataclasses.field(
        default=0,
        metadata={
            "help": "levels of the adaptive course curriculum, jaxstep/curriculum.py (0: every course from the full ranges)"
        },
    )
    curriculum_height_share: float = dataclasses.field(
        default=1.0,
        metadata={
            "help": "share of the curriculum's episodes whose level sets the riser's band; the others band one of "
            "stairs, tread or friction (those drawn from a range; the riser if none is) and cap the riser at the "
            "level (at the riser's own level with --curriculum-per-axis) (1: the riser always)"
        },
    )
    curriculum_full_share: float = dataclasses.field(
        default=0.0,
        metadata={
            "help": "share of the curriculum's episodes drawn from the full ranges whatever the env's level, "
            "their outcome leaving the level as it is (0: none)"
        },
    )
    curriculum_per_axis: bool = dataclasses.field(
        default=False,
        metadata={
            "help": "a curriculum level per course axis (riser, stairs, tread, friction): an episode bands one "
            "axis (the riser in --curriculum-height-share of them, which must be below 1) and draws each other "
            "axis up to its own level's cap, and only the banded axis's level moves after it (false: one level)"
        },
    )
    curriculum_demote_progress: float = dataclasses.field(
        default=0.0,
        metadata={
            "help": "a fall demotes an env only when its episode passed fewer than this share of the flight's "
            "stairs, as legged_gym demotes a robot that walked less than half its tile (0: every fall demotes)"
        },
    )
    curriculum_init_level: int = dataclasses.field(
        default=0,
        metadata={
            "help": "the highest curriculum level an env starts at: each env's first level is drawn uniformly from "
            "[0, this], as legged_gym's max_init_terrain_level (0: every env starts at the easiest level)"
        },
    )
    curriculum_whole_stairs: bool = dataclasses.field(
        default=False,
        metadata={
            "help": "every curriculum level draws the flight's stairs from their whole range, so that long flights "
            "of low risers come at the low levels (false: up to the level's cap, with its riser)"
        },
    )
    focus_share: float = dataclasses.field(
        default=0.0,
        metadata={
            "help": "share of the episodes drawn from the focus ranges below instead, a static curriculum (0: off)"
        },
    )
    focus_height_min: float = dataclasses.field(
        default=0.12, metadata={"help": "lowest stair height of the focus courses [m]"}
    )
    focus_height_max: float = dataclasses.field(
        default=0.15, metadata={"help": "highest stair height of the focus courses [m]"}
    )
    focus_stairs_min: int = dataclasses.field(default=3, metadata={"help": "fewest stairs of a focus flight"})
    focus_stairs_max: int = dataclasses.field(default=4, metadata={"help": "most stairs of a focus flight"})
    focus_tread_min: float = dataclasses.field(
        default=MIN_TREAD, metadata={"help": "shortest tread of a focus flight [m], clipped to the tread range"}
    )
    focus_tread_max: float = dataclasses.field(
        default=MAX_TREAD, metadata={"help": "longest tread of a focus flight [m], clipped to the tread range"}
    )
    start_xy_noise: float = dataclasses.field(
        default=0.02, metadata={"help": "uniform perturbation of the start position, each axis [m]"}
    )
    start_yaw_noise: float = dataclasses.field(
        default=0.03, metadata={"help": "uniform perturbation of the start heading [rad]"}
    )
    # --- physics ---
    friction_min: float = dataclasses.field(
        default=1.0,
        metadata={
            "help": "lowest sliding friction of feet, stairs and floor, drawn per episode (1.0 to 1.0: the model's own)"
        },
    )
    friction_max: float = dataclasses.field(
        default=1.0, metadata={"help": "highest sliding friction, drawn per episode"}
    )
    payload_min: float = dataclasses.field(
        default=0.0, metadata={"help": "lightest trunk payload [kg], drawn per episode (0 to 0: none)"}
    )
    payload_max: float = dataclasses.field(
        default=0.0, metadata={"help": "heaviest trunk payload [kg], drawn per episode (the robot weighs 12.5 kg)"}
    )
    # --- gait ---
    pitch_gain: float = dataclasses.field(
        default=0.0,
        metadata={"help": "share of the rear-to-front feet slope the stable step pitches the trunk by (0: level)"},
    )
    max_pitch: float = dataclasses.field(
        default=0.35, metadata={"help": "largest trunk pitch the stable step commands [rad]"}
    )
    stand_height: float = dataclasses.field(
        default=StableStepConfig().stand_height,
        metadata={"help": "trunk height the stable step holds over the feet's mean height [m]"},
    )
    stand_drop: float = dataclasses.field(
        default=StableStepConfig().stand_drop,
        metadata={
            "help": "share of the front feet's rise over the rear feet by which the stable step lowers the trunk (0: off)"
        },
    )
    edge_nz: float = dataclasses.field(
        default=StableStepConfig().edge_nz,
        metadata={
            "help": "touchdown contact-normal z under which a swing foot counts as on a stair's nose and is set down further on (0: off)"
        },
    )
    # --- observation ---
    obs_frame: str = dataclasses.field(
        default="world",
        metadata={
            "help": "frame the networks read the observation in: world (the paper) or body (relative to the CoM, goal clipped)"
        },
    )
    goal_horizon: float = dataclasses.field(
        default=0.5, metadata={"help": "with --obs-frame body, each component of goal - CoM is clipped to +- this [m]"}
    )
    goal_rise: float = dataclasses.field(
        default=10.0,
        metadata={
            "help": "with --obs-frame body, the goal's height over the CoM is capped at this [m] (at or above the horizon: no cap)"
        },
    )
    obs_footholds: bool = dataclasses.field(
        default=False, metadata={"help": "append each foot's previous foothold to the observation"}
    )
    critic_privileged: bool = dataclasses.field(
        default=False,
        metadata={
            "help": "the critic also reads the course (each foot's distance to the nearest riser and height over its tread, the riser, tread, stairs, grip, payload and the stairs ahead); the actor stays blind"
        },
    )
    # --- reward ---
    r_fall: float = dataclasses.field(
        default=-3.0,
        metadata={
            "help": "eq. 2's reward for a fall (the paper's -0.3 makes falling cheaper than three steps without progress)"
        },
    )
    stair_bonus: str = dataclasses.field(
        default="each",
        metadata={
            "help": "how eq. 6 pays on a flight: each (per stair passed), top (once, at the top) or rate (per stair, scaled by stairs per step)"
        },
    )
    # --- sac ---
    hidden: int = dataclasses.field(default=512, metadata={"help": "width of each hidden layer (paper: 512)"})
    layers: int = dataclasses.field(default=4, metadata={"help": "hidden layers of actor and critic (paper: 4)"})
    critic_hidden: int = dataclasses.field(
        default=0, metadata={"help": "width of each of the critic's hidden layers (0: --hidden)"}
    )
    learning_rate: float = dataclasses.field(
        default=3e-4,
        metadata={"help": "Adam learning rate of the critic, and of the actor unless --actor-learning-rate is set"},
    )
    actor_learning_rate: float = dataclasses.field(
        default=0.0, metadata={"help": "Adam learning rate of the actor (0: --learning-rate)"}
    )
    discounting: float = dataclasses.field(default=0.97, metadata={"help": "discount factor"})
    n_step: int = dataclasses.field(
        default=1,
        metadata={"help": "env steps summed into each critic target, an n-step return (1: Brax's one-step target)"},
    )
    batch_size: int = dataclasses.field(default=512, metadata={"help": "transitions per gradient update"})
    grad_updates_per_step: int = dataclasses.field(
        default=32, metadata={"help": "gradient updates per batched env step (num_envs transitions)"}
    )
    reward_scaling: float = dataclasses.field(default=1.0, metadata={"help": "reward multiplier in the critic target"})
    tau: float = dataclasses.field(default=0.005, metadata={"help": "target-network averaging rate"})
    replay_size: int = dataclasses.field(default=1_000_000, metadata={"help": "replay buffer capacity [transitions]"})
    min_replay: int = dataclasses.field(
        default=4096, metadata={"help": "transitions collected before the first update"}
    )
    init_alpha: float = dataclasses.field(
        default=0.01, metadata={"help": "initial entropy temperature, tuned automatically from there (Brax SAC: 1.0)"}
    )
    fixed_alpha: float = dataclasses.field(
        default=0.0, metadata={"help": "hold the entropy temperature at this value throughout (0: tuned automatically)"}
    )
    target_entropy: float = dataclasses.field(
        default=-0.5,
        metadata={"help": "entropy the automatic temperature steers towards [nats per action dimension] (Brax: -0.5)"},
    )
    critic_layer_norm: bool = dataclasses.field(
        default=True, metadata={"help": "LayerNorm in the critic's hidden layers (Brax's default: false)"}
    )
    # --- demonstrations ---
    demo_steps: int = dataclasses.field(
        default=64,
        metadata={
            "help": "batched env steps of scripted demonstrations recorded into the replay buffer before a fresh run (0: none)"
        },
    )
    demo_policies: str = dataclasses.field(
        default="edge-aware",
        metadata={
            "help": "comma list of the scripted crawls that demonstrate (baseline, edge-aware), the envs split between them"
        },
    )
    demo_ratio: float = dataclasses.field(
        default=0.0,
        metadata={
            "help": "share of every gradient batch drawn from a separate demo buffer that is never overwritten (0: none)"
        },
    )
    # --- fine-tuning ---
    init_policy: str = dataclasses.field(
        default="",
        metadata={"help": "a policy file whose actor and observation normaliser start this run ('': fresh networks)"},
    )
    actor_hold: int = dataclasses.field(
        default=0,
        metadata={
            "help": "gradient updates in which the actor and temperature stay fixed while a fresh critic learns (0: none)"
        },
    )
    bc_weight: float = dataclasses.field(
        default=0.0,
        metadata={
            "help": "weight of a behaviour-cloning term pulling the actor's mean action towards --init-policy's (0: off)"
        },
    )
    bc_decay: int = dataclasses.field(
        default=0,
        metadata={
            "help": "gradient updates after --actor-hold over which --bc-weight falls linearly to 0 (0: it stays)"
        },
    )
    # --- evaluation ---
    eval_every: int = dataclasses.field(
        default=0,
        metadata={
            "help": "env steps between runs of the current actor on the evaluation grid in the CPU twin, at least: "
            "one starts only after the one before has finished (0: off)"
        },
    )
    eval_episodes: int = dataclasses.field(
        default=10, metadata={"help": "deterministic episodes per cell of the evaluation grid"}
    )
    eval_heights: str = dataclasses.field(
        default="0.05,0.10,0.15",
        metadata={"help": "stair heights of the evaluation grid [m], a comma list or lo:hi:step"},
    )
    eval_stairs: str = dataclasses.field(
        default="1,2,3,4", metadata={"help": "flight lengths of the evaluation grid, a comma list"}
    )
    eval_treads: str = dataclasses.field(
        default="0.3", metadata={"help": "treads of the evaluation grid [m], a comma list"}
    )

    @property
    def goal_rise_cap(self) -> float | None:
        """`goal_rise` as `jaxstep.task.policy_input` takes it (None: no cap beyond the horizon)."""
        return None if self.goal_rise >= self.goal_horizon else self.goal_rise

    @property
    def actor_lr(self) -> float:
        """The actor's Adam learning rate (`actor_learning_rate`, or `learning_rate` where that is 0)."""
        return self.actor_learning_rate or self.learning_rate

    @property
    def step(self) -> StableStepConfig:
        """The stable step these flags set (its `GAIT_LIMITS` settings: trunk pitch and height; the rest as
        `StableStepConfig`)."""
        return StableStepConfig(**{name: getattr(self, name) for name in GAIT_LIMITS})

    def validate(self) -> None:
        """Raises ValueError naming the first invalid field."""
        positive = (
            "num_envs",
            "num_timesteps",
            "hidden",
            "layers",
            "batch_size",
            "grad_updates_per_step",
            "n_step",
            "replay_size",
            "steps_per_chunk",
            "checkpoint_every",
            "keep_checkpoints",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {getattr(self, name)}")
        if self.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {self.seed}")
        if self.critic_hidden < 0:
            raise ValueError(f"--critic-hidden must be >= 0 (0: --hidden), got {self.critic_hidden}")
        for name in (
            "height_min",
            "height_max",
            "focus_share",
            "focus_height_min",
            "focus_height_max",
            "focus_tread_min",
            "focus_tread_max",
            "learning_rate",
            "actor_learning_rate",
            "discounting",
            "tau",
            "max_minutes",
            "max_buffer_mb",
            "init_alpha",
            "fixed_alpha",
            "target_entropy",
            "bc_weight",
            "demo_ratio",
            "r_fall",
            "checkpoint_minutes",
        ):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"--{name.replace('_', '-')} must be a finite number")
        if self.obs_frame not in POLICY_FRAMES:
            raise ValueError(f"--obs-frame must be one of {', '.join(POLICY_FRAMES)}, got {self.obs_frame!r}")
        if not (math.isfinite(self.goal_horizon) and self.goal_horizon > 0):
            raise ValueError(f"--goal-horizon must be > 0 m, got {self.goal_horizon}")
        if not math.isfinite(self.goal_rise):
            raise ValueError(f"--goal-rise must be a finite number of metres, got {self.goal_rise}")
        check_gait(self.step)
        if self.backend not in BACKENDS:
            raise ValueError(f"--backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        if not 0 <= self.workers <= self.num_envs:
            raise ValueError(f"--workers must be in [0, --num-envs], got {self.workers}")
        self.validate_devices()
        if self.init_alpha <= 0:
            raise ValueError(f"--init-alpha must be > 0, got {self.init_alpha}")
        if self.fixed_alpha < 0:
            raise ValueError(f"--fixed-alpha must be >= 0 (0: tuned automatically), got {self.fixed_alpha}")
        if self.max_minutes < 0 or self.checkpoint_minutes < 0:
            raise ValueError("--max-minutes and --checkpoint-minutes must be >= 0")
        if self.stair_bonus not in STAIR_BONUSES:
            raise ValueError(f"--stair-bonus must be one of {', '.join(STAIR_BONUSES)}, got {self.stair_bonus!r}")
        if self.r_fall > 0:
            raise ValueError(f"--r-fall is a penalty and must be <= 0, got {self.r_fall}")
        if not 0.0 <= self.demo_ratio < 1.0:
            raise ValueError(f"--demo-ratio must be in [0, 1), got {self.demo_ratio}")
        if self.demo_ratio > 0:
            if self.demo_steps == 0:
                raise ValueError("--demo-ratio > 0 needs --demo-steps > 0 (the demo buffer would be empty)")
            if not 1 <= self.demo_batch <= self.batch_size - 1:
                raise ValueError(
                    f"--demo-ratio {self.demo_ratio} of --batch-size {self.batch_size} leaves no demo or "
                    "no online transition in a batch"
                )
        names = [n for n in self.demo_policies.split(",") if n]
        if not names or any(n not in DEMO_POLICIES for n in names):
            raise ValueError(
                f"--demo-policies takes a comma list of {', '.join(DEMO_POLICIES)}, got {self.demo_policies!r}"
            )
        if self.demo_steps and len(names) > self.num_envs:
            raise ValueError(f"--demo-policies names {len(names)} crawls for only {self.num_envs} envs")
        if self.height_min < 0 or self.height_max < 0:
            raise ValueError(f"stair heights must be >= 0 m, got [{self.height_min}, {self.height_max}]")
        if self.height_min > self.height_max:
            raise ValueError(f"--height-min {self.height_min} is above --height-max {self.height_max}")
        if self.height_max > 0.25:
            raise ValueError(f"--height-max must be <= 0.25 m, got {self.height_max}")
        for name, (a, b) in (("friction", FRICTION_LIMITS), ("payload", PAYLOAD_LIMITS)):
            lo, hi = getattr(self, f"{name}_min"), getattr(self, f"{name}_max")
            if not (math.isfinite(lo) and math.isfinite(hi) and a <= lo <= hi <= b):
                raise ValueError(f"need {a} <= --{name}-min <= --{name}-max <= {b}, got [{lo}, {hi}]")
        for name in ("start_xy_noise", "start_yaw_noise"):
            if not 0.0 <= getattr(self, name) <= 0.2 or not math.isfinite(getattr(self, name)):
                raise ValueError(f"--{name.replace('_', '-')} must be in [0, 0.2], got {getattr(self, name)}")
        if not 1 <= self.stairs_min <= self.stairs_max <= MAX_FLIGHT:
            raise ValueError(
                f"need 1 <= --stairs-min <= --stairs-max <= {MAX_FLIGHT}, got [{self.stairs_min}, {self.stairs_max}]"
            )
        if not 0.0 <= self.focus_share <= 1.0:
            raise ValueError(f"--focus-share must be in [0, 1], got {self.focus_share}")
        if self.focus_share > 0 and not (
            self.height_min <= self.focus_height_min <= self.focus_height_max <= self.height_max
        ):
            raise ValueError(
                f"need --height-min <= --focus-height-min <= --focus-height-max <= --height-max, got "
                f"[{self.focus_height_min}, {self.focus_height_max}] in [{self.height_min}, {self.height_max}]"
            )
        if (
            self.focus_share > 0
            and not self.stairs_min <= self.focus_stairs_min <= self.focus_stairs_max <= self.stairs_max
        ):
            raise ValueError(
                f"need --stairs-min <= --focus-stairs-min <= --focus-stairs-max <= --stairs-max, got "
                f"[{self.focus_stairs_min}, {self.focus_stairs_max}] in [{self.stairs_min}, {self.stairs_max}]"
            )
        if not (
            math.isfinite(self.tread_min)
            and math.isfinite(self.tread_max)
            and MIN_TREAD <= self.tread_min <= self.tread_max <= MAX_TREAD
        ):
            raise ValueError(
                f"need {MIN_TREAD} <= --tread-min <= --tread-max <= {MAX_TREAD} m, got "
                f"[{self.tread_min}, {self.tread_max}]"
            )
        t_lo, t_hi = self.focus_treads
        if self.focus_share > 0 and not t_lo <= t_hi:
            raise ValueError(
                f"need --focus-tread-min <= --focus-tread-max, both within the --tread range, got "
                f"[{self.focus_tread_min}, {self.focus_tread_max}] in [{self.tread_min}, {self.tread_max}]"
            )
        if not 0.0 < self.discounting <= 1.0:
            raise ValueError(f"--discounting must be in (0, 1], got {self.discounting}")
        if self.demo_steps < 0 or (self.demo_ratio == 0 and self.demo_steps * self.num_envs > self.replay_size):
            raise ValueError(
                f"--demo-steps x --num-envs must be in [0, --replay-size], got {self.demo_steps} x {self.num_envs}"
            )
        if self.min_replay < 0 or self.min_replay > self.replay_size:
            raise ValueError(f"--min-replay must be in [0, --replay-size], got {self.min_replay}")
        if self.n_step > 1 and self.min_replay < self.n_step * self.num_envs:
            raise ValueError(
                f"--min-replay must hold one chain of --n-step batched steps ({self.n_step} x {self.num_envs}), "
                f"got {self.min_replay}"
            )
        if self.n_step > 1 and self.demo_ratio > 0 and self.demo_steps < self.n_step:
            raise ValueError(f"--demo-steps must be >= --n-step with --demo-ratio, got {self.demo_steps}")
        check_writable(self.out, "--out", directory=True)
        if self.resume and not (Path(self.out) / "checkpoints").is_dir():
            raise ValueError(f"--resume: no checkpoints in {self.out}")
        if self.resume and self.force:
            raise ValueError("--resume continues the run in --out and --force replaces it: give one")
        if not self.resume and not self.force and _holds_checkpoints(Path(self.out)):
            raise ValueError(
                f"--out {self.out} holds another run's checkpoints: give --resume to continue it or "
                "--force to start afresh there"
            )
        if self.actor_learning_rate < 0:
            raise ValueError(f"--actor-learning-rate must be >= 0 (0: --learning-rate), got {self.actor_learning_rate}")
        if self.bc_weight < 0 or self.bc_decay < 0:
            raise ValueError(f"--bc-weight and --bc-decay must be >= 0, got {self.bc_weight} and {self.bc_decay}")
        if self.bc_weight > 0 and not self.init_policy:
            raise ValueError("--bc-weight needs --init-policy: the policy whose actions the actor is held near")
        self.validate_curriculum()
        if self.actor_hold < 0:
            raise ValueError(f"--actor-hold must be >= 0 gradient updates, got {self.actor_hold}")
        if self.init_policy and self.critic_privileged:
            raise ValueError(
                "--critic-privileged starts a critic on an observation no policy file holds: not with --init-policy"
            )
        if self.init_policy and (not self.resume or self.bc_weight > 0):  # a resume restores the actor it had
            self.check_init_policy()  # reached, but the BC anchor is read from the file again

    def validate_devices(self) -> None:
        """Raises ValueError naming the first invalid flag of --devices and the processes (`train.devices`; the
        local device count is checked where JAX starts, in `train.trainer.train`)."""
        from train.devices import check_distributed

        if self.devices < 0:
            raise ValueError(f"--devices must be >= 0 (0: all local devices), got {self.devices}")
        if self.backend == "cpu" and self.devices > 1:
            raise ValueError("--devices > 1 needs --backend mjx: the CPU twin's envs are worker processes")
        check_distributed(self.coordinator, self.num_processes, self.process_id)
        if self.backend == "cpu" and self.num_processes > 1:
            raise ValueError("--num-processes > 1 needs --backend mjx: the CPU twin's envs are worker processes")
        if self.num_envs % (max(self.devices, 1) * self.num_processes):
            raise ValueError(
                f"--num-envs {self.num_envs} does not divide by --devices {self.devices} x "
                f"--num-processes {self.num_processes}"
            )
        if self.resume and self.num_processes > 1:
            raise ValueError("--resume is for a run on one host: --num-processes > 1 saves only process 0's share")

    def validate_curriculum(self) -> None:
        """Raises ValueError naming the first invalid field of the preset, the curriculum or the evaluation grid."""
        from train import presets

        if self.preset and self.preset not in presets.PRESETS:
            raise ValueError(f"--preset must be one of {', '.join(presets.PRESETS)}, got {self.preset!r}")
        if not 0 <= self.curriculum_levels <= 100:
            raise ValueError(f"--curriculum-levels must be in [0, 100] (0: off), got {self.curriculum_levels}")
        if not 0.0 <= self.curriculum_height_share <= 1.0:
            raise ValueError(f"--curriculum-height-share must be in [0, 1], got {self.curriculum_height_share}")
        if not 0.0 <= self.curriculum_full_share < 1.0:
            raise ValueError(f"--curriculum-full-share must be in [0, 1), got {self.curriculum_full_share}")
        if not 0.0 <= self.curriculum_demote_progress <= 1.0:
            raise ValueError(f"--curriculum-demote-progress must be in [0, 1], got {self.curriculum_demote_progress}")
        if not 0 <= self.curriculum_init_level < max(self.curriculum_levels, 1):
            raise ValueError(
                "--curriculum-init-level must be in [0, --curriculum-levels - 1] (0 without --curriculum-levels), "
                f"got {self.curriculum_init_level}"
            )
        if not self.curriculum_levels and (
            self.curriculum_height_share != 1.0
            or self.curriculum_full_share
            or self.curriculum_demote_progress
            or self.curriculum_whole_stairs
        ):
            raise ValueError(
                "--curriculum-height-share, --curriculum-full-share, --curriculum-demote-progress and "
                "--curriculum-whole-stairs need --curriculum-levels"
            )
        if self.curriculum_per_axis and not (self.curriculum_levels and self.curriculum_height_share < 1.0):
            raise ValueError(
                "--curriculum-per-axis needs --curriculum-levels and a --curriculum-height-share below 1 (the "
                "riser's share of the banded axes)"
            )
        if self.curriculum_levels and self.focus_share:
            raise ValueError("--curriculum-levels replaces --focus-share: give one of them")
        if self.eval_every < 0:
            raise ValueError(f"--eval-every must be >= 0 env steps (0: off), got {self.eval_every}")
        if self.eval_episodes <= 0:
            raise ValueError(f"--eval-episodes must be > 0, got {self.eval_episodes}")
        self.eval_grid()

    def eval_grid(self) -> tuple[list[float], list[int], list[float]]:
        """(heights [m], flight lengths, treads [m]) of the evaluation grid; ValueError naming a bad flag."""
        from eval.select import parse_treads
        from eval.sweep import parse_stairs, parse_heights

        try:
            heights = [float(h) for h in parse_heights(self.eval_heights, "--eval-heights")]
            flights, treads = parse_stairs(self.eval_stairs), parse_treads(self.eval_treads)
        except ValueError as e:
            raise ValueError(
                f"the evaluation grid: {str(e).replace('--stairs', '--eval-stairs').replace('--treads', '--eval-treads')}"
            ) from None
        if max(flights) > MAX_FLIGHT:
            raise ValueError(f"--eval-stairs: at most {MAX_FLIGHT} steps, got {self.eval_stairs!r}")
        return heights, flights, treads

    def check_init_policy(self):
        """`init_policy` loaded (an `eval.policy.Policy`) if its actor fits these flags (observation layout,
        policy input, layer widths); raises ValueError (a `PolicyFileError`) naming the first mismatch."""
        from eval.policy import Policy, PolicyFileError, input_frame

        pol = Policy.load(self.init_policy, expect_obs_layout=[list(x) for x in obs_layout(self.obs_footholds)])
        frame, horizon, rise = input_frame(pol.header)
        if (frame, horizon, rise) != (self.obs_frame, self.goal_horizon, self.goal_rise_cap):
            raise PolicyFileError(
                f"--init-policy {self.init_policy} reads the observation in frame {frame!r}, goal "
                f"horizon {horizon}, goal rise {rise}; these flags: {self.obs_frame!r}, "
                f"{self.goal_horizon}, {self.goal_rise_cap}"
            )
        widths = [w.shape[1] for w in pol.weights[:-1]]
        if widths != [self.hidden] * self.layers:
            raise PolicyFileError(
                f"--init-policy {self.init_policy} has hidden layers {widths}, these flags "
                f"{[self.hidden] * self.layers} (--hidden, --layers)"
            )
        return pol

    @property
    def focus_treads(self) -> tuple[float, float]:
        """[m] the focus courses' tread range: --focus-tread-min/max clipped to the --tread range."""
        return max(self.focus_tread_min, self.tread_min), min(self.focus_tread_max, self.tread_max)

    @property
    def physics(self) -> Physics:
        """The per-episode physics of the flags: a range is off where it is the model's own value."""
        return Physics(
            friction=None if self.friction_min == self.friction_max == 1.0 else (self.friction_min, self.friction_max),
            payload=None if self.payload_min == self.payload_max == 0.0 else (self.payload_min, self.payload_max),
        )

    @property
    def critic_width(self) -> int:
        """Width of each of the critic's hidden layers (`critic_width`)."""
        return critic_width(self.hidden, self.critic_hidden)

    @property
    def demo_batch(self) -> int:
        """Demo transitions in every gradient batch (`demo_ratio` of `batch_size`, rounded)."""
        return int(round(self.demo_ratio * self.batch_size))


def critic_width(hidden: int, critic_hidden: int) -> int:
    """The critic's hidden width: `critic_hidden`, where 0 stands for the actor's `hidden`."""
    return critic_hidden or hidden


# the flags' groups, in the order `--help` shows them
GROUPS = {
    "run": (
        "preset",
        "backend",
        "workers",
        "num_envs",
        "num_timesteps",
        "seed",
        "out",
        "resume",
        "force",
        "steps_per_chunk",
        "overlap",
        "checkpoint_every",
        "checkpoint_minutes",
        "keep_checkpoints",
        "save_buffer",
        "max_buffer_mb",
        "max_minutes",
        "progress",
        "devices",
        "coordinator",
        "num_processes",
        "process_id",
    ),
    "course": (
        "height_min",
        "height_max",
        "stairs_min",
        "stairs_max",
        "tread_min",
        "tread_max",
        "curriculum_levels",
        "curriculum_height_share",
        "curriculum_full_share",
        "curriculum_per_axis",
        "curriculum_demote_progress",
        "curriculum_init_level",
        "curriculum_whole_stairs",
        "focus_share",
        "focus_height_min",
        "focus_height_max",
        "focus_stairs_min",
        "focus_stairs_max",
        "focus_tread_min",
        "focus_tread_max",
        "start_xy_noise",
        "start_yaw_noise",
    ),
    "physics": ("friction_min", "friction_max", "payload_min", "payload_max"),
    "gait": ("pitch_gain", "max_pitch", "stand_height", "stand_drop", "edge_nz"),
    "observation": ("obs_frame", "goal_horizon", "goal_rise", "obs_footholds", "critic_privileged"),
    "reward": ("r_fall", "stair_bonus"),
    "sac": (
        "hidden",
        "layers",
        "critic_hidden",
        "learning_rate",
        "actor_learning_rate",
        "discounting",
        "n_step",
        "batch_size",
        "grad_updates_per_step",
        "reward_scaling",
        "tau",
        "replay_size",
        "min_replay",
        "init_alpha",
        "fixed_alpha",
        "target_entropy",
        "critic_layer_norm",
    ),
    "demonstrations": ("demo_steps", "demo_policies", "demo_ratio"),
    "fine-tuning": ("init_policy", "actor_hold", "bc_weight", "bc_decay"),
    "evaluation": ("eval_every", "eval_episodes", "eval_heights", "eval_stairs", "eval_treads"),
}

BACKENDS = ("auto", "mjx", "cpu")
DEMO_POLICIES = ("baseline", "edge-aware")  # scripted crawls that can demonstrate (eval.baseline)


# where and how a run goes, not what it trains: --like leaves them
# Fields that policy files written before a rename record under their old names: old name -> today's
RENAMED = {
    "flight_min": "stairs_min",
    "flight_max": "stairs_max",
    "focus_flight_min": "focus_stairs_min",
    "focus_flight_max": "focus_stairs_max",
}
LIKE_SKIPS = ("out", "resume", "force", "progress", "devices", "coordinator", "num_processes", "process_id")


def _holds_checkpoints(out: Path) -> bool:
    """Whether `out/checkpoints` holds anything (a run's checkpoints, complete or not)."""
    ck = out / "checkpoints"
    return ck.is_dir() and any(ck.iterdir())


def _kind(f: dataclasses.Field):
    """argparse type of a TrainConfig field."""
    name = f.type if isinstance(f.type, str) else f.type.__name__
    return parse_bool if name == "bool" else {"int": int, "float": float, "str": str}[name]


def _shown_default(name: str, default) -> str:
    """The default `--help` shows: the default preset's value (per backend where it differs), else the field's."""
    from train import presets

    cpu, mjx = (presets.preset_fields(presets.DEFAULT, b).get(name, default) for b in ("cpu", "mjx"))
    return f"{cpu}" if cpu == mjx else f"{cpu} on the CPU, {mjx} with MJX"


def build_parser() -> argparse.ArgumentParser:
    """The command line: a flag per TrainConfig field, in the groups of `GROUPS`, plus --like. A flag that is
    not given is absent from the parsed namespace (argparse.SUPPRESS), so that only given flags override."""
    from train import presets

    p = ArgumentParser(
        prog="python -m train.sac",
        argument_default=argparse.SUPPRESS,
        description="Train SAC (Brax) over the MJX stable step to climb randomised stairs. "
        f"Presets: {', '.join(presets.PRESETS)} (default: {presets.DEFAULT}); "
        "a given flag overrides the preset's field.",
    )
    fields = {f.name: f for f in dataclasses.fields(TrainConfig)}
    for group, names in GROUPS.items():
        g = p.add_argument_group(group)
        for name in names:
            f, flag = fields[name], "--" + name.replace("_", "-")
            text = f"{f.metadata['help']} (default: {_shown_default(name, f.default)})"
            if _kind(f) is parse_bool:  # `--flag` alone means true; `--flag false` also works
                g.add_argument(flag, type=parse_bool, nargs="?", const=True, metavar="BOOL", help=text)
            else:
                g.add_argument(flag, type=_kind(f), help=text)
        if group == "run":
            g.add_argument(
                "--like",
                metavar="FILE",
                help="retrain with the config a policy file's header records (train_config), instead of a preset",
            )
    return p


def like_fields(path: str) -> dict:
    """The TrainConfig fields a policy file's header records (`train_config`, old names `RENAMED`), less `LIKE_SKIPS`; raises
    ValueError naming the file unless every recorded field is one of today's."""
    from eval.policy import Policy

    recorded = Policy.load(path).header.get("train_config")
    if not isinstance(recorded, dict):
        raise ValueError(f"--like {path}: the file records no train_config")
    recorded = {RENAMED.get(k, k): v for k, v in recorded.items()}
    unknown = sorted(set(recorded) - {f.name for f in dataclasses.fields(TrainConfig)})
    if unknown:
        raise ValueError(f"--like {path}: its train_config has fields train.sac no longer takes: {', '.join(unknown)}")
    fields = {f.name: f for f in dataclasses.fields(TrainConfig)}
    for k, v in recorded.items():
        kind = _kind(fields[k])
        want = bool if kind is parse_bool else (int, float) if kind is float else kind
        if not isinstance(v, want) or (kind is int and isinstance(v, bool)):
            raise ValueError(
                f"--like {path}: train_config field {k} is {v!r}, not a {getattr(kind, '__name__', 'bool')}"
            )
    return {k: v for k, v in recorded.items() if k not in LIKE_SKIPS}


def detect_backend() -> str:
    """'mjx' where JAX has an accelerator, else 'cpu' (the twin, measured faster on a CPU). Imports JAX."""
    import jax

    return "cpu" if jax.default_backend() == "cpu" else "mjx"


def resolve(given: dict) -> TrainConfig:
    """The TrainConfig of the parsed flags `given` (only those on the command line): --like's recorded config
    or the preset's fields on the backend ('auto': `detect_backend`), with the given flags over them."""
    from train import presets

    given = dict(given)
    like = given.pop("like", None)
    if like is not None:
        if "preset" in given:
            raise ValueError("--like and --preset both choose the config: give one")
        return TrainConfig(**{**like_fields(like), **given})
    backend = given.get("backend", "auto")
    if backend not in BACKENDS:
        raise ValueError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "auto":  # several processes: no JAX before jax.distributed.initialize (mjx, checked in train.sac)
        backend = "mjx" if given.get("num_processes", 1) > 1 else detect_backend()
    return presets.resolve(TrainConfig, given.pop("preset", presets.DEFAULT), backend, given)


def parse_args(argv=None) -> TrainConfig:
    """CLI -> validated TrainConfig; bad input exits with status 2 and one line."""
    ns = build_parser().parse_args(argv)
    try:
        cfg = resolve(vars(ns))
        cfg.validate()
    except (ValueError, TypeError) as e:
        raise SystemExit(fail(e))
    return cfg
