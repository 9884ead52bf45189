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

import numpy as np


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


def eval_workers(backend: str, training: bool = True) -> int:
    """Processes of an evaluation: while training runs, one beside the CPU twin's training workers, and on a
    GPU machine, whose CPU cores are otherwise idle, half of them (at most 8); after it, every core."""
    cores = os.cpu_count() or 2
    if not training:
        return cores
    return 1 if backend == "cpu" else max(1, min(8, cores // 2))


def select_command(cfg, policy: Path, out: Path, training: bool = True) -> list[str]:
    """The `eval.select` command line that scores `policy` on `cfg`'s evaluation grid into `out` (JSON), with
    `eval_workers`' processes."""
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
        str(eval_workers(cfg.backend, training)),
        "--progress",
        "false",
        "--out",
        str(out),
    ]


def read_score(select_json: Path, env_step: int, policy: Path) -> Score:
    """The score that `eval.select` wrote for `policy` (one policy per file)."""
    row = json.loads(select_json.read_text())["policies"][0]
    return Score(env_step, policy, float(row["mean_success"]), row["worst"], row["by_stairs"])


def is_better(mean_success: float, best: float | None) -> bool:
    """Whether a later file's mean success takes the place of the best so far (None: none yet): a higher
    one, or the same."""
    return best is None or mean_success >= best


def scores_on_disk(out: Path, up_to: int) -> list[Score]:
    """The evaluations a run in `out` finished (`out/evals`), in env-step order, up to env step `up_to`: what
    a resume carries on from, including those scored after the checkpoint it restores was written. Those
    of later steps, scored from a state the resume rewinds, move to `out/evals/rewound/`."""
    scores: list[Score] = []
    for path in sorted((out / "evals").glob("select_*.json")):
        try:
            step = int(path.stem.split("_")[1])
            policy = path.with_name(f"policy_{step:010d}.npz")
            if step > up_to:
                (out / "evals" / "rewound").mkdir(exist_ok=True)
                for f in (path, policy):
                    if f.exists():
                        f.replace(out / "evals" / "rewound" / f.name)
                continue
            if policy.is_file():
                scores.append(read_score(path, step, policy))
        except (OSError, ValueError, KeyError, IndexError):
            continue  # not one of the evaluator's files
    return scores


def merge_scores(records: list[dict], scores: list[Score]) -> tuple[list[dict], dict | None]:
    """(evaluations, best): the records of a checkpoint's metadata with `scores` (`scores_on_disk`) in their
    place at the same env step, in env-step order, and the best of them by `is_better`."""
    merged = {r["env_step"]: r for r in records} | {s.env_step: s.record() for s in scores}
    evaluations = [merged[k] for k in sorted(merged)]
    best = None
    for r in evaluations:
        best = r if is_better(r["mean_success"], best and best["mean_success"]) else best
    return evaluations, best


class GridEvaluator:
    """Scores policy files of a run in one background process at a time (`submit`, `poll`, `close`)."""

    def __init__(self, cfg, out: Path, nice: int = 10):
        self.cfg, self.dir, self.nice = cfg, out / "evals", nice
        self.dir.mkdir(parents=True, exist_ok=True)
        self.best_path = out / "best_policy.npz"
        self.best: Score | None = None  # a resumed run's: `adopt`
        self.scores: list[Score] = []
        self._job: tuple[subprocess.Popen, int, Path, Path] | None = None

    @property
    def busy(self) -> bool:
        return self._job is not None and self._job[0].poll() is None

    def submit(self, policy: Path, env_step: int, training: bool = True) -> bool:
        """Starts scoring a copy of `policy` (taken now: the run rewrites its files); False while one runs or
        its score waits for `poll`. `training`: whether training goes on beside it (False: the run's last file,
        on every core)."""
        if self._job is not None:
            return False
        copy = self.dir / f"policy_{env_step:010d}.npz"
        shutil.copyfile(policy, copy)
        out = self.dir / f"select_{env_step:010d}.json"
        log = open(self.dir / f"select_{env_step:010d}.log", "w")
        env = {**os.environ, "JAX_PLATFORMS": "cpu"}
        nice = ["nice", "-n", str(self.nice)] if self.nice and shutil.which("nice") else []
        proc = subprocess.Popen(
            [*nice, *select_command(self.cfg, copy, out, training)],
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            process_group=0,
        )  # its own process group: a terminal's Ctrl-C reaches only the trainer, which ends it (`close`); no `setsid`:
        # a new SID gets an autogroup of its own, to which the kernel gives an equal share of the CPU whatever its nice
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
        if is_better(score.mean_success, self.best.mean_success if self.best else None):
            self.keep_best(score)
        return [score]

    def keep_best(self, score: Score) -> None:
        """`score`'s file becomes `best_policy.npz`, its header naming the grid score it was picked by."""
        from train.export import rewrite_header

        self.best = score
        grid = {
            "heights": self.cfg.eval_heights,
            "stairs": self.cfg.eval_stairs,
            "treads": self.cfg.eval_treads,
            "episodes": self.cfg.eval_episodes,
            "seed": 0,
        }
        rewrite_header(score.policy, self.best_path, {"picked_by": {**score.record(), "grid": grid}})

    def adopt(self, best: Score | None) -> bool:
        """Takes a resumed run's `best`; where `best_policy.npz` names another file (a score that came in after
        the trainer was killed), makes it `best`'s. Returns whether it rewrote the file."""
        self.best = best
        if best is None or not best.policy.is_file() or self.picked_step() == best.env_step:
            return False
        self.keep_best(best)
        return True

    def picked_step(self) -> int | None:
        """The env step that `best_policy.npz`'s header names (None: no readable file)."""
        try:
            with np.load(self.best_path, allow_pickle=False) as z:
                return int(json.loads(str(z["header"]))["picked_by"]["env_step"])
        except (OSError, ValueError, KeyError):
            return None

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
