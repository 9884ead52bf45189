"""A training run of `train.sac`: `train(cfg)` runs a `TrainConfig` as `Trainer`'s named steps.

Writes into --out: `checkpoints/` (orbax, every --checkpoint-every env steps and at the end: networks,
optimiser states, alpha, step counters, the environments' states, the PRNG key and, when it fits,
the replay buffer), `tb/` (TensorBoard events), `episodes.json` (every finished episode) and
`policy.npz` (the exported actor for `eval.run`; both rewritten at every checkpoint; a copy of each
checkpoint's policy stays in `policies/policy_STEP.npz`, to pick among them later), `success_rate.png`
and `return.png` (the paper's Figs. 8-9), `config.json` and `summary.json`. `--resume` continues from the
latest complete checkpoint; an --out with another run's checkpoints is refused unless `--force` (which
removes that run's outputs first).

After every chunk the SGD losses and the learner's parameters are checked: a non-finite one ends the run
with exit status 1 and one line, with no checkpoint or policy of that state written. `last-finite/` holds
the latest checkpoint (all finite), whichever --keep-checkpoints rotates out; with --eval-every, `best/` holds
the checkpoint whose actor scored best on the evaluation grid (`best_policy.npz` is its policy).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault("XLA_FLAGS", "--xla_gpu_triton_gemm_any=true")  # as MuJoCo Playground, for MJX on GPU

import numpy as np  # noqa: E402

from jaxstep.cli import write_atomic  # noqa: E402
from train.config import TrainConfig, critic_width  # noqa: E402
from train.curves import learning_marks  # noqa: E402
from train.plots import plot_curves  # noqa: E402


def _episodes_from_logs(logs, start_env_step: int, num_envs: int, wall_s: float) -> list[dict]:
    """Finished episodes of one chunk; `wall_s`: training wall time at the chunk's end [s]."""
    fin = {k: np.asarray(v) for k, v in logs["finished"].items()}
    rows = []
    for t, i in zip(*np.nonzero(fin["done"] > 0)):
        rows.append(
            {
                "env_step": start_env_step + (int(t) + 1) * num_envs,
                "env": int(i),
                "wall_s": round(wall_s, 2),
                "success": bool(fin["success"][t, i] > 0),
                "fell": bool(fin["fell"][t, i] > 0),
                "blowup": bool(fin["blowup"][t, i] > 0),
                "return": float(fin["return"][t, i]),
                "length": int(fin["length"][t, i]),
                "height": float(fin["height"][t, i]),
                "tread": round(float(fin["tread"][t, i]), 4),
                "stairs": int(fin["stairs"][t, i]),
                "passed": int(fin["passed"][t, i]),
                "level": int(fin["level"][t, i]),
                "friction": round(float(fin["friction"][t, i]), 4),
                "payload": round(float(fin["payload"][t, i]), 4),
                "full": bool(fin["full"][t, i] > 0),
                **({"axis": int(fin["axis"][t, i])} if "axis" in fin else {}),
            }
        )
    return rows


class Logger:
    """Progress bar and TensorBoard scalars."""

    def __init__(self, cfg: TrainConfig, out: Path, start: int):
        from tensorboardX import SummaryWriter

        self.writer = SummaryWriter(str(out / "tb"))
        self.bar, self.last_line = None, 0.0
        if cfg.progress:
            from tqdm import tqdm

            self.bar = tqdm(
                total=cfg.num_timesteps,
                initial=start,
                unit="step",
                dynamic_ncols=True,
                file=sys.stderr,
                mininterval=1.0,
            )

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


class StopSignal:
    """While alive, SIGINT (Ctrl-C) and SIGTERM end training after the chunk in flight, with a checkpoint,
    the exported policy and the curves (`received` names the signal). A second signal stops at once."""

    def __init__(self):
        self.received: str | None = None
        self._old = {}
        if threading.current_thread() is threading.main_thread():
            self._old = {sig: signal.signal(sig, self._handle) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _handle(self, signum, frame):
        if self.received is not None:
            self.restore()
            raise KeyboardInterrupt
        self.received = signal.Signals(signum).name
        print(f"{self.received}: stopping after the chunk in flight, with a checkpoint", file=sys.stderr, flush=True)

    def restore(self) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        self._old = {}


class Diverged(RuntimeError):
    """The learner's losses or parameters went non-finite (`python -m train.sac` exits 1)."""


SGD_METRICS = ("critic_loss", "actor_loss", "alpha_loss", "alpha", "bc_gap")  # checked in this order
LEARNER_TREES = ("q_params", "policy_params", "target_q_params", "alpha_params", "normalizer_params")


def make_finite_check():
    """jit(training_state) -> {name: all finite} over the `LEARNER_TREES` of a Brax SAC `TrainingState`."""
    import jax
    import jax.numpy as jnp

    def finite(tree):
        leaves = [jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(tree) if jnp.issubdtype(x.dtype, jnp.inexact)]
        return jnp.all(jnp.stack(leaves)) if leaves else jnp.bool_(True)

    return jax.jit(lambda ts: {name: finite(getattr(ts, name)) for name in LEARNER_TREES})


def non_finite(sgd_logs: dict, finite_trees: dict) -> str | None:
    """The first non-finite SGD metric of a chunk (`logs["sgd"]`) or learner tree (`make_finite_check`'s
    result); None where all are finite."""
    for name in (*SGD_METRICS, *sorted(set(sgd_logs) - set(SGD_METRICS))):
        if name in sgd_logs and not np.all(np.isfinite(np.asarray(sgd_logs[name]))):
            return name
    return next((name for name in LEARNER_TREES if not bool(finite_trees[name])), None)


def divergence_message(step: int, what: str, out: Path) -> str:
    """The one line of a diverged run: where, what, and where its last finite checkpoint is."""
    from train import checkpoint as ckpt

    saved = ckpt.complete_steps(out / ckpt.LAST_FINITE)
    where = (
        f"the last finite checkpoint (env step {saved[-1]}) is in {out / ckpt.LAST_FINITE}"
        if saved
        else "no checkpoint was saved before it"
    )
    return f"the learner diverged at env step {step} (non-finite {what}); {where}"


RUN_OUTPUTS = (
    "checkpoints",
    "last-finite",
    "best",
    "policies",
    "evals",
    "tb",
    "policy.npz",
    "best_policy.npz",
    "episodes.json",
    "config.json",
    "summary.json",
    "success_rate.png",
    "return.png",
    "curriculum.png",
)


def remove_outputs(out: Path, keep: str = "") -> None:
    """--force: the files and directories a run writes into `out` (only those) are removed, except the file
    `keep` (the --init-policy the new run starts from) and a directory holding it."""
    kept = Path(keep).resolve() if keep else None
    for name in RUN_OUTPUTS:
        path = out / name
        if kept is not None and (kept == path.resolve() or path.resolve() in kept.parents):
            continue
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()


SHAPE_FIELDS = (
    "num_envs",
    "hidden",
    "layers",
    "critic_hidden",
    "replay_size",
    "batch_size",
    "grad_updates_per_step",
    "critic_layer_norm",
    "demo_ratio",
    "devices",
)  # what fixes the layout of the saved state


def check_resumable(cfg: TrainConfig, saved: dict, backend: str = "mjx") -> None:
    """Raises ValueError if `cfg` would build a state of another layout than the checkpoint's config `saved`,
    trained on `backend`: the networks and buffers, and what the envs' state holds (the MJX env's info, the
    CPU envs' levels)."""
    names = SHAPE_FIELDS + (("demo_steps",) if cfg.demo_ratio > 0 else ())
    ours = {name: getattr(cfg, name) for name in names}
    theirs = dict(saved)
    for fields in (ours, theirs):
        if "critic_hidden" in fields:
            fields["critic_hidden"] = critic_width(fields.get("hidden", 0), fields["critic_hidden"])
    layout = [
        ("curriculum-full-share", "above 0", lambda c: c.get("curriculum_full_share", 0.0) > 0),
        ("curriculum-per-axis", "on", lambda c: bool(c.get("curriculum_per_axis", False))),
        ("obs-footholds", "on", lambda c: bool(c.get("obs_footholds", False))),  # the observation's width
        ("critic-privileged", "on", lambda c: bool(c.get("critic_privileged", False))),
    ]
    if backend == "mjx":  # its env's state holds the banded axis where the riser is not the only one banded
        banding = ("curriculum-height-share", "below 1", lambda c: c.get("curriculum_height_share", 1.0) < 1)
        layout.append(banding)
        if banding[2](saved) and "curriculum_per_axis" not in saved:
            raise ValueError(
                "--resume: the checkpoint's MJX env state comes from a version that did not record the banded axis "
                "of --curriculum-height-share below 1; start the run afresh"
            )
    for flag, what, on in layout:
        if on(dataclasses.asdict(cfg)) != on(saved):
            was = "was" if on(saved) else "was not"
            raise ValueError(f"--resume: the checkpoint's --{flag} {was} {what}; a resumed run cannot change that")
    for name in names:
        if name in theirs and theirs[name] != ours[name]:
            raise ValueError(
                f"--resume: --{name.replace('_', '-')} is {getattr(cfg, name)} but the checkpoint has {saved[name]}"
            )


def train(cfg: TrainConfig) -> dict:
    """Runs (or resumes) training; returns a summary dict."""
    # imported here, after the command line is checked: a bad flag fails fast, without JAX/MJX start-up
    import jax

    from train import checkpoint as ckpt
    from train import devices
    from train import learner

    devices.initialize(cfg)  # several processes: before any other use of JAX
    cfg = dataclasses.replace(
        cfg,
        devices=devices.resolve_devices(  # the count the checkpoints record
            cfg, resolve_backend(cfg.backend, jax.default_backend()), jax.local_device_count()
        ),
    )
    t0 = time.time()  # wall times count from here: set-up, demonstrations and compilation included
    cfg, out = devices.process_view(cfg)
    stop = StopSignal()  # from here on a signal stops the run after the step in flight (set-up included)
    pool = None
    try:
        if cfg.force:
            remove_outputs(out, keep=cfg.init_policy)
        out.mkdir(parents=True, exist_ok=True)
        backend = resolve_backend(cfg.backend, jax.default_backend())
        parts = learner.build(cfg, with_env=backend == "mjx", devices=cfg.devices, processes=cfg.num_processes)
        mngr = ckpt.manager(out, cfg.keep_checkpoints)
        pool = start_cpu_envs(cfg, learner.env_config(cfg)) if backend == "cpu" else None
        return _train(cfg, backend, parts, mngr, pool, out, t0, stop)
    finally:
        if pool is not None:
            pool.close()
        stop.restore()


def resolve_backend(backend: str, jax_backend: str) -> str:
    """'auto' -> 'mjx' where JAX has an accelerator, else 'cpu' (the twin, measured faster on a CPU)."""
    if backend != "auto":
        return backend
    return "cpu" if jax_backend == "cpu" else "mjx"


def start_cpu_envs(cfg: TrainConfig, env_cfg):
    """The CPU-twin envs of `--backend cpu`: the training task of `env_cfg` in worker processes."""
    from jaxstep import cpu_episode
    from eval import parallel
    from train.cpu_envs import CpuEnvPool

    workers = cfg.workers or min(cfg.num_envs, parallel.default_workers())
    ep = cpu_episode.EpisodeConfig(
        stairs=env_cfg.stairs,
        step=env_cfg.step,
        task=env_cfg.task,
        start_xy_noise=env_cfg.start_xy_noise,
        start_yaw_noise=env_cfg.start_yaw_noise,
    )
    return CpuEnvPool(cfg.num_envs, workers, cfg.seed, env_cfg.courses, ep, env_cfg.episode_steps, env_cfg.physics)


@dataclasses.dataclass
class Run:
    """What a run carries between chunks besides the jitted state `rs`."""

    rs: object  # train.learner.RunState
    episodes: list  # every finished episode (`_episodes_from_logs`)
    wall0: float = 0.0  # training wall time of the runs before this one (resume) [s]
    demo_transitions: int = 0  # scripted transitions put into the replay buffer before training
    levels: list = dataclasses.field(default_factory=list)  # [env step, envs at each level (axis after axis)]
    evaluations: list = dataclasses.field(default_factory=list)  # `train.evaluator.Score.record()` of each
    best: dict | None = None  # the record of best_policy.npz
    commit: str | None = None  # the code's commit (`train.export.git_commit`)


def start_run(cfg: TrainConfig, backend: str, parts, mngr, pool, out: Path) -> Run:
    """A fresh run (fresh or --init-policy networks, then the demonstrations), or the latest checkpoint's.
    A resume adds the evaluations in `out/evals` to the checkpoint's (`train.evaluator.merge_scores`): its
    metadata lacks those that finished after it was written."""
    import jax.numpy as jnp

    from train import checkpoint as ckpt
    from train import learner
    from train.evaluator import merge_scores, scores_on_disk
    from train.export import git_commit, load_actor

    rs = learner.init_state(parts, cfg.seed, None if pool is None else jnp.asarray(pool.reset(), jnp.float32))
    if cfg.init_policy and not cfg.resume:
        rs = rs._replace(training=learner.replicate(parts, load_actor(learner.unreplicate(parts, rs.training), cfg)))
    run = Run(rs=rs, episodes=[], commit=git_commit())
    if cfg.resume:
        saved = ckpt.latest_meta(mngr)
        check_resumable(cfg, saved.get("config", {}), saved.get("backend", backend))
        if saved.get("backend", backend) != backend:
            raise ValueError(f"--resume: the checkpoint was trained with --backend {saved['backend']}, not {backend}")
        rs, meta, _ = ckpt.restore(mngr, rs)
        run = Run(
            rs=rs,
            episodes=meta.get("episodes", []),
            wall0=float(meta.get("wall_s", 0.0)),
            demo_transitions=int(meta.get("demo_transitions", 0)),
            levels=meta.get("levels", []),
            evaluations=meta.get("evaluations", []),
            best=meta.get("best"),
            commit=run.commit,
        )
        scores = scores_on_disk(out, learner.env_steps(rs))
        if scores:
            run.evaluations, run.best = merge_scores(run.evaluations, scores)
        if cfg.demo_steps:
            print("--demo-steps: ignored on --resume (the restored run keeps its own buffer)", file=sys.stderr)
        if cfg.init_policy:
            print("--init-policy: ignored on --resume (the restored run keeps its own actor)", file=sys.stderr)
        if pool is not None:  # the CPU envs' simulator states are not saved: their episodes start afresh
            level = meta.get("env_levels")
            run.rs = rs._replace(env=jnp.asarray(pool.reset(None if level is None else np.asarray(level)), jnp.float32))
    elif cfg.demo_steps:
        demo = learner.demo_policy(cfg)
        prefill = (
            learner.make_prefill(parts, demo, cfg.demo_steps)
            if pool is None
            else learner.make_cpu_prefill(parts, pool, demo, cfg.demo_steps)
        )
        run.rs = prefill(rs)
        run.demo_transitions = cfg.demo_steps * cfg.num_envs
    return run


def lineage(cfg: TrainConfig, run: Run, step: int, complete: bool) -> dict:
    """What a policy file records of the run that wrote it, besides its train_config (every field)."""
    import jax.numpy as jnp

    return {
        "preset": cfg.preset,
        "commit": run.commit,
        "env_steps": step,
        "complete": complete,
        "alpha": float(np.ravel(jnp.exp(run.rs.training.alpha_params))[0]),
    }  # for --init-alpha of a fine-tune


def level_names(cfg: TrainConfig) -> list[str]:
    """The names of the axes that hold a level: [""] for one level of all, every one of `curriculum.AXES` with
    --curriculum-per-axis (an axis without a range stays at level 0)."""
    from jaxstep.curriculum import AXES

    return list(AXES) if cfg.curriculum_per_axis else [""]


def level_groups(cfg: TrainConfig, levels) -> dict[str, np.ndarray]:
    """The envs' levels (N,), or (N, 4) per axis, by the name of the axis that holds them (`level_names`)."""
    levels = np.asarray(levels)
    return dict(zip(level_names(cfg), levels.T if cfg.curriculum_per_axis else [levels]))


def record_levels(cfg: TrainConfig, run: Run, step: int, levels, logger) -> None:
    """The curriculum's level distribution after a chunk: a row of `run.levels` (the env step, then the envs at
    each level, axis after axis with per-axis levels), and TensorBoard scalars."""
    from jaxstep.curriculum import level_counts

    if not cfg.curriculum_levels:
        return
    row = [step]
    for name, group in level_groups(cfg, levels).items():
        counts = level_counts(group, cfg.curriculum_levels)
        row.extend(map(int, counts))
        tag = f"curriculum/{name}/" if name else "curriculum/"
        logger.writer.add_scalar(tag + "top_share", counts[-1] / max(counts.sum(), 1), step)
        logger.writer.add_scalar(tag + "mean_level", float(np.mean(group)), step)
        logger.writer.add_histogram(tag + "level", np.asarray(group), step)
    run.levels.append(row)


def top_shares(cfg: TrainConfig, row: list[int]) -> dict[str, float]:
    """The share of envs at the top level in a row of `run.levels`, by axis name as `level_groups`."""
    names = level_names(cfg)
    counts = np.asarray(row[1:], dtype=np.float64).reshape(len(names), cfg.curriculum_levels)
    return {n: float(c[-1] / max(c.sum(), 1.0)) for n, c in zip(names, counts)}


def record_scores(run: Run, scores, logger) -> None:
    """Finished evaluations on the grid: into `run` (and `best`) and TensorBoard."""
    for s in scores:
        run.evaluations.append(s.record())
        logger.writer.add_scalar("eval/mean_success", s.mean_success, s.env_step)
        logger.writer.add_scalar("eval/worst_cell", s.worst["success_rate"], s.env_step)
        print(
            json.dumps({"evaluated": s.env_step, "mean_success": round(s.mean_success, 3), "worst": s.worst}),
            file=sys.stderr,
            flush=True,
        )


class Trainer:
    """One run's loop, as named steps: `train_chunk` (one jitted chunk, checked for divergence), `log_chunk`,
    `evaluate` (the in-training evaluator), `save` (checkpoint and exports), `finish` (the last evaluation,
    checkpoint and `summary.json`)."""

    def __init__(self, cfg: TrainConfig, backend: str, parts, mngr, pool, out: Path, t0: float, stop: StopSignal):
        from train import checkpoint as ckpt
        from train import learner
        from train.evaluator import GridEvaluator, Score

        self.cfg, self.backend, self.parts, self.mngr, self.pool, self.out = cfg, backend, parts, mngr, pool, out
        self.t0, self.stop = t0, stop
        self.run = run = start_run(cfg, backend, parts, mngr, pool, out)
        (out / "config.json").write_text(
            json.dumps({**dataclasses.asdict(cfg), "resolved_backend": backend, "commit": run.commit}, indent=1)
        )
        self.chunk = learner.make_chunk(parts) if pool is None else learner.make_cpu_chunk(parts, pool)
        self.step = learner.env_steps(run.rs)
        self.logger = Logger(cfg, out, self.step)
        self.with_buffer = cfg.save_buffer and ckpt.buffer_megabytes(run.rs) <= cfg.max_buffer_mb
        self.evaluator = None
        if cfg.eval_every:
            best = run.best and Score(
                run.best["env_step"],
                Path(run.best["policy"]),
                run.best["mean_success"],
                run.best["worst"],
                run.best["by_stairs"],
            )
            self.evaluator = GridEvaluator(cfg, out)
            if self.evaluator.adopt(best) and best.env_step in ckpt.complete_steps(Path(mngr.directory)):
                ckpt.keep_copy(mngr, best.env_step, out, ckpt.BEST)
        self.last_eval, self.env_levels = self.step, None
        self.marks = learning_marks(run.episodes)  # landmarks reached before a resume are not announced again
        self.finite_check = make_finite_check()
        self.steady = None  # (env steps, time) after the first chunk, which compiles: the steady rate from there

    @property
    def best(self) -> dict | None:
        """The record of best_policy.npz."""
        ev = self.evaluator
        return ev.best.record() if ev is not None and ev.best is not None else self.run.best

    def export(self, path: Path, complete: bool) -> Path:
        """The current actor as a policy file at `path`, with its lineage."""
        from train import learner
        from train.export import export_policy

        ts = learner.unreplicate(self.parts, self.run.rs.training)  # several devices: device 0's copy
        return export_policy(
            path,
            ts.normalizer_params,
            ts.policy_params,
            self.cfg,
            self.cfg.seed,
            self.cfg.step,
            extra=lineage(self.cfg, self.run, self.step, complete),
        )

    def save(self, complete: bool = False) -> None:
        """Checkpoint, and export the policy, episode records and curves so far (usable while training runs)."""
        from train import checkpoint as ckpt
        from train.plots import plot_curriculum

        cfg, run, out, step = self.cfg, self.run, self.out, self.step
        meta = {
            "config": dataclasses.asdict(cfg),
            "backend": self.backend,
            "env_steps": step,
            "episodes": run.episodes,
            "wall_s": run.wall0 + time.time() - self.t0,
            "demo_transitions": run.demo_transitions,
            "levels": run.levels,
            "evaluations": run.evaluations,
            "best": self.best,
            "env_levels": None if self.env_levels is None else np.asarray(self.env_levels).astype(int).tolist(),
        }
        ckpt.save(self.mngr, step, run.rs, meta, self.with_buffer)
        ckpt.keep_last_finite(self.mngr, step, out)  # every state saved has passed the check after its chunk
        ckpt.dump_json(out / "episodes.json", run.episodes)
        policy = self.export(out / "policy.npz", complete)
        write_atomic(out / "policies" / f"policy_{step:010d}.npz", policy.read_bytes())  # eval.select may read
        plot_curves(run.episodes, out)
        if cfg.curriculum_levels:
            plot_curriculum(run.levels, cfg.curriculum_levels, out / "curriculum.png", tuple(level_names(cfg)))

    def train_chunk(self):
        """One jitted chunk; returns (its logs, its env steps, its wall time [s]). Raises Diverged, writing no
        checkpoint or policy of that state, where a loss or a learner parameter is not finite."""
        from train import learner

        t = time.time()
        self.run.rs, logs = self.chunk(self.run.rs)
        new_step = learner.env_steps(self.run.rs)  # syncs
        dt = time.time() - t
        bad = non_finite(logs["sgd"], self.finite_check(self.run.rs.training))
        if bad is not None:
            if self.evaluator is not None:
                self.evaluator.close(wait=False)
            self.logger.close()
            raise Diverged(divergence_message(new_step, bad, self.out))
        self.steady = self.steady or (new_step, time.time())
        return logs, new_step - self.step, dt

    def log_chunk(self, logs, advanced: int, dt: float) -> None:
        """A chunk's episodes, scalars, landmarks and curriculum levels; `step` moves on by `advanced`."""
        import jax

        run, pool = self.run, self.pool
        run.episodes.extend(_episodes_from_logs(logs, self.step, self.cfg.num_envs, run.wall0 + time.time() - self.t0))
        recent_s = [e["success"] for e in run.episodes[-50:]]
        recent_r = [e["return"] for e in run.episodes[-100:]]
        sgd = jax.tree.map(lambda x: float(np.mean(np.asarray(x))), logs["sgd"])
        scalars = {
            "train/env_steps_per_s": advanced / dt,
            "train/episodes": len(run.episodes),
            "train/worker_restarts": pool.restarts if pool is not None else 0,
            **{f"sgd/{k}": v for k, v in sgd.items()},
            **{f"env/{k}": float(np.mean(np.asarray(v))) for k, v in logs["env"].items()},
        }
        if recent_s:
            scalars.update(
                {"episode/success_rate_50": float(np.mean(recent_s)), "episode/return_100": float(np.mean(recent_r))}
            )
        for name, mark in learning_marks(run.episodes).items():
            if mark is not None and self.marks.get(name) is None:
                self.marks[name] = mark
                print(json.dumps({"reached": name, **mark}), file=sys.stderr, flush=True)
        postfix = {
            "sps": f"{advanced / dt:.0f}",
            "eps": len(run.episodes),
            "succ": f"{np.mean(recent_s):.2f}" if recent_s else "-",
            "ret": f"{np.mean(recent_r):.1f}" if recent_r else "-",
        }
        self.step += advanced
        self.logger.log(self.step, advanced, scalars, postfix)
        self.env_levels = np.asarray(logs["level"])[-1].astype(np.int64)
        record_levels(self.cfg, run, self.step, self.env_levels, self.logger)

    def evaluate(self) -> bool:
        """Collects finished evaluations; every --eval-every env steps checkpoints the current state and starts
        scoring its actor. Returns whether it checkpointed."""
        if self.evaluator is None:
            return False
        busy = self.evaluator.busy  # before the poll, so that a job which ends in between is collected by it
        self.record(self.evaluator.poll())
        if self.step - self.last_eval < self.cfg.eval_every or busy:
            return False
        self.save()  # the checkpoint of the state scored, which `best/` keeps if it scores best
        self.submit(training=True)
        self.last_eval = self.step
        return True

    def submit(self, training: bool) -> None:
        """Starts scoring the exported actor at this env step, and says so in the log; its score comes later as
        an "evaluated" line."""
        if self.evaluator.submit(self.out / "policy.npz", self.step, training=training):
            print(json.dumps({"evaluating": self.step}), file=sys.stderr, flush=True)

    def record(self, scores) -> None:
        """Finished evaluations into the run and TensorBoard; a new best's checkpoint is kept in `best/`."""
        from train import checkpoint as ckpt

        record_scores(self.run, scores, self.logger)
        best = self.evaluator.best
        if any(s is best for s in scores) and best.env_step in ckpt.complete_steps(Path(self.mngr.directory)):
            ckpt.keep_copy(self.mngr, best.env_step, self.out, ckpt.BEST)

    def loop(self) -> tuple[str | None, float]:
        """Chunks until --num-timesteps, --max-minutes or a signal; returns (what stopped the run before
        --num-timesteps: the signal's name, 'max-minutes', or None; the loop's end time)."""
        cfg = self.cfg
        last_ckpt, last_ckpt_time, wall_limit = self.step, time.time(), cfg.max_minutes * 60.0
        while self.step < cfg.num_timesteps and not self.stop.received:
            self.log_chunk(*self.train_chunk())
            if self.evaluate():
                last_ckpt, last_ckpt_time = self.step, time.time()
            if self.step - last_ckpt >= cfg.checkpoint_every or (
                cfg.checkpoint_minutes and time.time() - last_ckpt_time >= 60.0 * cfg.checkpoint_minutes
            ):
                self.save()
                last_ckpt, last_ckpt_time = self.step, time.time()
            if wall_limit and time.time() - self.t0 >= wall_limit and self.step < cfg.num_timesteps:
                return "max-minutes", time.time()
        return (self.stop.received if self.step < cfg.num_timesteps else None), time.time()

    def finish(self, stopped_by: str | None, loop_end: float) -> dict:
        """The last evaluation (unless a signal stopped the run), checkpoint and exports; the run's summary."""
        from train import learner

        ev, run, step = self.evaluator, self.run, self.step
        if ev is not None:
            self.record(ev.close(wait=self.stop.received is None))
        self.save(complete=stopped_by is None)
        if ev is not None and not self.stop.received and step - self.last_eval > 0:
            self.submit(training=False)  # the last file, unless a signal stopped the run
            self.record(ev.close(wait=True))
        self.logger.close()
        recent, steady, pool = run.episodes[-200:], self.steady, self.pool
        top_share = top_shares(self.cfg, run.levels[-1]) if run.levels else {}  # by axis with per-axis levels
        top_share = top_share.get("", top_share)
        summary = {
            "env_steps": step,
            "episodes": len(run.episodes),
            "wall_s": run.wall0 + time.time() - self.t0,
            "backend": self.backend,
            "preset": self.cfg.preset,
            "commit": run.commit,
            "worker_restarts": pool.restarts if pool is not None else 0,
            "gradient_steps": learner.as_int(run.rs.training.gradient_steps),
            "demo_transitions": run.demo_transitions,
            "stopped_early": stopped_by is not None,
            "stopped_by": stopped_by,
            "env_steps_per_s": (step - steady[0]) / max(loop_end - steady[1], 1e-9) if steady else None,
            "success_rate_last_200": float(np.mean([e["success"] for e in recent])) if recent else None,
            "return_last_200": float(np.mean([e["return"] for e in recent])) if recent else None,
            "curriculum_top_share": top_share if run.levels else None,
            "evaluations": run.evaluations,
            "best": self.best,
            **learning_marks(run.episodes),
        }
        (self.out / "summary.json").write_text(json.dumps(summary, indent=1))
        print(json.dumps(summary), flush=True)
        return summary


def _train(cfg: TrainConfig, backend: str, parts, mngr, pool, out: Path, t0: float, stop: StopSignal) -> dict:
    """A run of `Trainer`'s steps; returns its summary."""
    trainer = Trainer(cfg, backend, parts, mngr, pool, out, t0, stop)
    return trainer.finish(*trainer.loop())
