"""Episodes of the stair task in CPU MuJoCo: the CPU stable step with the shared task definition."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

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


def draw_start_noise(cfg: EpisodeConfig, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """A start perturbation drawn from `rng`: (xy offset (2,) [m], yaw [rad])."""
    xy = rng.uniform(-cfg.start_xy_noise, cfg.start_xy_noise, size=2)
    return xy, float(rng.uniform(-cfg.start_yaw_noise, cfg.start_yaw_noise))


def start_noise(cfg: EpisodeConfig, seed: int) -> tuple[np.ndarray, float]:
    """The seeded start perturbation of episode `seed`: (xy offset (2,) [m], yaw [rad]).
    Shared by the CPU episodes and the MJX sweep, so both start episode `seed` identically."""
    return draw_start_noise(cfg, np.random.default_rng(seed))


def start_pose(scene: Scene, cfg: stairs.StairsConfig, height: float, xy, yaw: float) -> None:
    """Standing keyframe moved by xy (2,) [m] and turned by yaw [rad], in front of a stair of `height` [m]."""
    m, d = scene.model, scene.data
    stairs.reset_standing(m, d, height, cfg)
    d.qpos[0:2] += xy
    rot = np.zeros(4)
    mujoco.mju_mulQuat(rot, np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]), d.qpos[3:7].copy())
    d.qpos[3:7] = rot
    mujoco.mj_forward(m, d)


def observe(scene: Scene, goal: np.ndarray) -> tuple[np.ndarray, gait.Measurement]:
    meas = cpu_step.measure(scene.ids, scene.model, scene.data)
    return task.observation(goal, meas.com, meas.feet, meas.foot_fz), meas


class StepOutcome(NamedTuple):
    """What one macro-step of `CpuTask` gives back."""

    obs: np.ndarray  # (OBS_SIZE,) float64
    verdict: task.Verdict
    result: gait.StepResult


class CpuTask:
    """The stair task in CPU MuJoCo: the CPU stable step judged by `task.judge_step`, the same
    definition as the Brax env's. Used by `run_episode` and the Gymnasium env."""

    def __init__(self, scene: Scene, cfg: EpisodeConfig):
        self.scene, self.cfg = scene, cfg
        self.height, self.goal, self.steps, self.passed, self.best_x = 0.0, np.zeros(3), 0, False, 0.0
        self.meas = None

    def reset(self, height: float, xy=(0.0, 0.0), yaw: float = 0.0) -> np.ndarray:
        """Starts an episode before a stair of `height` [m]; returns the first observation."""
        start_pose(self.scene, self.cfg.stairs, height, np.asarray(xy, dtype=np.float64), yaw)
        self.height, self.steps, self.passed = float(height), 0, False
        self.goal = np.asarray(stairs.goal_position(np.float64(height), self.cfg.stairs))
        obs, self.meas = observe(self.scene, self.goal)
        self.best_x = float(self.meas.com[0])
        return obs

    def step(self, action, on_tick=None) -> StepOutcome:
        """One macro-step for action (4,) in [-1, 1]; `on_tick(data)` after every control tick."""
        sc, cfg = self.scene, self.cfg
        leg, dx, dy, h = task.action_to_step(np.asarray(action, dtype=np.float64), cfg.step)
        com_before = self.meas.com
        res = cpu_step.stable_step(sc.model, sc.data, int(leg), dx, dy, h, cfg.step, sc.ids, on_tick)
        self.steps += 1
        obs, self.meas = observe(sc, self.goal)
        obs, finite = task.finite_observation(obs, sc.data.qpos, sc.data.qvel)
        v = task.judge_step(com_before, self.meas.com, self.meas.feet, self.goal, res.outcome == gait.FELL, finite,
                            self.passed, self.best_x, self.steps, cfg.stairs.last_riser_x, cfg.task)
        self.passed, self.best_x = bool(v.passed), float(v.best_x)
        return StepOutcome(obs=obs, verdict=v, result=res)


def run_episode(policy, scene: Scene, cfg: EpisodeConfig, seed: int, on_tick=None) -> dict:
    """One episode; returns its record (success, fall, macro-steps, return, reward terms, outcomes).
    `on_tick(data)` is called after every control tick of every stable step (rendering)."""
    env = CpuTask(scene, cfg)
    xy, yaw = start_noise(cfg, seed)
    obs = env.reset(cfg.height, xy, yaw)
    ret, outcomes = 0.0, [0, 0, 0, 0]
    terms = {name: 0.0 for name in task.StepReward._fields}
    success = fell = False
    physics_steps = 0
    com_x = float(env.meas.com[0])
    while env.steps < cfg.task.max_steps:
        out = env.step(policy.act(obs, env.steps), on_tick)
        obs, v = out.obs, out.verdict
        physics_steps += out.result.physics_steps
        outcomes[out.result.outcome] += 1
        for name, x in zip(task.StepReward._fields, v.terms):
            terms[name] += float(x)
        ret += float(v.reward)
        fell, success, com_x = bool(v.fell), bool(v.success), float(v.com[0])
        if fell or success:
            break
    return {
        "seed": seed, "height": cfg.height, "success": success, "fell": fell, "steps": env.steps,
        "physics_steps": physics_steps, "final_x": com_x, "return": ret,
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
