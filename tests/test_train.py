"""train.sac: CLI, a tiny CPU run with checkpoints/events/policy/plots, resume, and the export."""

import functools
import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from jaxstep import cpu_episode
from eval.policy import Policy, PolicyFileError
from jaxstep import gait, task
from train.config import TrainConfig, parse_args

ROOT = Path(__file__).resolve().parents[1]
TINY = (
    "--preset base --num-envs 4 --hidden 16 --layers 2 --min-replay 8 --batch-size 8 --grad-updates-per-step "
    "2 --steps-per-chunk 2 --checkpoint-every 8 --replay-size 512 --demo-steps 0 --progress false"
).split()


def run_cli(args, timeout=600):
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    return subprocess.run(
        [sys.executable, "-m", "train.sac", *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout
    )


def load_script(name):
    """`scripts/NAME.py`, which is not a package, imported as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def expect_one_line_exit_2(argv, words, capsys):
    """`parse_args(argv)` exits 2 with one line on stderr that contains `words`."""
    with pytest.raises(SystemExit) as e:
        parse_args(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


def test_help_lists_the_flags():
    out = subprocess.run([sys.executable, "-m", "train.sac", "--help"], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0
    for flag in (
        "--num-envs",
        "--num-timesteps",
        "--height-min",
        "--height-max",
        "--seed",
        "--out",
        "--resume",
        "--hidden",
        "--grad-updates-per-step",
    ):
        assert flag in out.stdout


@pytest.mark.parametrize(
    "args, words",
    [
        (["--num-envs", "0"], "num-envs"),
        (["--height-min", "0.2", "--height-max", "0.1"], "height-min"),
        (["--height-min", "-0.05"], ">= 0"),
        (["--bogus"], "unrecognized"),
        (["--num-envs", "many"], "invalid int"),
        (["--demo-steps", "-1"], "demo-steps"),
        (["--demo-steps", "9", "--num-envs", "4", "--replay-size", "32"], "demo-steps"),
    ],
)
def test_bad_cli_values_exit_2_with_one_line(args, words, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        parse_args([*args, "--out", str(tmp_path / "run")])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
    assert not (tmp_path / "run").exists()


def test_resume_without_checkpoints_is_refused(tmp_path):
    out = run_cli(["--resume", "--out", str(tmp_path / "none")], timeout=120)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [f"error: --resume: no checkpoints in {tmp_path / 'none'}"]


def test_tiny_training_run_writes_everything_and_resumes(tmp_path):
    run = tmp_path / "run"
    first = run_cli([*TINY, "--num-timesteps", "16", "--out", str(run)])
    assert first.returncode == 0, first.stderr[-2000:]
    summary = json.loads(first.stdout.strip().splitlines()[-1])
    assert summary["env_steps"] == 16
    steps = sorted(int(p.name) for p in (run / "checkpoints").iterdir() if p.name.isdigit())
    assert steps[-1] == 16
    assert list((run / "tb").glob("events.out.tfevents.*"))
    for name in ("policy.npz", "success_rate.png", "return.png", "episodes.json", "config.json"):
        assert (run / name).stat().st_size > 0, name
    Policy.load(run / "policy.npz")

    second = run_cli([*TINY, "--num-timesteps", "32", "--out", str(run), "--resume"])
    assert second.returncode == 0, second.stderr[-2000:]
    assert json.loads(second.stdout.strip().splitlines()[-1])["env_steps"] == 32
    steps = sorted(int(p.name) for p in (run / "checkpoints").iterdir() if p.name.isdigit())
    assert steps[-1] == 32 and 16 in steps
    kept = sorted((run / "policies").glob("policy_*.npz"))  # every checkpoint's policy (--checkpoint-every 8)
    assert [p.name for p in kept] == [f"policy_{s:010d}.npz" for s in (8, 16, 24, 32)]
    assert [Policy.load(p).header["env_steps"] for p in kept] == [8, 16, 24, 32]
    alphas = [Policy.load(p).header["alpha"] for p in kept]  # the entropy temperature it was trained at
    assert all(a > 0 for a in alphas) and alphas[-1] != alphas[0]


@pytest.fixture(scope="module")
def tiny_parts():
    from train import learner

    cfg = TrainConfig(num_envs=2, hidden=32, layers=2)
    parts = learner.build(cfg)
    nets = parts.networks
    key = jax.random.PRNGKey(3)
    policy_params = nets.policy_network.init(key)
    from brax.training.acme import running_statistics, specs

    norm = running_statistics.init_state(specs.Array((22,), np.dtype("float32")))
    obs = jax.random.normal(jax.random.PRNGKey(4), (256, 22)) * 0.5 + 0.2
    norm = running_statistics.update(norm, obs)
    return cfg, parts, norm, policy_params


def test_exported_numpy_policy_matches_jax(tiny_parts, tmp_path):
    from train.export import export_policy

    cfg, parts, norm, params = tiny_parts
    path = export_policy(tmp_path / "p.npz", norm, params, cfg, seed=0)
    obs = np.random.default_rng(0).normal(size=(64, 22)).astype(np.float32)
    act_jax, _ = parts.make_policy((norm, params), deterministic=True)(obs, jax.random.PRNGKey(0))
    act_np = Policy.load(path).act(obs)
    np.testing.assert_allclose(act_np, np.asarray(act_jax), atol=1e-5)
    # and it loads and acts with JAX blocked
    code = (
        "import sys; sys.modules['jax'] = None\n"
        "import numpy as np\nfrom eval.policy import Policy\n"
        f"p = Policy.load({str(path)!r}); a = p.act(np.zeros(22)); assert a.shape == (4,)\n"
        "assert 'jax' not in [m for m in sys.modules if sys.modules[m] is not None]\nprint('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert out.stdout.strip() == "ok", out.stderr


@pytest.mark.parametrize("goal_rise,footholds", [(10.0, False), (0.05, False), (10.0, True)])
def test_a_body_frame_policy_acts_in_numpy_and_in_the_mjx_sweep_as_in_training(goal_rise, footholds, tmp_path):
    from brax.training.acme import running_statistics, specs

    from eval.sweep import _jax_policy
    from train import learner
    from train.export import export_policy

    cfg = TrainConfig(
        num_envs=2,
        hidden=32,
        layers=2,
        obs_frame="body",
        goal_horizon=0.4,
        goal_rise=goal_rise,
        obs_footholds=footholds,
    )
    parts = learner.build(cfg, with_env=False)
    params = parts.networks.policy_network.init(jax.random.PRNGKey(3))
    width = task.OBS_SIZE_FOOTHOLDS if footholds else task.OBS_SIZE
    assert params["params"]["hidden_0"]["kernel"].shape[0] == width
    obs = np.random.default_rng(0).normal(size=(64, width)).astype(np.float32)
    norm = learner.update_normalizer(
        cfg, running_statistics.init_state(specs.Array((width,), np.dtype("float32"))), obs
    )
    cap = None if goal_rise >= 0.4 else goal_rise  # at or beyond the horizon: no cap
    np.testing.assert_allclose(np.asarray(norm.mean), task.policy_input(obs, "body", 0.4, cap).mean(axis=0), atol=1e-5)
    path = export_policy(tmp_path / "body.npz", norm, params, cfg, seed=0)
    policy = Policy.load(path)
    assert (policy.frame, policy.goal_horizon, policy.goal_rise, policy.footholds) == ("body", 0.4, cap, footholds)
    assert policy.header["obs_layout"] == [list(x) for x in task.obs_layout(footholds)]
    assert cpu_episode.on_own_gait(policy, cpu_episode.EpisodeConfig()).task.footholds == footholds  # what it runs on
    act_jax, _ = parts.make_policy((norm, params), deterministic=True)(obs, jax.random.PRNGKey(0))
    np.testing.assert_allclose(policy.act(obs), np.asarray(act_jax), atol=1e-5)
    np.testing.assert_allclose(
        np.asarray(_jax_policy(policy)(jax.numpy.asarray(obs), 0)), np.asarray(act_jax), atol=1e-5
    )
    as_world = Policy(
        policy.weights, policy.biases, policy.obs_mean, policy.obs_std, {**policy.header, "policy_input": None}
    )
    assert as_world.frame == "world" and not np.allclose(as_world.act(obs), policy.act(obs), atol=1e-3)


def test_a_privileged_critic_reads_the_course_and_the_exported_actor_does_not(tmp_path):
    """With --critic-privileged the critic's input is the actor's and the course after it; the actor reads the
    first columns alone, so the exported file (its normaliser cut to them) acts on a blind observation as the
    training actor on the full one."""
    from train import learner
    from train.export import export_policy

    cfg = TrainConfig(num_envs=2, hidden=32, layers=2, critic_hidden=48, obs_frame="body", critic_privileged=True)
    parts = learner.build(cfg, with_env=False)
    blind, full = task.OBS_SIZE, task.OBS_SIZE + task.PRIVILEGED_SIZE
    assert learner.env_config(cfg).task.privileged and (learner.actor_width(cfg), learner.obs_width(cfg)) == (
        blind,
        full,
    )
    actor = parts.networks.policy_network.init(jax.random.PRNGKey(3))
    critic = parts.networks.q_network.init(jax.random.PRNGKey(4))
    assert actor["params"]["hidden_0"]["kernel"].shape == (blind, 32)
    assert {v["hidden_0"]["kernel"].shape for v in critic["params"].values()} == {(full + task.ACTION_SIZE, 48)}
    obs = np.random.default_rng(0).normal(size=(64, full)).astype(np.float32)
    norm = learner.update_normalizer(cfg, learner.fresh_normalizer(cfg), obs)
    np.testing.assert_allclose(np.asarray(norm.mean)[blind:], obs[:, blind:].mean(axis=0), atol=1e-5)  # as it is
    act_jax, _ = parts.make_policy((norm, actor), deterministic=True)(obs, jax.random.PRNGKey(0))
    moved = obs.copy()
    moved[:, blind:] += 5.0  # another course: the actor does not see it, the critic does
    np.testing.assert_allclose(
        np.asarray(parts.make_policy((norm, actor), deterministic=True)(moved, jax.random.PRNGKey(0))[0]),
        np.asarray(act_jax),
    )
    q = functools.partial(parts.networks.q_network.apply, norm, critic)
    assert not np.allclose(q(obs, np.zeros((64, task.ACTION_SIZE))), q(moved, np.zeros((64, task.ACTION_SIZE))))
    policy = Policy.load(export_policy(tmp_path / "asym.npz", norm, actor, cfg, seed=0))
    assert policy.obs_mean.shape == (blind,) and policy.header["obs_size"] == blind
    np.testing.assert_allclose(policy.act(obs[:, :blind]), np.asarray(act_jax), atol=1e-5)


def test_a_policy_file_records_its_gait_and_its_episodes_run_on_it(tiny_parts, tmp_path):
    import argparse
    import dataclasses

    from jaxstep import cpu_episode
    from eval.run import crawl_gait, load_beside_crawls, load_policy
    from train import learner
    from train.export import export_policy

    cfg, parts, norm, params = tiny_parts
    cfg = dataclasses.replace(cfg, pitch_gain=0.7, max_pitch=0.4, stand_height=0.24, stand_drop=0.3)
    trained = gait.StableStepConfig(pitch_gain=0.7, max_pitch=0.4, stand_height=0.24, stand_drop=0.3)
    assert learner.env_config(cfg).step == trained  # what training steps
    pitched = Policy.load(export_policy(tmp_path / "p.npz", norm, params, cfg, seed=0, step_cfg=cfg.step))
    assert pitched.step_cfg == trained
    shipped = load_policy("sac")
    for name in gait.GAIT_LIMITS:  # trained and run alike
        assert getattr(shipped.step_cfg, name) == shipped.header["train_config"].get(
            name, getattr(gait.StableStepConfig(), name)
        )
    level = Policy(pitched.weights, pitched.biases, pitched.obs_mean, pitched.obs_std, {**pitched.header, "gait": None})
    assert level.step_cfg == gait.StableStepConfig()  # older files (no `gait`): the default, a level trunk
    no_height = {**pitched.header, "gait": {"pitch_gain": 0.7, "max_pitch": 0.4}}  # files of before --stand-height
    assert Policy(
        pitched.weights, pitched.biases, pitched.obs_mean, pitched.obs_std, no_height
    ).step_cfg == gait.StableStepConfig(pitch_gain=0.7, max_pitch=0.4)
    # the crawls beside a policy file take its gait; flags override it
    flags = argparse.Namespace(pitch_gain=None, max_pitch=None, stand_height=None, stand_drop=None)
    assert crawl_gait(flags, pitched) == pitched.step_cfg
    assert crawl_gait(argparse.Namespace(**{**vars(flags), "pitch_gain": 0.2}), pitched) == dataclasses.replace(
        pitched.step_cfg, pitch_gain=0.2
    )
    assert crawl_gait(flags) == gait.StableStepConfig()
    for name, bad in (("pitch-gain", 1.5), ("stand-height", 0.1), ("stand-drop", 0.9)):
        with pytest.raises(ValueError, match=name):
            crawl_gait(argparse.Namespace(**{**vars(flags), name.replace("-", "_"): bad}))
    _, crawls = load_beside_crawls("sac", flags)
    assert crawls == shipped.step_cfg  # eval.table4 and eval.sweep: the crawls beside the shipped policy
    # an episode runs on the policy's gait, whatever the config it is given says
    ecfg = cpu_episode.EpisodeConfig(height=0.0)
    assert cpu_episode.on_own_gait(pitched, ecfg).step == pitched.step_cfg


def test_bad_policy_files_are_refused_with_a_reason(tiny_parts, tmp_path):
    from train.export import export_policy

    cfg, parts, norm, params = tiny_parts
    good = export_policy(tmp_path / "good.npz", norm, params, cfg, seed=0)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(PolicyFileError, match="not a readable"):
        Policy.load(truncated)
    with pytest.raises(PolicyFileError, match="not found"):
        Policy.load(tmp_path / "missing.npz")
    with np.load(good) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(str(arrays["header"]))
    for change, words in (
        (dict(version=99), "version"),
        (dict(format="other"), "format"),
        (dict(obs_layout=[["goal", 3, "m"]]), "observation layout"),
        (dict(policy_input={"frame": "robot"}), "frame"),
    ):
        bad = tmp_path / "bad.npz"
        np.savez(bad, **{**arrays, "header": np.array(json.dumps({**header, **change}))})
        with pytest.raises(PolicyFileError, match=words):
            Policy.load(bad)
    np.savez(tmp_path / "noheader.npz", w0=np.zeros((22, 8)))
    with pytest.raises(PolicyFileError, match="no header"):
        Policy.load(tmp_path / "noheader.npz")


def test_demo_prefill_puts_the_scripted_crawl_into_the_replay_buffer(tiny_parts):
    from eval.baseline import EdgeAwareCrawl
    from train import learner

    cfg, parts, _, _ = tiny_parts
    rs = learner.init_state(parts, seed=0)
    first_obs = np.asarray(rs.env.obs)
    filled = learner.make_prefill(parts, EdgeAwareCrawl(), steps=2)(rs)
    assert int(parts.replay.size(filled.buffer)) == 2 * cfg.num_envs
    stored = parts.replay._unflatten_fn(filled.buffer.data[: cfg.num_envs])  # the first batched step
    np.testing.assert_allclose(np.asarray(stored.observation), first_obs, atol=1e-6)
    np.testing.assert_allclose(np.asarray(stored.action), EdgeAwareCrawl().actions(first_obs, 0), atol=1e-5)
    assert int(filled.training.normalizer_params.count) == 2 * cfg.num_envs
    assert np.all(np.asarray(filled.env.info["ep_steps"]) == 0)  # training starts on fresh episodes
    assert learner.env_steps(filled) == 0  # demonstrations are not counted as training env steps


def _tiny_policy_file(tmp_path, env_steps=5000, **cfg_fields):
    """A policy file of random TINY-sized nets (hidden 16 x 2, the world frame) and a fitted normaliser."""
    from brax.training.acme import running_statistics, specs

    from train import learner
    from train.export import export_policy

    cfg = TrainConfig(num_envs=4, hidden=16, layers=2, **cfg_fields)
    parts = learner.build(cfg, with_env=False)
    params = parts.networks.policy_network.init(jax.random.PRNGKey(7))
    obs = np.random.default_rng(1).normal(size=(128, task.OBS_SIZE)).astype(np.float32) * 0.3 + 0.1
    norm = learner.update_normalizer(
        cfg, running_statistics.init_state(specs.Array((task.OBS_SIZE,), np.dtype("float32"))), obs
    )
    return export_policy(tmp_path / "init.npz", norm, params, cfg, seed=0, extra={"env_steps": env_steps})


def _random_transitions(obs, rng):
    """A Brax SAC batch of 8 transitions: observations obs[:8] -> obs[8:16], random actions and rewards."""
    from brax.training import types

    return types.Transition(
        observation=obs[:8],
        action=jax.numpy.asarray(rng.uniform(-1, 1, (8, 4)), jax.numpy.float32),
        reward=jax.numpy.asarray(rng.normal(size=8), jax.numpy.float32),
        discount=jax.numpy.ones(8),
        next_observation=obs[8:16],
        extras={"state_extras": {"truncation": jax.numpy.zeros(8)}, "policy_extras": {}},
    )


def test_a_policy_file_starts_a_run_whose_actor_and_alpha_are_held_for_actor_hold_updates(tmp_path):
    import dataclasses

    from train import learner
    from train.export import load_actor

    path = _tiny_policy_file(tmp_path)
    cfg = TrainConfig(
        num_envs=4, hidden=16, layers=2, batch_size=8, grad_updates_per_step=2, init_policy=str(path), actor_hold=3
    )
    parts = learner.build(cfg, with_env=False)
    ts = load_actor(learner.init_state(parts, seed=0, env_state=np.zeros((4, task.OBS_SIZE), np.float32)).training, cfg)
    file = Policy.load(path)
    for i, name in enumerate(("hidden_0", "hidden_1", "hidden_2")):
        np.testing.assert_array_equal(np.asarray(ts.policy_params["params"][name]["kernel"]), file.weights[i])
    np.testing.assert_allclose(np.asarray(ts.normalizer_params.mean), file.obs_mean, rtol=1e-6)
    np.testing.assert_allclose(np.asarray(ts.normalizer_params.std), file.obs_std, rtol=1e-6)
    assert learner.as_int(ts.normalizer_params.count) == 5000  # the file's training steps
    obs = jax.numpy.asarray(np.random.default_rng(2).normal(size=(64, task.OBS_SIZE)), jax.numpy.float32)
    act_jax, _ = parts.make_policy((ts.normalizer_params, ts.policy_params), deterministic=True)(
        obs, jax.random.PRNGKey(0)
    )
    np.testing.assert_allclose(file.act(np.asarray(obs)), np.asarray(act_jax), atol=1e-5)  # the same actor
    # a batch of random transitions; the first 3 updates move the critic and keep the actor
    rng = np.random.default_rng(3)
    batch = _random_transitions(obs, rng)
    step = jax.jit(parts.sgd_step)
    carry = (ts, jax.random.PRNGKey(1))
    kernels, alphas, counts = [], [], []
    for _ in range(4):
        carry, _ = step(carry, batch)
        kernels.append(np.asarray(carry[0].policy_params["params"]["hidden_0"]["kernel"]))
        alphas.append(float(carry[0].alpha_params))
        counts.append(int(carry[0].policy_optimizer_state[0].count))
    for k in kernels[:3]:
        np.testing.assert_array_equal(k, file.weights[0])
    assert counts == [1, 2, 3, 4]  # the actor's Adam moments learn through the hold: no cold start at release
    assert np.abs(np.asarray(carry[0].policy_optimizer_state[0].nu["params"]["hidden_0"]["kernel"])).max() > 0
    assert not np.allclose(kernels[3], file.weights[0])  # the fourth update trains it
    assert alphas[:3] == [float(ts.alpha_params)] * 3 and alphas[3] != alphas[2]  # alpha: held alike
    assert not all(np.allclose(a, b) for a, b in zip(jax.tree.leaves(carry[0].q_params), jax.tree.leaves(ts.q_params)))
    free = learner.build(dataclasses.replace(cfg, actor_hold=0), with_env=False)
    moved = jax.jit(free.sgd_step)((ts, jax.random.PRNGKey(1)), batch)[0][0]
    assert not np.allclose(np.asarray(moved.policy_params["params"]["hidden_0"]["kernel"]), file.weights[0])


def test_the_actor_learns_at_its_own_rate():
    """--actor-learning-rate sets the actor's Adam rate apart from the critic's: Adam's first step moves each
    weight by at most the rate."""
    from train import learner

    obs = jax.numpy.asarray(np.random.default_rng(2).normal(size=(16, task.OBS_SIZE)), jax.numpy.float32)
    rng = np.random.default_rng(3)
    batch = _random_transitions(obs, rng)
    moved = {}
    for actor_lr in (0.0, 1e-6):
        cfg = TrainConfig(
            num_envs=4,
            hidden=16,
            layers=2,
            batch_size=8,
            grad_updates_per_step=1,
            learning_rate=1e-3,
            actor_learning_rate=actor_lr,
        )
        parts = learner.build(cfg, with_env=False)
        ts = learner.init_state(parts, seed=0, env_state=np.zeros((4, task.OBS_SIZE), np.float32)).training
        after = jax.jit(parts.sgd_step)((ts, jax.random.PRNGKey(1)), batch)[0][0]
        moved[actor_lr] = [
            np.abs(np.asarray(a) - np.asarray(b)).max()
            for a, b in (
                (after.policy_params["params"]["hidden_0"]["kernel"], ts.policy_params["params"]["hidden_0"]["kernel"]),
                (
                    after.q_params["params"]["MLP_0"]["hidden_0"]["kernel"],
                    ts.q_params["params"]["MLP_0"]["hidden_0"]["kernel"],
                ),
            )
        ]
    assert 1e-4 < moved[0.0][0] <= 1.05e-3  # 0: the critic's rate (float32 rounding aside)
    assert 0 < moved[1e-6][0] <= 1.05e-6
    assert moved[1e-6][1] == pytest.approx(moved[0.0][1])  # the critic's rate is unchanged
    with pytest.raises(ValueError, match="actor-learning-rate"):
        TrainConfig(actor_learning_rate=-1e-4).validate()


def test_the_bc_term_keeps_a_fine_tuned_actor_near_the_loaded_one(tmp_path):
    """--bc-weight adds the squared distance of the actor's mean action from the --init-policy's to the actor
    loss: zero at the start, and with a large weight the actor strays less than without; --bc-decay takes it
    to zero after the hold."""
    import dataclasses

    from brax.training import types

    from train import learner
    from train.export import load_actor

    path = _tiny_policy_file(tmp_path)
    base = TrainConfig(
        num_envs=4,
        hidden=16,
        layers=2,
        batch_size=8,
        grad_updates_per_step=1,
        init_policy=str(path),
        learning_rate=3e-3,
    )
    rng = np.random.default_rng(4)
    gaps = {}
    for weight in (0.0, 100.0):
        cfg = dataclasses.replace(base, bc_weight=weight)
        parts = learner.build(cfg, with_env=False)
        ts = load_actor(
            learner.init_state(parts, seed=0, env_state=np.zeros((4, task.OBS_SIZE), np.float32)).training, cfg
        )
        anchor = learner.anchor_actor(dataclasses.replace(cfg, bc_weight=1.0), parts.networks)
        step = jax.jit(parts.sgd_step)
        carry = (ts, jax.random.PRNGKey(1))
        for i in range(30):
            obs = jax.numpy.asarray(rng.normal(size=(16, task.OBS_SIZE)), jax.numpy.float32)
            batch = _random_transitions(obs, rng)
            carry, metrics = step(carry, batch)
            if i == 0 and weight:
                assert float(metrics["bc_gap"]) < 1e-10  # the loaded actor is the anchor
        mode = parts.networks.parametric_action_distribution.mode
        probe = jax.numpy.asarray(rng.normal(size=(256, task.OBS_SIZE)), jax.numpy.float32)
        own = mode(parts.networks.policy_network.apply(carry[0].normalizer_params, carry[0].policy_params, probe))
        ref = mode(parts.networks.policy_network.apply(*anchor, probe))
        gaps[weight] = float(np.mean(np.sum(np.square(np.asarray(own - ref)), -1)))
    assert gaps[0.0] > 0 and gaps[100.0] < 0.5 * gaps[0.0]
    decaying = dataclasses.replace(base, bc_weight=2.0, bc_decay=100, actor_hold=50)
    at = [float(learner.bc_weight(decaying, types.UInt64(hi=0, lo=n))) for n in (0, 50, 100, 150, 400)]
    assert at == pytest.approx([2.0, 2.0, 1.0, 0.0, 0.0])


def test_a_fixed_alpha_holds_the_temperature_where_the_automatic_one_moves():
    """--fixed-alpha A: every update uses and keeps alpha = A, whatever alpha the state came with (a resume's);
    0 leaves Brax's automatic tuning, which moves it; a negative value is refused."""
    import dataclasses

    from train import learner

    obs = jax.numpy.asarray(np.random.default_rng(5).normal(size=(16, task.OBS_SIZE)), jax.numpy.float32)
    batch = _random_transitions(obs, np.random.default_rng(6))
    base = TrainConfig(num_envs=4, hidden=16, layers=2, batch_size=8, grad_updates_per_step=1, init_alpha=0.05)
    alphas = {}
    for fixed in (0.0, 0.002):
        parts = learner.build(dataclasses.replace(base, fixed_alpha=fixed), with_env=False)
        ts = learner.init_state(parts, seed=0, env_state=np.zeros((4, task.OBS_SIZE), np.float32)).training
        ts = ts.replace(alpha_params=jax.numpy.log(jax.numpy.float32(0.05)))  # a resumed state's own alpha
        step, carry = jax.jit(parts.sgd_step), (ts, jax.random.PRNGKey(1))
        seen = []
        for _ in range(5):
            carry, metrics = step(carry, batch)
            seen.append(float(metrics["alpha"]))
        alphas[fixed] = seen
    assert alphas[0.002] == pytest.approx([0.002] * 5, rel=1e-6)
    assert alphas[0.0][0] != pytest.approx(0.05, rel=1e-6) and len(set(alphas[0.0])) == 5
    with pytest.raises(ValueError, match="fixed-alpha"):
        TrainConfig(fixed_alpha=-0.1).validate()


def test_the_target_entropy_sets_which_way_the_automatic_alpha_goes():
    """--target-entropy T [nats per action dimension]: above the policy's entropy estimate alpha rises every
    update, below it alpha falls; Brax's -0.5 keeps Brax's own alpha loss; a non-finite value is refused."""
    import dataclasses

    from train import learner

    obs = jax.numpy.asarray(np.random.default_rng(5).normal(size=(16, task.OBS_SIZE)), jax.numpy.float32)
    batch = _random_transitions(obs, np.random.default_rng(6))
    base = TrainConfig(num_envs=4, hidden=16, layers=2, batch_size=8, grad_updates_per_step=1, init_alpha=0.05)
    alphas = {}
    for target in (20.0, -20.0):  # far above and far below any entropy a squashed 4-d Gaussian estimates
        parts = learner.build(dataclasses.replace(base, target_entropy=target), with_env=False)
        ts = learner.init_state(parts, seed=0, env_state=np.zeros((4, task.OBS_SIZE), np.float32)).training
        step, carry = jax.jit(parts.sgd_step), (ts, jax.random.PRNGKey(1))
        seen = [0.05]
        for _ in range(4):
            carry, metrics = step(carry, batch)
            seen.append(float(metrics["alpha"]))
        alphas[target] = seen
    assert all(b > a for a, b in zip(alphas[20.0], alphas[20.0][1:])), alphas
    assert all(b < a for a, b in zip(alphas[-20.0], alphas[-20.0][1:])), alphas
    brax_loss = object()
    assert learner.retargeted_alpha_loss(brax_loss, learner.BRAX_TARGET_ENTROPY) is brax_loss
    assert TrainConfig().target_entropy == learner.BRAX_TARGET_ENTROPY
    with pytest.raises(ValueError, match="target-entropy"):
        TrainConfig(target_entropy=float("nan")).validate()


def test_an_init_policy_that_does_not_fit_the_flags_exits_2_with_one_line(tmp_path, capsys):
    path = _tiny_policy_file(tmp_path)
    base = ["--preset", "base", "--init-policy", str(path), "--out", str(tmp_path / "run")]
    for extra, words in (
        (["--hidden", "32", "--layers", "2"], "hidden layers"),
        (["--hidden", "16", "--layers", "3"], "hidden layers"),
        (["--hidden", "16", "--layers", "2", "--obs-frame", "body"], "frame"),
        (["--hidden", "16", "--layers", "2", "--obs-footholds"], "observation layout"),
        (["--hidden", "16", "--layers", "2", "--actor-hold", "-1"], "actor-hold"),
        (["--hidden", "16", "--layers", "2", "--bc-weight", "-1"], "bc-weight"),
        (["--hidden", "16", "--layers", "2", "--critic-privileged"], "critic-privileged"),
    ):
        expect_one_line_exit_2([*base, *extra], words, capsys)
    expect_one_line_exit_2(["--init-policy", str(tmp_path / "none.npz")], "not found", capsys)
    expect_one_line_exit_2(["--bc-weight", "1", "--out", str(tmp_path / "run")], "needs --init-policy", capsys)
    parse_args([*base, "--hidden", "16", "--layers", "2"])  # fits


def test_a_run_from_a_policy_file_exports_the_held_actor(tmp_path):
    path = _tiny_policy_file(tmp_path, env_steps=10**6)
    run = tmp_path / "run"
    out = run_cli(
        [*TINY, "--num-timesteps", "16", "--init-policy", str(path), "--actor-hold", "1000", "--out", str(run)]
    )
    assert out.returncode == 0, out.stderr[-2000:]
    start, trained = Policy.load(path), Policy.load(run / "policy.npz")
    assert json.loads(out.stdout.strip().splitlines()[-1])["gradient_steps"] > 0
    for a, b in zip(start.weights + start.biases, trained.weights + trained.biases):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(trained.obs_mean, start.obs_mean, atol=1e-3)  # 16 new steps against a million
    assert trained.header["train_config"]["init_policy"] == str(path)
