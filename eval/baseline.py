"""The scripted baseline ("stable gait only", the paper's ablation): a fixed crawl with fixed steps.

Lateral-sequence crawl RR, FR, RL, FL with constant (dx, dy, h); it never looks at the observation.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxstep import gait, task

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
        return task.step_to_action(leg, np.float64(self.dx), np.float64(self.dy), np.float64(self.h),
                                   self.step_cfg)
