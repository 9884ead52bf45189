"""Presets, --like and the lineage in a policy file, the course curriculum, and the in-training evaluator."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from jaxstep import curriculum
from models import stairs
from train import presets
from tests.test_train import expect_one_line_exit_2 as one_line_exit_2
from train.config import GROUPS, LIKE_SKIPS, TrainConfig, parse_args

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "models" / "sac_policy.npz"


@pytest.fixture(autouse=True)
def _in_tmp_path(tmp_path, monkeypatch):
    """Each test in a fresh directory, so that the default --out (runs/sac) holds no other run's checkpoints."""
    monkeypatch.chdir(tmp_path)


# --- presets ---------------------------------------------------------------------------------------------


def test_the_default_preset_is_the_recipe_with_the_backends_sizes():
    cfg = parse_args(["--backend", "cpu"])
    assert cfg.preset == presets.DEFAULT == "stairs"
    for name, value in {**presets.PRESETS["stairs"], **presets.SIZES["stairs"]["cpu"]}.items():
        assert getattr(cfg, name) == value, name
    mjx = parse_args(["--backend", "mjx"])
    assert (mjx.num_envs, mjx.batch_size, mjx.grad_updates_per_step, mjx.demo_steps) == (4096, 512, 960, 16)
    assert (mjx.curriculum_init_level, cfg.curriculum_init_level) == (9, 0)  # 4096 envs of few episodes each
    # the GPU and CPU variants differ only in sizes
    differ = {f.name for f in dataclasses.fields(TrainConfig) if getattr(cfg, f.name) != getattr(mjx, f.name)}
    assert differ <= set(presets.SIZES["stairs"]["mjx"]) | set(presets.SIZES["stairs"]["cpu"]) | {"backend"}


def test_a_given_flag_overrides_its_field_and_only_that_one():
    base = parse_args(["--backend", "cpu"])
    cfg = parse_args(["--backend", "cpu", "--hidden", "64", "--stair-bonus", "each", "--num-envs", "8"])
    assert (cfg.hidden, cfg.stair_bonus, cfg.num_envs) == (64, "each", 8)  # "each" is TrainConfig's default too
    same = {f.name for f in dataclasses.fields(TrainConfig)} - {"hidden", "stair_bonus", "num_envs"}
    assert all(getattr(cfg, n) == getattr(base, n) for n in same)
    assert cfg.layers == 2 and cfg.batch_size == 256  # the preset's and the backend's, not TrainConfig's


def test_the_paper_preset_is_the_papers_setup():
    cfg = parse_args(["--preset", "paper", "--backend", "cpu"])
    assert (cfg.height_min, cfg.height_max, cfg.stairs_min, cfg.stairs_max) == (0.10, 0.10, 1, 1)
    assert (cfg.obs_frame, cfg.hidden, cfg.layers) == ("world", 512, 4)
    assert (cfg.init_alpha, cfg.critic_layer_norm, cfg.demo_steps, cfg.r_fall) == (1.0, False, 0, -0.3)
    assert cfg.curriculum_levels == 0 and cfg.pitch_gain == 0.0
    on_gpu = parse_args(["--preset", "paper", "--backend", "mjx"])
    assert (on_gpu.demo_steps, on_gpu.init_alpha, on_gpu.hidden) == (0, 1.0, 512)  # the GPU's sizes, not its recipe
    assert (
        on_gpu.curriculum_init_level == 0
        and parse_args(["--preset", "grid", "--backend", "mjx"]).curriculum_init_level == 9
    )


@pytest.mark.parametrize(
    "args, words",
    [
        (["--preset", "best"], "--preset"),
        (["--curriculum-levels", "-1"], "--curriculum-levels"),
        (["--curriculum-levels", "5", "--focus-share", "0.3"], "--curriculum-levels"),
        (["--curriculum-height-share", "1.5"], "--curriculum-height-share"),
        (["--curriculum-height-share", "nan"], "--curriculum-height-share"),
        (["--curriculum-full-share", "1"], "--curriculum-full-share"),
        (["--preset", "base", "--curriculum-full-share", "0.2"], "need --curriculum-levels"),
        (["--curriculum-init-level", "10"], "--curriculum-init-level"),
        (["--curriculum-demote-progress", "1.5"], "--curriculum-demote-progress"),
        (["--preset", "base", "--curriculum-demote-progress", "0.5"], "need --curriculum-levels"),
        (["--preset", "base", "--curriculum-whole-stairs", "true"], "need --curriculum-levels"),
        (["--preset", "base", "--curriculum-init-level", "1"], "--curriculum-init-level"),
        (["--eval-every", "-5"], "--eval-every"),
        (["--eval-episodes", "0"], "--eval-episodes"),
        (["--eval-stairs", "1,11"], "--eval-stairs"),
        (["--eval-heights", "tall"], "--eval-heights"),
        (["--like", "/nonexistent/policy.npz"], "policy.npz"),
        (["--like", str(SHIPPED), "--preset", "paper"], "--like"),
    ],
)
def test_bad_presets_curricula_and_like_files_exit_2_with_one_line(args, words, tmp_path, capsys):
    one_line_exit_2([*args, "--backend", "cpu", "--out", str(tmp_path / "run")], words, capsys)


def test_a_text_file_as_like_exits_2_naming_it(tmp_path, capsys):
    bad = tmp_path / "notes.npz"
    bad.write_text("not a policy")
    one_line_exit_2(["--like", str(bad)], "notes.npz", capsys)


def test_the_flags_come_in_groups_that_hold_every_field_once():
    names = [n for g in GROUPS.values() for n in g]
    assert sorted(names) == sorted(f.name for f in dataclasses.fields(TrainConfig))
    assert len(names) == len(set(names))
    assert {"course", "physics", "gait", "observation", "sac", "demonstrations", "run"} <= set(GROUPS)


# --- lineage ---------------------------------------------------------------------------------------------


def tiny_policy_file(path: Path, cfg: TrainConfig, extra: dict | None = None) -> Path:
    """A policy file of `cfg` with random weights (export_policy's format), without building the networks."""
    from train.export import export_policy

    rng = np.random.default_rng(0)
    widths = [22] + [cfg.hidden] * cfg.layers + [8]
    params = {
        "params": {
            f"hidden_{i}": {"kernel": rng.normal(size=(a, b)) * 0.1, "bias": np.zeros(b)}
            for i, (a, b) in enumerate(zip(widths[:-1], widths[1:]))
        }
    }
    norm = SimpleNamespace(mean=np.zeros(22), std=np.ones(22))
    return export_policy(path, norm, params, cfg, cfg.seed, cfg.step, extra=extra)


def test_like_retrains_with_the_files_config_field_by_field(tmp_path):
    cfg = parse_args(
        [
            "--preset",
            "grid",
            "--backend",
            "cpu",
            "--hidden",
            "16",
            "--seed",
            "3",
            "--tread-max",
            "0.4",
            "--out",
            str(tmp_path / "a"),
        ]
    )
    path = tiny_policy_file(tmp_path / "p.npz", cfg, extra={"preset": cfg.preset, "env_steps": 123})
    header = json.loads(str(np.load(path)["header"]))
    assert header["train_config"] == dataclasses.asdict(cfg) and header["preset"] == "grid"
    again = parse_args(["--like", str(path), "--out", str(tmp_path / "b")])
    for f in dataclasses.fields(TrainConfig):
        if f.name not in LIKE_SKIPS:
            assert getattr(again, f.name) == getattr(cfg, f.name), f.name
    assert again.out == str(tmp_path / "b")
    assert parse_args(["--like", str(path), "--seed", "7"]).seed == 7  # a given flag still overrides


def test_like_reads_the_shipped_files_old_field_names_under_todays():
    from train.config import like_fields

    recorded = json.loads(str(np.load(SHIPPED)["header"]))["train_config"]
    assert (recorded["flight_min"], recorded["flight_max"]) == (1, 4)  # written before the rename
    cfg = parse_args(["--like", str(SHIPPED), "--backend", "cpu"])
    assert (cfg.stairs_min, cfg.stairs_max) == (1, 4) and "flight_max" not in like_fields(str(SHIPPED))


def test_like_refuses_a_file_whose_config_has_fields_of_another_version(tmp_path, capsys):
    cfg = TrainConfig(hidden=16, layers=2, obs_frame="body")
    path = tiny_policy_file(tmp_path / "p.npz", cfg)
    from train.export import rewrite_header

    header = json.loads(str(np.load(path)["header"]))
    rewrite_header(path, tmp_path / "old.npz", {"train_config": {**header["train_config"], "retired_flag": 1}})
    one_line_exit_2(["--like", str(tmp_path / "old.npz")], "retired_flag", capsys)
    rewrite_header(path, tmp_path / "typed.npz", {"train_config": {**header["train_config"], "num_envs": "many"}})
    one_line_exit_2(["--like", str(tmp_path / "typed.npz")], "num_envs", capsys)


# --- the curriculum --------------------------------------------------------------------------------------


def test_the_curriculum_promotes_on_success_demotes_on_a_fall_and_redraws_at_the_top():
    level = np.array([0, 3, 3, 3, 0, 9, 9])
    success = np.array([1, 1, 0, 0, 0, 1, 0], bool)
    fell = np.array([0, 0, 1, 0, 1, 0, 1], bool)
    redraw = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.45, 0.0])
    np.testing.assert_array_equal(curriculum.next_level(level, success, fell, redraw, 10), [1, 4, 2, 3, 0, 4, 8])
    held = np.array([0, 1, 1, 0, 0, 1, 0], bool)  # episodes drawn from the full ranges leave the level as it is
    np.testing.assert_array_equal(curriculum.next_level(level, success, fell, redraw, 10, held), [1, 3, 3, 3, 0, 9, 8])


def test_a_fall_demotes_only_short_of_the_demotion_progress_in_numpy_and_jax():
    import jax.numpy as jnp

    fell = np.array([1, 1, 1, 1, 0], bool)
    passed, flight = np.array([0, 1, 2, 4, 0]), np.array([1, 4, 4, 4, 4])
    np.testing.assert_array_equal(curriculum.fell_short(fell, passed, flight, 0.0), fell)  # off: every fall
    np.testing.assert_array_equal(curriculum.fell_short(fell, passed, flight, 0.5), [1, 1, 0, 0, 0])
    np.testing.assert_array_equal(curriculum.fell_short(fell, passed, flight, 1.0), [1, 1, 1, 0, 0])
    got = curriculum.fell_short(jnp.asarray(fell), jnp.asarray(passed), jnp.asarray(flight), 0.5)
    np.testing.assert_array_equal(np.asarray(got), [1, 1, 0, 0, 0])


def test_the_curriculum_runs_the_same_in_jax():
    import jax.numpy as jnp

    level, u = np.array([0, 5, 9]), np.random.default_rng(1).uniform(size=(3, 4))
    side = np.array([0.2, 0.7, 0.9])
    ranges = ((0.03, 0.18), (1, 10), (0.2, 0.45), (0.5, 1.2))
    d = curriculum.difficulty(level, u, 10)
    want = curriculum.course_at(d, side, *ranges)
    got = curriculum.course_at(
        curriculum.difficulty(jnp.asarray(level), jnp.asarray(u), 10), jnp.asarray(side), *ranges
    )
    for a, b in zip(want, got):
        np.testing.assert_allclose(np.asarray(b), a, rtol=1e-5, atol=1e-6)
    moved = curriculum.next_level(
        jnp.asarray(level), jnp.array([1, 0, 1], bool), jnp.array([0, 1, 0], bool), jnp.array([0.0, 0.0, 0.15]), 10
    )
    np.testing.assert_array_equal(np.asarray(moved), [1, 4, 1])


def test_envs_start_at_level_0_or_at_levels_drawn_up_to_the_initial_level_in_numpy_jax_and_the_cpu_pool(monkeypatch):
    import jax
    import jax.numpy as jnp

    from jaxstep.env import StairClimbEnv
    from train import learner
    from train.cpu_envs import CpuEnvPool, initial_levels

    u = np.linspace(0.0, 0.999, 1000)
    np.testing.assert_array_equal(curriculum.initial_level(u, 0), 0)
    np.testing.assert_array_equal(np.bincount(curriculum.initial_level(u, 4)), [200] * 5)  # 0-4, each as often
    np.testing.assert_array_equal(
        np.asarray(curriculum.initial_level(jnp.asarray(u), 4)), curriculum.initial_level(u, 4)
    )

    keys = jax.random.split(jax.random.PRNGKey(0), 500)

    def first_episodes(init_level, per_axis=False):  # the MJX env's reset: the key and level its episode gets
        cfg = SimpleNamespace(curriculum_levels=10, curriculum_per_axis=per_axis, curriculum_init_level=init_level)
        env = SimpleNamespace(cfg=cfg, reset_at=lambda rng, level: (rng, level))
        rng, level = jax.vmap(lambda k: StairClimbEnv.reset(env, k))(keys)
        return np.asarray(rng), np.asarray(level)

    rng, level = first_episodes(0)
    assert set(level.ravel()) == {0}
    np.testing.assert_array_equal(rng, np.asarray(keys))  # the default draws nothing: the episode's stream as before
    rng, level = first_episodes(5)
    assert set(level.ravel()) == set(range(6)) and not np.array_equal(rng, np.asarray(keys))
    axes = first_episodes(5, per_axis=True)[1]
    assert axes.shape == (500, 4) and set(axes.ravel()) == set(range(6)) and (axes[:, 0] != axes[:, 1]).any()

    courses = stairs.Courses(levels=10, init_level=3)
    pool = initial_levels(400, courses, seed=0)
    assert set(pool) == {0, 1, 2, 3} and pool.dtype == np.int64
    np.testing.assert_array_equal(pool, initial_levels(400, courses, seed=0))  # the seed's own stream
    assert (initial_levels(400, stairs.Courses(levels=10), seed=0) == 0).all()
    monkeypatch.setattr(CpuEnvPool, "_start", lambda self, w: None)  # no workers: only the levels it starts with
    started = CpuEnvPool(400, 2, 0, courses, episode_cfg=None, episode_steps=1)
    started._closed = True
    np.testing.assert_array_equal(started.level, pool)
    with pytest.raises(ValueError, match="initial curriculum level"):
        stairs.Courses(levels=4, init_level=4).check(stairs.StairsConfig())
    cfg = parse_args(["--backend", "cpu", "--curriculum-init-level", "7"])
    assert learner.env_config(cfg).courses.init_level == 7


def test_the_curriculum_levels_cover_the_ranges_from_easy_to_hard():
    heights, flights, treads, frictions = (0.03, 0.18), (1, 10), (0.2, 0.45), (0.5, 1.2)
    rng = np.random.default_rng(0)
    seen = {
        k: curriculum.course_at(
            curriculum.difficulty(np.full(4000, k), rng.uniform(size=(4000, 4)), 10),
            rng.uniform(size=4000),
            heights,
            flights,
            treads,
            frictions,
        )
        for k in range(10)
    }
    h0, t0, n0, f0 = seen[0]
    assert h0.max() < 0.03 + 0.015 + 1e-9 and set(n0) == {1} and f0.min() > 1.2 - 0.07 - 1e-9
    assert np.all(np.abs(t0 - 0.3) <= 0.015 + 1e-9)
    h9, t9, n9, f9 = seen[9]
    assert h9.min() >= 0.18 - 0.015 - 1e-9 and set(n9) == set(range(1, 11))  # the top riser band, every flight
    assert f9.min() < 0.51 and f9.max() > 1.19 and t9.min() < 0.21 and t9.max() > 0.44
    h4, _, n4, f4 = seen[4]  # the other axes reach up to the level's cap, no further
    assert 0.09 - 1e-9 <= h4.min() and h4.max() < 0.105 + 1e-9 and set(n4) == set(range(1, 6))
    assert f4.min() >= 1.2 - 0.35 - 1e-9
    every = [np.concatenate([seen[k][i] for k in range(10)]) for i in range(4)]
    assert every[0].min() == pytest.approx(0.03, abs=1e-3) and every[0].max() == pytest.approx(0.18, abs=1e-3)
    assert set(every[2]) == set(range(1, 11))
    assert every[1].min() == pytest.approx(0.2, abs=2e-3) and every[1].max() == pytest.approx(0.45, abs=2e-3)
    means = [seen[k][0].mean() for k in range(10)]
    assert means == sorted(means)  # a higher level is a taller riser


def test_a_height_share_bands_the_other_axes_in_the_rest_of_the_episodes_with_the_riser_capped():
    a = np.linspace(0.0, 1.0, 1000, endpoint=False)
    axes = curriculum.banded_axis(a, 0.4, (1, 2, 3))
    shares = [np.mean(axes == k) for k in range(4)]
    assert shares == pytest.approx([0.4, 0.2, 0.2, 0.2], abs=0.002)
    assert set(curriculum.banded_axis(a, 1.0, (1, 2, 3))) == {0} and set(curriculum.banded_axis(a, 0.0, ())) == {0}
    d = curriculum.difficulty(np.full(3, 9), np.full((3, 4), 0.5), 10, np.array([0, 1, 3]))
    np.testing.assert_allclose(d, [[0.95, 0.5, 0.5, 0.5], [0.5, 0.95, 0.5, 0.5], [0.5, 0.5, 0.5, 0.95]])

    frictions, rng = (0.5, 1.2), np.random.default_rng(0)
    courses = stairs.Courses(heights=(0.03, 0.18), treads=(0.2, 0.45), stairs=(1, 10), levels=10, height_share=0.4)
    assert courses.banded_others(frictions) == (1, 2, 3) and courses.banded_others(None) == (1, 2)
    top = np.array([courses.draw_at(rng, 9, frictions) for _ in range(600)], dtype=float)
    low = top[:, 0] < 0.12  # riser at most 12 cm, in the top level's episodes
    assert np.any(low & (top[:, 2] == 10)) and np.any(low & (top[:, 3] < 0.6))  # long flights, low grip
    assert 0.45 < np.mean(top[:, 0] < 0.165) < 0.75  # the 60 % that band another axis, less those drawn tall
    only = dataclasses.replace(courses, height_share=1.0)
    assert min(only.draw_at(rng, 9, frictions)[0] for _ in range(200)) >= 0.165 - 1e-9  # the riser's band only


def test_a_riser_banded_level_draws_no_long_low_flight_and_a_full_share_does():
    """At a height share of 1 a level bands the riser and draws the flight's length only up to the same level's cap,
    so the grid preset's curriculum never draws a flight of 3 or 4 stairs of about 5 cm; a full share draws them."""
    from models.stairs import Courses
    from tests.test_train import load_script

    split = load_script("episode_levels")
    rng = np.random.default_rng(0)
    banded = Courses(heights=(0.05, 0.15), treads=(0.25, 0.35), stairs=(1, 4), levels=10)
    for courses, drawn in ((banded, False), (dataclasses.replace(banded, full_share=0.3), True)):
        e = []
        for _ in range(3000):
            h, t, n, _, _, _ = courses.draw_at(rng, int(rng.integers(10)))
            e.append({"height": h, "stairs": n, "success": n < 3})
        cells = split.flight_cells(e)
        assert sorted({n for n, _ in cells}) == [1, 2, 3, 4]
        assert abs(sum(share for share, _ in cells.values()) - 1.0) < 1e-9
        for n in (3, 4):
            share, ok = cells[(n, 0.05)]
            assert (share > 0.005) == drawn and (ok == 0.0 if drawn else ok is None)
        assert cells[(1, 0.10)][1] == 1.0 and cells[(4, 0.15)][0] > 0.01  # tall long flights either way


def test_whole_stairs_draw_long_low_flights_at_the_low_levels_and_keep_the_riser_band():
    """With whole stairs every level draws the flight's length from its whole range, so a low level meets 3 and 4
    stairs of about 5 cm, while the riser stays in the level's band."""
    rng = np.random.default_rng(0)
    courses = stairs.Courses(heights=(0.05, 0.15), treads=(0.25, 0.35), stairs=(1, 4), levels=10, whole_stairs=True)
    for level in (0, 1, 5, 9):
        drawn = np.array([courses.draw_at(rng, level)[:3] for _ in range(800)], dtype=float)
        h, n = drawn[:, 0], drawn[:, 2]
        lo, hi = 0.05 + 0.01 * level, 0.05 + 0.01 * (level + 1)
        assert lo - 1e-9 <= h.min() and h.max() <= hi + 1e-9  # the riser in its band
        assert set(n) == {1, 2, 3, 4} and all(0.15 < (n == k).mean() < 0.35 for k in (1, 2, 3, 4))
    capped = np.array([dataclasses.replace(courses, whole_stairs=False).draw_at(rng, 0)[2] for _ in range(400)])
    assert set(capped) == {1}  # without it, level 0 holds one stair
    with pytest.raises(ValueError, match="whole stairs"):
        stairs.Courses(heights=(0.05, 0.15), treads=(0.25, 0.35), stairs=(1, 4), whole_stairs=True).check(
            stairs.StairsConfig()
        )


def test_the_level_split_names_the_axis_that_holds_a_level():
    from tests.test_train import load_script

    split = load_script("episode_levels")
    rng = np.random.default_rng(0)
    n = 400
    level = np.repeat([2, 3], n // 2)
    stairs_, tread = np.tile([1, 4], n // 2), rng.uniform(0.2, 0.4, n)
    success = np.where(stairs_ > 2, rng.uniform(size=n) < 0.1, rng.uniform(size=n) < 0.9)  # long flights fall
    episodes = [
        {"height": 0.05 + 0.01 * k, "stairs": int(s), "tread": float(t), "friction": 1.0, "payload": 0.0}
        for k, s, t in zip(level, stairs_, tread)
    ]
    rows = split.axis_split(level, success, ~success, split.hardness(episodes), min_episodes=50)
    assert [r["level"] for r in rows] == [2, 3] and [r["episodes"] for r in rows] == [200, 200]
    for r in rows:
        hard_success, hard_fell, easy_success, easy_fell = r["axes"]["stairs"]
        assert hard_success < 0.2 < 0.8 < easy_success and hard_fell > 0.8
        assert abs(r["axes"]["tread"][0] - r["axes"]["tread"][2]) < 0.2  # the tread does not matter
        # one riser and one friction per level: no halves
        assert r["axes"]["riser"] is None and r["axes"]["friction"] is None
        assert "stairs 0." in split.split_text(r) and "friction" not in split.split_text(r)
    assert split.axis_split(level, success, ~success, split.hardness(episodes), min_episodes=201) == []
    falls = [
        {"fell": f, "passed": p, "stairs": n} for f, p, n in [(1, 0, 1), (1, 1, 4), (1, 2, 4), (1, 3, 3), (0, 4, 4)]
    ]
    assert split.fall_progress(falls) == {"falls": 4, "none": 1, "under half": 1, "half or more": 2}
    assert split.fall_progress([{"fell": True, "stairs": 2}]) is None  # an older run's records: not recorded


def test_a_full_share_draws_from_the_whole_ranges_at_any_level_and_says_so():
    frictions, rng = (0.5, 1.2), np.random.default_rng(1)
    courses = stairs.Courses(heights=(0.03, 0.18), treads=(0.2, 0.45), stairs=(1, 10), levels=10, full_share=0.3)
    drawn = np.array([courses.draw_at(rng, 0, frictions) for _ in range(1000)], dtype=float)
    full = drawn[:, 4] > 0
    assert 0.25 < full.mean() < 0.35
    assert drawn[~full, 0].max() < 0.045 + 1e-9 and set(drawn[~full, 2]) == {1}  # level 0 as before
    h, t, n, f = drawn[full, :4].T
    assert h.max() > 0.17 and n.max() == 10 and f.min() < 0.55 and t.min() < 0.21 and t.max() > 0.44


def test_the_courses_of_a_level_are_the_same_in_jax():
    import jax
    import jax.numpy as jnp

    courses = stairs.Courses(heights=(0.03, 0.18), treads=(0.2, 0.45), stairs=(1, 10), levels=10, height_share=0.4)
    rng = np.random.default_rng(2)
    level, u, side, a = np.array([0, 5, 9, 0]), rng.uniform(size=(4, 4)), rng.uniform(size=4), rng.uniform(size=4)
    full = np.array([False, False, False, True])
    want = courses.course_of(level, u, side, a, (0.5, 1.2), full)
    np.testing.assert_allclose(want[0][3], 0.03 + u[3, 0] * 0.15)  # the full ranges, though at level 0
    got = jax.jit(lambda *x: courses.course_of(*x[:4], (0.5, 1.2), x[4]))(*map(jnp.asarray, (level, u, side, a, full)))
    for w, g in zip(want, got):
        np.testing.assert_allclose(np.asarray(g), w, rtol=1e-5, atol=1e-6)


def test_a_cpu_worker_draws_each_envs_course_at_its_level():
    from jaxstep import cpu_episode
    from train.cpu_envs import WorkerSpec, _Envs

    courses = stairs.Courses(heights=(0.03, 0.18), treads=(0.2, 0.45), stairs=(1, 4), levels=4)
    ep = cpu_episode.EpisodeConfig(stairs=stairs.StairsConfig(n_stairs=4))
    envs = _Envs(
        WorkerSpec(
            n=2,
            seed=0,
            courses=courses,
            episode=ep,
            episode_steps=40,
            physics=stairs.Physics(friction=(0.5, 1.2), payload=(0.0, 3.0)),
        )
    )
    envs.reset_all(np.array([0, 3]))
    assert envs.tasks.height[0] < 0.03 + 0.15 / 4 + 1e-9 <= envs.tasks.height[1]
    assert envs.tasks.stairs[0] == 1 and 1 <= envs.tasks.stairs[1] <= 4  # level 0: one stair; the top: up to 4
    assert envs.tasks.friction[0] >= 1.2 - 0.7 / 4 - 1e-9  # level 0: the highest friction band


# --- the in-training evaluator ---------------------------------------------------------------------------


def assert_runs_below_the_training(pid: int) -> None:
    """The evaluator's process `pid` runs at nice 10 with the trainer's SID, cgroup and autogroup, so that its
    nice counts against the training's processes, and in a process group of its own, out of reach of a
    terminal's Ctrl-C. A process in no autogroup of its own (as where autogroups are off) reads an empty file."""
    deadline = time.time() + 5.0
    expected = min(os.getpriority(os.PRIO_PROCESS, 0) + 10, 19)  # nice saturates at 19
    while os.getpriority(os.PRIO_PROCESS, pid) != expected:
        assert time.time() < deadline, "the evaluator does not run at nice 10"  # `nice` sets it before its exec
        time.sleep(0.05)
    assert os.getsid(pid) == os.getsid(0) and os.getpgid(pid) == pid != os.getpgid(0)
    for group in ("cgroup", "autogroup"):  # the scheduling groups within which nice ranks processes
        if Path(f"/proc/self/{group}").exists():
            assert Path(f"/proc/{pid}/{group}").read_text() == Path(f"/proc/self/{group}").read_text(), group


def test_the_evaluator_keeps_the_better_of_two_policy_files_without_blocking(tmp_path):
    from train.evaluator import GridEvaluator

    cfg = TrainConfig(eval_every=1, eval_episodes=2, eval_heights="0.07", eval_stairs="1", eval_treads="0.3")
    weak = tiny_policy_file(tmp_path / "weak.npz", parse_args(["--backend", "cpu", "--preset", "grid"]))
    ev = GridEvaluator(cfg, tmp_path / "run")
    for step, policy in ((100, SHIPPED), (200, weak)):
        t = time.time()
        assert ev.submit(policy, step)
        assert time.time() - t < 2.0 and ev.busy  # returns at once, the episodes run in another process
        assert_runs_below_the_training(ev._job[0].pid)
        assert not ev.submit(policy, step + 1)  # one at a time
        while ev.busy:
            time.sleep(0.2)
        assert not ev.submit(policy, step + 2)  # ended but not yet collected: its score waits for `poll`
        assert len(ev.poll()) == 1
    assert [s.env_step for s in ev.scores] == [100, 200]
    assert ev.scores[0].mean_success == 1.0 and ev.scores[1].mean_success < 1.0
    picked = json.loads(str(np.load(tmp_path / "run" / "best_policy.npz")["header"]))["picked_by"]
    assert picked["env_step"] == 100 and picked["mean_success"] == 1.0 and picked["grid"]["heights"] == "0.07"

    # a resumed run whose best came in after its trainer was killed: best_policy.npz is made that file
    again = GridEvaluator(cfg, tmp_path / "run")
    assert not again.adopt(ev.scores[0]) and again.best == ev.scores[0]  # the file already is the best's
    assert again.adopt(ev.scores[1]) and again.picked_step() == 200


def test_an_evaluation_beside_cpu_training_takes_one_process_and_the_last_one_every_core(monkeypatch):
    from train.evaluator import select_command

    monkeypatch.setattr(os, "cpu_count", lambda: 16)
    for backend, beside in (("cpu", "1"), ("mjx", "8")):
        cfg = TrainConfig(backend=backend)
        for training, workers in ((True, beside), (False, "16")):
            cmd = select_command(cfg, Path("p.npz"), Path("o.json"), training)
            assert cmd[cmd.index("--workers") + 1] == workers


def test_the_overlap_split_puts_the_log_lines_between_a_submit_and_its_score_beside_the_evaluation():
    from tests.test_train import load_script

    overlap = load_script("eval_overlap")
    lines = [json.dumps({"env_steps": 100 * k, "sps": "100"}) for k in range(1, 6)]  # 100-500: alone
    lines += [json.dumps({"env_steps": 500 + 100 * k, "sps": "50"}) for k in range(1, 4)]  # 600-800: beside
    lines += [json.dumps({"evaluated": 500, "mean_success": 0.5}), "a line that is not JSON"]
    lines += [json.dumps({"env_steps": 800 + 100 * k, "sps": "90"}) for k in range(1, 3)]  # 900-1000: alone
    out = overlap.split(lines)
    assert out["beside"]["lines"] == 3 and out["beside"]["env_steps"] == 300 and out["beside"]["sps_median"] == 50
    assert out["alone"]["lines"] == 7 and out["alone"]["env_steps"] == 700 and out["alone"]["sps_median"] == 100
    # the trainer's "evaluating" lines mark the start, so one still running at a live log's end counts as beside
    live = [json.dumps({"env_steps": 100 * k, "sps": "100"}) for k in range(1, 3)] + [json.dumps({"evaluating": 200})]
    live += [json.dumps({"env_steps": 200 + 100 * k, "sps": "50"}) for k in range(1, 4)]
    out = overlap.split(live)
    assert out["beside"]["lines"] == 3 and out["beside"]["env_steps"] == 300 and out["alone"]["lines"] == 2


def test_the_overlap_script_on_a_missing_log_says_so_in_one_line_and_exits_2(tmp_path):
    import subprocess
    import sys

    script = Path(__file__).resolve().parents[1] / "scripts" / "eval_overlap.py"
    for args in ([str(tmp_path / "missing.log")], []):
        proc = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True)
        assert proc.returncode == 2 and proc.stdout == "" and len(proc.stderr.strip().splitlines()) == 1


def test_a_resume_merges_the_finished_evaluations_up_to_its_step_into_the_checkpoints(tmp_path):
    from train.evaluator import merge_scores, scores_on_disk

    evals = tmp_path / "evals"
    evals.mkdir()
    row = {"worst": {"success_rate": 0.0}, "by_stairs": {"1": 0.5}}
    for step, mean in ((100, 0.5), (200, 0.75), (300, 0.75), (400, 1.0)):
        (evals / f"policy_{step:010d}.npz").write_bytes(b"")
        (evals / f"select_{step:010d}.json").write_text(json.dumps({"policies": [{**row, "mean_success": mean}]}))
    (evals / "select_notes.json").write_text("{}")  # not the evaluator's
    (evals / f"policy_{200:010d}.npz").unlink()  # its file gone: the checkpoint's record stands
    scores = scores_on_disk(tmp_path, up_to=399)
    assert [s.env_step for s in scores] == [100, 300]
    assert sorted(p.name for p in (evals / "rewound").iterdir()) == [
        f"policy_{400:010d}.npz",
        f"select_{400:010d}.json",
    ]
    meta = [{"env_step": 100, "policy": "elsewhere/evals/policy_0000000100.npz", "mean_success": 0.5}]
    meta.append({"env_step": 200, "policy": "elsewhere/evals/policy_0000000200.npz", "mean_success": 0.75})
    evaluations, best = merge_scores(meta, scores)
    assert [(e["env_step"], Path(e["policy"]).parent) for e in evaluations] == [
        (100, evals),
        (200, Path("elsewhere/evals")),
        (300, evals),
    ]
    assert best["env_step"] == 300  # a tie with 200: the later file
    assert scores_on_disk(tmp_path / "none", up_to=399) == []


@pytest.mark.parametrize(
    "full, progress, after",
    [((False, False, False), 0.0, [2, 1, 3]), ((True, True, False), 0.0, [1, 2, 3]), ((False,) * 3, 0.5, [2, 2, 3])],
)
def test_a_cpu_worker_moves_each_env_up_on_a_success_and_down_on_a_fall(full, progress, after, monkeypatch):
    from jaxstep import cpu_episode
    from jaxstep import task
    from train.cpu_envs import WorkerSpec, _Envs

    courses = stairs.Courses(
        heights=(0.03, 0.18), treads=(0.2, 0.45), stairs=(1, 4), levels=4, demote_progress=progress
    )
    ep = cpu_episode.EpisodeConfig(stairs=stairs.StairsConfig(n_stairs=4))
    envs = _Envs(WorkerSpec(n=3, seed=0, courses=courses, episode=ep, episode_steps=40))
    envs.reset_all(np.array([1, 2, 3]))
    envs.full[:] = full  # episodes drawn from the full ranges, whose outcome holds the level
    n = 3
    verdict = task.Verdict(
        terms=task.StepReward(*[np.zeros(n)] * len(task.StepReward._fields)),
        reward=np.zeros(n),
        com=np.zeros((n, 3)),
        fell=np.array([False, True, False]),
        blowup=np.zeros(n, bool),
        success=np.array([True, False, False]),
        passed=envs.tasks.stairs.copy(),  # env 1 falls on the top platform: past any progress but 0
        best_x=np.zeros(n),
    )
    outcome = cpu_episode.StepOutcome(
        obs=envs.obs.copy(), verdict=verdict, result=SimpleNamespace(physics_steps=np.zeros(n))
    )
    monkeypatch.setattr(envs.tasks, "step", lambda actions: outcome)
    out = envs.step(np.zeros((n, 4)))
    np.testing.assert_array_equal(out.level, after)  # up, down, a time-out would keep it: still running here
    np.testing.assert_array_equal(out.finished["level"], [1, 2, 0])  # the level each finished episode was played at
    np.testing.assert_array_equal(out.finished["full"], [full[0], full[1], False])
    np.testing.assert_array_equal(out.finished["passed"], [*verdict.passed[:2], 0])  # how far each came
    assert out.finished["friction"][0] > 0 and out.finished["friction"][2] == 0.0  # the grip each was played on
    if not any(full):
        assert envs.tasks.stairs[0] >= 2 and envs.tasks.stairs[1] <= 2  # the new episodes drawn at the new levels


class ThreeEnvStub:
    """An env of three whose step ends env 0 in a success, env 1 in a fall and leaves env 2 running; its
    `reset_at` makes a state of `info(level)` (a subclass's) for `FreshAutoResetWrapper`."""

    unwrapped = property(lambda self: self)

    def reset_at(self, rng, level):
        import jax.numpy as jnp
        from brax.envs import base as brax_base

        zero = jnp.zeros(())
        metrics = {"success": zero, "fell": zero, "blowup": zero}
        info = {"rng": rng, **self.info(level)}
        return brax_base.State(
            pipeline_state=zero, obs=jnp.zeros(2), reward=zero, done=zero, metrics=metrics, info=info
        )

    def step(self, state, action):
        import jax.numpy as jnp

        metrics = {"success": jnp.array([1.0, 0.0, 0.0]), "fell": jnp.array([0.0, 1.0, 0.0]), "blowup": jnp.zeros(3)}
        return state.replace(done=jnp.array([1.0, 1.0, 0.0]), metrics=metrics)


@pytest.mark.parametrize(
    "progress, held, after", [(0.0, True, [2, 2, 3]), (0.0, False, [2, 1, 3]), (0.5, False, [2, 2, 3])]
)
def test_the_mjx_auto_reset_moves_each_finished_env_a_level_and_draws_its_next_episode_there(progress, held, after):
    import jax
    import jax.numpy as jnp

    from jaxstep.env import FreshAutoResetWrapper

    class Stub(ThreeEnvStub):
        cfg = SimpleNamespace(curriculum_levels=4, curriculum_per_axis=False, curriculum_demote_progress=progress)

        def info(self, level):
            return {
                "level": level,
                "passed": level,  # env 1 falls having passed 2 of its 3 stairs: past a progress of 0.5, short of 1
                "full": (level == 2) & held,  # env 1's episode drawn from the full ranges: its fall holds its level
                "friction": 0.5 + 0.1 * level.astype(jnp.float32),
                "payload": jnp.float32(0.0),
                "height": 0.01 * level.astype(jnp.float32),
                "tread": jnp.float32(0.3),
                "stairs": level + 1,
            }

    stub = Stub()
    start = jax.vmap(stub.reset_at)(jax.random.split(jax.random.PRNGKey(0), 3), jnp.array([1, 2, 3]))
    out = FreshAutoResetWrapper(stub).step(start, jnp.zeros((3, 4)))
    np.testing.assert_array_equal(np.asarray(out.info["level"]), after)
    np.testing.assert_array_equal(np.asarray(out.info["stairs"]), np.add(after, 1))  # the new episodes there
    np.testing.assert_array_equal(np.asarray(out.info["finished"]["level"]), [1, 2, 0])
    np.testing.assert_allclose(np.asarray(out.info["finished"]["friction"]), [0.6, 0.7, 0.0])  # their grip
    np.testing.assert_array_equal(np.asarray(out.info["finished"]["full"]), [0, held, 0])
    np.testing.assert_array_equal(np.asarray(out.info["finished"]["passed"]), [1, 2, 0])


class PromotingPool:
    """A CPU pool of `n` envs at level 0 whose every step ends each env's episode in a success that moves it up a
    level, as the crawls' episodes would during the demonstrations."""

    def __init__(self, n: int, obs_size: int):
        self.n, self.obs_size = n, obs_size
        self.level = np.zeros(n, np.int64)
        self.ep_steps, self.course = np.zeros(n, np.int64), np.tile([0.3, 1.0], (n, 1))

    def step(self, actions):
        self.level = self.level + 1
        zeros = np.zeros(self.n)
        return SimpleNamespace(obs=np.zeros((self.n, self.obs_size)), reward=zeros, done=zeros + 1, truncation=zeros)

    def reset(self, level=None):
        if level is not None:
            self.level = np.asarray(level, np.int64).copy()
        return np.zeros((self.n, self.obs_size))


def test_the_demonstrations_leave_the_cpu_envs_at_their_starting_levels_as_on_mjx():
    import jax.numpy as jnp

    from jaxstep import task
    from train import learner

    flags = "--preset base --backend cpu --num-envs 3 --hidden 8 --layers 1 --replay-size 64 --min-replay 8"
    cfg = parse_args([*flags.split(), "--demo-steps", "2", "--curriculum-levels", "4"])
    parts = learner.build(cfg, with_env=False)
    pool = PromotingPool(3, task.obs_size(cfg.obs_footholds))
    rs = learner.init_state(parts, seed=0, env_state=jnp.asarray(pool.reset(), jnp.float32))
    still = SimpleNamespace(actions=lambda obs, step, course: np.zeros((len(obs), task.ACTION_SIZE)))
    learner.make_cpu_prefill(parts, pool, still, steps=2)(rs)
    np.testing.assert_array_equal(pool.level, [0, 0, 0])  # make_prefill's env.reset: level 0


def test_an_out_that_is_a_file_or_under_one_exits_2_with_one_line_before_anything_runs(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    one_line_exit_2(["--backend", "cpu", "--out", str(afile)], "--out", capsys)
    one_line_exit_2(["--backend", "cpu", "--out", str(afile / "run")], "not a directory", capsys)
    assert afile.read_text() == "x"


def test_a_run_scores_its_actor_during_training_and_keeps_the_best_files_checkpoint(tmp_path):
    from tests.test_train import TINY, run_cli
    from train import checkpoint as ckpt

    run = tmp_path / "run"
    args = [
        *TINY,
        "--backend",
        "cpu",
        "--workers",
        "1",
        "--num-timesteps",
        "16",
        "--checkpoint-every",
        "1000",
        "--eval-every",
        "8",
        "--eval-episodes",
        "1",
        "--eval-heights",
        "0.05",
        "--eval-stairs",
        "1",
        "--out",
        str(run),
    ]
    res = run_cli(args)
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads((run / "summary.json").read_text())
    steps = [e["env_step"] for e in summary["evaluations"]]
    assert steps[-1] == summary["env_steps"] == 16 and len(steps) >= 2  # during training and at its end
    marks = [json.loads(line) for line in res.stderr.splitlines() if line.startswith('{"evaluat')]
    assert [m.get("evaluating", m.get("evaluated")) for m in marks] == [s for s in steps for _ in (0, 1)]
    assert all("evaluating" in m for m in marks[::2])  # the log says when each evaluation started
    picked = json.loads(str(np.load(run / "best_policy.npz")["header"]))["picked_by"]
    assert picked["env_step"] == summary["best"]["env_step"] and picked["grid"]["stairs"] == "1"
    assert ckpt.complete_steps(run / ckpt.BEST) == [picked["env_step"]]

    # a resume, in a copy of the run's directory, carries on from every finished evaluation: also the last one,
    # scored after the last checkpoint was written, so missing from its metadata
    assert 16 not in [e["env_step"] for e in ckpt.latest_meta(ckpt.manager(run, 3))["evaluations"]]
    moved = tmp_path / "moved"
    shutil.copytree(run, moved)
    args[args.index("--num-timesteps") + 1], args[-1] = "24", str(moved)
    res = run_cli([*args, "--resume"])
    assert res.returncode == 0, res.stderr[-2000:]
    resumed = json.loads((moved / "summary.json").read_text())
    assert [e["env_step"] for e in resumed["evaluations"]] == [*steps, 24]
    assert {Path(e["policy"]).parent for e in resumed["evaluations"]} == {moved / "evals"}  # the copies' own files
