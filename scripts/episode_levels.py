"""Where a run's training episodes were played: episodes and success at each curriculum level, and how many
met the courses the shipping rule's hardest rows ask for (single stairs of 13.5 cm and more, flights of 6 and
of 8 or more stairs), and how many were played at friction 0.65 or less or drawn from the whole ranges
(`--curriculum-full-share`), with their success, and how far along their flights the falls came
(`fall_progress`), and the share and success of the episodes at each flight length and riser nearest the rule's
5 / 10 / 15 cm (`flight_cells`: which of the rule's flight cells the curriculum drew). Then, level by level, the
success and fall rates of the episodes in the harder and the easier half of that level's draws on each axis of
the course (`axis_split`): which axis holds an env at its level. Where the curriculum bands other axes than the riser
(`--curriculum-height-share`, `--curriculum-per-axis`), the episodes and success at each level of each banded
axis (`by_banded_axis`). With per-axis levels an episode's level is that of the axis it banded, so the tables by
level mix the axes' levels; read `by_banded_axis` there.

    python scripts/episode_levels.py runs/stairs/episodes.json
"""

import json
import sys

import numpy as np

from jaxstep.curriculum import AXES, EASY_TREAD


def hardness(e: list[dict]) -> dict[str, np.ndarray]:
    """Each recorded axis of the episodes' courses as a number that grows with the course's difficulty: the
    riser [m], the stairs of the flight, the tread's distance from `EASY_TREAD` [m], minus the friction, the
    payload [kg]."""
    axes = {
        "riser": [x["height"] for x in e],
        "stairs": [x["stairs"] for x in e],
        "tread": [abs(x["tread"] - EASY_TREAD) for x in e],
    }
    if "friction" in e[0]:
        axes["friction"] = [-x["friction"] for x in e]
    if "payload" in e[0]:
        axes["payload"] = [x["payload"] for x in e]
    return {name: np.asarray(v, dtype=np.float64) for name, v in axes.items()}


def axis_split(level, success, fell, axes: dict[str, np.ndarray], min_episodes: int = 50) -> list[dict]:
    """For each level with `min_episodes` or more episodes, and each axis of `axes` (episode -> hardness), the
    success and fall rates of the episodes above that level's median on the axis (the harder half) and of the
    rest (the easier half): [{"level", "episodes", "success", "fell", "axes": {AXIS: (hard success, hard fell,
    easy success, easy fell), or None where the level's draws on the axis do not differ}}]."""
    rows = []
    for k in range(int(level.max()) + 1):
        at = level == k
        if at.sum() < min_episodes:
            continue
        row = {"level": k, "episodes": int(at.sum()), "success": success[at].mean(), "fell": fell[at].mean()}
        row["axes"] = {}
        for name, v in axes.items():
            hard = at & (v > np.median(v[at]))
            easy = at & ~hard
            row["axes"][name] = (
                None
                if not hard.any() or not easy.any()
                else (success[hard].mean(), fell[hard].mean(), success[easy].mean(), fell[easy].mean())
            )
        rows.append(row)
    return rows


def split_text(row: dict) -> str:
    """One level of `axis_split` as a line: success / falls overall, then per axis, harder half | easier half."""
    parts = [f"level {row['level']} ({row['episodes']} episodes): {row['success']:.2f} / {row['fell']:.2f}"]
    for name, rates in row["axes"].items():
        if rates is not None:
            parts.append(f"{name} {rates[0]:.2f} / {rates[1]:.2f} | {rates[2]:.2f} / {rates[3]:.2f}")
    return "; ".join(parts)


def by_banded_axis(e: list[dict], levels: int) -> dict[str, tuple[list[int], list]]:
    """For each axis that episodes of `e` banded (their "axis"; none recorded: {}), (episodes at each level,
    success at each level, None where there were none)."""
    out = {}
    for a, name in enumerate(AXES):
        on = [x for x in e if x.get("axis", -1) == a]
        if on:
            level = np.array([x["level"] for x in on])
            success = np.array([x["success"] for x in on])
            counts = np.bincount(level, minlength=levels).tolist()
            rates = [round(float(success[level == k].mean()), 2) if counts[k] else None for k in range(levels)]
            out[name] = (counts, rates)
    return out


def fall_progress(e: list[dict]) -> dict[str, int] | None:
    """The falls of `e` by how far along their flight they came ("passed", the stairs all four feet passed; not
    recorded: None): none passed, under half the flight, half or more (those a demotion progress of 0.5 holds)."""
    falls = [x for x in e if x["fell"]]
    if not falls or "passed" not in falls[0]:
        return None
    share = np.array([x["passed"] / max(x["stairs"], 1) for x in falls])
    return {
        "falls": len(falls),
        "none": int(np.sum(share == 0)),
        "under half": int(np.sum((share > 0) & (share < 0.5))),
        "half or more": int(np.sum(share >= 0.5)),
    }


def flight_cells(e: list[dict], risers=(0.05, 0.10, 0.15)) -> dict[tuple[int, float], tuple[float, float | None]]:
    """(stairs, riser [m]) -> (share of the episodes of `e`, their success; None where there were none), each
    episode at its flight's stairs and the riser of `risers` nearest its own, for every flight length recorded."""
    height = np.array([x["height"] for x in e])
    stairs = np.array([x["stairs"] for x in e])
    success = np.array([x["success"] for x in e], dtype=np.float64)
    risers_m = np.asarray(risers)
    nearest = risers_m[np.abs(height[:, None] - risers_m[None, :]).argmin(axis=1)]
    out = {}
    for n in range(int(stairs.min()), int(stairs.max()) + 1):
        for r in risers:
            at = (stairs == n) & (nearest == r)
            out[(n, r)] = (float(at.mean()), float(success[at].mean()) if at.any() else None)
    return out


def main(path: str, window: int = 20_000) -> None:
    try:
        e = json.load(open(path))
    except (OSError, ValueError) as err:
        sys.exit(f"episode_levels: cannot read the episodes of {path}: {err}")
    if not e:
        sys.exit(f"episode_levels: {path} holds no episodes")
    level = np.array([x["level"] for x in e])
    height = np.array([x["height"] for x in e])
    stairs = np.array([x["stairs"] for x in e])
    success = np.array([x["success"] for x in e])
    levels = int(level.max()) + 1
    print("episodes", len(e), "by level", np.bincount(level, minlength=levels).tolist())
    print(
        "success by level",
        [round(float(success[level == k].mean()), 2) if (level == k).any() else None for k in range(levels)],
    )
    print(f"max height {height.max():.3f}, max stairs {stairs.max()}")
    print(
        f"singles >= 13.5 cm: {np.sum((stairs == 1) & (height >= 0.135))}; flights >= 8: {np.sum(stairs >= 8)}; "
        f">= 6: {np.sum(stairs >= 6)}"
    )
    if "friction" in e[0]:
        friction = np.array([x["friction"] for x in e])
        low = friction <= 0.65
        print(
            f"min friction {friction.min():.2f}; friction <= 0.65: {low.sum()} episodes, success {_rate(success[low])}"
        )
    if "full" in e[0]:
        full = np.array([bool(x["full"]) for x in e])
        print(f"full-range draws: {full.sum()} episodes, success {_rate(success[full])}")
    progress = fall_progress(e)
    if progress is not None:
        print("falls by the share of their flight passed:", progress)
    print("episodes by flight x nearest riser: share % (success)")
    cells = flight_cells(e)
    for n in sorted({n for n, _ in cells}):
        row = [
            f"{r * 100:.0f} cm {share * 100:.1f} ({'-' if ok is None else f'{ok:.2f}'})"
            for (m, r), (share, ok) in cells.items()
            if m == n
        ]
        print(f"  {n} stairs: " + "; ".join(row))
    last = [x["level"] for x in e if x["env_step"] > e[-1]["env_step"] - window]
    print(f"last {window // 1000}k env steps: levels", np.bincount(last, minlength=levels).tolist())
    for name, (counts, rates) in by_banded_axis(e, levels).items():
        print(f"{name} banded: episodes by level {counts}, success by level {rates}")
    ranged = np.array([not x.get("full") for x in e])  # the episodes drawn at their env's level
    fell = np.array([x["fell"] for x in e])
    axes = {name: v[ranged] for name, v in hardness(e).items()}
    print("success / falls at each level; per axis, its harder half | its easier half at that level:")
    for row in axis_split(level[ranged], success[ranged], fell[ranged], axes):
        print(" ", split_text(row))


def _rate(wins: np.ndarray) -> str:
    return f"{wins.mean():.2f}" if wins.size else "-"


if __name__ == "__main__":
    main(sys.argv[1])
