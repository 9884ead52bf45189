"""n-step transitions from the replay buffer (train.nstep): chains of one env, their stops, Brax's target."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.training import replay_buffers, types

from train import nstep
from train.config import TrainConfig

OBS = 3


def _batch(obs, reward, discount, next_obs, truncation):
    """Transitions [rows, ...] from per-row arrays."""
    f = jnp.float32
    return types.Transition(
        observation=jnp.asarray(obs, f),
        action=jnp.zeros((len(reward), 2), f),
        reward=jnp.asarray(reward, f),
        discount=jnp.asarray(discount, f),
        next_observation=jnp.asarray(next_obs, f),
        extras={"state_extras": {"truncation": jnp.asarray(truncation, f)}, "policy_extras": {}},
    )


def _chain(rewards, discounts, truncations, breaks=()):
    """One chain [1, n, ...]: observation t is (t, t, t); row t's next observation is row t + 1's observation,
    except after the rows in `breaks`."""
    n = len(rewards)
    obs = np.repeat(np.arange(n, dtype=np.float32)[:, None], OBS, axis=1)
    nxt = obs + 1.0
    for t in breaks:
        nxt[t] = -7.0  # not the next row's observation: an env reset between them
    tr = _batch(obs, rewards, discounts, nxt, truncations)
    return jax.tree.map(lambda x: x[None], tr)


def _fold(*args, **kw):
    return jax.tree.map(lambda x: np.asarray(x)[0], nstep.fold(_chain(*args, **kw), 0.5))


def test_a_whole_chain_sums_its_discounted_rewards_and_bootstraps_after_n_steps():
    t = _fold([1.0, 2.0, 4.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    assert t.reward == pytest.approx(1.0 + 0.5 * 2.0 + 0.25 * 4.0)
    assert t.discount == pytest.approx(0.25)  # Brax multiplies by discounting once more: 0.5 ** 3 in all
    np.testing.assert_array_equal(t.next_observation, [3.0] * OBS)
    np.testing.assert_array_equal(t.observation, [0.0] * OBS)
    assert t.extras["state_extras"]["truncation"] == 0.0


def test_a_chain_stops_at_its_episodes_end_before_a_cut_step_and_at_a_reset():
    ended = _fold([1.0, 2.0, 4.0], [1.0, 0.0, 1.0], [0.0, 0.0, 0.0])  # the episode ends on step 1
    assert (ended.reward, ended.discount) == (pytest.approx(2.0), 0.0)
    cut = _fold([1.0, 2.0, 4.0], [1.0, 1.0, 1.0], [0.0, 1.0, 0.0])  # the time limit cut step 1
    assert (cut.reward, cut.discount) == (pytest.approx(1.0), pytest.approx(1.0))
    np.testing.assert_array_equal(cut.next_observation, [1.0] * OBS)
    assert cut.extras["state_extras"]["truncation"] == 0.0
    reset = _fold([1.0, 2.0, 4.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], breaks=(1,))  # no step 2 after step 1
    assert (reset.reward, reset.discount) == (pytest.approx(2.0), pytest.approx(0.5))
    np.testing.assert_array_equal(reset.next_observation, [-7.0] * OBS)
    first_cut = _fold([1.0, 2.0], [1.0, 1.0], [1.0, 0.0])  # masked by Brax, as a one-step transition would be
    assert (first_cut.reward, first_cut.extras["state_extras"]["truncation"]) == (pytest.approx(1.0), 1.0)


def test_one_step_is_the_transition_itself():
    t = _fold([3.0], [1.0], [0.0])
    assert (t.reward, t.discount) == (pytest.approx(3.0), pytest.approx(1.0))
    np.testing.assert_array_equal(t.next_observation, [1.0] * OBS)


def test_sampled_chains_follow_one_env_across_a_wrapped_buffer():
    envs, n, steps = 3, 4, 15
    dummy = jax.tree.map(lambda x: x[0], _batch(np.zeros((1, OBS)), [0.0], [1.0], np.zeros((1, OBS)), [0.0]))
    replay = replay_buffers.UniformSamplingQueue(max_replay_size=20, dummy_data_sample=dummy, sample_batch_size=1)
    state = replay.init(jax.random.PRNGKey(0))
    for t in range(steps):  # env e at step t observes (t, e, 0) and next (t + 1, e, 0): 45 rows through 20
        obs = np.array([[t, e, 0.0] for e in range(envs)])
        state = replay.insert(state, _batch(obs, [float(t)] * envs, [1.0] * envs, obs + [1, 0, 0], [0.0] * envs))
    state, chains = jax.jit(lambda s: nstep.sample(s, nstep.unflatten_fn(dummy), 64, n, envs))(state)
    obs = np.asarray(chains.observation)  # [64, n, 3]
    assert obs.shape == (64, n, OBS)
    np.testing.assert_array_equal(np.diff(obs[:, :, 0], axis=1), 1.0)  # successive steps
    np.testing.assert_array_equal(obs[:, :, 1], obs[:, :1, 1].repeat(n, axis=1))  # of one env
    assert obs[:, 0, 0].min() >= 8 and obs[:, -1, 0].max() == steps - 1  # its newest 20 rows: from step 8 (env 1)
    t = nstep.fold(chains, 0.5)
    np.testing.assert_allclose(
        np.asarray(t.reward), obs[:, 0, 0] * (1 + 0.5 + 0.25 + 0.125) + 0.5 * 1 + 0.25 * 2 + 0.125 * 3
    )


def test_the_learner_draws_n_step_batches_and_refuses_a_buffer_too_short_for_a_chain():
    from train import learner

    cfg = TrainConfig(num_envs=2, hidden=8, layers=1, batch_size=4, grad_updates_per_step=2, n_step=3, min_replay=6)
    parts = learner.build(cfg, with_env=False)
    rs = learner.init_state(parts, seed=0, env_state=jnp.zeros((2, 22)))
    for t in range(5):
        obs = np.full((2, 22), float(t))
        rs = learner.observe(
            parts, rs, _batch(obs, [1.0, 1.0], [1.0, 1.0], obs + 1.0, [0.0, 0.0])._replace(action=jnp.zeros((2, 4)))
        )
    _, _, batch = jax.jit(lambda b, d: learner.draw_batches(parts, b, d))(rs.buffer, rs.demo)
    np.testing.assert_allclose(np.asarray(batch.reward), 1 + 0.97 + 0.97**2, rtol=1e-6)
    np.testing.assert_allclose(np.asarray(batch.discount), 0.97**2, rtol=1e-6)
    with pytest.raises(ValueError, match="--min-replay must hold one chain"):
        TrainConfig(num_envs=2, n_step=3, min_replay=5).validate()
    with pytest.raises(ValueError, match="--n-step must be > 0"):
        TrainConfig(n_step=0).validate()
