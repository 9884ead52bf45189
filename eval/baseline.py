"""The scripted baseline ("stable gait only", the paper's ablation): a fixed crawl with fixed steps.

Lateral-sequence crawl RR, FR, RL, FL with constant (dx, dy, h); it never looks at the observation.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxstep import gait, task
from jaxstep import kinematics as K
from models import stairs

CRAWL_ORDER = (2, 0, 3, 1)  # RR, FR, RL, FL


@dataclasses.dataclass(frozen=True)
class BaselinePolicy:
    """Fixed crawl; `act(obs, step)` returns the action for macro-step `step` of the episode."""

    dx: float = 0.10  # [m]
    dy: float = 0.0  # [m]
    h: float = 0.15  # [m]
    order: tuple = CRAWL_ORDER
    step_cfg: gait.StableStepConfig = gait.StableStepConfig()
    name: str = "baseline"

    def act(self, obs: np.ndarray, step: int) -> np.ndarray:
        leg = self.order[step % len(self.order)]
        return task.step_to_action(leg, np.float64(self.dx), np.float64(self.dy), np.float64(self.h), self.step_cfg)

    def actions(self, obs, step, course=None):
        """obs: (B, OBS_SIZE), step: () or (B,) macro-step index of each episode (may be traced);
        course: unused (the crawl is blind to the layout) -> (B, 4) actions in [-1, 1] (NumPy or JAX)."""
        xp = K.xp_of(obs, step)
        leg = xp.asarray(self.order)[xp.asarray(step) % len(self.order)] + xp.zeros(obs.shape[0], dtype=int)
        zero = 0.0 * obs[:, 0]
        return task.step_to_action(leg + zero, self.dx + zero, self.dy + zero, self.h + zero, self.step_cfg).T


@dataclasses.dataclass(frozen=True)
class EdgeAwareCrawl:
    """The same crawl, but each foot's step is chosen from its own x so that it never lands on an edge.

    Knows where the risers are in x (those of `stairs_cfg`, or of each episode's course when `actions`
    is given one), not how high they are. A foot
    far from its next riser takes steps of (`dx`, `h`), but stops `approach` short of the riser;
    from there it crosses in one step with the riser under the parabola's apex (h = 0.20 m), landing
    at least `clearance` past the edge. Not the paper's ablation: a reference for what foot
    placement alone buys on this robot."""

    stairs_cfg: stairs.StairsConfig = stairs.StairsConfig()
    dx: float = 0.10  # [m] step length away from the risers
    h: float = 0.10  # [m] apex height away from the risers
    approach: float = 0.10  # [m] where a foot waits before its crossing step, short of the riser
    clearance: float = 0.06  # [m] how far past the edge a crossing step lands, at least
    over: float = 0.03  # [m] a foot this far past a riser counts as over it
    order: tuple = CRAWL_ORDER
    step_cfg: gait.StableStepConfig = gait.StableStepConfig()
    name: str = "edge-aware"

    def foot_step(self, foot_x, course=None):
        """foot_x: (B,) foot x [m] (NumPy or JAX); course: None (the risers of `stairs_cfg`) or
        (tread (B,) [m], steps (B,)) of each episode's flight, at most `stairs_cfg.n_stairs` steps
        -> (dx, h): (B,) each [m]."""
        xp = K.xp_of(foot_x)
        c, (lo, hi) = self.stairs_cfg, self.step_cfg.dx_range
        tread, steps = (c.tread, None) if course is None else (xp.asarray(course[0]), xp.asarray(course[1]))
        gaps = stairs.risers_x(tread, c, steps) - foot_x[:, None]  # (B, n_stairs)
        gap = xp.min(xp.where(gaps > -self.over, gaps, xp.inf), axis=1)  # to the next riser; inf past the last
        far = gap - self.approach > self.dx - 0.02  # a normal step ends near or short of the waiting point
        closing = gap > self.approach + 0.03
        dx = xp.where(far, self.dx, xp.where(closing, gap - self.approach, xp.maximum(2.0 * gap, gap + self.clearance)))
        h = xp.where(far | closing, self.h, self.step_cfg.h_range[1])
        return xp.clip(xp.where(xp.isfinite(gap), dx, self.dx), lo, hi), h

    def actions(self, obs, step, course=None):
        """obs: (B, OBS_SIZE), step: () or (B,) macro-step index of each episode (may be traced);
        course: None or (tread (B,), steps (B,)) of each episode (`foot_step`) -> (B, 4) actions in
        [-1, 1] (NumPy or JAX)."""
        xp = K.xp_of(obs, step)
        leg = xp.asarray(self.order)[xp.asarray(step) % len(self.order)] + xp.zeros(obs.shape[0], dtype=int)
        foot_x = task.obs_slice("feet").start + 3 * leg  # column of the moving foot's x
        dx, h = self.foot_step(xp.take_along_axis(obs, foot_x[:, None], axis=1)[:, 0], course)
        zero = 0.0 * dx
        return task.step_to_action(leg + zero, dx, zero, h, self.step_cfg).T

    def act(self, obs: np.ndarray, step: int) -> np.ndarray:
        return self.actions(np.asarray(obs, dtype=np.float64)[None, :], step)[0]


@dataclasses.dataclass(frozen=True)
class SplitDemo:
    """Several scripted crawls side by side, for demonstrations: of a batch of B envs, env i follows
    `policies[i * len(policies) // B]` (the envs split into equal blocks, one crawl each)."""

    policies: tuple

    def actions(self, obs, step, course=None):
        """obs: (B, OBS_SIZE), step: () or (B,), course: None or (tread (B,), steps (B,)) of each
        episode -> (B, 4) actions (NumPy or JAX)."""
        xp = K.xp_of(obs, step)
        which = (xp.arange(obs.shape[0]) * len(self.policies)) // obs.shape[0]
        acts = xp.stack([p.actions(obs, step, course) for p in self.policies])  # (P, B, 4)
        return xp.take_along_axis(acts, which[None, :, None], axis=0)[0]
