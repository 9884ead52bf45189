"""Beyond one stair: flights of any length, courses drawn per episode, and the tools that take them."""

import dataclasses
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxstep import cpu_episode
from eval import baseline, sweep
from jaxstep import gait, task
from jaxstep.env import EnvConfig, StairClimbEnv, wrap_for_training
from models import stairs
from tests.test_eval_tools import run_sweep_cli
from tests.test_train import ROOT, expect_one_line_exit_2
from train.config import TrainConfig

FLIGHTS = EnvConfig(stairs=stairs.StairsConfig(n_stairs=4, tread=0.25), tread_range=(0.22, 0.40), stairs_range=(1, 4))
PHYSICS = stairs.Physics(friction=(0.4, 1.2), payload=(0.0, 4.0))
GOAL = task.obs_slice("goal")


@pytest.fixture(scope="module")
def drawn():
    """One MJX env that draws flights, treads and physics per episode, with its compiled programs: the
    training wrapper's reset and step (8 envs, episodes of 2 steps) and an episode's start before a course
    (tread [m], stairs) with physics, shared by the tests that ask them, so that each compiles once."""
    env = StairClimbEnv(dataclasses.replace(FLIGHTS, physics=PHYSICS))
    w = wrap_for_training(env, episode_length=2)

    def start(tread, steps, phys):
        data = env.start_data_at(jnp.zeros(2), jnp.zeros(()), jnp.float32(0.1), tread, steps, env.episode_model(phys))
        return env.state_from(data, jnp.float32(0.1), jax.random.PRNGKey(0), tread, steps, phys)

    return env, jax.jit(w.reset), jax.jit(w.step), jax.jit(start)


def draw_episodes(drawn, seed: int, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    """`drawn`'s 8 envs over 3 episodes each (from PRNGKey(seed)): each info field in `keys` at the start and
    after each of 4 steps, (40,), asserting on the way that every step's metrics count the first (> 0)."""
    _, reset, step, _ = drawn
    state = reset(jax.random.split(jax.random.PRNGKey(seed), 8))
    seen = {k: [np.asarray(state.info[k])] for k in keys}
    action = jnp.tile(jnp.array([[0.3, 0.0, 0.0, 0.2]]), (8, 1))
    for _ in range(4):  # episode_length=2: new episodes at steps 2 and 4
        state = step(state, action)
        for k in keys:
            seen[k].append(np.asarray(state.info[k]))
        assert np.all(np.asarray(state.metrics[keys[0]]) > 0), keys[0]  # counted in every step's metrics
    return {k: np.concatenate(v) for k, v in seen.items()}


def test_longer_courses_get_proportionally_longer_episodes():
    assert EnvConfig().episode_steps == task.TaskConfig().max_steps == 120  # the paper's single stair
    longest = 0.5 + 3 * 0.40 + 1.0  # 4 steps at the longest tread, the target 1 m past the last riser
    assert FLIGHTS.episode_steps == int(np.ceil(120 * longest / 1.5))
    assert cpu_episode.EpisodeConfig(stairs=stairs.StairsConfig(n_stairs=10, tread=0.4)).episode_steps == 408


def test_treads_and_flights_differ_across_envs_and_episodes_and_stay_out_of_the_observation(drawn):
    seen = draw_episodes(drawn, 5, ("stairs", "tread"))
    treads, flights = seen["tread"], seen["stairs"]
    assert len(np.unique(np.round(treads[:8], 6))) == 8  # across envs
    assert len(np.unique(np.round(treads, 6))) >= 8 * 3  # and episodes
    assert np.all((treads >= 0.22) & (treads <= 0.40))
    assert set(flights.tolist()) == {1, 2, 3, 4}
    # The same start before two different courses: only the goal (where the target is) tells them apart.
    env, _, _, start = drawn
    nominal = env.nominal_physics()
    a = np.asarray(start(jnp.float32(0.22), jnp.int32(1), nominal).obs)
    b = np.asarray(start(jnp.float32(0.40), jnp.int32(4), nominal).obs)
    rest = np.ones(task.OBS_SIZE, bool)
    rest[GOAL] = False
    np.testing.assert_allclose(a[rest], b[rest], atol=1e-6)
    np.testing.assert_allclose(a[GOAL], [0.5 + 1.0, 0.0, 0.1], atol=1e-6)
    np.testing.assert_allclose(b[GOAL], [0.5 + 3 * 0.40 + 1.0, 0.0, 0.4], atol=1e-6)


def test_cpu_training_envs_draw_treads_flights_and_physics_too():
    from train.cpu_envs import CpuEnvPool

    courses = stairs.Courses(heights=(0.05, 0.15), treads=(0.22, 0.40), stairs=(1, 4))
    ep = cpu_episode.EpisodeConfig(stairs=stairs.StairsConfig(n_stairs=4, tread=0.22))
    pool = CpuEnvPool(6, 2, 0, courses, ep, FLIGHTS.episode_steps, PHYSICS)
    try:
        obs = pool.reset()
        out = pool.step(baseline.BaselinePolicy().actions(obs, pool.ep_steps))
    finally:
        pool.close()
    treads, flights = out.metrics["tread"], out.metrics["stairs"]
    assert len(np.unique(np.round(treads, 6))) == 6 and np.all((treads >= 0.22) & (treads <= 0.40))
    assert set(flights.tolist()) <= {1, 2, 3, 4} and len(set(flights.tolist())) > 1
    for name, (lo, hi) in (("friction", PHYSICS.friction), ("payload", PHYSICS.payload)):
        x = out.metrics[name]
        assert len(np.unique(np.round(x, 6))) == 6 and np.all((x >= lo) & (x <= hi))
    goal_x = 0.5 + (flights - 1) * treads + 1.0  # each env's goal sits 1 m past its own last riser
    np.testing.assert_allclose(obs[:, GOAL][:, 0], goal_x, atol=1e-9)
    np.testing.assert_allclose(out.course, np.stack([treads, flights], axis=1))  # no env ended: same courses
    np.testing.assert_allclose(pool.course, out.course)


def test_the_edge_aware_crawl_told_each_episodes_course_steps_as_one_told_that_layout():
    crawl = baseline.EdgeAwareCrawl(stairs_cfg=stairs.StairsConfig(n_stairs=4))
    foot_x = np.linspace(0.1, 1.8, 60)
    for tread, steps in ((0.25, 3), (0.35, 2), (0.3, 1), (0.22, 4)):
        course = (np.full(60, tread), np.full(60, steps))
        alone = baseline.EdgeAwareCrawl(stairs_cfg=stairs.StairsConfig(n_stairs=steps, tread=tread))
        np.testing.assert_allclose(crawl.foot_step(foot_x, course), alone.foot_step(foot_x), atol=1e-12)
        np.testing.assert_allclose(
            crawl.foot_step(jnp.asarray(foot_x), tuple(map(jnp.asarray, course))), alone.foot_step(foot_x), atol=1e-6
        )
    mixed = (np.where(foot_x > 1.0, 0.25, 0.35), np.where(foot_x > 1.0, 3, 2))  # per env, not one layout
    dx, _ = crawl.foot_step(foot_x, mixed)
    assert not np.allclose(dx, crawl.foot_step(foot_x, (np.full(60, 0.35), np.full(60, 2)))[0])


class CourseEcho:
    """A demonstrator whose actions are the course it is told: (tread, steps / 10, 0, 0)."""

    def actions(self, obs, step, course):
        xp = jnp if isinstance(obs, jax.Array) else np
        tread, steps = (xp.asarray(c, dtype=xp.float32) for c in course)
        zero = 0.0 * tread
        return xp.stack([tread, steps / 10.0, zero, zero], axis=1)


@pytest.mark.parametrize("backend", ["mjx", "cpu"])
def test_demonstrations_on_drawn_flights_are_told_each_episodes_course(backend):
    from train import config, learner, trainer

    cfg = config.parse_args(
        [
            "--preset",
            "base",
            "--backend",
            backend,
            "--num-envs",
            "6",
            "--workers",
            "2",
            "--stairs-min",
            "1",
            "--stairs-max",
            "4",
            "--tread-min",
            "0.22",
            "--tread-max",
            "0.4",
            "--hidden",
            "8",
            "--layers",
            "1",
        ]
    )
    parts = learner.build(cfg, with_env=backend == "mjx")
    if backend == "mjx":
        rs = learner.init_state(parts, seed=0)
        course = np.stack([np.asarray(rs.env.info["tread"]), np.asarray(rs.env.info["stairs"])], axis=1)
        filled = learner.make_prefill(parts, CourseEcho(), steps=1)(rs)
    else:
        pool = trainer.start_cpu_envs(cfg, learner.env_config(cfg))
        try:
            obs = pool.reset()
            rs = learner.init_state(parts, seed=0, env_state=jnp.asarray(obs, jnp.float32))
            course = pool.course.copy()
            filled = learner.make_cpu_prefill(parts, pool, CourseEcho(), steps=1)(rs)
        finally:
            pool.close()
    assert len(set(course[:, 1].tolist())) > 1 and len(np.unique(np.round(course[:, 0], 6))) == 6
    stored = np.asarray(parts.replay._unflatten_fn(filled.buffer.data[: cfg.num_envs]).action)
    np.testing.assert_allclose(stored[:, :2], course * [1.0, 0.1], atol=1e-6)


def test_train_flags_set_the_drawn_courses():
    from train import learner

    env_cfg = learner.env_config(TrainConfig(stairs_min=2, stairs_max=4, tread_min=0.25, tread_max=0.35))
    assert env_cfg.stairs.n_stairs == 4 and env_cfg.courses.stairs == (2, 4) and env_cfg.treads == (0.25, 0.35)


def _in_corner(heights, steps, treads):
    return (np.asarray(heights) >= 0.12) & (np.asarray(steps) >= 3) & (np.asarray(treads) >= 0.32)


def test_a_focus_share_draws_more_courses_from_its_corner_in_the_twin_and_mjx():
    """Half the episodes from 12-15 cm x treads 0.32-0.35 m x 3-4 steps: that corner gets
    0.5 + 0.5 x 0.3 x 0.3 x 0.5 = 52.25 % of the courses (4.5 % without a focus), on the twin's NumPy
    draw and the MJX env's alike; no focus share leaves the twin's random stream as it was."""
    base = dict(heights=(0.05, 0.15), treads=(0.25, 0.35), stairs=(1, 4))
    focus = stairs.Courses(
        **base, focus_share=0.5, focus_heights=(0.12, 0.15), focus_treads=(0.32, 0.35), focus_stairs=(3, 4)
    )
    rng = np.random.default_rng(1)
    draws = np.array([focus.draw(rng) for _ in range(2000)])
    assert abs(_in_corner(draws[:, 0], draws[:, 2], draws[:, 1]).mean() - 0.5225) < 0.04
    assert draws[:, 0].min() < 0.07 and draws[:, 1].min() < 0.27  # the rest: the full ranges
    assert set(draws[:, 2].astype(int)) == {1, 2, 3, 4}
    plain, rng, ref = stairs.Courses(**base), np.random.default_rng(3), np.random.default_rng(3)
    assert plain.draw(rng) == (ref.uniform(0.05, 0.15), ref.uniform(0.25, 0.35), ref.integers(1, 5))

    env = StairClimbEnv(
        dataclasses.replace(
            FLIGHTS, focus_share=0.5, focus_height=(0.12, 0.15), focus_tread=(0.32, 0.35), focus_stairs=(3, 4)
        )
    )
    keys = jax.random.split(jax.random.PRNGKey(0), 3 * 1024).reshape(3, 1024, -1)
    h, t, n = jax.jit(jax.vmap(env._draw_course))(*keys)
    assert abs(_in_corner(h, n, t).mean() - 0.5225) < 0.05 and float(h.min()) < 0.07 and float(t.min()) < 0.27
    assert set(np.asarray(n)) == {1, 2, 3, 4}


def test_focus_flags_reach_the_training_courses():
    from train import learner

    cfg = TrainConfig(stairs_min=1, stairs_max=4, focus_share=0.3, focus_height_min=0.1, focus_stairs_min=2)
    courses = learner.env_config(cfg).courses
    assert (courses.focus_share, courses.focus) == (0.3, ((0.1, 0.15), (0.3, 0.3), (2, 4)))  # treads: all of them
    cfg = dataclasses.replace(cfg, tread_min=0.25, tread_max=0.35, focus_tread_min=0.32)
    assert learner.env_config(cfg).courses.focus[1] == (0.32, 0.35)  # the max clipped to --tread-max
    assert learner.env_config(TrainConfig(stairs_max=4)).courses.focus_share == 0.0


@pytest.mark.parametrize(
    "args, words",
    [
        (["--focus-share", "1.5"], "focus-share"),
        (["--stairs-max", "4", "--focus-share", "0.3", "--focus-stairs-max", "5"], "--focus-stairs"),
        (["--stairs-max", "4", "--focus-share", "0.3", "--focus-height-min", "0.02"], "focus-height"),
        (
            [
                "--stairs-max",
                "4",
                "--tread-min",
                "0.25",
                "--focus-share",
                "0.3",
                "--focus-tread-min",
                "0.33",
                "--focus-tread-max",
                "0.32",
            ],
            "focus-tread",
        ),
        (["--stairs-max", "4", "--focus-share", "0.3", "--focus-tread-min", "0.32"], "focus-tread"),
        (["--stairs-min", "0"], "stairs-min"),
        (["--stairs-min", "3", "--stairs-max", "2"], "stairs-min"),
        (["--stairs-max", "11"], "stairs-max"),
        (["--tread-min", "0.1"], "tread-min"),
        (["--tread-min", "0.35", "--tread-max", "0.3"], "tread-min"),
        (["--tread-max", "nan"], "tread-max"),
    ],
)
def test_bad_course_ranges_exit_2_with_one_line(args, words, tmp_path, capsys):
    expect_one_line_exit_2(["--preset", "base", *args, "--out", str(tmp_path / "run")], words, capsys)


@pytest.mark.parametrize(
    "tool, args",
    [
        ("eval.run", ["--stairs", "11"]),
        ("eval.run", ["--tread", "0.1"]),
        ("eval.sweep", ["--stairs", "1,0"]),
        ("eval.sweep", ["--stairs", "two"]),
        ("eval.run", ["--friction", "0"]),
        ("eval.run", ["--payload", "11"]),
        ("eval.sweep", ["--frictions", "0.5,4"]),
        ("eval.sweep", ["--frictions", "slippery"]),
        ("eval.sweep", ["--stairs", "1,2", "--frictions", "0.5,1"]),
        ("eval.run", ["--pitch-gain", "2"]),
        ("eval.sweep", ["--max-pitch", "-0.1"]),
        ("eval.run", ["--policy", "sac", "--pitch-gain", "0.5"]),
        ("eval.table4", ["--stand-height", "0.1"]),
        ("eval.run", ["--policy", "sac", "--stand-height", "0.25"]),  # a policy file runs on the gait it records
    ],
)
def test_eval_tools_refuse_bad_flights_physics_and_gaits_with_one_line(tool, args):
    res = subprocess.run(
        [sys.executable, "-m", tool, "--policy", "baseline", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert [a for a in args if a.startswith("--")][-1] in res.stderr  # the line names the flag at fault


def test_a_flight_runs_the_same_in_the_cpu_twin_and_mjx():
    """3 x 13 cm on the pitched gait that lowers the trunk on the flight (a level trunk falls from such
    flights), on both backends."""
    layout = stairs.StairsConfig(n_stairs=3, tread=0.3)
    pol = baseline.EdgeAwareCrawl(stairs_cfg=layout, step_cfg=gait.StableStepConfig(pitch_gain=0.7, stand_drop=0.3))
    heights = np.array([0.13])
    cpu = sweep.sweep_cpu(pol, heights, episodes=2, seed=1, base=cpu_episode.EpisodeConfig(stairs=layout))
    mjx = sweep.sweep_mjx(pol, heights, episodes=2, seed=1, base=cpu_episode.EpisodeConfig(stairs=layout))
    assert cpu[0]["success_rate"] == mjx[0]["success_rate"] == 1.0  # all three steps, to a target at x = 2.1 m
    assert mjx[0]["mean_steps"] == pytest.approx(cpu[0]["mean_steps"], abs=2)


def test_a_pitched_trunk_climbs_the_flight_a_level_one_falls_from():
    """2 x 15 cm at a tread of 0.25 m: with the front feet two risers above the rear ones, a level trunk
    asks the rear legs for more than their reach (the edge-aware crawl falls); pitched with the feet's
    slope (`gait.feet_pitch`), the same crawl climbs."""
    layout = stairs.StairsConfig(n_stairs=2, tread=0.25)
    cfg = cpu_episode.EpisodeConfig(height=0.15, stairs=layout)
    results = {}
    for name, step in (("level", gait.StableStepConfig()), ("pitched", gait.StableStepConfig(pitch_gain=0.7))):
        crawl = baseline.EdgeAwareCrawl(stairs_cfg=layout, step_cfg=step)  # runs on its own gait
        results[name] = cpu_episode.run_episodes(crawl, cpu_episode.Scene(layout), cfg, [0, 1], batch=2)
    assert all(r["fell"] for r in results["level"]), results["level"]
    assert all(r["success"] for r in results["pitched"]), results["pitched"]


def test_a_lower_trunk_climbs_the_tall_flight_the_nominal_one_falls_from():
    """3 x 15 cm at a tread of 0.3 m, pitched: at the nominal 0.27 m the rear legs still run out of reach
    on the lower steps (the edge-aware crawl falls); with the trunk at 0.23 m over the feet
    (`StableStepConfig.stand_height`), or lowered only where the front feet stand higher
    (`stand_drop`, `gait.stand_z`), the same crawl climbs."""
    layout = stairs.StairsConfig(n_stairs=3, tread=0.3)
    cfg = cpu_episode.EpisodeConfig(height=0.15, stairs=layout)
    results = {}
    for name, kw in (("nominal", {}), ("low", {"stand_height": 0.23}), ("dropping", {"stand_drop": 0.3})):
        step = gait.StableStepConfig(pitch_gain=0.7, **kw)
        crawl = baseline.EdgeAwareCrawl(stairs_cfg=layout, step_cfg=step)
        results[name] = cpu_episode.run_episodes(crawl, cpu_episode.Scene(layout), cfg, [0, 2], batch=2)
    assert all(r["fell"] for r in results["nominal"]), results["nominal"]
    assert all(r["success"] for r in results["low"]), results["low"]
    assert all(r["success"] for r in results["dropping"]), results["dropping"]


def test_the_sweep_draws_a_heat_map_over_height_and_flight_length(tmp_path):
    rows = run_sweep_cli(
        tmp_path,
        "--compare",
        "",
        "--heights",
        "0.06,0.12",
        "--stairs",
        "1,2",
        "--episodes",
        "1",
        "--workers",
        "2",
        timeout=600,
    )
    assert [tuple(r[1:3]) for r in rows] == [("0.06", "1"), ("0.12", "1"), ("0.06", "2"), ("0.12", "2")]


# --- physics drawn per episode ------------------------------------------------------------------


def test_friction_and_payload_differ_across_envs_and_episodes_and_only_the_com_sees_the_payload(drawn):
    seen = draw_episodes(drawn, 7, ("friction", "payload"))
    f, p = seen["friction"], seen["payload"]
    assert len(np.unique(np.round(f, 6))) >= 8 * 3 and np.all((f >= 0.4) & (f <= 1.2))
    assert len(np.unique(np.round(p, 6))) >= 8 * 3 and np.all((p >= 0.0) & (p <= 4.0))
    # The episode's model carries them; the observation has no slot for either: the same start with other
    # physics gives the same observation, but for the whole-body CoM, which the payload really moves.
    env, _, _, start = drawn
    ph = {"friction": jnp.float32(0.5), "payload": jnp.float32(3.0)}
    m = env.episode_model(ph)
    ids = env.ids
    assert float(m.geom_friction[ids.foot_geoms[0], 0]) == pytest.approx(0.5)
    assert float(m.geom_friction[ids.floor_geom, 0]) == pytest.approx(0.5)
    assert float(m.body_mass[ids.trunk_body]) == pytest.approx(env.mj_model.body_mass[ids.trunk_body] + 3.0)
    course = jnp.float32(0.3), jnp.int32(1)
    a = np.asarray(start(*course, env.nominal_physics()).obs)
    b = np.asarray(start(*course, {"friction": jnp.float32(0.5), "payload": jnp.float32(0.0)}).obs)
    c = np.asarray(start(*course, ph).obs)
    forces, com = task.obs_slice("foot_forces"), task.obs_slice("com")
    np.testing.assert_allclose(a[: forces.start], b[: forces.start], atol=1e-6)  # positions: the same
    np.testing.assert_allclose(a[forces], b[forces], atol=0.01)  # measured forces: what friction moves, a little
    rest = np.ones(task.OBS_SIZE, bool)
    rest[com] = False
    rest[forces] = False
    np.testing.assert_allclose(a[rest], c[rest], atol=1e-5)
    assert np.abs(a[com] - c[com]).max() > 1e-4


def test_cpu_twin_physics_matches_mjx_for_a_heavy_slippery_episode(drawn):
    # One stable step with a 4 kg payload and friction 0.5 in both twins, on one 10 cm stair of tread 0.3 m:
    # the same feet and CoM.
    layout = stairs.StairsConfig()
    env, _, _, start = drawn
    s = start(jnp.float32(layout.tread), jnp.int32(1), {"friction": jnp.float32(0.5), "payload": jnp.float32(4.0)})
    action = jnp.array([0.3, 0.2, 0.0, 0.1])
    out = jax.jit(env.step)(s, action)
    tasks = cpu_episode.CpuTasks(cpu_episode.Scene(layout), cpu_episode.EpisodeConfig(stairs=layout), 2)
    o0 = tasks.reset(0, 0.1, physics=(0.5, 4.0))
    tasks.reset(1, 0.1)  # a nominal env beside it keeps its own model
    np.testing.assert_allclose(o0, np.asarray(s.obs), atol=2e-3)
    res = tasks.step(np.stack([np.asarray(action)] * 2))
    np.testing.assert_allclose(res.obs[0], np.asarray(out.obs), atol=0.01)
    assert tasks.models[1] is tasks.scene.model and tasks.models[0] is not tasks.scene.model
    assert tasks.models[0].body_mass[tasks.scene.ids.trunk_body] == pytest.approx(
        tasks.scene.model.body_mass[tasks.scene.ids.trunk_body] + 4.0
    )


@pytest.mark.parametrize(
    "args, words",
    [
        (["--friction-min", "0.01"], "friction-min"),
        (["--friction-min", "1.2", "--friction-max", "0.8"], "friction-min"),
        (["--payload-max", "20"], "payload-max"),
        (["--payload-min", "-1"], "payload-min"),
        (["--start-xy-noise", "1"], "start-xy-noise"),
    ],
)
def test_bad_physics_ranges_exit_2_with_one_line(args, words, tmp_path, capsys):
    expect_one_line_exit_2([*args, "--out", str(tmp_path / "run")], words, capsys)


def test_physics_flags_reach_the_env_and_are_off_by_default():
    from train import learner

    assert not learner.env_config(TrainConfig()).physics.randomised
    cfg = learner.env_config(TrainConfig(friction_min=0.5, friction_max=1.0, payload_max=3.0))
    assert cfg.physics == stairs.Physics(friction=(0.5, 1.0), payload=(0.0, 3.0))


def test_a_flight_in_a_scene_with_more_boxes_runs_as_in_a_scene_of_its_own_length():
    """The boxes a flight leaves unused are out of reach: no doubled contacts on its top platform."""
    runs = []
    for n_boxes in (2, 4):
        layout = stairs.StairsConfig(n_stairs=n_boxes, tread=0.3)
        tasks = cpu_episode.CpuTasks(cpu_episode.Scene(layout), cpu_episode.EpisodeConfig(stairs=layout), 1)
        obs = tasks.reset(0, 0.10, tread=0.3, steps=2)
        crawl = baseline.EdgeAwareCrawl(stairs_cfg=stairs.StairsConfig(n_stairs=2, tread=0.3))
        traj = [obs]
        for k in range(30):  # past the first riser: the front feet reach the second step
            obs = tasks.step(crawl.act(obs, k)[None]).obs[0]
            traj.append(obs)
        runs.append(np.array(traj))
    assert runs[0][-1][task.obs_slice("com")][0] > 0.5
    np.testing.assert_allclose(runs[0], runs[1], atol=1e-9)


@pytest.mark.parametrize("bonus", task.STAIR_BONUSES)
def test_eq6_pays_each_stair_of_a_flight_once_or_only_the_top(bonus):
    """Feet placed on a 3-step flight (tread 0.3, 10 cm): flat ground, on step 1, on step 2, back on
    step 1, on the top platform (steps 10, 20, 30, 40, 50)."""
    cfg = task.TaskConfig(stair_bonus=bonus)
    layout = stairs.StairsConfig(n_stairs=4, tread=0.3)
    edges = stairs.flight_edges(0.1, 0.3, layout, 3)
    goal = stairs.goal_position(0.1, layout, 0.3, 3)

    def feet_at(x, z):
        return np.array([[x + 0.05, 0.1, z], [x + 0.05, -0.1, z], [x, 0.1, z], [x, -0.1, z]])

    places = [(0.3, 0.02), (0.6, 0.12), (0.9, 0.22), (0.6, 0.12), (1.3, 0.32)]
    passed, paid, tops = 0, [], []
    for k, (x, z) in enumerate(places, start=1):
        com = np.array([x, 0.0, z + 0.25])
        v = task.judge_step(com, com, feet_at(x, z), goal, False, True, passed, 0.0, 10 * k, edges, cfg)
        passed = int(v.passed)
        paid.append(round(float(v.terms.stair), 6))
        tops.append(passed)
    assert tops == [0, 1, 2, 2, 3]
    if bonus == "each":
        np.testing.assert_allclose(paid, [0.0, 200 / 20, 200 / 30, 0.0, 200 / 50], atol=1e-5)
    elif bonus == "rate":  # stair k at step s pays 200 k / s
        np.testing.assert_allclose(paid, [0.0, 200 / 20, 2 * 200 / 30, 0.0, 3 * 200 / 50], atol=1e-5)
    else:
        np.testing.assert_allclose(paid, [0.0, 0.0, 0.0, 0.0, 200 / 50], atol=1e-5)
    with pytest.raises(ValueError, match="stair_bonus"):
        task.TaskConfig(stair_bonus="all")


def test_the_stair_bonus_flag_reaches_the_training_task():
    from train import learner

    assert learner.env_config(TrainConfig()).task.stair_bonus == "each"
    assert learner.env_config(TrainConfig(stair_bonus="rate")).task.stair_bonus == "rate"


# --- footholds: where each foot last stood --------------------------------------------------------

HOLDS, FEET = task.obs_slice("footholds"), task.obs_slice("feet")


def _feet(obs):
    return np.asarray(obs)[..., FEET].reshape(np.shape(obs)[:-1] + (4, 3))


def _holds(obs):
    return np.asarray(obs)[..., HOLDS].reshape(np.shape(obs)[:-1] + (4, 3))


def test_update_footholds_moves_only_the_swung_foot_in_numpy_and_jax():
    holds = np.arange(24.0).reshape(2, 4, 3)
    before = -np.arange(24.0).reshape(2, 4, 3)
    leg = np.array([2, 0])
    for xp in (np, jnp):
        out = np.asarray(task.update_footholds(xp.asarray(holds), xp.asarray(before), xp.asarray(leg)))
        np.testing.assert_array_equal(out[0, 2], before[0, 2])
        np.testing.assert_array_equal(out[1, 0], before[1, 0])
        keep = np.ones((2, 4), bool)
        keep[0, 2] = keep[1, 0] = False
        np.testing.assert_array_equal(out[keep], holds[keep])


def test_the_footholds_remember_where_each_swung_foot_stood_and_start_afresh_in_the_twin_and_mjx():
    """With `TaskConfig.footholds` the observation goes on with each foot's previous foothold: the swung
    foot's becomes where it stood when the macro-step began, the others' stay, and a new episode starts with
    each foot's own tip; the body frame gives them relative to the CoM; without it, the observation of
    earlier versions."""
    on = task.TaskConfig(footholds=True)
    legs = (2, 0)
    actions = np.array([task.step_to_action(leg, 0.08, 0.0, 0.1, gait.StableStepConfig()) for leg in legs])

    def check_step(prev, nxt, leg):
        moved = np.arange(4) == leg
        np.testing.assert_allclose(_holds(nxt)[moved], _feet(prev)[moved], atol=1e-6)
        np.testing.assert_allclose(_holds(nxt)[~moved], _holds(prev)[~moved], atol=1e-6)
        assert np.abs(_feet(nxt)[leg, 0] - _feet(prev)[leg, 0]) > 0.03  # the foot did move on

    tasks = cpu_episode.CpuTasks(cpu_episode.Scene(stairs.StairsConfig()), cpu_episode.EpisodeConfig(task=on), 1)
    obs = tasks.reset(0, 0.1)
    assert obs.shape == (task.OBS_SIZE_FOOTHOLDS,) and np.allclose(_holds(obs), _feet(obs))
    for leg, a in zip(legs, actions):
        nxt = tasks.step(a[None]).obs[0]
        check_step(obs, nxt, leg)
        obs = nxt
    again = tasks.reset(0, 0.1)
    np.testing.assert_allclose(_holds(again), _feet(again))
    plain = cpu_episode.CpuTasks(cpu_episode.Scene(stairs.StairsConfig()), cpu_episode.EpisodeConfig(), 1).reset(0, 0.1)
    np.testing.assert_allclose(plain, again[: task.OBS_SIZE])
    body = task.policy_input(obs, "body", 0.5)
    np.testing.assert_allclose(body[HOLDS], (_holds(obs) - obs[task.obs_slice("com")]).ravel())
    np.testing.assert_allclose(body[: task.OBS_SIZE], task.policy_input(obs[: task.OBS_SIZE], "body", 0.5))

    env = StairClimbEnv(EnvConfig(task=on))
    assert env.observation_size == task.OBS_SIZE_FOOTHOLDS
    w = wrap_for_training(env, episode_length=2)
    state = jax.jit(w.reset)(jax.random.split(jax.random.PRNGKey(0), 2))
    np.testing.assert_allclose(_holds(state.obs), _feet(state.obs))
    step = jax.jit(w.step)
    for leg, a in zip(legs, actions):
        nxt = step(state, jnp.tile(jnp.asarray(a, jnp.float32), (2, 1)))
        if leg == legs[0]:
            for i in range(2):
                check_step(state.obs[i], nxt.obs[i], leg)
        state = nxt
    assert np.all(np.asarray(state.info["finished"]["done"]) > 0)  # episode_length 2: new episodes
    np.testing.assert_allclose(_holds(state.obs), _feet(state.obs), atol=1e-6)  # their footholds afresh


# --- the course, for the critic alone ---------------------------------------------------------------

PRIV = slice(task.OBS_SIZE, task.OBS_SIZE + task.PRIVILEGED_SIZE)


def test_the_critics_course_reads_each_foots_riser_and_tread_in_numpy_and_jax():
    """Two stairs of 10 cm at 0.3 m in a layout of four: the unused risers count for nothing."""
    layout = stairs.StairsConfig(n_stairs=4, tread=0.3)
    for xp, f in ((np, np.float64), (jnp, jnp.float32)):
        edges = stairs.flight_edges(f(0.1), f(0.3), layout, xp.asarray(2))
        r0, r1 = float(edges.riser_x[0]), float(edges.riser_x[1])
        feet = xp.asarray(
            [[r0 + 0.05, 0.1, 0.12], [r1 + 0.02, -0.1, 0.21], [r0 - 0.1, 0.1, 0.02], [r1 + 0.7, 0.0, 0.2]], f
        )
        com = xp.asarray([r0 - 0.01, 0.0, 0.3], f)
        got = np.asarray(task.privileged_observation(com, feet, edges, f(0.1), f(0.3), xp.asarray(2), f(0.8), f(1.5)))
        want = [0.05, 0.02, -0.1, task.EDGE_CLIP, 0.02, 0.01, 0.02, 0.0, 0.1, 0.3, 2.0, 0.8, 1.5, 2.0]
        np.testing.assert_allclose(got, want, atol=1e-6)
        assert got.shape == (task.PRIVILEGED_SIZE,)


def test_the_twin_and_mjx_give_the_critic_the_same_course_after_the_blind_observation():
    on = task.TaskConfig(privileged=True)
    width = task.obs_size(False, True)
    assert width == task.OBS_SIZE + task.PRIVILEGED_SIZE
    layout = stairs.StairsConfig(n_stairs=4)
    tasks = cpu_episode.CpuTasks(cpu_episode.Scene(layout), cpu_episode.EpisodeConfig(stairs=layout, task=on), 1)
    cpu = tasks.reset(0, 0.12, tread=0.25, steps=3, physics=(0.7, 0.0))
    plain = cpu_episode.CpuTasks(cpu_episode.Scene(layout), cpu_episode.EpisodeConfig(stairs=layout), 1)
    np.testing.assert_allclose(cpu[: task.OBS_SIZE], plain.reset(0, 0.12, tread=0.25, steps=3, physics=(0.7, 0.0)))
    assert cpu.shape == (width,)
    riser = float(stairs.flight_edges(0.12, 0.25, layout, 3).riser_x[0])
    rear = np.clip(_feet(cpu)[:, 0] - riser, -task.EDGE_CLIP, task.EDGE_CLIP)  # all four before the first riser,
    np.testing.assert_allclose(cpu[PRIV][:4], rear)
    np.testing.assert_allclose(cpu[PRIV][4:8], _feet(cpu)[:, 2])  # on the floor
    np.testing.assert_allclose(cpu[PRIV][8:], [0.12, 0.25, 3, 0.7, 0.0, 3])  # the course; 3 risers ahead

    env = StairClimbEnv(EnvConfig(stairs=layout, task=on))
    assert env.observation_size == width
    course = {"height": 0.12, "tread": 0.25, "stairs": 3, "friction": 0.7, "payload": 0.0}
    mjx_obs, _, _ = env._observe(env._data0, {k: jnp.asarray(v) for k, v in course.items()})  # the same standing pose
    np.testing.assert_allclose(np.asarray(mjx_obs), cpu, atol=2e-3)
