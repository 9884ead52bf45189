"""A reproducible recipe study: the same seeds and budget for each variant of `train.sac`.

    python -m train.study --out runs/study --minutes 25 --seeds 0 --base "--backend cpu --eval-every 40000" \
        --variant "recipe=" --variant "updates16=--grad-updates-per-step 16"

Each (variant, seed) trains `--minutes` of wall time (set-up and compilation included) one after
another, with `--base` then the variant's flags (on top of the default preset unless they name
another), into OUT/VARIANT/seed-S. Then each final policy runs deterministically in CPU MuJoCo
(`eval.run`: --eval-episodes per height at 7, 10 and 13 cm, seeds from 1000). Writes OUT/study.csv,
OUT/study.md (a Markdown table: env steps, episodes, env steps and wall time to the first success and
to 50 % / 90 % rolling training success (window 50), training success over the last 200 episodes, the
in-training evaluator's mean success on the preset's grid at its last evaluation and at its best, when
--eval-every is on, and the final evaluation) and OUT/study.png (rolling training success against wall
time). A run already finished (its summary.json exists) is not run again, so a study that was stopped
picks up where it was, and neither is its evaluation.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np

from jaxstep.cli import ArgumentParser, fail, pyplot, require_positive

EVAL_HEIGHTS = (0.07, 0.10, 0.13)
EVAL_SEED = 1000


def run_one(out: Path, base: str, flags: str, seed: int, minutes: float) -> dict:
    """Trains one (variant, seed) unless its summary exists; returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    summary = out / "summary.json"
    if not summary.exists():
        cmd = [
            sys.executable,
            "-m",
            "train.sac",
            *shlex.split(base),
            *shlex.split(flags),
            "--seed",
            str(seed),
            "--max-minutes",
            str(minutes),
            "--num-timesteps",
            str(10**12),
            "--progress",
            "false",
            "--out",
            str(out),
        ]
        with open(out / "train.log", "w") as log:
            rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode
        if rc != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed with exit status {rc}: see {out / 'train.log'}")
    return json.loads(summary.read_text())


def evaluate(policy: Path, episodes: int, workers: int) -> dict:
    """Deterministic CPU MuJoCo success rate of `policy` at each evaluation height. Kept beside the policy
    (study_eval.json) and read from there while the policy file and `episodes` are unchanged, so that a
    restarted study does not evaluate its finished runs again."""
    from jaxstep import cpu_episode
    from eval.run import evaluate as run_eval
    from eval.run import load_policy

    kept = policy.parent / "study_eval.json"
    key = {"policy_mtime_ns": policy.stat().st_mtime_ns, "episodes": episodes, "seed": EVAL_SEED}
    if kept.exists():
        saved = json.loads(kept.read_text())
        if saved.get("key") == key:
            return saved["success"]
    pol = load_policy(str(policy))
    success = {
        f"{h:.2f}": run_eval(pol, cpu_episode.EpisodeConfig(height=h), episodes, EVAL_SEED, workers)["success_rate"]
        for h in EVAL_HEIGHTS
    }
    kept.write_text(json.dumps({"key": key, "success": success}))
    return success


def _cell(mark: dict | None, key: str):
    return None if mark is None else mark[key]


def row_of(variant: str, seed: int, summary: dict, evals: dict, episodes: list[dict]) -> dict:
    last = episodes[-200:]
    row = {
        "variant": variant,
        "seed": seed,
        "env_steps": summary["env_steps"],
        "episodes": summary["episodes"],
        "wall_s": round(summary["wall_s"], 1),
        "train_success_last_200": round(float(np.mean([e["success"] for e in last])), 3) if last else None,
    }
    grid = (summary.get("evaluations") or [None])[-1]  # the in-training evaluator's last grid score
    row["grid_env_steps"] = _cell(grid, "env_step")
    row["grid_success"] = _cell(grid, "mean_success")
    row["grid_best"] = _cell(summary.get("best"), "mean_success")
    for mark in ("first_success", "success_50", "success_90"):
        row[f"{mark}_env_steps"] = _cell(summary.get(mark), "env_steps")
        row[f"{mark}_wall_s"] = _cell(summary.get(mark), "wall_s")
    row.update({f"eval_{h}": v for h, v in evals.items()})
    return row


def markdown(rows: list[dict]) -> str:
    def fmt(v, pct=False):
        if v is None:
            return "-"
        if pct:
            return f"{100 * v:.0f} %"
        return f"{v:,.0f}" if isinstance(v, (int, float)) else str(v)

    def grid(r):
        steps = r["grid_env_steps"]
        return "-" if steps is None else f"{fmt(r['grid_success'], True)} at {steps:,}"

    def when(r, mark):
        steps, wall = r[f"{mark}_env_steps"], r[f"{mark}_wall_s"]
        return "never" if steps is None else f"{steps:,} / {wall / 60:.1f} min"

    head = (
        "| variant | seed | env steps | episodes | first success | 50 % rolling | 90 % rolling | "
        "train success, last 200 | grid, last evaluation | grid, best | eval 7 / 10 / 13 cm |"
    )
    lines = [head, "|---|---:|---:|---:|---|---|---|---:|---|---:|---|"]
    for r in rows:
        evals = " / ".join(fmt(r[f"eval_{h:.2f}"], True) for h in EVAL_HEIGHTS)
        lines.append(
            f"| {r['variant']} | {r['seed']} | {fmt(r['env_steps'])} | {fmt(r['episodes'])} | "
            f"{when(r, 'first_success')} | {when(r, 'success_50')} | {when(r, 'success_90')} | "
            f"{fmt(r['train_success_last_200'], True)} | {grid(r)} | {fmt(r['grid_best'], True)} | {evals} |"
        )
    return "\n".join(lines)


def plot(curves: dict[str, list[tuple[np.ndarray, np.ndarray]]], path: Path, window: int = 50) -> None:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7.5, 4))
    for k, (name, runs) in enumerate(curves.items()):
        for j, (wall, succ) in enumerate(runs):
            if len(succ) < window:
                continue
            rolling = np.convolve(succ, np.ones(window) / window, mode="valid")
            ax.plot(
                wall[window - 1 :] / 60,
                100 * rolling,
                color=f"C{k}",
                alpha=0.9 if j == 0 else 0.5,
                label=name if j == 0 else None,
            )
    ax.set(
        xlabel="training wall time [min]",
        ylabel=f"rolling training success, window {window} [%]",
        ylim=(-3, 103),
        title="Recipe study",
    )
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    p = ArgumentParser(
        prog="python -m train.study", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="runs/study", help="output directory")
    p.add_argument("--minutes", type=float, default=15.0, help="training wall time of each run [min]")
    p.add_argument("--seeds", default="0", help="comma list of seeds, the same for every variant")
    p.add_argument("--base", default="--backend cpu", help="train.sac flags of every run")
    p.add_argument("--variant", action="append", default=[], help="NAME=FLAGS (after --base); repeatable")
    p.add_argument("--eval-episodes", type=int, default=20, help="evaluation episodes per height")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes of the evaluation")
    args = p.parse_args(argv)
    try:
        require_positive("--minutes", args.minutes)
        require_positive("--eval-episodes", args.eval_episodes)
        require_positive("--workers", args.workers)
        seeds = [int(s) for s in args.seeds.split(",")]
        if not args.variant or any("=" not in v for v in args.variant):
            raise ValueError("give at least one --variant NAME=FLAGS")
        variants = dict(v.split("=", 1) for v in args.variant)
        if any(not name or "/" in name for name in variants):
            raise ValueError(f"bad variant names: {list(variants)}")
    except ValueError as e:
        return fail(e)
    out = Path(args.out)
    rows, curves = [], {}
    for name, flags in variants.items():
        for seed in seeds:
            run = out / name / f"seed-{seed}"
            try:
                summary = run_one(run, args.base, flags, seed, args.minutes)
            except RuntimeError as e:
                return fail(e)
            episodes = json.loads((run / "episodes.json").read_text())
            evals = evaluate(run / "policy.npz", args.eval_episodes, args.workers)
            rows.append(row_of(name, seed, summary, evals, episodes))
            curves.setdefault(name, []).append(
                (np.array([e["wall_s"] for e in episodes]), np.array([e["success"] for e in episodes], dtype=float))
            )
            print(json.dumps(rows[-1]), flush=True)
    with open(out / "study.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    table = markdown(rows)
    (out / "study.md").write_text(
        f"base: `{args.base}`, {args.minutes:g} min per run\n\n"
        + "\n".join(f"- {n}: `{v or '(base only)'}`" for n, v in variants.items())
        + "\n\n"
        + table
        + "\n"
    )
    plot(curves, out / "study.png")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
