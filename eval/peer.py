"""Peer benchmark: the paper's training setup (SB3 SAC, one env, CPU) against jaxstep's Brax SAC on
MJX, on the same machine for the same training wall time, both evaluated with `eval.run`.

    python -m eval.peer --minutes 10 --out runs/peer                 # one after the other
    python -m eval.peer --minutes 10 --out runs/peer --concurrent    # both at once (GPU machine)

Reports, for each: env steps, gradient updates, episodes, training wall time, the time at which the
rolling success rate of its training episodes (window 50, the paper's Fig. 8) first reached 90%
(null if never), and CPU MuJoCo success at 7, 10 and 13 cm. Writes `peer.json` into --out.
A script, not a test; needs the `peer` extra (stable-baselines3, torch).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from jaxstep.cli import ArgumentParser, check_writable, fail, require_positive, require_seed, write_atomic
from train.curves import first_reaching

EVAL_HEIGHTS = (0.07, 0.10, 0.13)


def time_to_rate(episodes: list[dict], rate: float = 0.9, window: int = 50):
    """Training wall time [s] at which the rolling success rate (window episodes) first reached `rate`."""
    mark = first_reaching(episodes, rate, window)
    return mark["wall_s"] if mark else None


def _evaluate(kind: str, path: str, height: float, episodes: int, seed: int) -> dict:
    from jaxstep import cpu_episode
    from eval.run import evaluate, load_policy

    if kind == "sb3":
        from eval.peer_sb3 import SB3Policy

        policy = SB3Policy(path)
    else:
        policy = load_policy(path)
    res = evaluate(policy, cpu_episode.EpisodeConfig(height=height), episodes, seed)
    return {k: res[k] for k in ("episodes", "success_rate", "falls", "mean_steps")}


def _commands(args, out: Path) -> dict[str, list[str]]:
    sac = [
        sys.executable,
        "-m",
        "train.sac",
        "--out",
        str(out / "jaxstep"),
        "--max-minutes",
        str(args.minutes),
        "--num-timesteps",
        str(10**12),
        "--height-min",
        str(args.height_min),
        "--height-max",
        str(args.height_max),
        "--seed",
        str(args.seed),
        "--progress",
        "false",
        *args.jaxstep_args.split(),
    ]
    sb3 = [
        sys.executable,
        "-m",
        "eval.peer_sb3",
        "--out",
        str(out / "sb3"),
        "--minutes",
        str(args.minutes),
        "--height-min",
        str(args.height_min),
        "--height-max",
        str(args.height_max),
        "--seed",
        str(args.seed),
        "--threads",
        str(args.sb3_threads),
    ]
    return {"jaxstep": sac, "sb3": sb3}


def _train(commands: dict[str, list[str]], out: Path, concurrent: bool) -> dict[str, float]:
    """Runs the training commands (logs in out/NAME.log); returns each one's process wall time [s]."""
    walls, procs = {}, {}
    for name, cmd in commands.items():
        log = open(out / f"{name}.log", "w")
        procs[name] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), time.time(), log)
        if not concurrent:
            _wait(name, procs.pop(name), walls)
    for name, p in procs.items():
        _wait(name, p, walls)
    return walls


def _wait(name, proc_t0_log, walls):
    proc, t0, log = proc_t0_log
    rc = proc.wait()
    walls[name] = time.time() - t0
    log.close()
    if rc != 0:
        raise RuntimeError(f"{name} training failed with exit status {rc}: see {log.name}")


def _side(name: str, out: Path, process_wall: float) -> dict:
    episodes = json.loads((out / name / "episodes.json").read_text())
    s = json.loads((out / name / "summary.json").read_text())
    return {
        "env_steps": s["env_steps"],
        "gradient_steps": s["gradient_steps"],
        "episodes": len(episodes),
        "train_wall_s": s["wall_s"],
        "process_wall_s": process_wall,
        "time_to_90_s": time_to_rate(episodes),
        "train_success_last_50": float(np.mean([e["success"] for e in episodes[-50:]])) if episodes else None,
    }


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog="python -m eval.peer", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--minutes", type=float, required=True, help="training wall time of each side [min]")
    p.add_argument("--out", default="runs/peer", help="output directory")
    p.add_argument("--concurrent", action="store_true", help="train both at once (jaxstep on the GPU, SB3 on the CPU)")
    p.add_argument("--eval-episodes", type=int, default=50, help="CPU MuJoCo episodes per height and policy")
    p.add_argument("--height-min", type=float, default=0.05, help="lowest training stair height [m]")
    p.add_argument("--height-max", type=float, default=0.15, help="highest training stair height [m]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sb3-threads", type=int, default=1, help="torch CPU threads of the SB3 side")
    p.add_argument("--jaxstep-args", default="", help="extra flags for train.sac, e.g. '--num-envs 1024'")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes for the evaluation")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        for flag in ("minutes", "eval_episodes", "sb3_threads", "workers"):
            require_positive("--" + flag.replace("_", "-"), getattr(args, flag))
        require_seed("--seed", args.seed)
        check_writable(Path(args.out) / "peer.json", "--out")
    except ValueError as e:
        return fail(e)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        walls = _train(_commands(args, out), out, args.concurrent)
    except RuntimeError as e:
        return fail(e)
    policies = {
        "jaxstep": ("npz", str(out / "jaxstep" / "policy.npz")),
        "sb3": ("sb3", str(out / "sb3" / "sb3_sac.zip")),
    }
    jobs = [(name, h) for name in policies for h in EVAL_HEIGHTS]
    with ProcessPoolExecutor(max_workers=min(args.workers, len(jobs))) as pool:
        futures = {
            job: pool.submit(_evaluate, *policies[job[0]], job[1], args.eval_episodes, args.seed) for job in jobs
        }
        evals = {job: f.result() for job, f in futures.items()}
    report = {
        "minutes": args.minutes,
        "concurrent": args.concurrent,
        "eval_episodes": args.eval_episodes,
        "training_heights": [args.height_min, args.height_max],
        "jaxstep_args": args.jaxstep_args,
        "sb3_threads": args.sb3_threads,
    }
    for name in policies:
        report[name] = {**_side(name, out, walls[name]), "eval": {f"{h:.2f}": evals[(name, h)] for h in EVAL_HEIGHTS}}
    write_atomic(out / "peer.json", json.dumps(report, indent=1))
    print(format_report(report))
    return 0


def format_report(r: dict) -> str:
    lines = [
        "| | env steps | gradient updates | episodes | time to 90% | "
        + " | ".join(f"success {100 * h:.0f} cm" for h in EVAL_HEIGHTS)
        + " |",
        "|---" * (5 + len(EVAL_HEIGHTS)) + "|",
    ]
    for name, label in (("sb3", "SB3 SAC, 1 env"), ("jaxstep", "jaxstep Brax SAC")):
        s = r[name]
        t90 = f"{s['time_to_90_s']:.0f} s" if s["time_to_90_s"] is not None else "not reached"
        succ = " | ".join(f"{100 * s['eval'][f'{h:.2f}']['success_rate']:.0f} %" for h in EVAL_HEIGHTS)
        lines.append(f"| {label} | {s['env_steps']:,} | {s['gradient_steps']:,} | {s['episodes']:,} | {t90} | {succ} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
