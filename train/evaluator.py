"""The policy picked during training: the current actor, run deterministically on a fixed grid in the CPU twin.

`GridEvaluator.submit` starts `python -m eval.select` on a policy file in a child process at a low CPU
priority and returns at once; `poll`, called between training chunks, collects what has finished. The run
keeps `best_policy.npz`: the evaluated file with the highest mean success over the grid's cells (ties: the
later one), as `eval.select.pick` chooses. Training never waits for an evaluation, except `close(wait=True)`
at the end of a run, so that the last checkpoint's policy is scored too.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple


class Score(NamedTuple):
    """One evaluated policy file."""

    env_step: int
    policy: Path  # the file that was evaluated
    mean_success: float  # over the grid's cells
    worst: dict  # the worst cell: height, stairs, tread, success_rate
    by_stairs: dict  # flight length -> mean success

    def record(self) -> dict:
        return {
            "env_step": self.env_step,
            "policy": str(self.policy),
            "mean_success": self.mean_success,
            "worst": self.worst,
            "by_stairs": self.by_stairs,
        }


def eval_workers(backend: str) -> int:
    """Processes of an evaluation: one beside the CPU twin's training workers; on a GPU machine, whose CPU
    cores are otherwise idle, half of them (at most 8)."""
    return 1 if backend == "cpu" else max(1, min(8, (os.cpu_count() or 2) // 2))


def select_command(cfg, policy: Path, out: Path) -> list[str]:
    """The `eval.select` command line that scores `policy` on `cfg`'s evaluation grid into `out` (JSON)."""
    return [
        sys.executable,
        "-m",
        "eval.select",
        "--policies",
        str(policy),
        "--heights",
        cfg.eval_heights,
        "--stairs",
        cfg.eval_stairs,
        "--treads",
        cfg.eval_treads,
        "--episodes",
        str(cfg.eval_episodes),
        "--seed",
        "0",
        "--workers",
        str(eval_workers(cfg.backend)),
        "--progress",
        "false",
        "--out",
        str(out),
    ]


def read_score(select_json: Path, env_step: int, policy: Path) -> Score:
    """The score that `eval.select` wrote for `policy` (one policy per file)."""
    row = json.loads(select_json.read_text())["policies"][0]
    return Score(env_step, policy, float(row["mean_success"]), row["worst"], row["by_stairs"])


def is_better(score: Score, best: Score | None) -> bool:
    """Whether `score` takes `best`'s place: a higher mean success, or the same (the later file wins)."""
    return best is None or score.mean_success >= best.mean_success


def scores_on_disk(out: Path, up_to: int) -> tuple[list[Score], Score | None]:
    """(scores, best) of the evaluations a run in `out` finished, in env-step order, up to env step `up_to`:
    what a resume carries on from, including those scored after the checkpoint it restores was written."""
    scores: list[Score] = []
    best = None
    for path in sorted((out / "evals").glob("select_*.json")):
        step = int(path.stem.split("_")[1])
        policy = path.with_name(f"policy_{step:010d}.npz")
        if step > up_to or not policy.is_file():
            continue
        try:
            score = read_score(path, step, policy)
        except (OSError, ValueError, KeyError, IndexError):
            continue  # a file cut short by a kill: that evaluation is lost
        scores.append(score)
        best = score if is_better(score, best) else best
    return scores, best


class GridEvaluator:
    """Scores policy files of a run in one background process at a time (`submit`, `poll`, `close`)."""

    def __init__(self, cfg, out: Path, best: Score | None = None, nice: int = 10):
        self.cfg, self.dir, self.nice = cfg, out / "evals", nice
        self.dir.mkdir(parents=True, exist_ok=True)
        self.best_path = out / "best_policy.npz"
        self.best = best
        self.scores: list[Score] = []
        self._job: tuple[subprocess.Popen, int, Path, Path] | None = None

    @property
    def busy(self) -> bool:
        return self._job is not None and self._job[0].poll() is None

    def submit(self, policy: Path, env_step: int) -> bool:
        """Starts scoring a copy of `policy` (taken now: the run rewrites its files); False while one runs."""
        if self.busy:
            return False
        self.poll()
        copy = self.dir / f"policy_{env_step:010d}.npz"
        shutil.copyfile(policy, copy)
        out = self.dir / f"select_{env_step:010d}.json"
        log = open(self.dir / f"select_{env_step:010d}.log", "w")
        env = {**os.environ, "JAX_PLATFORMS": "cpu"}
        nice = ["nice", "-n", str(self.nice)] if self.nice and shutil.which("nice") else []
        proc = subprocess.Popen(
            [*nice, *select_command(self.cfg, copy, out)],
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
        log.close()
        self._job = (proc, env_step, copy, out)
        return True

    def poll(self) -> list[Score]:
        """The scores that finished since the last call (at most one); keeps `best_policy.npz` up to date."""
        if self._job is None or self._job[0].poll() is None:
            return []
        proc, env_step, copy, out = self._job
        self._job = None
        if proc.returncode != 0 or not out.is_file():
            print(
                f"evaluation of {copy.name} failed (exit {proc.returncode}); see {out.with_suffix('.log')}",
                file=sys.stderr,
                flush=True,
            )
            return []
        score = read_score(out, env_step, copy)
        self.scores.append(score)
        if is_better(score, self.best):
            from train.export import rewrite_header

            self.best = score
            grid = {
                "heights": self.cfg.eval_heights,
                "stairs": self.cfg.eval_stairs,
                "treads": self.cfg.eval_treads,
                "episodes": self.cfg.eval_episodes,
                "seed": 0,
            }
            rewrite_header(copy, self.best_path, {"picked_by": {**score.record(), "grid": grid}})
        return [score]

    def close(self, wait: bool) -> list[Score]:
        """Ends the run's evaluations: waits for the one in flight (`wait`) or stops it; returns its score."""
        if self._job is not None and self._job[0].poll() is None:
            if wait:
                self._job[0].wait()
            else:
                self._job[0].kill()
                self._job[0].wait()
                self._job = None
        return self.poll()
