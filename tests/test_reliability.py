"""Reliability: interrupted training, NaN containment in training, bad eval input, determinism."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from tests.test_train import ROOT, TINY, run_cli


def _complete_checkpoints(run: Path) -> list[int]:
    ck = run / "checkpoints"
    if not ck.is_dir():
        return []
    # orbax renames a checkpoint's temporary directory to its step number only once it is complete
    return sorted(int(p.name) for p in ck.iterdir() if p.name.isdigit() and (p / "_CHECKPOINT_METADATA").exists())


def test_sigkill_after_a_checkpoint_loses_at_most_one_interval(tmp_path):
    run = tmp_path / "run"
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    proc = subprocess.Popen([sys.executable, "-m", "train.sac", *TINY, "--num-timesteps", "100000",
                             "--out", str(run)], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 600
        while not _complete_checkpoints(run) and time.time() < deadline and proc.poll() is None:
            time.sleep(0.5)
        assert _complete_checkpoints(run), "no checkpoint appeared"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    saved = max(_complete_checkpoints(run))
    # a half-written checkpoint directory left by a crash is ignored
    (run / "checkpoints" / f"{saved + 1000}.orbax-checkpoint-tmp-1").mkdir()
    target = saved + 16
    out = run_cli([*TINY, "--num-timesteps", str(target), "--out", str(run), "--resume"])
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads(out.stdout.strip().splitlines()[-1])["env_steps"] == target
    steps = _complete_checkpoints(run)
    assert target in steps
    # it continued from the saved step: the first new checkpoint is one interval after it
    assert min(s for s in steps if s > saved) == saved + 8


def test_nan_in_one_env_never_reaches_buffer_losses_or_params():
    from train import loop
    from train.config import TrainConfig

    cfg = TrainConfig(num_envs=3, hidden=16, layers=2, min_replay=3, batch_size=3, grad_updates_per_step=2,
                      steps_per_chunk=2, replay_size=64)
    parts = loop.build(cfg)
    rs = loop.init_state(parts, seed=0)
    ps = rs.env.pipeline_state
    rs = rs._replace(env=rs.env.replace(pipeline_state=ps.replace(qpos=ps.qpos.at[1, 2].set(jnp.nan))))
    rs, logs = loop.make_chunk(parts)(rs)
    assert float(np.asarray(logs["env"]["blowup"]).max()) > 0  # counted
    assert bool(np.asarray(logs["learned"]).any())
    for name, tree in (("buffer", rs.buffer.data), ("params", rs.training.policy_params),
                       ("critic", rs.training.q_params), ("losses", logs["sgd"]), ("obs", rs.env.obs)):
        for leaf in jax.tree.leaves(tree):
            assert np.all(np.isfinite(np.asarray(leaf))), name


def test_eval_run_refuses_a_missing_policy_and_writes_nothing(tmp_path):
    out_json = tmp_path / "out.json"
    for policy in (str(tmp_path / "nope.npz"), str(tmp_path)):
        res = subprocess.run([sys.executable, "-m", "eval.run", "--policy", policy, "--episodes", "1",
                              "--json", str(out_json)], cwd=ROOT, capture_output=True, text=True)
        assert res.returncode == 2
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "policy file not found" in lines[0]
        assert not out_json.exists()
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(b"not a zip file")
    res = subprocess.run([sys.executable, "-m", "eval.run", "--policy", str(bad), "--episodes", "1"],
                         cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 2 and "not a readable" in res.stderr and "Traceback" not in res.stderr


def test_eval_run_writes_valid_json_for_short_episodes(tmp_path):
    out_json = tmp_path / "out.json"
    res = subprocess.run([sys.executable, "-m", "eval.run", "--policy", "baseline", "--height", "0.07",
                          "--episodes", "3", "--seed", "5", "--json", str(out_json)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    data = json.loads(out_json.read_text())
    assert {"episodes", "success_rate", "falls", "mean_steps", "records"} <= set(data)
    assert data["episodes"] == len(data["records"]) == 3
    assert [r["seed"] for r in data["records"]] == [5, 6, 7]
    assert data["gait"] == {"pitch_gain": 0.0, "max_pitch": 0.35, "stand_height": 0.27, "stand_drop": 0.0,
                            "edge_nz": 0.0}  # the default stable step


def test_cpu_evaluation_is_deterministic():
    from eval import baseline, episode

    cfg = episode.EpisodeConfig(height=0.1)
    scene = episode.Scene(cfg.stairs)
    pol = baseline.BaselinePolicy()
    first = [episode.run_episode(pol, scene, cfg, seed=s) for s in (11, 12)]
    again = [episode.run_episode(pol, episode.Scene(cfg.stairs), cfg, seed=s) for s in (11, 12)]
    assert first == again
    assert first[0]["final_x"] != first[1]["final_x"]  # different seeds, different episodes


def test_short_cpu_training_is_deterministic(tmp_path):
    results = []
    for name in ("a", "b"):
        out = run_cli([*TINY, "--num-timesteps", "16", "--seed", "3", "--out", str(tmp_path / name)])
        assert out.returncode == 0, out.stderr[-2000:]
        episodes = [{k: v for k, v in e.items() if k != "wall_s"}  # wall time is the one thing allowed to differ
                    for e in json.loads((tmp_path / name / "episodes.json").read_text())]
        with np.load(tmp_path / name / "policy.npz") as z:
            weights = [z[k] for k in sorted(z.files) if k.startswith("w")]
        results.append((episodes, weights))
    assert results[0][0] == results[1][0]
    for wa, wb in zip(results[0][1], results[1][1]):
        np.testing.assert_array_equal(wa, wb)


def test_cpu_evaluation_runs_without_jax():
    code = ("import sys; sys.modules['jax'] = None\n"
            "from eval import run\n"
            "sys.exit(run.main(['--policy', 'baseline', '--height', '0.07', '--episodes', '1']))")
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1])["episodes"] == 1
