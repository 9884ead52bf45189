"""Episodes of the stair task in CPU MuJoCo: the CPU stable step with the shared task definition."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from eval import cpu_step
from jaxstep import gait, task
from models import stairs


@dataclasses.dataclass(frozen=True)
class EpisodeConfig:
    """What an evaluation episode is."""

    height: float = 0.10  # [m] step height
    stairs: stairs.StairsConfig = stairs.StairsConfig()
    step: gait.StableStepConfig = gait.StableStepConfig()
    task: task.TaskConfig = task.TaskConfig()
    start_xy_noise: float = 0.02  # [m] uniform perturbation of the start position
    start_yaw_noise: float = 0.03  # [rad] uniform perturbation of the start heading


class Scene:
    """A compiled CPU scene for one stairs layout; names resolved once."""

    def __init__(self, cfg: stairs.StairsConfig):
        self.cfg = cfg
        self.model = stairs.build_model(cfg)
        self.data = mujoco.MjData(self.model)
        self.ids = stairs.SceneIds.from_model(self.model, cfg.n_steps)


def start_noise(cfg: EpisodeConfig, seed: int) -> tuple[np.ndarray, float]:
    """The seeded start perturbation of episode `seed`: (xy offset (2,) [m], yaw [rad]).
    Shared by the CPU episodes and the MJX sweep, so both start episode `seed` identically."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-cfg.start_xy_noise, cfg.start_xy_noise, size=2)
    return xy, float(rng.uniform(-cfg.start_yaw_noise, cfg.start_yaw_noise))


def reset(scene: Scene, cfg: EpisodeConfig, seed: int) -> None:
    """Standing keyframe at x ~ 0, perturbed by the seeded start noise, in front of the stair."""
    m, d = scene.model, scene.data
    stairs.reset_standing(m, d, cfg.height, cfg.stairs)
    xy, yaw = start_noise(cfg, seed)
    d.qpos[0:2] += xy
    rot = np.zeros(4)
    mujoco.mju_mulQuat(rot, np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]), d.qpos[3:7].copy())
    d.qpos[3:7] = rot
    mujoco.mj_forward(m, d)


def observe(scene: Scene, goal: np.ndarray) -> tuple[np.ndarray, gait.Measurement]:
    meas = cpu_step.measure(scene.ids, scene.model, scene.data)
    return task.observation(goal, meas.com, meas.feet, meas.foot_fz), meas


def run_episode(policy, scene: Scene, cfg: EpisodeConfig, seed: int, on_tick=None) -> dict:
    """One episode; returns its record (success, fall, macro-steps, return, reward terms, outcomes).
    `on_tick(data)` is called after every control tick of every stable step (rendering)."""
    reset(scene, cfg, seed)
    goal = np.asarray(stairs.goal_position(np.float64(cfg.height), cfg.stairs))
    last_riser = cfg.stairs.riser_x + (cfg.stairs.n_steps - 1) * cfg.stairs.tread
    obs, meas = observe(scene, goal)
    passed, ret, outcomes = False, 0.0, [0, 0, 0, 0]
    terms = {name: 0.0 for name in task.StepReward._fields}
    success = fell = False
    steps = 0
    physics_steps = 0
    while steps < cfg.task.max_steps:
        action = np.asarray(policy.act(obs, steps), dtype=np.float64)
        leg, dx, dy, h = task.action_to_step(action, cfg.step)
        com_before = meas.com
        res = cpu_step.stable_step(scene.model, scene.data, int(leg), dx, dy, h, cfg.step, scene.ids, on_tick)
        steps += 1
        physics_steps += res.physics_steps
        outcomes[res.outcome] += 1
        obs, meas = observe(scene, goal)
        fell = res.outcome == gait.FELL or not np.all(np.isfinite(obs))
        on_top = bool(task.feet_on_top(meas.feet, last_riser, goal[2]))
        passed_now = on_top and not passed
        passed = passed or on_top
        r = task.step_reward(com_before, meas.com, goal, fell, passed_now, steps, cfg.task)
        for name, v in zip(task.StepReward._fields, r):
            terms[name] += float(v)
        ret += float(r.total())
        success = bool(task.reached_goal(meas.com, goal, on_top, cfg.task)) and not fell
        if fell or success:
            break
    return {
        "seed": seed, "height": cfg.height, "success": success, "fell": fell, "steps": steps,
        "physics_steps": physics_steps, "final_x": float(meas.com[0]), "return": ret,
        "reward_terms": terms, "outcomes": dict(zip(gait.OUTCOME_NAMES, outcomes)),
    }


def summarize(records: list[dict]) -> dict:
    """Success rate, falls and mean macro-steps of the successful episodes."""
    n = len(records)
    wins = [r for r in records if r["success"]]
    return {
        "episodes": n,
        "success_rate": len(wins) / n if n else 0.0,
        "falls": sum(r["fell"] for r in records),
        "mean_steps": float(np.mean([r["steps"] for r in wins])) if wins else None,
    }
