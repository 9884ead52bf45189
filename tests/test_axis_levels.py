"""Per-axis curriculum levels (`--curriculum-per-axis`): a level per course axis, only the banded one moving."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from jaxstep import curriculum
from models import stairs
from tests.test_presets import ThreeEnvStub
from tests.test_train import TINY, expect_one_line_exit_2, run_cli
from train.config import TrainConfig

FRICTIONS = (0.5, 1.2)
COURSES = stairs.Courses(
    heights=(0.03, 0.18), treads=(0.2, 0.45), stairs=(1, 10), levels=10, height_share=0.25, per_axis=True
)


def test_only_the_banded_axis_moves_up_on_a_success_and_down_on_a_fall():
    level = np.array([[3, 5, 0, 9], [3, 5, 0, 9], [3, 5, 0, 9], [3, 5, 0, 9], [3, 5, 0, 9]])
    axis = np.array([1, 1, 3, 2, -1])  # the last: drawn from the full ranges, banding none
    success = np.array([1, 0, 1, 0, 1], bool)
    fell = np.array([0, 1, 0, 1, 0], bool)
    redraw = np.array([0.0, 0.0, 0.25, 0.0, 0.0])
    moved = curriculum.next_axis_levels(level, axis, success, fell, redraw, 10)
    np.testing.assert_array_equal(
        moved,
        [[3, 6, 0, 9], [3, 4, 0, 9], [3, 5, 0, 2], [3, 5, 0, 9], [3, 5, 0, 9]],  # the top redrawn; 0 holds
    )
    held = np.array([1, 0, 0, 0, 0], bool)
    np.testing.assert_array_equal(
        curriculum.next_axis_levels(level, axis, success, fell, redraw, 10, held)[0], level[0]
    )
    np.testing.assert_array_equal(curriculum.played_level(level, axis), [5, 5, 9, 0, 3])  # -1: the riser's


def test_each_axis_is_drawn_up_to_its_own_level_and_the_banded_one_in_its_band():
    rng = np.random.default_rng(0)
    level = np.array([9, 0, 0, 4])  # tall risers, one stair, the easiest tread, grip down to level 4's cap
    drawn = [COURSES.draw_at(rng, level, FRICTIONS) for _ in range(2000)]
    h, t, n, f, full, axis = (np.array(x, dtype=float) for x in zip(*drawn))
    assert not full.any() and set(axis) == {0.0, 1.0, 2.0, 3.0}
    assert np.mean(axis == 0) == pytest.approx(0.25, abs=0.03)  # the riser's share; the rest each as often
    riser, others = axis == 0, axis > 0
    assert h[riser].min() >= 0.03 + 0.9 * 0.15 - 1e-9  # banded: level 9's band
    assert h[others].min() < 0.05 and h[others].max() > 0.17  # capped at level 9: any riser
    assert set(n) == {1}  # stairs at level 0, banded or not: one stair
    assert np.all(np.abs(t - 0.3) <= 0.1 * 0.15 + 1e-9)  # the tread at level 0, banded or not: near 0.3 m
    grip = f[axis == 3]
    assert grip.min() >= 1.2 - 0.5 * 0.7 - 1e-9 and grip.max() <= 1.2 - 0.4 * 0.7 + 1e-9  # level 4's band
    assert f[axis != 3].min() >= 1.2 - 0.5 * 0.7 - 1e-9


def test_the_per_axis_courses_are_the_same_in_jax():
    import jax
    import jax.numpy as jnp

    rng = np.random.default_rng(2)
    level = np.array([[0, 0, 0, 0], [9, 2, 5, 7], [3, 9, 1, 0], [0, 0, 0, 0]])
    u, side, a = rng.uniform(size=(4, 4)), rng.uniform(size=4), np.array([0.1, 0.4, 0.8, 0.3])
    full = np.array([False, False, False, True])
    want = COURSES.course_of(level, u, side, a, FRICTIONS, full)
    np.testing.assert_allclose(want[0][3], 0.03 + u[3, 0] * 0.15)  # the full ranges, though at level 0
    got = jax.jit(lambda *x: COURSES.course_of(*x[:4], FRICTIONS, x[4]))(*map(jnp.asarray, (level, u, side, a, full)))
    for w, g in zip(want, got):
        np.testing.assert_allclose(np.asarray(g), w, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(
        np.asarray(COURSES.banded(jnp.asarray(a), jnp.asarray(full), FRICTIONS)), [0, 1, 3, -1]
    )


def test_a_cpu_worker_moves_only_the_banded_axis_of_each_finished_env(monkeypatch):
    from jaxstep import cpu_episode, task
    from train.cpu_envs import WorkerSpec, _Envs

    courses = stairs.Courses(
        heights=(0.03, 0.18), treads=(0.2, 0.45), stairs=(1, 4), levels=4, height_share=0.25, per_axis=True
    )
    ep = cpu_episode.EpisodeConfig(stairs=stairs.StairsConfig(n_stairs=4))
    envs = _Envs(WorkerSpec(n=3, seed=0, courses=courses, episode=ep, episode_steps=40))
    start = np.array([[1, 2, 0, 0], [2, 1, 3, 0], [3, 3, 3, 0]])
    envs.reset_all(start)
    assert envs.level.shape == (3, 4)
    envs.axis[:] = [1, 2, 0]  # the axes their episodes banded
    verdict = task.Verdict(
        terms=task.StepReward(*[np.zeros(3)] * len(task.StepReward._fields)),
        reward=np.zeros(3),
        com=np.zeros((3, 3)),
        fell=np.array([False, True, False]),
        blowup=np.zeros(3, bool),
        success=np.array([True, False, False]),
        passed=np.zeros(3, int),
        best_x=np.zeros(3),
    )
    outcome = cpu_episode.StepOutcome(
        obs=envs.obs.copy(), verdict=verdict, result=SimpleNamespace(physics_steps=np.zeros(3))
    )
    monkeypatch.setattr(envs.tasks, "step", lambda actions: outcome)
    out = envs.step(np.zeros((3, 4)))
    np.testing.assert_array_equal(out.level, [[1, 3, 0, 0], [2, 1, 2, 0], [3, 3, 3, 0]])  # stairs up, tread down
    np.testing.assert_array_equal(out.finished["level"], [2, 3, 0])  # the banded axis's level each was played at
    np.testing.assert_array_equal(out.finished["axis"], [1, 2, 0])


def test_the_mjx_auto_reset_moves_only_the_banded_axis_and_draws_the_next_episode_at_the_new_levels():
    import jax
    import jax.numpy as jnp

    from jaxstep.env import FreshAutoResetWrapper

    class Stub(ThreeEnvStub):
        cfg = SimpleNamespace(curriculum_levels=4, curriculum_per_axis=True, curriculum_demote_progress=0.0)

        def info(self, level):
            axis = jnp.sum(level) % 4  # any axis, from the levels: the test follows it
            return {
                "passed": jnp.int32(0),
                "levels": level,
                "axis": axis,
                "level": curriculum.played_level(level, axis),
                "friction": jnp.float32(1.0),
                "payload": jnp.float32(0.0),
                "height": jnp.float32(0.05),
                "tread": jnp.float32(0.3),
                "stairs": level[1] + 1,
            }

    stub = Stub()
    start = jnp.array([[0, 0, 1, 1], [0, 1, 2, 2], [2, 2, 2, 1]])  # axes banded: 2 (level 1), 1 (level 1), 3
    state = jax.vmap(stub.reset_at)(jax.random.split(jax.random.PRNGKey(0), 3), start)
    out = FreshAutoResetWrapper(stub).step(state, jnp.zeros((3, 4)))
    # env 0's tread up, env 1's stairs down, env 2 still running
    np.testing.assert_array_equal(np.asarray(out.info["levels"]), [[0, 0, 2, 1], [0, 0, 2, 2], [2, 2, 2, 1]])
    np.testing.assert_array_equal(np.asarray(out.info["stairs"]), [1, 1, 3])  # the new episodes at the new levels
    np.testing.assert_array_equal(np.asarray(out.info["finished"]["axis"]), [2, 1, 0])
    np.testing.assert_array_equal(np.asarray(out.info["finished"]["level"]), [1, 1, 0])


def test_the_mjx_env_draws_its_episode_at_its_per_axis_levels():
    import jax
    import jax.numpy as jnp

    from jaxstep.env import EnvConfig, StairClimbEnv

    cfg = EnvConfig(
        height_min=0.03,
        height_max=0.18,
        stairs=stairs.StairsConfig(n_stairs=4, tread=0.2),
        tread_range=(0.2, 0.45),
        stairs_range=(1, 4),
        curriculum_levels=4,
        curriculum_height_share=0.25,
        curriculum_per_axis=True,
    )
    env = StairClimbEnv(cfg)
    assert jax.eval_shape(env.reset, jax.random.PRNGKey(0)).info["levels"].shape == (4,)  # traced, not run
    levels = jnp.array([[3, 0, 0, 0]] * 16)
    state = jax.jit(jax.vmap(env.reset_at))(jax.random.split(jax.random.PRNGKey(1), 16), levels)
    axis, height = np.asarray(state.info["axis"]), np.asarray(state.info["height"])
    assert set(axis) <= {0, 1, 2} and (axis == 0).any() and (axis > 0).any()  # friction: not drawn here
    assert height[axis == 0].min() >= 0.03 + 0.75 * 0.15 - 1e-6  # the riser's top band where it is banded
    assert set(np.asarray(state.info["stairs"])) == {1}  # stairs at level 0
    np.testing.assert_array_equal(np.asarray(state.info["level"]), np.where(axis == 0, 3, 0))


def test_per_axis_levels_need_a_curriculum_and_a_height_share_below_1(tmp_path, capsys):
    for flags in (
        ["--curriculum-per-axis", "true"],
        ["--preset", "base", "--curriculum-levels", "4", "--curriculum-per-axis", "true"],
    ):
        expect_one_line_exit_2(
            [*flags, "--backend", "cpu", "--out", str(tmp_path / "run")], "--curriculum-per-axis", capsys
        )


def test_a_resume_cannot_turn_per_axis_levels_on_or_off():
    from train.trainer import SHAPE_FIELDS, check_resumable

    cfg = TrainConfig(curriculum_levels=4, curriculum_height_share=0.5)
    saved = {name: getattr(cfg, name) for name in SHAPE_FIELDS} | {
        "curriculum_levels": 4,
        "curriculum_height_share": 0.5,
    }
    per_axis = TrainConfig(curriculum_levels=4, curriculum_height_share=0.5, curriculum_per_axis=True)
    check_resumable(cfg, {**saved, "curriculum_per_axis": False})
    with pytest.raises(ValueError, match="--curriculum-per-axis was not on"):
        check_resumable(per_axis, {**saved, "curriculum_per_axis": False})
    with pytest.raises(ValueError, match="--curriculum-per-axis was on"):
        check_resumable(cfg, {**saved, "curriculum_per_axis": True})
    with pytest.raises(ValueError, match="--curriculum-height-share was below 1"):  # the MJX env's state
        check_resumable(TrainConfig(curriculum_levels=4), {**saved, "curriculum_per_axis": False})
    check_resumable(TrainConfig(curriculum_levels=4), {**saved, "curriculum_per_axis": False}, "cpu")  # none there
    with pytest.raises(ValueError, match="did not record the banded axis"):  # an MJX state of an earlier version
        check_resumable(cfg, saved)
    check_resumable(cfg, saved, "cpu")


def test_a_resume_cannot_change_the_observations_width():
    from train.trainer import SHAPE_FIELDS, check_resumable

    cfg = TrainConfig()
    saved = {name: getattr(cfg, name) for name in SHAPE_FIELDS}  # a checkpoint from before either flag
    check_resumable(cfg, saved, "cpu")
    for flag in ("obs_footholds", "critic_privileged"):
        with pytest.raises(ValueError, match=f"--{flag.replace('_', '-')} was not on"):
            check_resumable(TrainConfig(**{flag: True}), saved, "cpu")
        with pytest.raises(ValueError, match=f"--{flag.replace('_', '-')} was on"):
            check_resumable(cfg, {**saved, flag: True}, "cpu")


def test_without_per_axis_levels_the_draws_and_the_mjx_state_are_as_before():
    import jax

    from jaxstep.env import EnvConfig, StairClimbEnv

    courses = stairs.Courses(
        heights=(0.03, 0.18), treads=(0.2, 0.45), stairs=(1, 10), levels=10, height_share=0.4, full_share=0.2
    )
    rng = np.random.default_rng(7)
    drawn = [courses.draw_at(rng, k, FRICTIONS)[:5] for k in (0, 3, 9)]
    golden = [  # the same seed's draws before per-axis levels were added
        (0.041635, 0.296998, 1, 1.138851, False),
        (0.058076, 0.267216, 2, 1.128637, False),
        (0.179325, 0.237782, 10, 0.507728, False),
    ]
    np.testing.assert_allclose(np.array(drawn, dtype=float), np.array(golden, dtype=float), atol=1e-6)
    cfg = EnvConfig(stairs=stairs.StairsConfig(n_stairs=4), stairs_range=(1, 4), curriculum_levels=4)
    info = jax.eval_shape(StairClimbEnv(cfg).reset, jax.random.PRNGKey(0)).info
    assert "level" in info and not {"levels", "axis"} & set(info)  # the state's layout without the options


def test_a_cpu_run_with_per_axis_levels_records_plots_and_resumes_them(tmp_path):
    from train import checkpoint as ckpt

    run = tmp_path / "run"
    flags = [
        *TINY,
        *("--backend", "cpu", "--workers", "1", "--eval-every", "0", "--num-envs", "4", "--out", str(run)),
        *("--stairs-max", "3", "--tread-min", "0.25", "--tread-max", "0.35", "--friction-min", "0.6"),
        *("--curriculum-levels", "4", "--curriculum-height-share", "0.25", "--curriculum-per-axis", "true"),
    ]
    res = run_cli([*flags, "--num-timesteps", "48"])
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads((run / "summary.json").read_text())
    assert set(summary["curriculum_top_share"]) == {"riser", "stairs", "tread", "friction"}
    meta = ckpt.latest_meta(ckpt.manager(run, 3))
    assert all(len(row) == 1 + 4 * 4 for row in meta["levels"])  # the env step, then 4 levels of 4 axes
    assert all(sum(row[1 + 4 * a : 5 + 4 * a]) == 4 for row in meta["levels"] for a in range(4))
    assert np.asarray(meta["env_levels"]).shape == (4, 4)
    assert (run / "curriculum.png").stat().st_size > 0
    episodes = json.loads((run / "episodes.json").read_text())
    assert episodes and all(-1 <= e["axis"] <= 3 for e in episodes)

    res = run_cli([*flags, "--num-timesteps", "56", "--resume"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert json.loads((run / "summary.json").read_text())["env_steps"] == 56
    assert np.asarray(ckpt.latest_meta(ckpt.manager(run, 3))["env_levels"]).shape == (4, 4)


def test_a_cpu_pool_starts_its_envs_at_the_per_axis_levels_it_is_given():
    from jaxstep import cpu_episode
    from train.cpu_envs import CpuEnvPool

    courses = stairs.Courses(
        heights=(0.03, 0.18), treads=(0.2, 0.45), stairs=(1, 4), levels=4, height_share=0.25, per_axis=True
    )
    ep = cpu_episode.EpisodeConfig(stairs=stairs.StairsConfig(n_stairs=4))
    pool = CpuEnvPool(4, 2, 0, courses, ep, 40)
    try:
        start = np.array([[3, 0, 0, 0], [0, 3, 0, 0], [0, 0, 3, 0], [1, 2, 3, 1]])
        pool.reset(start)  # as a resume restores them
        out = pool.step(np.zeros((4, 4)))
        moved = np.abs(out.level - start)
        assert (out.done == 0).any() and moved[out.done == 0].sum() == 0  # the envs still playing keep theirs
        assert np.all((moved > 0).sum(axis=1) <= 1)  # a finished one moved one axis at most
    finally:
        pool.close()
