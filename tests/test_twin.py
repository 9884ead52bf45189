"""The CPU path at the physics' speed: the batched twin, evaluation workers, and training envs on the twin."""

import json
import subprocess
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from jaxstep import cpu_episode
from eval import baseline
from eval.policy import Policy
from jaxstep import task
from models import stairs
from tests.test_train import ROOT, TINY, run_cli

RESULTS = ROOT / "docs" / "results"


def test_a_batch_gives_each_episode_the_record_it_gets_alone():
    cfg = cpu_episode.EpisodeConfig(height=0.12)
    scene = cpu_episode.Scene(cfg.stairs)
    pol = baseline.EdgeAwareCrawl()
    alone = [cpu_episode.run_episode(pol, scene, cfg, seed) for seed in (3, 4, 5)]
    assert cpu_episode.run_episodes(pol, scene, cfg, [3, 4, 5], batch=2) == alone
    assert cpu_episode.run_episodes(pol, scene, cfg, [5, 3, 4], batch=3) == [alone[2], alone[0], alone[1]]


@pytest.mark.parametrize("height", ["0.10", "0.13"])
def test_the_twin_keeps_the_recorded_baseline_outcomes(height):
    recorded = json.loads((RESULTS / f"baseline_{height}.json").read_text())["records"][:8]
    cfg = cpu_episode.EpisodeConfig(height=float(height))
    got = cpu_episode.run_episodes(
        baseline.BaselinePolicy(), cpu_episode.Scene(cfg.stairs), cfg, [r["seed"] for r in recorded]
    )
    for old, new in zip(recorded, got):
        assert (new["success"], new["fell"], new["steps"], new["physics_steps"], new["outcomes"]) == (
            old["success"],
            old["fell"],
            old["steps"],
            old["physics_steps"],
            old["outcomes"],
        )
        assert new["final_x"] == pytest.approx(old["final_x"], abs=1e-9)


def _eval_run(tmp_path: Path, workers: int) -> dict:
    out = tmp_path / f"w{workers}.json"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "eval.run",
            "--policy",
            "edge-aware",
            "--height",
            "0.07",
            "--episodes",
            "5",
            "--seed",
            "20",
            "--workers",
            str(workers),
            "--json",
            str(out),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    return json.loads(out.read_text())


def test_two_workers_give_the_records_of_one(tmp_path):
    one, two = _eval_run(tmp_path, 1), _eval_run(tmp_path, 2)
    assert one["records"] == two["records"]
    assert [r["seed"] for r in two["records"]] == [20, 21, 22, 23, 24]


@pytest.mark.parametrize("tool", ["eval.run", "eval.table4", "eval.sweep"])
def test_bad_workers_exit_2_with_one_line(tool):
    res = subprocess.run(
        [sys.executable, "-m", tool, "--workers", "0", "--episodes", "1"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "--workers" in lines[0], res.stderr


def _pool(n=4, workers=2, seed=0):
    from train.cpu_envs import CpuEnvPool

    return CpuEnvPool(n, workers, seed, stairs.Courses(heights=(0.05, 0.15)), cpu_episode.EpisodeConfig(), 120)


def test_cpu_envs_draw_new_heights_and_a_dead_worker_ends_its_episodes_as_falls():
    pool = _pool()
    try:
        obs = pool.reset()
        assert obs.shape == (4, 22)
        crawl = baseline.BaselinePolicy()
        first = pool.step(crawl.actions(obs, pool.ep_steps))
        heights = first.metrics["height"]
        assert len(set(np.round(heights, 6))) == 4  # every env its own height
        assert np.all(first.ep_steps == 1) and not first.done.any()
        pool.kill_worker(0)
        out = pool.step(crawl.actions(first.obs, pool.ep_steps))
        assert pool.restarts == 1
        sl = pool.slices[0]
        assert np.all(out.done[sl] == 1) and np.all(out.finished["fell"][sl] == 1)
        assert np.all(out.reward[sl] == cpu_episode.EpisodeConfig().task.r_fall)
        assert np.all(out.ep_steps[sl] == 0)  # the new worker's envs start fresh episodes
        assert np.all(out.done[pool.slices[1]] == 0)  # the other worker's envs carry on
        again = pool.step(crawl.actions(out.obs, pool.ep_steps))
        assert np.all(again.ep_steps == np.where(np.arange(4) < sl.stop, 1, 3))
    finally:
        pool.close()


def test_a_blowup_in_a_cpu_env_ends_that_episode_as_a_fall_and_is_counted():
    from train.cpu_envs import WorkerSpec, _Envs

    envs = _Envs(
        WorkerSpec(n=2, seed=0, courses=stairs.Courses(), episode=cpu_episode.EpisodeConfig(), episode_steps=120)
    )
    obs, _ = envs.reset_all()
    envs.tasks.datas[1].qpos[2] = np.nan
    out = envs.step(baseline.BaselinePolicy().actions(obs, 0))
    assert out.done.tolist() == [0.0, 1.0] and out.metrics["blowup"].tolist() == [0.0, 1.0]
    assert out.finished["fell"][1] == 1 and np.all(np.isfinite(out.obs))


def test_training_on_the_twin_writes_a_checkpoint_policy_and_curves_and_resumes(tmp_path):
    """Here with the footholds in the observation (`--obs-footholds`) and the course for the critic
    (`--critic-privileged`): the pool's envs, the networks and the resume carry the wider observation, the
    policy file the actor's."""
    run = tmp_path / "run"
    args = [*TINY, "--backend", "cpu", "--workers", "2", "--out", str(run), "--obs-footholds", "true"]
    args += ["--critic-privileged", "true"]
    first = run_cli([*args, "--num-timesteps", "16"])
    assert first.returncode == 0, first.stderr[-2000:]
    policy = Policy.load(run / "policy.npz")
    assert policy.footholds and policy.act(np.zeros(task.OBS_SIZE_FOOTHOLDS)).shape == (4,)
    assert policy.obs_mean.shape == (task.OBS_SIZE_FOOTHOLDS,) and policy.header["train_config"]["critic_privileged"]
    summary = json.loads(first.stdout.strip().splitlines()[-1])
    assert summary["backend"] == "cpu" and summary["env_steps"] == 16 and summary["worker_restarts"] == 0
    for name in ("policy.npz", "success_rate.png", "return.png", "episodes.json"):
        assert (run / name).stat().st_size > 0
    assert (run / "checkpoints" / "16").is_dir()
    second = run_cli([*args, "--num-timesteps", "24", "--resume"])
    assert second.returncode == 0, second.stderr[-2000:]
    assert json.loads(second.stdout.strip().splitlines()[-1])["env_steps"] == 24
    wider = ["--obs-footholds", "true", "--critic-privileged", "true"]  # the same observation: only the backend differs
    wrong = run_cli([*TINY, "--backend", "mjx", "--out", str(run), *wider, "--num-timesteps", "32", "--resume"])
    assert wrong.returncode == 2 and "--backend" in wrong.stderr.strip().splitlines()[-1]


def test_overlapped_learning_stores_every_step_and_learns_from_the_buffer_before_the_step():
    """--overlap runs a batched step's updates while the workers step: the same transitions reach the
    buffer, and the learner starts one batched step later (it sees the buffer before that step)."""
    from train import config, learner, trainer

    runs = {}
    for overlap in ("true", "false"):
        cfg = config.parse_args(
            [*TINY, "--backend", "cpu", "--workers", "1", "--steps-per-chunk", "4", "--overlap", overlap]
        )
        parts = learner.build(cfg, with_env=False)
        pool = trainer.start_cpu_envs(cfg, learner.env_config(cfg))
        try:
            rs = learner.init_state(parts, seed=0, env_state=jnp.asarray(pool.reset(), jnp.float32))
            rs, logs = learner.make_cpu_chunk(parts, pool)(rs)
        finally:
            pool.close()
        runs[overlap] = rs, logs
    (on, on_logs), (off, off_logs) = runs["true"], runs["false"]
    size = 4 * 4  # 4 batched steps of 4 envs
    assert int(on.buffer.insert_position) == int(off.buffer.insert_position) == size
    # the first batched step's 4 transitions, before any update changed the policy, are the same
    np.testing.assert_allclose(np.asarray(on.buffer.data)[:4], np.asarray(off.buffer.data)[:4], atol=1e-6)
    assert np.asarray(off_logs["learned"]).tolist() == [False, True, True, True]  # 8 transitions after step 2
    assert np.asarray(on_logs["learned"]).tolist() == [False, False, True, True]  # 8 before step 3
    assert learner.as_int(off.training.gradient_steps) == 3 * 2 and learner.as_int(on.training.gradient_steps) == 2 * 2
    assert learner.env_steps(on) == learner.env_steps(off) == size
