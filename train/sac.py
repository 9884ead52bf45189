"""Train SAC over the MJX stable step: `python -m train.sac --num-envs 64` (see `--help`).

Writes into --out: `checkpoints/` (orbax, every --checkpoint-every env steps and at the end: networks,
optimiser states, alpha, step counters, the environments' states, the PRNG key and, when it fits,
the replay buffer), `tb/` (TensorBoard events), `episodes.json` (every finished episode) and
`policy.npz` (the exported actor for `eval.run`; both rewritten at every checkpoint), `success_rate.png` and `return.png` (the paper's
Figs. 8-9), `config.json` and `summary.json`. `--resume` continues from the latest complete checkpoint.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("XLA_FLAGS", "--xla_gpu_triton_gemm_any=true")  # as MuJoCo Playground, for MJX on GPU

import numpy as np  # noqa: E402

from jaxstep.cli import fail  # noqa: E402
from train.config import TrainConfig, parse_args  # noqa: E402
from train.plots import plot_curves  # noqa: E402


def _episodes_from_logs(logs, start_env_step: int, num_envs: int, wall_s: float) -> list[dict]:
    """Finished episodes of one chunk; `wall_s`: training wall time at the chunk's end [s]."""
    fin = {k: np.asarray(v) for k, v in logs["finished"].items()}
    rows = []
    for t, i in zip(*np.nonzero(fin["done"] > 0)):
        rows.append({"env_step": start_env_step + (int(t) + 1) * num_envs, "env": int(i), "wall_s": round(wall_s, 2),
                     "success": bool(fin["success"][t, i] > 0), "fell": bool(fin["fell"][t, i] > 0),
                     "blowup": bool(fin["blowup"][t, i] > 0), "return": float(fin["return"][t, i]),
                     "length": int(fin["length"][t, i]), "height": float(fin["height"][t, i])})
    return rows


class Logger:
    """Progress bar and TensorBoard scalars."""

    def __init__(self, cfg: TrainConfig, out: Path, start: int):
        from tensorboardX import SummaryWriter

        self.writer = SummaryWriter(str(out / "tb"))
        self.bar, self.last_line = None, 0.0
        if cfg.progress:
            from tqdm import tqdm

            self.bar = tqdm(total=cfg.num_timesteps, initial=start, unit="step", dynamic_ncols=True,
                            file=sys.stderr, mininterval=1.0)

    def log(self, step: int, advanced: int, scalars: dict, postfix: dict) -> None:
        for k, v in scalars.items():
            self.writer.add_scalar(k, v, step)
        if self.bar is not None:
            self.bar.update(advanced)
            self.bar.set_postfix(postfix, refresh=False)
        elif time.time() - self.last_line >= 30.0:  # no bar: a plain log line every 30 s
            self.last_line = time.time()
            print(json.dumps({"env_steps": step, **postfix}), file=sys.stderr, flush=True)

    def close(self):
        self.writer.close()
        if self.bar is not None:
            self.bar.close()


def train(cfg: TrainConfig) -> dict:
    """Runs (or resumes) training; returns a summary dict."""
    # imported here, after the command line is checked: a bad flag fails fast, without JAX/MJX start-up
    import jax

    from train import checkpoint as ckpt
    from train import loop
    from train.export import export_policy

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    parts = loop.build(cfg)
    mngr = ckpt.manager(out, cfg.keep_checkpoints)
    rs = loop.init_state(parts, cfg.seed)
    episodes: list[dict] = []
    wall0 = 0.0  # training wall time of the runs before this one (resume) [s]
    demo_transitions = 0  # scripted transitions put into the replay buffer before training
    if cfg.resume:
        rs, meta, _ = ckpt.restore(mngr, rs)
        episodes = meta.get("episodes", [])
        wall0 = float(meta.get("wall_s", 0.0))
        demo_transitions = int(meta.get("demo_transitions", 0))
        if cfg.demo_steps:
            print("--demo-steps: ignored on --resume (the restored run keeps its own buffer)", file=sys.stderr)
        saved = meta.get("config", {})
        for name in ("num_envs", "hidden", "layers", "replay_size", "batch_size", "grad_updates_per_step"):
            if name in saved and saved[name] != getattr(cfg, name):
                raise ValueError(f"--resume: {name} is {getattr(cfg, name)} but the checkpoint has {saved[name]}")
    elif cfg.demo_steps:
        from eval.baseline import EdgeAwareCrawl

        rs = loop.make_prefill(parts, EdgeAwareCrawl(), cfg.demo_steps)(rs)
        demo_transitions = cfg.demo_steps * cfg.num_envs
    (out / "config.json").write_text(json.dumps(dataclasses.asdict(cfg), indent=1))
    chunk = loop.make_chunk(parts)
    step = loop.env_steps(rs)
    logger = Logger(cfg, out, step)
    t0, last_ckpt, wall_limit = time.time(), step, cfg.max_minutes * 60.0
    with_buffer = cfg.save_buffer and ckpt.buffer_megabytes(rs) <= cfg.max_buffer_mb

    def save(complete=False):
        """Checkpoint, and export the policy and episode records so far (usable while training runs)."""
        meta = {"config": dataclasses.asdict(cfg), "env_steps": step, "episodes": episodes,
                "wall_s": wall0 + time.time() - t0, "demo_transitions": demo_transitions}
        ckpt.save(mngr, step, rs, meta, with_buffer)
        ckpt.dump_json(out / "episodes.json", episodes)
        export_policy(out / "policy.npz", rs.training.normalizer_params, rs.training.policy_params, cfg, cfg.seed,
                      extra={"env_steps": step, "complete": complete})

    stopped_early = False
    while step < cfg.num_timesteps:
        t = time.time()
        rs, logs = chunk(rs)
        new_step = loop.env_steps(rs)  # syncs
        dt = time.time() - t
        episodes.extend(_episodes_from_logs(logs, step, cfg.num_envs, wall0 + time.time() - t0))
        recent_s = [e["success"] for e in episodes[-50:]]
        recent_r = [e["return"] for e in episodes[-100:]]
        sgd = jax.tree.map(lambda x: float(np.mean(np.asarray(x))), logs["sgd"])
        scalars = {"train/env_steps_per_s": (new_step - step) / dt, "train/episodes": len(episodes),
                   **{f"sgd/{k}": v for k, v in sgd.items()},
                   **{f"env/{k}": float(np.mean(np.asarray(v))) for k, v in logs["env"].items()}}
        if recent_s:
            scalars.update({"episode/success_rate_50": float(np.mean(recent_s)),
                            "episode/return_100": float(np.mean(recent_r))})
        postfix = {"sps": f"{(new_step - step) / dt:.0f}", "eps": len(episodes),
                   "succ": f"{np.mean(recent_s):.2f}" if recent_s else "-",
                   "ret": f"{np.mean(recent_r):.1f}" if recent_r else "-"}
        logger.log(new_step, new_step - step, scalars, postfix)
        step = new_step
        if step - last_ckpt >= cfg.checkpoint_every:
            save()
            last_ckpt = step
        if wall_limit and time.time() - t0 >= wall_limit and step < cfg.num_timesteps:
            stopped_early = True
            break
    save(complete=not stopped_early)
    logger.close()
    plot_curves(episodes, out)
    recent = episodes[-200:]
    summary = {"env_steps": step, "episodes": len(episodes), "wall_s": time.time() - t0,
               "gradient_steps": loop.as_int(rs.training.gradient_steps), "demo_transitions": demo_transitions,
               "stopped_early": stopped_early,
               "success_rate_last_200": float(np.mean([e["success"] for e in recent])) if recent else None,
               "return_last_200": float(np.mean([e["return"] for e in recent])) if recent else None}
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary), flush=True)
    return summary


def main(argv=None) -> int:
    cfg = parse_args(argv)
    try:
        train(cfg)
    except (ValueError, FileNotFoundError) as e:
        return fail(e)
    return 0


if __name__ == "__main__":
    sys.exit(main())
