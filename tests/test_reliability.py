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
    proc = subprocess.Popen(
        [sys.executable, "-m", "train.sac", *TINY, "--num-timesteps", "100000", "--out", str(run)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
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
    from train import learner
    from train.config import TrainConfig

    cfg = TrainConfig(
        num_envs=3,
        hidden=16,
        layers=2,
        min_replay=3,
        batch_size=3,
        grad_updates_per_step=2,
        steps_per_chunk=2,
        replay_size=64,
    )
    parts = learner.build(cfg)
    rs = learner.init_state(parts, seed=0)
    ps = rs.env.pipeline_state
    rs = rs._replace(env=rs.env.replace(pipeline_state=ps.replace(qpos=ps.qpos.at[1, 2].set(jnp.nan))))
    rs, logs = learner.make_chunk(parts)(rs)
    assert float(np.asarray(logs["env"]["blowup"]).max()) > 0  # counted
    assert bool(np.asarray(logs["learned"]).any())
    for name, tree in (
        ("buffer", rs.buffer.data),
        ("params", rs.training.policy_params),
        ("critic", rs.training.q_params),
        ("losses", logs["sgd"]),
        ("obs", rs.env.obs),
    ):
        for leaf in jax.tree.leaves(tree):
            assert np.all(np.isfinite(np.asarray(leaf))), name


def test_eval_run_refuses_a_missing_policy_and_writes_nothing(tmp_path):
    out_json = tmp_path / "out.json"
    for policy in (str(tmp_path / "nope.npz"), str(tmp_path)):
        res = subprocess.run(
            [sys.executable, "-m", "eval.run", "--policy", policy, "--episodes", "1", "--json", str(out_json)],
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        assert res.returncode == 2
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "policy file not found" in lines[0]
        assert not out_json.exists()
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(b"not a zip file")
    res = subprocess.run(
        [sys.executable, "-m", "eval.run", "--policy", str(bad), "--episodes", "1"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2 and "not a readable" in res.stderr and "Traceback" not in res.stderr


def test_eval_run_writes_valid_json_for_short_episodes(tmp_path):
    out_json = tmp_path / "out.json"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "eval.run",
            "--policy",
            "baseline",
            "--height",
            "0.07",
            "--episodes",
            "3",
            "--seed",
            "5",
            "--json",
            str(out_json),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr
    data = json.loads(out_json.read_text())
    assert {"episodes", "success_rate", "falls", "mean_steps", "records"} <= set(data)
    assert data["episodes"] == len(data["records"]) == 3
    assert [r["seed"] for r in data["records"]] == [5, 6, 7]
    assert data["gait"] == {
        "pitch_gain": 0.0,
        "max_pitch": 0.35,
        "stand_height": 0.27,
        "stand_drop": 0.0,
        "edge_nz": 0.0,
    }  # the default stable step


def test_cpu_evaluation_is_deterministic():
    from jaxstep import cpu_episode
    from eval import baseline

    cfg = cpu_episode.EpisodeConfig(height=0.1)
    scene = cpu_episode.Scene(cfg.stairs)
    pol = baseline.BaselinePolicy()
    first = [cpu_episode.run_episode(pol, scene, cfg, seed=s) for s in (11, 12)]
    again = [cpu_episode.run_episode(pol, cpu_episode.Scene(cfg.stairs), cfg, seed=s) for s in (11, 12)]
    assert first == again
    assert first[0]["final_x"] != first[1]["final_x"]  # different seeds, different episodes


def test_short_cpu_training_is_deterministic(tmp_path):
    results = []
    for name in ("a", "b"):
        out = run_cli([*TINY, "--num-timesteps", "16", "--seed", "3", "--out", str(tmp_path / name)])
        assert out.returncode == 0, out.stderr[-2000:]
        episodes = [
            {k: v for k, v in e.items() if k != "wall_s"}  # wall time is the one thing allowed to differ
            for e in json.loads((tmp_path / name / "episodes.json").read_text())
        ]
        with np.load(tmp_path / name / "policy.npz") as z:
            weights = [z[k] for k in sorted(z.files) if k.startswith("w")]
        results.append((episodes, weights))
    assert results[0][0] == results[1][0]
    for wa, wb in zip(results[0][1], results[1][1]):
        np.testing.assert_array_equal(wa, wb)


def test_cpu_evaluation_runs_without_jax():
    code = (
        "import sys; sys.modules['jax'] = None\n"
        "from eval import run\n"
        "sys.exit(run.main(['--policy', 'baseline', '--height', '0.07', '--episodes', '1']))"
    )
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1])["episodes"] == 1


# --- bad policy files: one strict loader, one line naming the file and the field, exit 2 everywhere -----------


def _policy_arrays():
    with np.load(ROOT / "models" / "sac_policy.npz") as z:
        arrays = {k: z[k] for k in z.files}
    return arrays, json.loads(str(arrays["header"]))


def _bad_header(change):
    def make(arrays, header):
        return {**arrays, "header": np.array(json.dumps(change(header)))}

    return make


def _with(**over):
    def make(arrays, header):
        return {**arrays, **{k: f(arrays[k]) for k, f in over.items()}}

    return make


BAD_POLICY_FILES = {  # name: (how the shipped file is changed, words the one line names)
    "header_list": (_bad_header(lambda h: [h]), "JSON object"),
    "obs_std_zero": (_with(obs_std=np.zeros_like), "obs_std"),
    "obs_std_short": (_with(obs_std=lambda a: a[:5]), "obs_std"),
    "pitch_gain": (_bad_header(lambda h: {**h, "gait": {**h["gait"], "pitch_gain": 5}}), "pitch_gain"),
    "stand_height": (_bad_header(lambda h: {**h, "gait": {**h["gait"], "stand_height": 0.05}}), "stand_height"),
    "gait_text": (_bad_header(lambda h: {**h, "gait": {**h["gait"], "max_pitch": "high"}}), "max_pitch"),
    "goal_horizon_0": (
        _bad_header(lambda h: {**h, "policy_input": {**h["policy_input"], "goal_horizon": 0}}),
        "goal_horizon",
    ),
    "goal_horizon_neg": (
        _bad_header(lambda h: {**h, "policy_input": {**h["policy_input"], "goal_horizon": -1}}),
        "goal_horizon",
    ),
    "policy_input_text": (_bad_header(lambda h: {**h, "policy_input": "body"}), "policy_input"),
    "n_layers_text": (_bad_header(lambda h: {**h, "n_layers": "two"}), "n_layers"),
    "train_config_list": (_bad_header(lambda h: {**h, "train_config": []}), "train_config"),
    "nan_bias": (_with(b1=lambda a: a * np.nan), "b1"),
    "w1_text": (_with(w1=lambda a: np.array("weights")), "w1"),
    "w0_rows": (_with(w0=lambda a: a[:5]), "w0"),
}


def _write_bad_policy(tmp_path, name) -> Path:
    path = tmp_path / f"{name}.npz"
    if name == "text":  # a text file renamed .npz
        path.write_text("not a policy\n" * 20)
    else:
        arrays, header = _policy_arrays()
        np.savez(path, **BAD_POLICY_FILES[name][0](arrays, header))
    return path


def _words(name):
    return "zip archive" if name == "text" else BAD_POLICY_FILES[name][1]


def test_every_bad_policy_file_is_one_policy_file_error_naming_the_file_and_the_field(tmp_path):
    from eval.policy import Policy, PolicyFileError

    for name in [*BAD_POLICY_FILES, "text"]:
        path = _write_bad_policy(tmp_path, name)
        try:
            Policy.load(path)
        except PolicyFileError as e:
            message = str(e)
        else:
            raise AssertionError(f"{name}: loaded")
        assert str(path) in message and _words(name) in message and "\n" not in message, (name, message)
        assert "allow_pickle" not in message, message
    Policy.load(ROOT / "models" / "sac_policy.npz")  # the shipped one still loads


def _no_episodes(monkeypatch):
    """Makes any episode an eval tool would run fail the test."""
    from eval import parallel, render

    def ran(*a, **k):
        raise AssertionError("an episode ran")

    for name in ("run_seeds", "run_jobs"):
        monkeypatch.setattr(parallel, name, ran)
    monkeypatch.setattr(render, "render_episode", ran)


def _tool_args(tool, policy, tmp_path):
    """A short command line of eval tool `tool` running the policy file `policy`."""
    return {
        "run": ["--policy", policy, "--episodes", "1", "--workers", "1"],
        "table4": ["--policy", policy, "--compare", "", "--episodes", "1", "--workers", "1"],
        "sweep": [
            "--policy",
            policy,
            "--compare",
            "",
            "--heights",
            "0.05",
            "--episodes",
            "1",
            "--backend",
            "cpu",
            "--workers",
            "1",
            "--out",
            str(tmp_path / "sweep"),
        ],
        "select": [
            "--policies",
            policy,
            "--heights",
            "0.05",
            "--stairs",
            "1",
            "--treads",
            "0.3",
            "--episodes",
            "1",
            "--workers",
            "1",
            "--out",
            str(tmp_path / "select.json"),
        ],
        "render": ["--policy", policy, "--out", str(tmp_path / "climb.gif")],
    }[tool]


def _main(tool):
    import importlib

    return importlib.import_module(f"eval.{tool}").main


EVAL_TOOLS = ("run", "table4", "sweep", "select", "render")


def test_the_eval_tools_refuse_bad_policy_files_with_exit_2_and_one_line(tmp_path, monkeypatch, capsys):
    _no_episodes(monkeypatch)
    for tool in EVAL_TOOLS:
        for name in ("header_list", "pitch_gain", "goal_horizon_0", "n_layers_text", "obs_std_zero", "text"):
            path = _write_bad_policy(tmp_path, name)
            assert _main(tool)(_tool_args(tool, str(path), tmp_path)) == 2, (tool, name)
            out = capsys.readouterr()
            lines = out.err.strip().splitlines()
            assert len(lines) == 1 and str(path) in lines[0] and _words(name) in lines[0], (tool, name, out.err)
            assert out.out == ""
    assert not (tmp_path / "sweep").exists() and not (tmp_path / "select.json").exists()


def test_train_init_policy_refuses_a_header_that_is_not_an_object_with_one_line(tmp_path):
    path = _write_bad_policy(tmp_path, "header_list")
    res = subprocess.run(
        [sys.executable, "-m", "train.sac", "--init-policy", str(path), "--out", str(tmp_path / "run")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and str(path) in lines[0] and "JSON object" in lines[0], res.stderr


def test_the_eval_tools_refuse_a_negative_seed_naming_it(tmp_path, monkeypatch, capsys):
    _no_episodes(monkeypatch)
    for tool in EVAL_TOOLS:
        assert _main(tool)([*_tool_args(tool, "baseline", tmp_path), "--seed", "-1"]) == 2, tool
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and "--seed" in lines[0] and "-1" in lines[0], (tool, lines)
    res = subprocess.run(
        [sys.executable, "-m", "eval.run", "--policy", "baseline", "--seed", "-1"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2 and res.stderr.startswith("error: --seed") and "Traceback" not in res.stderr, res.stderr


# --- training: stopped by a signal, refused over another run, a diverging learner, a hung CPU worker ----------

CPU_TINY = [*TINY, "--backend", "cpu", "--workers", "2", "--eval-every", "0", "--checkpoint-minutes", "0"]


def _wait_for(condition, proc, timeout=300.0) -> None:
    deadline = time.time() + timeout
    while not condition() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)


def _group_gone(pgid: int, timeout=10.0) -> bool:
    """Whether every process of group `pgid` has ended within `timeout` [s]."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_ctrl_c_on_the_cpu_backend_stops_cleanly_without_restarts_or_fake_falls(tmp_path):
    run = tmp_path / "run"
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "train.sac", *CPU_TINY, "--num-timesteps", "100000", "--out", str(run)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )  # its own group, as a terminal's foreground job
    pgid = os.getpgid(proc.pid)
    try:
        _wait_for(lambda: _complete_checkpoints(run), proc)
        assert _complete_checkpoints(run), "no checkpoint appeared"
        os.killpg(pgid, signal.SIGINT)  # what Ctrl-C does: the main process and its CPU workers all get it
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-2000:]
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr[-2000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["stopped_by"] == "SIGINT" and summary["worker_restarts"] == 0
    assert summary["env_steps"] == max(_complete_checkpoints(run))  # the last chunk's state was saved
    episodes = json.loads((run / "episodes.json").read_text())
    assert all(e["stairs"] >= 1 for e in episodes)  # a replaced worker's episodes end as falls on no course
    assert _group_gone(pgid), "a worker outlived the run"


def test_an_out_with_another_runs_checkpoints_is_refused_unless_force(tmp_path, capsys):
    from tests.test_train import expect_one_line_exit_2

    run = tmp_path / "run"
    (run / "checkpoints" / "96").mkdir(parents=True)  # another run's outputs
    (run / "policies").mkdir()
    (run / "policies" / "policy_0000000096.npz").write_bytes(b"old")
    (run / "notes.txt").write_text("mine")
    expect_one_line_exit_2([*CPU_TINY, "--out", str(run)], f"--out {run} holds another run's checkpoints", capsys)
    expect_one_line_exit_2([*CPU_TINY, "--out", str(run), "--resume", "--force"], "give one", capsys)
    assert (run / "checkpoints" / "96").is_dir()
    out = run_cli([*CPU_TINY, "--num-timesteps", "16", "--out", str(run), "--force"])
    assert out.returncode == 0, out.stderr[-2000:]
    assert _complete_checkpoints(run) == [8, 16] and not (run / "checkpoints" / "96").exists()
    assert sorted(p.name for p in (run / "policies").iterdir()) == ["policy_0000000008.npz", "policy_0000000016.npz"]
    assert (run / "notes.txt").read_text() == "mine"  # only the run's own outputs are removed


def test_a_negative_seed_is_refused_naming_it_before_anything_is_written(tmp_path, capsys):
    from tests.test_train import expect_one_line_exit_2

    expect_one_line_exit_2([*CPU_TINY, "--seed", "-1", "--out", str(tmp_path / "run")], "--seed must be >= 0", capsys)
    assert not (tmp_path / "run").exists()


def test_a_diverging_learner_stops_the_run_with_one_line_and_keeps_the_last_finite_checkpoint(tmp_path):
    import orbax.checkpoint as ocp

    from eval.policy import Policy

    run = tmp_path / "run"
    # learning starts at 16 transitions, after the checkpoints at env steps 8 and 16; then Adam at 1e30 blows up
    out = run_cli(
        [
            *CPU_TINY,
            "--num-timesteps",
            "400",
            "--min-replay",
            "16",
            "--learning-rate",
            "1e30",
            "--keep-checkpoints",
            "1",
            "--out",
            str(run),
        ]
    )
    assert out.returncode == 1, out.stderr[-2000:]
    errors = [line for line in out.stderr.strip().splitlines() if line.startswith("error")]
    assert errors == [out.stderr.strip().splitlines()[-1]] and "Traceback" not in out.stderr, out.stderr[-2000:]
    assert errors[0].startswith("error: the learner diverged at env step ") and "non-finite" in errors[0]
    assert errors[0].endswith(f"the last finite checkpoint (env step 16) is in {run / 'last-finite'}"), errors[0]
    assert _complete_checkpoints(run) == [16]  # no checkpoint of the diverged state
    mngr = ocp.CheckpointManager((run / "last-finite").absolute())
    assert mngr.latest_step() == 16
    state = mngr.restore(16, args=ocp.args.Composite(state=ocp.args.StandardRestore()))["state"]
    assert state and all(
        np.all(np.isfinite(np.asarray(x)))
        for x in jax.tree.leaves(state)
        if np.issubdtype(np.asarray(x).dtype, np.inexact)
    )
    pol = Policy.load(run / "policy.npz")  # the last checkpoint's policy, not the diverged one (the loader
    assert pol.header["env_steps"] == 16  # refuses non-finite weights)


def test_a_hung_cpu_worker_is_killed_and_replaced_after_the_timeout():
    from jaxstep import cpu_episode
    from eval import baseline
    from models import stairs
    from train.cpu_envs import CpuEnvPool

    pool = CpuEnvPool(4, 2, 0, stairs.Courses(heights=(0.05, 0.15)), cpu_episode.EpisodeConfig(), 120, timeout=1.0)
    try:
        crawl = baseline.BaselinePolicy()
        first = pool.step(crawl.actions(pool.reset(), pool.ep_steps))
        os.kill(pool._procs[0].pid, signal.SIGSTOP)  # hangs as a worker stuck in a step would
        t = time.time()
        out = pool.step(crawl.actions(first.obs, pool.ep_steps))
        assert pool.restarts == 1 and time.time() - t < 60
        sl = pool.slices[0]
        assert np.all(out.done[sl] == 1) and np.all(out.finished["fell"][sl] == 1)
        assert np.all(out.done[pool.slices[1]] == 0)  # the other worker's envs carry on
        again = pool.step(crawl.actions(out.obs, pool.ep_steps))
        assert pool.restarts == 1 and np.all(again.ep_steps[sl] == 1)
    finally:
        pool.close()
