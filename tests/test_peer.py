"""The peer benchmark's parts: SB3 SAC on the Gymnasium env, its policy in eval.run, time to 90%."""

import json
import subprocess
import sys

import numpy as np
import pytest

from jaxstep import cpu_episode
from eval.peer import format_report, time_to_rate
from eval.run import evaluate

pytest.importorskip("stable_baselines3")


def test_time_to_rate_is_the_first_window_at_the_rate():
    eps = [{"success": i >= 10, "wall_s": float(i)} for i in range(100)]
    # window 50 first holds >= 45 successes when it ends at episode 54 (episodes 10..54 succeed)
    assert time_to_rate(eps, 0.9, 50) == 54.0
    assert time_to_rate(eps[:40], 0.9, 50) is None
    assert time_to_rate([{"success": False, "wall_s": 1.0}] * 60) is None


def test_sb3_trains_saves_and_acts_through_eval_run(tmp_path):
    from eval.peer_sb3 import SB3Policy, train_sb3

    s = train_sb3(0.05, tmp_path, 0.05, 0.15, seed=0, threads=1)
    assert s["env_steps"] > 0 and s["wall_s"] < 60
    assert (tmp_path / "sb3_sac.zip").is_file()
    episodes = json.loads((tmp_path / "episodes.json").read_text())
    assert len(episodes) == s["episodes"] and all({"success", "wall_s", "return"} <= e.keys() for e in episodes)
    policy = SB3Policy(tmp_path / "sb3_sac.zip")
    a = policy.act(np.zeros(22), 0)
    assert a.shape == (4,) and np.all(np.abs(a) <= 1)
    res = evaluate(policy, cpu_episode.EpisodeConfig(height=0.07), episodes=1, seed=0)
    assert res["episodes"] == 1 and len(res["records"]) == 1


def test_report_table_has_both_sides():
    side = {
        "env_steps": 10,
        "gradient_steps": 5,
        "episodes": 2,
        "time_to_90_s": None,
        "eval": {f"{h:.2f}": {"success_rate": 0.5} for h in (0.07, 0.10, 0.13)},
    }
    text = format_report({"sb3": side, "jaxstep": {**side, "time_to_90_s": 12.0}})
    assert "SB3 SAC" in text and "jaxstep" in text and "12 s" in text and "not reached" in text


def test_bad_minutes_fail_with_one_line():
    res = subprocess.run(
        [sys.executable, "-m", "eval.peer", "--minutes", "0"], capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 2 and res.stderr.strip().count("\n") == 0 and "--minutes" in res.stderr


def test_a_failing_training_side_fails_with_one_line(tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "eval.peer",
            "--minutes",
            "0.1",
            "--out",
            str(tmp_path),
            "--jaxstep-args",
            "--num-envs 0",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2 and res.stderr.strip().count("\n") == 0 and "jaxstep.log" in res.stderr
    assert "--num-envs must be > 0" in (tmp_path / "jaxstep.log").read_text()
