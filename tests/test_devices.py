"""train.sac --devices: data-parallel training over several (here: fake CPU) devices.

JAX reads `--xla_force_host_platform_device_count` only when it starts, so every test that needs two devices
runs in a subprocess of its own with XLA_FLAGS set.
"""

import dataclasses
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from train.config import parse_args

ROOT = Path(__file__).resolve().parents[1]
TINY = (
    "--preset base --backend mjx --num-envs 4 --hidden 16 --layers 2 --batch-size 8 --grad-updates-per-step "
    "1 --min-replay 8 --demo-steps 0 --eval-every 0 --height-min 0.1 --height-max 0.1 --stairs-min 1 "
    "--stairs-max 1 --replay-size 512 --steps-per-chunk 2 --progress false"
).split()


def two_devices_env(tmp_path: Path) -> dict:
    """The environment of a subprocess whose JAX has two CPU devices (and conftest's compilation cache)."""
    return {**os.environ, "JAX_PLATFORMS": "cpu", "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}


def run_module(module, args, tmp_path, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=ROOT,
        env=two_devices_env(tmp_path),
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def run_script(script: str, flags: list[str], tmp_path: Path) -> dict:
    """The JSON that `script` (Python source, given `flags` as its argv[1]) prints last, run on two devices."""
    res = subprocess.run(
        [sys.executable, "-c", script, json.dumps(flags)],
        cwd=ROOT,
        env=two_devices_env(tmp_path),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


GRADIENTS = textwrap.dedent("""
    import json, sys
    import jax, jax.numpy as jnp, numpy as np
    from brax.training import distribution, types
    from jaxstep import task
    from train import learner
    from train.config import parse_args

    assert jax.local_device_count() == 2
    cfg = parse_args(json.loads(sys.argv[1]))
    one, two = learner.build(cfg, with_env=False, devices=1), learner.build(cfg, with_env=False, devices=2)
    ts = learner.init_state(one, cfg.seed, env_state=jnp.zeros((cfg.num_envs, 1))).training
    n, obs, act = cfg.batch_size, task.obs_size(cfg.obs_footholds), task.ACTION_SIZE
    k = jax.random.split(jax.random.PRNGKey(7), 6)
    batch = types.Transition(  # the same transitions for both: the full batch on one device, a half on each of two
        observation=jax.random.normal(k[0], (n, obs)), action=jax.random.uniform(k[1], (n, act), minval=-1, maxval=1),
        reward=jax.random.normal(k[2], (n,)), discount=jnp.ones((n,)).at[0].set(0.0),
        next_observation=jax.random.normal(k[3], (n, obs)),
        extras={"state_extras": {"truncation": jnp.zeros((n,))}, "policy_extras": {}})
    halves = jax.tree.map(lambda x: x.reshape((2, n // 2) + x.shape[1:]), batch)
    replicated = learner.replicate(two, ts)
    key, keys = k[4], jax.random.split(k[5], 2)

    grads_one = jax.jit(lambda t, tr, key: learner.sgd_gradients(one, t, tr, key))
    grads_two = jax.pmap(lambda t, tr, key: learner.sgd_gradients(two, t, tr, key), axis_name=learner.AXIS)

    def on_one(tr, key):
        return grads_one(ts, tr, key)

    def on_two(tr, keys):
        return grads_two(replicated, tr, keys)

    def first_update(parts, t, tr, key):
        (t, _), _ = parts.sgd_step((t, key), tr)  # its losses are the device's (pmean'd in the chunk's logs)
        return {"q": t.q_params, "policy": t.policy_params, "alpha": t.alpha_params}

    def gap(a, b):
        return max(float(jnp.max(jnp.abs(x - y)) / (jnp.max(jnp.abs(y)) + 1e-12))
                   for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))

    def device(tree, i):
        return jax.tree.map(lambda x: np.asarray(x)[i], tree)

    out = {"init_same": gap(learner.unreplicate(two, replicated), ts)}
    # SAC's losses draw actions: with a sample that is a function of each transition alone (its mean plus half its
    # std), a device's half batch meets the same numbers as on one device, so pmean must give the full batch's.
    normal = distribution._NormalDistribution  # NormalTanhDistribution's
    sample, normal.sample = normal.sample, lambda self, seed: self.loc + 0.5 * self.scale
    full, split = on_one(batch, key), on_two(halves, keys)
    out["devices_agree"] = gap(device(split, 1), device(split, 0))
    out["full_vs_pmean"] = gap(device(split, 0), full)
    out["full_vs_half"] = gap(on_one(device(halves, 0), key), full)  # what a missing pmean would give
    up_one = jax.jit(lambda t, tr, key: first_update(one, t, tr, key))(ts, batch, key)
    up_two = jax.pmap(lambda t, tr, key: first_update(two, t, tr, key), axis_name=learner.AXIS)(replicated, halves, keys)
    out["update_full_vs_pmean"] = gap(device(up_two, 0), up_one)
    out["update_devices_agree"] = gap(device(up_two, 1), device(up_two, 0))
    # Brax's own sampling (each device its key): pmean is the mean of the two halves' gradients on one device.
    normal.sample = sample
    jax.clear_caches()  # traced with the sample above
    split = on_two(halves, keys)
    mean = jax.tree.map(lambda a, b: (a + b) / 2, on_one(device(halves, 0), keys[0]), on_one(device(halves, 1), keys[1]))
    out["sampled_pmean_vs_mean"] = gap(device(split, 0), mean)
    out["sampled_devices_agree"] = gap(device(split, 1), device(split, 0))
    print(json.dumps(out))
""")


def test_first_update_gradients_on_two_devices_match_one(tmp_path):
    gaps = run_script(GRADIENTS, [*TINY, "--out", str(tmp_path / "unused")], tmp_path)
    assert gaps["init_same"] == 0.0
    assert gaps["full_vs_half"] > 1e-2, gaps  # the check below can tell a half batch's gradient from the full one's
    for name in (
        "devices_agree",
        "full_vs_pmean",
        "update_full_vs_pmean",
        "update_devices_agree",
        "sampled_pmean_vs_mean",
        "sampled_devices_agree",
    ):
        assert gaps[name] < 1e-5, (name, gaps)


def test_two_devices_train_checkpoint_resume_and_export(tmp_path, monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))  # train.sac sets its GPU default once imported
    from train import checkpoint as ckpt
    from train.trainer import check_resumable

    run = tmp_path / "run"
    first = run_module(
        "train.sac",
        [*TINY, "--devices", "2", "--num-timesteps", "8", "--checkpoint-every", "8", "--out", str(run)],
        tmp_path,
    )
    assert first.returncode == 0, first.stderr[-3000:]
    summary = json.loads(first.stdout.strip().splitlines()[-1])
    assert summary["env_steps"] == 8 and summary["gradient_steps"] >= 1, summary
    assert json.loads((run / "config.json").read_text())["devices"] == 2

    saved = ckpt.latest_meta(ckpt.manager(run, 3))["config"]  # what `start_run` checks a resume against
    one = dataclasses.replace(parse_args([*TINY, "--resume", "--out", str(run)]), devices=1)
    with pytest.raises(ValueError, match="^--resume: --devices is 1 but the checkpoint has 2$"):
        check_resumable(one, saved)

    again = run_module(
        "train.sac",
        [*TINY, "--devices", "2", "--num-timesteps", "16", "--checkpoint-every", "8", "--resume", "--out", str(run)],
        tmp_path,
    )
    assert again.returncode == 0, again.stderr[-3000:]
    summary = json.loads(again.stdout.strip().splitlines()[-1])
    assert summary["env_steps"] == 16 and summary["gradient_steps"] >= 3, summary
    steps = sorted(int(p.name) for p in (run / "checkpoints").iterdir() if p.name.isdigit())
    assert steps[-2:] == [8, 16]

    ev = run_module("eval.run", ["--policy", str(run / "policy.npz"), "--episodes", "1"], tmp_path)
    assert ev.returncode == 0, ev.stderr[-3000:]


RESTORED = textwrap.dedent("""
    import json, sys
    import jax, jax.numpy as jnp, numpy as np
    from train import checkpoint as ckpt
    from train import learner
    from train.config import parse_args

    cfg = parse_args(json.loads(sys.argv[1]))
    one, two = learner.build(cfg, with_env=False, devices=1), learner.build(cfg, with_env=False, devices=2)
    ts = learner.init_state(one, cfg.seed, env_state=jnp.zeros((cfg.num_envs, 1))).training
    key = jax.random.split(jax.random.PRNGKey(0), 2)
    fresh = learner.RunState(training=learner.replicate(two, ts), env=None, buffer=None, demo=None, key=key)
    mngr = ckpt.manager(cfg.out, 1)
    ckpt.save(mngr, 8, fresh, {}, with_buffer=False)
    restored, _, _ = ckpt.restore(mngr, fresh)
    avals = lambda t: [[list(np.shape(x)), str(jnp.result_type(x)), jax.typeof(x).weak_type] for x in jax.tree.leaves(t)]
    print(json.dumps({"fresh": avals(fresh.training), "restored": avals(restored.training)}))
""")


def test_a_restored_training_state_has_the_fresh_ones_shapes_and_types_so_a_resume_hits_the_compile_cache(tmp_path):
    """The first training step of a run and of its resume see the same abstract state (shape, dtype and weak
    type of every leaf), or the resume traces and compiles the step again."""
    got = run_script(RESTORED, [*TINY, "--devices", "2", "--out", str(tmp_path / "run")], tmp_path)
    differ = [(i, f, r) for i, (f, r) in enumerate(zip(got["fresh"], got["restored"])) if f != r]
    assert len(got["fresh"]) == len(got["restored"]) and not differ, differ


NSTEP = textwrap.dedent("""
    import json, sys
    import jax, jax.numpy as jnp, numpy as np
    from brax.training import types
    from train import learner
    from train.config import parse_args

    cfg = parse_args(json.loads(sys.argv[1]))
    parts = learner.build(cfg, with_env=False, devices=2)
    pmap = lambda f: jax.pmap(f, axis_name=learner.AXIS)
    buffer = pmap(parts.replay.init)(jax.random.split(jax.random.PRNGKey(0), 2))
    e = parts.local_envs
    for t in range(6):  # device d's env j at step t observes (t, d, j, 0, ...)
        obs = np.zeros((2, e, 22), np.float32)
        obs[:, :, 0], obs[:, :, 1], obs[:, :, 2] = t, np.arange(2)[:, None], np.arange(e)[None, :]
        nxt = obs.copy()
        nxt[:, :, 0] += 1
        tr = types.Transition(observation=obs, action=np.zeros((2, e, 4), np.float32), reward=obs[:, :, 0],
            discount=np.ones((2, e), np.float32), next_observation=nxt,
            extras={"state_extras": {"truncation": np.zeros((2, e), np.float32)}, "policy_extras": {}})
        buffer = pmap(parts.replay.insert)(buffer, tr)
    _, _, batch = pmap(lambda b: learner.draw_batches(parts, b, None))(buffer)
    obs, nxt = np.asarray(batch.observation), np.asarray(batch.next_observation)  # [device, update, batch, 22]
    print(json.dumps({
        "device_own": bool((obs[..., 1] == np.arange(2)[:, None, None]).all()),
        "same_env": bool((nxt[..., 1:3] == obs[..., 1:3]).all()),
        "n_later": bool((nxt[..., 0] == obs[..., 0] + cfg.n_step).all()),
        "reward": bool(np.allclose(np.asarray(batch.reward), obs[..., 0] * (1 + cfg.discounting) + cfg.discounting)),
    }))
""")


def test_n_step_chains_stay_within_each_devices_envs(tmp_path):
    checks = run_script(NSTEP, [*TINY, "--n-step", "2", "--out", str(tmp_path / "unused")], tmp_path)
    assert checks == {"device_own": True, "same_env": True, "n_later": True, "reward": True}, checks


def test_more_devices_than_there_are_exit_2(tmp_path):
    res = run_module(
        "train.sac",
        [*TINY, "--devices", "4", "--num-timesteps", "8", "--out", str(tmp_path / "run")],
        tmp_path,
        timeout=300,
    )
    assert res.returncode == 2
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and "--devices 4" in err[0] and "2 local device" in err[0], err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (["--devices", "3"], "--num-envs 4 does not divide by --devices 3"),
        (["--devices", "-1"], "--devices must be >= 0"),
        (["--devices", "2", "--backend", "cpu"], "--devices > 1 needs --backend mjx"),
        (
            ["--num-processes", "2", "--backend", "cpu", "--coordinator", "h:1"],
            "--num-processes > 1 needs --backend mjx",
        ),
        (["--coordinator", "localhost:1234"], "--coordinator needs --num-processes > 1"),
        (["--num-processes", "2"], "--num-processes > 1 needs --coordinator HOST:PORT"),
        (["--num-processes", "2", "--coordinator", "nohost"], "--coordinator HOST:PORT"),
        (["--num-processes", "2", "--coordinator", "h:1", "--process-id", "2"], "--process-id must be in"),
        (["--process-id", "-1"], "--process-id must be in"),
        (["--num-processes", "0"], "--num-processes must be >= 1"),
        (["--num-processes", "3", "--coordinator", "h:1"], "--num-envs 4 does not divide"),
    ],
)
def test_bad_device_flags_exit_2_with_one_line(args, words, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        parse_args([*TINY, *args, "--out", str(tmp_path / "run")])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not (tmp_path / "run").exists()
