"""The paper's Figures 8-9 from a run's episode log: rolling success (window 50) and rolling return
(window 100) with its 95% band c = 1.96 sigma / sqrt(n) (eq. 7)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from jaxstep.cli import pyplot


def rolling(x: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean, std, n) over the trailing `window` values at each index (shorter at the start)."""
    x = np.asarray(x, dtype=np.float64)
    mean, std, n = np.empty(len(x)), np.empty(len(x)), np.empty(len(x))
    for i in range(len(x)):
        w = x[max(0, i - window + 1) : i + 1]
        mean[i], std[i], n[i] = w.mean(), w.std(), len(w)
    return mean, std, n


def plot_curves(episodes: list[dict], out_dir: str | Path) -> list[Path]:
    """Writes success_rate.png (Fig. 8) and return.png (Fig. 9); returns their paths."""
    plt = pyplot()

    out_dir = Path(out_dir)
    succ = np.array([e["success"] for e in episodes], dtype=float)
    ret = np.array([e["return"] for e in episodes], dtype=float)
    idx = np.arange(1, len(episodes) + 1)
    paths = []

    fig, ax = plt.subplots(figsize=(7, 3.5))
    if len(succ):
        ax.plot(idx, succ, ".", ms=2, alpha=0.3, label="episode (0/1)")
        ax.plot(idx, rolling(succ, 50)[0], lw=2, label="rolling mean, window 50")
        ax.legend(loc="lower right")
    ax.set(xlabel="episode", ylabel="stair climbed", ylim=(-0.05, 1.05), title="Stair-climbing success (paper Fig. 8)")
    fig.tight_layout()
    paths.append(out_dir / "success_rate.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    if len(ret):
        mean, std, n = rolling(ret, 100)
        band = 1.96 * std / np.sqrt(n)
        ax.plot(idx, mean, lw=2, label="rolling mean, window 100")
        ax.fill_between(idx, mean - band, mean + band, alpha=0.3, label="95% band, 1.96 sigma / sqrt(n)")
        ax.legend(loc="lower right")
    ax.set(xlabel="episode", ylabel="episode return", title="Cumulative reward per episode (paper Fig. 9)")
    fig.tight_layout()
    paths.append(out_dir / "return.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def plot_curriculum(history: list[list[int]], levels: int, path: str | Path, axes: tuple[str, ...] = ("",)) -> Path:
    """curriculum.png: the share of envs at each curriculum level over env steps (stacked), and the share at
    the top level (the figure to read: the mean level settles mid-scale once envs re-draw at the top); one
    panel per axis that holds a level of its own (`axes`, their names; [""]: one level of all).
    history: rows of [env_step, envs at level 0, ..., envs at level levels - 1], those counts axis after axis."""
    plt = pyplot()

    rows = np.asarray(history, dtype=np.float64).reshape(-1, len(axes) * levels + 1)
    fig, panels = plt.subplots(len(axes), 1, figsize=(7, 1.0 + 2.5 * len(axes)), sharex=True, squeeze=False)
    colours = plt.get_cmap("viridis")(np.linspace(0, 1, levels))
    for i, (name, ax) in enumerate(zip(axes, panels[:, 0])):
        if len(rows):
            counts = rows[:, 1 + i * levels : 1 + (i + 1) * levels]
            steps, share = rows[:, 0], counts / np.maximum(counts.sum(axis=1, keepdims=True), 1.0)
            ax.stackplot(steps, share.T, colors=colours, labels=[str(k) for k in range(levels)], alpha=0.85)
            ax.plot(steps, share[:, -1], "k-", lw=1.5, label="at the top level")
            if i == 0:
                ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7, title="level")
        title = f"Curriculum levels: {name}" if name else "Curriculum levels"
        ax.set(ylabel="share of envs", ylim=(0, 1), title=title)
    panels[-1, 0].set(xlabel="env steps")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
