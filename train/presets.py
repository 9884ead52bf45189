"""Named training recipes: `python -m train.sac --preset NAME` (default: `stairs`).

Each preset is a base plus its differences, as MuJoCo Playground's `config/` presets: `RECIPE` holds what
the learnt recipes share (the networks, gait and SAC settings that made SAC climb here, docs/RESULTS.md),
and each preset names only the fields in which it differs from `train.config.TrainConfig`'s defaults. What
depends on where the envs step, the number of envs, the batch, the gradient updates per batched step, the demo
steps per env and the length of the run, comes from `SIZES[preset][backend]`; a flag given on the command line
overrides any field, and only a flag that is given does (`resolve`).
"""

from __future__ import annotations

import dataclasses

DEFAULT = "stairs"

# What the learnt recipes share: a 2 x 256 actor and a 2 x 512 critic reading a body-frame observation with
# the goal's distance in view (3 m) and no height ahead (goal rise 0), a trunk that pitches with the stairs
# and lowers on a flight, SAC at alpha0 0.01 with a LayerNorm critic, edge-aware crawl demonstrations,
# eq. 2's fall at -3 and eq. 6 at the climb's rate.
RECIPE = {
    "hidden": 256,
    "layers": 2,
    "critic_hidden": 512,
    "obs_frame": "body",
    "goal_horizon": 3.0,
    "goal_rise": 0.0,
    "pitch_gain": 1.0,
    "max_pitch": 0.5,
    "stand_drop": 0.3,
    "learning_rate": 1e-4,
    "init_alpha": 0.01,
    "critic_layer_norm": True,
    "demo_steps": 128,
    "demo_policies": "edge-aware",
    "r_fall": -3.0,
    "stair_bonus": "rate",
}

PRESETS: dict[str, dict] = {
    # TrainConfig's own field defaults and no recipe: the start of a recipe of one's own (and of the tests)
    "base": {},
    # the courses users meet, learnt through the adaptive curriculum; its grid is the shipping rule's
    "stairs": {
        **RECIPE,
        "height_min": 0.03,
        "height_max": 0.18,
        "stairs_min": 1,
        "stairs_max": 10,
        "tread_min": 0.2,
        "tread_max": 0.45,
        "friction_min": 0.5,
        "friction_max": 1.2,
        "payload_min": 0.0,
        "payload_max": 3.0,
        "curriculum_levels": 10,
        "eval_heights": "0.05,0.10,0.15",
        "eval_stairs": "1,3,6,10",
        "eval_treads": "0.3",
    },
    # the same recipe on the shipped policy's own grid: flights of 1-4 steps of 5-15 cm, treads 0.25-0.35 m
    "grid": {
        **RECIPE,
        "height_min": 0.05,
        "height_max": 0.15,
        "stairs_min": 1,
        "stairs_max": 4,
        "tread_min": 0.25,
        "tread_max": 0.35,
        "curriculum_levels": 10,
        "eval_heights": "0.05,0.10,0.15",
        "eval_stairs": "1,2,3,4",
        "eval_treads": "0.25,0.3,0.35",
    },
    # the paper's setup: one 10 cm stair, the world frame, 4 x 512 nets, Brax SAC's defaults, eq. 2's -0.3
    "paper": {
        "height_min": 0.10,
        "height_max": 0.10,
        "stairs_min": 1,
        "stairs_max": 1,
        "tread_min": 0.3,
        "tread_max": 0.3,
        "obs_frame": "world",
        "hidden": 512,
        "layers": 4,
        "learning_rate": 1e-4,
        "discounting": 0.9,
        "init_alpha": 1.0,
        "critic_layer_norm": False,
        "demo_steps": 0,
        "r_fall": -0.3,
        "stair_bonus": "each",
        "eval_heights": "0.07,0.10,0.13",
        "eval_stairs": "1",
    },
}

# Envs, batch, gradient updates per batched step, demo steps per env and run length per backend: the CPU
# twin's 32 envs on 2 cores, and 4096 MJX envs on one GPU with 960 updates of batch 512 per batched step (one
# update per 4.3 env steps, near the CPU's one per 4), 16 crawl steps of demonstrations per env and first
# curriculum levels drawn from 0 to 9, as each of the many envs plays only a few episodes; how they were
# chosen: docs/BENCHMARKS.md ("Current figures") and docs/RESULTS.md ("On one GPU at 4,096 envs").
_CPU = {
    "num_envs": 32,
    "batch_size": 256,
    "grad_updates_per_step": 8,
    "min_replay": 1024,
    "steps_per_chunk": 4,
    "num_timesteps": 750_000,
    "eval_every": 50_000,
}
_MJX = {
    "num_envs": 4096,
    "batch_size": 512,
    "grad_updates_per_step": 960,
    "min_replay": 32768,
    "demo_steps": 16,
    "curriculum_init_level": 9,
    "steps_per_chunk": 4,
    "num_timesteps": 1_700_000,
    "eval_every": 150_000,
    "checkpoint_minutes": 2.0,
}
SIZES: dict[str, dict[str, dict]] = {
    "base": {"cpu": {}, "mjx": {}},
    "stairs": {"cpu": _CPU, "mjx": _MJX},
    "grid": {"cpu": _CPU, "mjx": _MJX},
    "paper": {
        "cpu": {**_CPU, "batch_size": 256},
        "mjx": {**_MJX, "batch_size": 256, "demo_steps": 0, "curriculum_init_level": 0},
    },
}


def preset_fields(name: str, backend: str) -> dict:
    """The fields preset `name` sets on `backend` ('cpu' or 'mjx'): its differences, then its sizes."""
    if name not in PRESETS:
        raise ValueError(f"--preset must be one of {', '.join(PRESETS)}, got {name!r}")
    return {**PRESETS[name], **SIZES[name][backend]}


def resolve(base_cls, name: str, backend: str, given: dict):
    """`base_cls` (a dataclass: TrainConfig) with preset `name`'s fields on `backend`, then the `given` flags."""
    names = {f.name for f in dataclasses.fields(base_cls)}
    fields = {**preset_fields(name, backend), **given, "preset": name, "backend": backend}
    unknown = sorted(set(fields) - names)
    if unknown:
        raise ValueError(f"preset {name!r} sets unknown fields {unknown}")
    return base_cls(**fields)
