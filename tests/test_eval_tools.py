"""eval.sweep (MJX and CPU backends agree), eval.table4, eval.render."""

import contextlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from eval import baseline, sweep, table4
from jaxstep import cpu_episode
from eval.run import load_policy
from models import stairs
from tests.test_train import ROOT


def test_sweep_backends_agree_for_the_scripted_baseline_on_set_physics():
    heights = np.array([0.07, 0.15])
    pol = baseline.BaselinePolicy()
    base = cpu_episode.EpisodeConfig(friction=0.7, payload=3.0)  # less friction, a heavier trunk: slower than nominal
    cpu = sweep.sweep_cpu(pol, heights, episodes=2, seed=3, base=base)
    mjx = sweep.sweep_mjx(pol, heights, episodes=2, seed=3, base=base)
    key = [(r["height"], r["friction"], r["payload"], r["success_rate"], r["falls"]) for r in cpu]
    assert key == [(r["height"], r["friction"], r["payload"], r["success_rate"], r["falls"]) for r in mjx]
    assert cpu[0]["success_rate"] == 1.0 and cpu[1]["success_rate"] == 0.0  # both outcomes are exercised
    assert mjx[0]["mean_steps"] == pytest.approx(cpu[0]["mean_steps"], abs=2)
    nominal = sweep.sweep_cpu(pol, heights[:1], episodes=2, seed=3, base=cpu_episode.EpisodeConfig())
    assert nominal[0]["mean_steps"] < cpu[0]["mean_steps"] - 4  # the set physics are in the episodes


def test_a_slippery_stair_makes_the_crawl_fall_where_it_climbs_on_the_nominal_one():
    pol, h = baseline.BaselinePolicy(), np.array([0.07])
    slippery = sweep.sweep_cpu(pol, h, episodes=2, seed=0, base=cpu_episode.EpisodeConfig(friction=0.3))
    nominal = sweep.sweep_cpu(pol, h, episodes=2, seed=0, base=cpu_episode.EpisodeConfig())
    assert (slippery[0]["friction"], slippery[0]["falls"]) == (0.3, 2)
    assert (nominal[0]["friction"], nominal[0]["success_rate"]) == (stairs.NOMINAL_FRICTION, 1.0)


def test_edge_aware_crawl_acts_the_same_in_numpy_and_in_jit():
    import jax
    import jax.numpy as jnp

    pol = baseline.EdgeAwareCrawl()
    obs = np.random.default_rng(0).uniform(-0.2, 0.9, size=(64, 22))
    jitted = jax.jit(pol.actions)
    for step in range(4):
        np.testing.assert_allclose(
            np.asarray(jitted(jnp.asarray(obs, jnp.float32), step)), pol.actions(obs, step), atol=1e-5
        )
        assert np.allclose(pol.act(obs[0], step), pol.actions(obs, step)[0])


def test_edge_aware_crawl_climbs_the_stair_the_fixed_crawl_falls_from():
    cfg = cpu_episode.EpisodeConfig(height=0.15)
    scene = cpu_episode.Scene(cfg.stairs)
    edge = cpu_episode.run_episode(baseline.EdgeAwareCrawl(), scene, cfg, seed=0)
    fixed = cpu_episode.run_episode(baseline.BaselinePolicy(), scene, cfg, seed=0)
    assert edge["success"] and not edge["fell"]
    assert fixed["fell"] and not fixed["success"]


def test_edge_aware_crossing_step_puts_the_riser_under_the_apex():
    pol = baseline.EdgeAwareCrawl()
    riser = pol.stairs_cfg.riser_x
    dx, h = pol.foot_step(np.array([riser - 0.09, riser - 0.5, riser + 0.2]))
    assert np.isclose(dx[0], 0.18) and h[0] == pol.step_cfg.h_range[1]  # apex over the riser
    assert riser - 0.09 + dx[0] >= riser + pol.clearance  # lands past the edge
    assert np.allclose(dx[1:], 0.10) and np.allclose(h[1:], 0.10)  # far before it, and past the last riser


def test_sweep_rejects_an_unknown_compare_policy(capsys):
    assert sweep.main(["--policy", "baseline", "--compare", "edge-aware,nope", "--heights", "0.07"]) != 0
    assert "--compare" in capsys.readouterr().err


def run_sweep_cli(out, *args, timeout=300) -> list[list[str]]:
    """`python -m eval.sweep --policy baseline --backend cpu --out OUT ARGS...`: checks its exit status,
    header and plot; returns the rows of sweep.csv, split at the commas."""
    res = subprocess.run(
        [sys.executable, "-m", "eval.sweep", "--policy", "baseline", "--backend", "cpu", "--out", str(out), *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert res.returncode == 0, res.stderr
    lines = (out / "sweep.csv").read_text().splitlines()
    assert lines[0] == (
        "policy,height,stairs,tread,friction,payload,pitch_gain,max_pitch,stand_height,stand_drop,"
        "edge_nz,episodes,success_rate,falls,mean_steps"
    )
    assert (out / "sweep.png").stat().st_size > 0
    return [r.split(",") for r in lines[1:]]


def test_sweep_cli_writes_csv_and_plot(tmp_path):
    rows = run_sweep_cli(tmp_path, "--heights", "0.07", "--episodes", "1")
    assert [r[:12] for r in rows] == [
        ["baseline", "0.07", "1", "0.3", "1.0", "0.0", "0.0", "0.35", "0.27", "0.0", "0.0", "1"],
        ["edge-aware", "0.07", "1", "0.3", "1.0", "0.0", "0.0", "0.35", "0.27", "0.0", "0.0", "1"],
    ]


def test_the_sweep_records_the_gait_the_crawls_ran_on(tmp_path):
    rows = run_sweep_cli(
        tmp_path,
        "--compare",
        "",
        "--heights",
        "0.07",
        "--episodes",
        "1",
        "--pitch-gain",
        "0.5",
        "--stand-height",
        "0.25",
        "--stand-drop",
        "0.2",
        "--edge-nz",
        "0.9",
    )
    assert [r[6:11] for r in rows] == [["0.5", "0.35", "0.25", "0.2", "0.9"]]


def test_the_sweep_draws_a_heat_map_over_height_and_friction(tmp_path):
    rows = run_sweep_cli(
        tmp_path, "--compare", "", "--heights", "0.07", "--frictions", "0.3,1.0", "--payload", "1", "--episodes", "1"
    )
    assert [r[:6] for r in rows] == [
        ["baseline", "0.07", "1", "0.3", "0.3", "1.0"],
        ["baseline", "0.07", "1", "0.3", "1.0", "1.0"],
    ]


@pytest.mark.parametrize("text", ["0.2:0.1:0.01", "a,b", "0.1:0.3:0.1", "-0.1"])
def test_sweep_rejects_bad_heights(text):
    with pytest.raises(ValueError, match="--heights"):
        sweep.parse_heights(text)


def test_table4_rows_default_to_the_shipped_policy_beside_both_crawls(tmp_path):
    out = tmp_path / "t4.json"
    assert table4.main(["--episodes", "1", "--workers", "1", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert [(r["policy"], r["height"]) for r in rows] == [
        (name, h) for name in ("sac", "baseline", "edge-aware") for h in (0.07, 0.10, 0.13)
    ]
    assert all(
        set(r)
        == {
            "policy",
            "height",
            "pitch_gain",
            "max_pitch",
            "stand_height",
            "stand_drop",
            "edge_nz",
            "episodes",
            "success_rate",
            "falls",
            "mean_steps",
        }
        for r in rows
    )
    shipped = load_policy("sac").step_cfg  # the crawls run on the policy's gait beside it, and say so
    assert all(
        (r["pitch_gain"], r["max_pitch"], r["stand_height"], r["stand_drop"], r["edge_nz"])
        == (shipped.pitch_gain, shipped.max_pitch, shipped.stand_height, shipped.stand_drop, shipped.edge_nz)
        for r in rows
    )


def test_table4_names_a_policy_file_by_its_stem(tmp_path):
    out, other = tmp_path / "t4.json", ROOT / "docs" / "results" / "flights_pitch_2026-12-15" / "policy_370k.npz"
    assert (
        table4.main(["--policy", str(other), "--compare", "", "--episodes", "1", "--workers", "1", "--json", str(out)])
        == 0
    )
    assert [r["policy"] for r in json.loads(out.read_text())] == ["policy_370k"] * 3


def test_the_shipped_policy_loads_without_jax_and_records_how_it_was_trained():
    from eval.run import SHIPPED, load_policy

    assert SHIPPED.is_file()
    pol = load_policy("sac")
    cfg = pol.header["train_config"]
    assert cfg["backend"] in ("cpu", "mjx", "auto") and cfg["height_min"] <= 0.05 and cfg["height_max"] >= 0.15
    code = (
        "import sys; sys.modules['jax'] = None\nfrom eval.run import load_policy\n"
        "import numpy as np\nprint(load_policy('sac').act(np.zeros(22)).shape)"
    )
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.stdout.strip() == "(4,)", res.stderr


def test_render_writes_frames(tmp_path):
    import mujoco

    try:
        mujoco.Renderer(stairs.build_model(), 32, 32).close()
    except Exception as e:  # no OpenGL backend on this machine
        pytest.skip(f"no offscreen OpenGL: {e}")
    res = subprocess.run(
        [sys.executable, "-m", "eval.render", "--height", "0.07", "--every", "200", "--out", str(tmp_path / "frames")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
    )
    assert res.returncode == 0, res.stderr
    frames = sorted((tmp_path / "frames").glob("frame_*.png"))
    assert len(frames) >= 5


@pytest.mark.parametrize("args", [["--size", "10x10"], ["--size", "wide"], ["--speed", "0"]])
def test_render_refuses_bad_sizes_and_speeds_with_one_line(args):
    res = subprocess.run(
        [sys.executable, "-m", "eval.render", *args, "--out", "unused.gif"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and args[0] in lines[0], res.stderr


def test_select_compares_policy_files_over_a_grid_and_names_the_best(tmp_path):
    from eval import select

    files = [
        str(ROOT / "models" / "sac_policy.npz"),
        str(ROOT / "docs" / "results" / "flights_pitch_2026-12-15" / "policy_370k.npz"),
    ]
    out = tmp_path / "select.json"
    assert (
        select.main(
            [
                "--policies",
                *files,
                "--out",
                str(out),
                "--heights",
                "0.05,0.10",
                "--stairs",
                "1,2",
                "--treads",
                "0.3,0.35",
                "--episodes",
                "1",
                "--workers",
                "1",
                "--progress",
                "false",
                "--plot",
                str(tmp_path / "select.png"),
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    assert (tmp_path / "select.png").stat().st_size > 0
    rows = data["policies"]
    assert [r["policy"] for r in rows] == files
    assert all(set(r["by_stairs"]) == {"1", "2"} for r in rows)
    assert [(c["stairs"], c["tread"], c["height"]) for c in rows[0]["cells"]] == [  # a single stair has no tread
        (1, 0.3, 0.05),
        (1, 0.3, 0.10),
        (2, 0.3, 0.05),
        (2, 0.3, 0.10),
        (2, 0.35, 0.05),
        (2, 0.35, 0.10),
    ]
    means = [r["mean_success"] for r in rows]
    assert means == [np.mean([c["success_rate"] for c in r["cells"]]) for r in rows]
    assert data["best"] == (files[0] if means[0] > means[1] else files[1])  # ties go to the later checkpoint
    assert data["single_floor"] == 0.0
    assert data["single_heights"] == [0.05, 0.10]


def test_select_single_heights_add_single_stairs_to_the_floor_not_to_the_mean(tmp_path):
    from eval import select

    out = tmp_path / "select.json"
    assert (
        select.main(
            [
                "--policies",
                str(ROOT / "models" / "sac_policy.npz"),
                "--out",
                str(out),
                "--heights",
                "0.05",
                "--stairs",
                "1,2",
                "--treads",
                "0.3",
                "--single-heights",
                "0.05:0.07:0.01",
                "--episodes",
                "1",
                "--workers",
                "1",
                "--progress",
                "false",
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    cells = data["policies"][0]["cells"]
    assert [(c["stairs"], c["height"], c.get("extra", False)) for c in cells] == [  # 0.05 m is in the grid already
        (1, 0.05, False),
        (2, 0.05, False),
        (1, 0.06, True),
        (1, 0.07, True),
    ]
    assert data["policies"][0]["mean_success"] == np.mean([c["success_rate"] for c in cells[:2]])
    assert data["single_heights"] == [0.05, 0.06, 0.07]
    rows = [
        {
            "mean_success": 0.9,
            "cells": [{**c, "success_rate": 1.0} for c in cells[:3]] + [{**cells[3], "success_rate": 0.0}],
        },
        {"mean_success": 0.5, "cells": [{**c, "success_rate": 1.0} for c in cells]},
    ]
    assert select.pick(rows, 0.95) == 1  # an extra single stair below the floor rules the better mean out


def test_select_heat_map_puts_each_flight_in_its_treads_panel_and_single_stairs_in_every_panel(tmp_path):
    from eval import select

    cells = [
        {"stairs": 1, "height": 0.05, "tread": 0.25, "success_rate": 1.0},
        {"stairs": 2, "height": 0.05, "tread": 0.25, "success_rate": 0.5},
        {"stairs": 2, "height": 0.05, "tread": 0.35, "success_rate": 0.25},
        {"stairs": 1, "height": 0.06, "tread": 0.25, "success_rate": 0.0, "extra": True},
    ]
    data = {
        "episodes": 4,
        "seed": 0,
        "best": "b.npz",
        "policies": [{"policy": "a.npz", "cells": cells[:1]}, {"policy": "b.npz", "cells": cells}],
    }
    rows = select.heat_rows(data)  # the best policy's
    assert [(r["policy"], r["stairs"], r["height"], r["success_rate"]) for r in rows] == [
        ("tread 0.25 m", 1, 0.05, 1.0),
        ("tread 0.25 m", 2, 0.05, 0.5),
        ("tread 0.35 m", 1, 0.05, 1.0),
        ("tread 0.35 m", 2, 0.05, 0.25),
    ]  # the extra single stair is left out
    assert [r["policy"] for r in select.heat_rows(data, "a.npz")] == ["tread 0.25 m"]
    with pytest.raises(ValueError, match="c.npz"):
        select.heat_rows(data, "c.npz")
    src, png = tmp_path / "select.json", tmp_path / "select.png"
    src.write_text(json.dumps(data))
    assert select.main(["--out", str(src), "--replot", "--plot", str(png)]) == 0
    select.plot(data, tmp_path / "a.png", "a.npz")
    import matplotlib.image

    two, one = matplotlib.image.imread(png), matplotlib.image.imread(tmp_path / "a.png")
    assert two.shape[1] > 1.3 * one.shape[1]  # a panel per tread (and one colour bar)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--out", "nowhere.json", "--replot", "--plot", "unused.png"], "nowhere.json"),
        (["--out", "unused.json", "--replot"], "--plot"),
    ],
)
def test_select_replot_refuses_a_missing_file_or_plot_with_one_line(args, words):
    res = subprocess.run(
        [sys.executable, "-m", "eval.select", *args], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and words in lines[0], res.stderr


def _row(mean, singles):
    cells = [{"stairs": 1, "height": 0.05 * (i + 1), "tread": 0.3, "success_rate": r} for i, r in enumerate(singles)]
    return {"mean_success": mean, "cells": cells + [{"stairs": 2, "height": 0.1, "tread": 0.3, "success_rate": 0.0}]}


def test_select_single_floor_passes_over_a_better_mean_that_drops_a_single_stair():
    from eval import select

    rows = [_row(0.5, [1.0, 0.96]), _row(0.7, [0.89, 1.0]), _row(0.6, [0.95, 0.97]), _row(0.6, [1.0, 1.0])]
    assert select.pick(rows) == 1  # no floor: the highest mean
    assert select.pick(rows, 0.95) == 3  # rows 2 and 3 tie above the floor: the later one
    assert select.pick(rows, 0.97) == 3
    assert select.pick(rows, 1.0) == 3
    assert select.pick(rows[:3], 0.99) == 1  # none reaches the floor: the highest mean of all
    assert select.single_stair_low({"cells": [{"stairs": 3, "success_rate": 0.2}]}) == 1.0  # no single stair


SHIPPED_FILE = str(ROOT / "models" / "sac_policy.npz")


@pytest.mark.parametrize(
    "args, words",
    [
        (["--policies", SHIPPED_FILE, "--treads", "0.1"], "--treads"),
        (["--policies", SHIPPED_FILE, "--episodes", "0"], "--episodes"),
        (["--policies", SHIPPED_FILE, "--single-floor", "95", "--out", "unused.json"], "--single-floor"),
        (["--policies", SHIPPED_FILE], "--out"),
        (
            ["--policies", SHIPPED_FILE, "--single-heights", "0.05:0.30:0.01", "--out", "unused.json"],
            "--single-heights",
        ),
        (["--run", "nowhere"], "no policy files"),
    ],
)
def test_select_refuses_bad_arguments_with_one_line(args, words):
    res = subprocess.run(
        [sys.executable, "-m", "eval.select", *args], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and words in lines[0], res.stderr


def test_a_nearer_goal_horizon_changes_what_the_actor_reads_of_a_far_goal_only():
    from eval.policy import Policy
    from jaxstep import task

    pol = load_policy("sac")
    near = pol.with_goal_horizon(1.5)
    assert (pol.goal_horizon, near.goal_horizon) == (3.0, 1.5) and near.name == "sac_h1.5"
    assert near.header["policy_input"]["goal_horizon"] == 1.5 and pol.header["policy_input"]["goal_horizon"] == 3.0
    goal = task.obs_slice("goal")
    obs = np.zeros((2, 22))
    obs[:, goal] = [[2.5, 0.0, 0.1], [1.0, 0.0, 0.1]]  # a goal 2.5 m and one 1 m ahead of the CoM
    assert pol.features(obs)[0, goal][0] == pytest.approx(2.5) and near.features(obs)[0, goal][0] == pytest.approx(1.5)
    assert not np.allclose(pol.act(obs[0]), near.act(obs[0]))
    np.testing.assert_array_equal(pol.act(obs[1]), near.act(obs[1]))  # within both horizons: the same action
    with pytest.raises(ValueError, match="> 0"):
        pol.with_goal_horizon(0.0)
    world = Policy(
        pol.weights, pol.biases, pol.obs_mean, pol.obs_std, {**pol.header, "policy_input": {"frame": "world"}}
    )
    with pytest.raises(ValueError, match="body-frame"):
        world.with_goal_horizon(1.5)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--policy", "baseline", "--goal-horizon", "1.5"], "scripted crawl"),
        (["--goal-horizon", "-1"], "> 0"),
    ],
)
def test_eval_run_refuses_a_goal_horizon_it_cannot_apply_with_one_line(args, words, capsys):
    from eval import run

    assert run.main([*args, "--episodes", "1", "--workers", "1"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], lines


def test_the_goal_horizon_flag_reaches_the_episodes_and_their_records(tmp_path):
    from eval import run

    out = tmp_path / "run.json"
    assert (
        run.main(["--goal-horizon", "1.5", "--height", "0.05", "--episodes", "1", "--workers", "1", "--json", str(out)])
        == 0
    )
    assert json.loads(out.read_text())["goal_horizon"] == 1.5
    assert (
        sweep.main(
            [
                "--goal-horizon",
                "1.5",
                "--heights",
                "0.05",
                "--compare",
                "",
                "--episodes",
                "1",
                "--backend",
                "cpu",
                "--workers",
                "1",
                "--progress",
                "false",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    assert (tmp_path / "sweep.csv").read_text().splitlines()[1].startswith("sac_h1.5,")


# --- output paths: checked before any episode, written whole --------------------------------------------------


def _bad_outputs(tmp_path):
    """(tool, args, flag, path) for every output flag of the eval tools, each given a path it cannot write:
    a directory where a file goes, a file where a directory goes, a path under a file, an unknown figure type."""
    from tests.test_reliability import _tool_args

    blocker = tmp_path / "a_file"
    blocker.write_text("in the way")
    under = str(blocker / "x.json")
    cases = [
        ("run", "--json", str(tmp_path)),
        ("run", "--json", under),
        ("table4", "--json", str(tmp_path)),
        ("table4", "--json", str(blocker / "t4.json")),
        ("sweep", "--out", str(blocker)),
        ("sweep", "--out", str(blocker / "sweep")),
        ("select", "--out", under),
        ("select", "--out", str(tmp_path)),
        ("select", "--plot", str(tmp_path)),
        ("select", "--plot", str(blocker / "s.png")),
        ("select", "--plot", str(tmp_path / "s.nope")),
        ("render", "--out", str(blocker / "climb.gif")),
        ("render", "--out", str(blocker / "frames")),
    ]
    return [
        (tool, [*_tool_args(tool, "baseline" if tool != "select" else SHIPPED_FILE, tmp_path), flag, path], flag, path)
        for tool, flag, path in cases
    ]


def test_every_eval_tool_refuses_an_output_path_it_cannot_write_before_any_episode(tmp_path, monkeypatch, capsys):
    from tests.test_reliability import _main, _no_episodes

    _no_episodes(monkeypatch)  # an episode run before the check fails the test
    for tool, args, flag, path in _bad_outputs(tmp_path):
        assert _main(tool)(args) == 2, (tool, flag, path)
        out = capsys.readouterr()
        lines = out.err.strip().splitlines()
        assert len(lines) == 1 and f"{flag} {path}" in lines[0], (tool, out.err)
        assert out.out == ""  # no table, no summary: nothing ran
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]  # nothing made on the way


def test_a_bad_output_path_costs_no_episode_from_the_command_line(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("in the way")
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "eval.run",
            "--policy",
            "baseline",
            "--episodes",
            "200",
            "--workers",
            "1",
            "--json",
            str(blocker / "x.json"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "--json" in lines[0] and str(blocker) in lines[0], res.stderr
    assert res.stdout == ""


def test_check_writable_accepts_new_directories_and_makes_nothing(tmp_path):
    from jaxstep.cli import check_writable

    assert check_writable(tmp_path / "new" / "deeper" / "x.json", "--json") == tmp_path / "new" / "deeper" / "x.json"
    assert check_writable(tmp_path / "out", "--out", directory=True) == tmp_path / "out"
    assert check_writable(tmp_path, "--out", directory=True) == tmp_path
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "f").write_text("")
    for path, directory, words in (
        (tmp_path, False, "is a directory"),
        (tmp_path / "f", True, "is a file"),
        (tmp_path / "f" / "x", False, "not a directory"),
    ):
        with pytest.raises(ValueError, match=words) as e:
            check_writable(path, "--flag", directory)
        assert str(e.value).startswith(f"--flag {path}: ")


def test_write_atomic_replaces_a_file_whole_or_not_at_all(tmp_path):
    from jaxstep.cli import write_atomic

    path = tmp_path / "sub" / "r.json"
    write_atomic(path, "first")
    write_atomic(path, b"second")
    assert path.read_text() == "second"
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # as open() would make it, not a private temp file
    with pytest.raises(TypeError):
        write_atomic(path, 12)  # fails half way: the old contents stay, no temporary file is left
    assert path.read_text() == "second" and [p.name for p in path.parent.iterdir()] == ["r.json"]


@pytest.mark.parametrize(
    "tool, args, flag",
    [
        ("run", ["--stairs", "11"], "--stairs"),
        ("run", ["--tread", "0.1"], "--tread"),
        ("sweep", ["--tread", "nan"], "--tread"),
        ("render", ["--stairs", "0"], "--stairs"),
        ("sweep", ["--payload", "11"], "--payload"),
        ("sweep", ["--stairs", "1,0"], "--stairs"),
        ("sweep", ["--stairs", "two"], "--stairs"),
        ("run", ["--friction", "0"], "--friction"),
        ("run", ["--payload", "11"], "--payload"),
        ("sweep", ["--frictions", "0.5,4"], "--frictions"),
        ("sweep", ["--frictions", "slippery"], "--frictions"),
        ("sweep", ["--stairs", "1,2", "--frictions", "0.5,1"], "--stairs and --frictions"),
        ("run", ["--pitch-gain", "2"], "--pitch-gain"),
        ("sweep", ["--max-pitch", "-0.1"], "--max-pitch"),
        ("run", ["--policy", "sac", "--pitch-gain", "0.5"], "--pitch-gain"),
        ("table4", ["--stand-height", "0.1"], "--stand-height"),
        ("run", ["--policy", "sac", "--stand-height", "0.25"], "--stand-height"),
        ("run", ["--episodes", "0"], "--episodes"),
        ("table4", ["--workers", "0"], "--workers"),
        ("run", ["--height", "nan"], "--height"),
        ("run", ["--nope", "1"], "--nope"),
    ],
)
def test_a_bad_flag_is_refused_with_one_line_that_names_it(tool, args, flag, monkeypatch, capsys):
    from tests.test_reliability import _main, _no_episodes

    _no_episodes(monkeypatch)
    with pytest.raises(SystemExit) if args[0] == "--nope" else contextlib.nullcontext():  # argparse's own exit
        assert _main(tool)(["--policy", "baseline", *args]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0], lines
