"""The training recipe's options: initial alpha, critic LayerNorm, the demo buffer and its batch share,
learning-curve landmarks, the recipe study's table and its kept evaluations, the GPU recipe's pick of updates, and a stopped run
keeping its work."""

import json
import os
import signal
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tests.test_train import ROOT, TINY, expect_one_line_exit_2, load_script, run_cli
from train.config import TrainConfig, parse_args
from train.curves import learning_marks


@pytest.mark.parametrize(
    "args, words",
    [
        (["--init-alpha", "0"], "init-alpha"),
        (["--init-alpha", "nan"], "init-alpha"),
        (["--demo-ratio", "1.0", "--demo-steps", "2"], "demo-ratio"),
        (["--demo-ratio", "-0.1"], "demo-ratio"),
        (["--demo-ratio", "0.5", "--demo-steps", "0"], "needs --demo-steps"),
        (["--demo-ratio", "0.001", "--demo-steps", "2", "--batch-size", "8"], "leaves no demo"),
        (["--demo-policies", "walk"], "demo-policies"),
        (["--critic-layer-norm", "maybe"], "critic-layer-norm"),
        (["--r-fall", "1"], "r-fall"),
        (["--backend", "gpu"], "backend"),
        (["--workers", "-1"], "workers"),
        (["--workers", "9", "--num-envs", "4"], "workers"),
        (["--checkpoint-minutes", "-1"], "checkpoint-minutes"),
        (["--obs-frame", "robot"], "obs-frame"),
        (["--goal-horizon", "0"], "goal-horizon"),
        (["--goal-rise", "nan"], "goal-rise"),
        (["--pitch-gain", "1.5"], "pitch-gain"),
        (["--max-pitch", "nan"], "max-pitch"),
        (["--stand-height", "0.35"], "stand-height"),
        (["--stair-bonus", "all"], "stair-bonus"),
    ],
)
def test_bad_recipe_flags_exit_2_with_one_line(args, words, tmp_path, capsys):
    expect_one_line_exit_2([*args, "--out", str(tmp_path / "run")], words, capsys)


@pytest.fixture(scope="module")
def demo_parts():
    from train import learner

    cfg = TrainConfig(
        num_envs=2,
        hidden=16,
        layers=2,
        batch_size=8,
        grad_updates_per_step=3,
        replay_size=32,
        demo_steps=5,
        demo_ratio=0.25,
        init_alpha=0.01,
        critic_layer_norm=True,
    )
    return cfg, learner.build(cfg, with_env=False)


def _transitions(n, reward):
    from brax.training import types

    obs = jnp.full((n, 22), reward, jnp.float32)
    return types.Transition(
        observation=obs,
        action=jnp.zeros((n, 4)),
        reward=jnp.full((n,), reward, jnp.float32),
        discount=jnp.ones((n,)),
        next_observation=obs,
        extras={"state_extras": {"truncation": jnp.zeros((n,))}, "policy_extras": {}},
    )


def test_initial_alpha_and_critic_layer_norm_are_in_the_first_training_state(demo_parts):
    from train import learner

    cfg, parts = demo_parts
    rs = learner.init_state(parts, seed=0, env_state=jnp.zeros((cfg.num_envs, 22)))
    assert float(jnp.exp(rs.training.alpha_params)) == pytest.approx(0.01, rel=1e-6)
    names = {k for layer in rs.training.q_params["params"].values() for k in layer}
    assert any("LayerNorm" in n for n in names), names
    plain = learner.build(
        TrainConfig(num_envs=2, hidden=16, layers=2, init_alpha=1.0, critic_layer_norm=False), with_env=False
    )
    ts = learner.init_state(plain, seed=0, env_state=jnp.zeros((2, 22))).training
    assert float(jnp.exp(ts.alpha_params)) == 1.0  # Brax's default stays reachable
    assert not any("LayerNorm" in k for layer in ts.q_params["params"].values() for k in layer)


def test_every_batch_holds_the_demo_share_and_the_demo_buffer_survives_a_wrap(demo_parts):
    from train import learner

    cfg, parts = demo_parts
    rs = learner.init_state(parts, seed=0, env_state=jnp.zeros((cfg.num_envs, 22)))
    rs = learner.store_demonstrations(parts, rs, _transitions(cfg.demo_steps * cfg.num_envs, 1.0))
    demo_before = np.asarray(rs.demo.data).copy()
    for _ in range(3):  # 3 x 20 online transitions: the 32-transition FIFO wraps
        rs = rs._replace(buffer=parts.replay.insert(rs.buffer, _transitions(20, 0.0)))
    np.testing.assert_array_equal(np.asarray(rs.demo.data), demo_before)
    _, _, batch = jax.jit(lambda b, d: learner.draw_batches(parts, b, d))(rs.buffer, rs.demo)
    rewards = np.asarray(batch.reward)
    assert rewards.shape == (cfg.grad_updates_per_step, cfg.batch_size)
    assert cfg.demo_batch == 2
    np.testing.assert_array_equal((rewards == 1.0).sum(axis=1), cfg.demo_batch)  # r of every batch, exactly


def test_learning_marks_find_first_success_and_rolling_rates():
    eps = [{"success": False, "env_step": 10 * i, "wall_s": float(i)} for i in range(60)]
    eps += [{"success": True, "env_step": 10 * i, "wall_s": float(i)} for i in range(60, 160)]
    marks = learning_marks(eps)
    assert marks["first_success"] == {"episode": 61, "env_steps": 600, "wall_s": 60.0}
    assert marks["success_50"]["episode"] == 60 + 25  # 25 wins in the last 50
    assert marks["success_90"]["episode"] == 60 + 45
    assert learning_marks(eps[:60]) == {"first_success": None, "success_50": None, "success_90": None}


def test_summary_has_the_learning_curve_fields_and_demos_resume(tmp_path):
    run = tmp_path / "run"
    args = [*TINY, "--backend", "cpu", "--workers", "1", "--demo-steps", "2", "--demo-ratio", "0.25", "--out", str(run)]
    first = run_cli([*args, "--num-timesteps", "8"])
    assert first.returncode == 0, first.stderr[-2000:]
    summary = json.loads((run / "summary.json").read_text())
    for name in ("first_success", "success_50", "success_90", "wall_s", "env_steps", "backend"):
        assert name in summary
    assert summary["demo_transitions"] == 8

    from train import checkpoint as ckpt
    from train import learner

    cfg = parse_args([*args, "--num-timesteps", "8", "--resume"])
    parts = learner.build(cfg, with_env=False)
    template = learner.init_state(parts, 0, env_state=jnp.zeros((cfg.num_envs, 22)))
    saved, _, _ = ckpt.restore(ckpt.manager(run, 3), template)
    assert int(parts.demo_replay.size(saved.demo)) == 8
    second = run_cli([*args, "--num-timesteps", "16", "--resume"])
    assert second.returncode == 0, second.stderr[-2000:]
    resumed, _, _ = ckpt.restore(ckpt.manager(run, 3), template)
    np.testing.assert_array_equal(np.asarray(resumed.demo.data), np.asarray(saved.demo.data))
    assert json.loads((run / "summary.json").read_text())["env_steps"] == 16


def test_sigterm_mid_run_leaves_a_checkpoint_policy_and_curves_that_resume_until_max_minutes(tmp_path):
    run = tmp_path / "run"
    args = [*TINY, "--backend", "cpu", "--workers", "1", "--checkpoint-every", "100000", "--out", str(run)]
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "train.sac", *args, "--num-timesteps", "100000"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.time() + 300
        while not (run / "tb").exists() and time.time() < deadline and proc.poll() is None:
            time.sleep(0.5)  # the logger starts once the set-up is done
        time.sleep(3.0)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["stopped_by"] == "SIGTERM" and summary["stopped_early"]
    assert 0 < summary["env_steps"] < 100000
    for name in ("policy.npz", "success_rate.png", "return.png", "episodes.json"):
        assert (run / name).stat().st_size > 0
    assert (run / "checkpoints" / str(summary["env_steps"])).is_dir()
    # the resumed run stops at its wall limit, after its first chunk (8 env steps), and says so
    again = run_cli([*args, "--num-timesteps", "100000", "--max-minutes", "0.001", "--resume"])
    assert again.returncode == 0, again.stderr[-2000:]
    resumed = json.loads(again.stdout.strip().splitlines()[-1])
    assert resumed["env_steps"] == summary["env_steps"] + 8
    assert resumed["stopped_by"] == "max-minutes" and resumed["stopped_early"]


def test_the_study_table_reports_the_last_and_best_grid_scores_and_dashes_without_an_evaluator():
    from train import study

    summary = {
        "env_steps": 120_000,
        "episodes": 900,
        "wall_s": 1320.0,
        "evaluations": [{"env_step": 40_000, "mean_success": 0.25}, {"env_step": 80_000, "mean_success": 0.2}],
        "best": {"env_step": 40_000, "mean_success": 0.25},
        "first_success": {"env_steps": 9_000, "wall_s": 100.0, "episodes": 40},
    }
    evals = {f"{h:.2f}": 0.5 for h in study.EVAL_HEIGHTS}
    row = study.row_of("recipe", 0, summary, evals, [{"success": 1.0}] * 3)
    assert (row["grid_env_steps"], row["grid_success"], row["grid_best"]) == (80_000, 0.2, 0.25)
    bare = study.row_of("none", 1, {**summary, "evaluations": [], "best": None}, evals, [])
    assert (bare["grid_env_steps"], bare["grid_success"], bare["grid_best"]) == (None, None, None)
    table = study.markdown([row, bare]).splitlines()
    assert "| 20 % at 80,000 | 25 % |" in table[2]
    assert "| - | - |" in table[3]
    assert all(line.count("|") == table[0].count("|") for line in table)


def test_the_study_evaluates_a_finished_run_once_until_its_policy_changes(tmp_path, monkeypatch):
    import eval.run
    from train import study

    calls = []
    monkeypatch.setattr(eval.run, "load_policy", lambda path: path)
    monkeypatch.setattr(
        eval.run, "evaluate", lambda pol, cfg, n, seed, workers: calls.append(n) or {"success_rate": 0.5}
    )
    policy = tmp_path / "policy.npz"
    policy.write_bytes(b"one")
    first = study.evaluate(policy, 4, 1)
    assert study.evaluate(policy, 4, 1) == first == {f"{h:.2f}": 0.5 for h in study.EVAL_HEIGHTS}
    assert len(calls) == len(study.EVAL_HEIGHTS)  # the second call read study_eval.json
    study.evaluate(policy, 6, 1)  # other episodes: evaluated again
    assert len(calls) == 2 * len(study.EVAL_HEIGHTS)
    os.utime(policy, ns=(policy.stat().st_atime_ns, policy.stat().st_mtime_ns + 10**9))  # a new policy
    study.evaluate(policy, 6, 1)
    assert len(calls) == 3 * len(study.EVAL_HEIGHTS)


def test_pick_updates_keeps_the_learner_within_its_share_and_picks_the_batch_that_updates_most():
    pick_updates = load_script("pick_updates")
    profile = {
        "acting": {"4096": {"s_per_batched_step": 0.9}},
        "learning": {  # seconds per batched step of `updates` updates
            "b512": {"s_per_batched_step": 0.032, "updates": 32, "batch_size": 512},  # 1 ms an update
            "b8192": {"s_per_batched_step": 0.08, "updates": 8, "batch_size": 8192},  # 10 ms an update
        },
    }
    # a quarter: the learner may take 0.3 s beside 0.9 s of acting
    assert pick_updates.pick(profile, "b512", 4096, 0.25) == 300
    assert pick_updates.pick(profile, "b8192", 4096, 0.25) == 30
    assert pick_updates.best(profile, 4096, 0.25) == (512, 300)  # 300 updates beat 30, though of fewer samples
    profile["acting"]["4096"]["s_per_batched_step"] = 9.0
    assert pick_updates.pick(profile, "b512", 4096, 0.25) == 1024  # 3,000 clamped to 1,024
    profile["learning"]["b8192"]["s_per_batched_step"] = 0.008  # as fast an update as 512's: the tie samples more
    assert pick_updates.best(profile, 4096, 0.25) == (8192, 1024)


def test_a_wider_critic_widens_the_critic_only_and_a_negative_width_is_refused():
    from train import learner

    cfg = TrainConfig(num_envs=2, hidden=16, layers=2, critic_hidden=48)
    ts = learner.init_state(learner.build(cfg, with_env=False), seed=0, env_state=jnp.zeros((2, 22))).training

    def widths(params):
        return sorted(
            {int(leaf.shape[-1]) for path, leaf in jax.tree_util.tree_leaves_with_path(params) if "kernel" in str(path)}
        )

    assert widths(ts.q_params) == [1, 48]  # each Q head: 48-wide hidden layers, one value
    assert 48 not in widths(ts.policy_params) and 16 in widths(ts.policy_params)
    with pytest.raises(ValueError, match="--critic-hidden"):
        TrainConfig(critic_hidden=-1).validate()


def test_a_resume_reads_a_critic_width_of_0_as_the_actors_width():
    from train.trainer import SHAPE_FIELDS, check_resumable

    cfg = TrainConfig(hidden=256, critic_hidden=256)
    saved = {name: getattr(cfg, name) for name in SHAPE_FIELDS}
    check_resumable(cfg, {**saved, "critic_hidden": 0})  # the same critic, written as "--hidden's"
    check_resumable(TrainConfig(hidden=256, critic_hidden=0), saved)
    with pytest.raises(ValueError, match="^--resume: --critic-hidden is 512 but the checkpoint has 0$"):
        check_resumable(TrainConfig(hidden=256, critic_hidden=512), {**saved, "critic_hidden": 0})
    with pytest.raises(ValueError, match="--curriculum-full-share"):  # the MJX env's state holds one more field
        check_resumable(TrainConfig(hidden=256, critic_hidden=256, curriculum_full_share=0.2), saved)
    check_resumable(
        TrainConfig(hidden=256, critic_hidden=256, curriculum_full_share=0.2), {**saved, "curriculum_full_share": 0.1}
    )
