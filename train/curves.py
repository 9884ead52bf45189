"""Learning-curve landmarks of a run's episode log (no JAX): when training first succeeded, and when
the rolling success rate of the training episodes (window 50, the paper's Fig. 8) first reached 50 %
and 90 %."""

from __future__ import annotations

import numpy as np

WINDOW = 50
RATES = (0.5, 0.9)


def first_reaching(episodes: list[dict], rate: float, window: int = WINDOW) -> dict | None:
    """The episode at which the rolling success over the last `window` episodes first reached `rate`
    (a full window needed): {episode, env_steps, wall_s}, or None if it never did."""
    wins = np.array([e["success"] for e in episodes], dtype=float)
    if len(wins) < window:
        return None
    rolling = np.convolve(wins, np.ones(window) / window, mode="valid")
    hit = np.nonzero(rolling >= rate - 1e-12)[0]
    return _mark(episodes, int(hit[0]) + window - 1) if hit.size else None


def first_success(episodes: list[dict]) -> dict | None:
    """The first successful episode: {episode, env_steps, wall_s}, or None."""
    hit = [i for i, e in enumerate(episodes) if e["success"]]
    return _mark(episodes, hit[0]) if hit else None


def _mark(episodes: list[dict], i: int) -> dict:
    e = episodes[i]
    return {
        "episode": i + 1,
        "env_steps": int(e["env_step"]) if "env_step" in e else None,
        "wall_s": float(e["wall_s"]),
    }


def learning_marks(episodes: list[dict], window: int = WINDOW) -> dict:
    """{first_success, success_50, success_90}: each {episode, env_steps, wall_s} or None."""
    marks = {"first_success": first_success(episodes)}
    for rate in RATES:
        marks[f"success_{round(100 * rate)}"] = first_reaching(episodes, rate, window)
    return marks
