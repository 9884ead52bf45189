"""The paper's own training setup: Stable-Baselines3 SAC on the Gymnasium env, one env, CPU.

    python -m eval.peer_sb3 --minutes 10 --out runs/peer/sb3

Actor and critic 4 x 512 ReLU (section 3.5), SB3's SAC defaults otherwise (one gradient update per
env step). Stops after --minutes of training wall time; writes `sb3_sac.zip` (the model),
`episodes.json` (every finished training episode with its wall time) and `summary.json`.
Needs the `peer` extra (stable-baselines3, torch).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from jaxstep.cli import ArgumentParser, check_writable, fail, require_positive, require_seed


def train_sb3(minutes: float, out: Path, height_min: float, height_max: float, seed: int, threads: int) -> dict:
    """Trains for `minutes` of wall time; returns the summary (also written to out/summary.json)."""
    import gymnasium
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    import jaxstep  # noqa: F401  (registers the env id)

    torch.set_num_threads(threads)
    out.mkdir(parents=True, exist_ok=True)
    env = gymnasium.make("jaxstep/StairClimb-v0", height_range=(height_min, height_max))
    model = SAC(
        "MlpPolicy",
        env,
        seed=seed,
        device="cpu",
        verbose=0,
        policy_kwargs={"net_arch": [512] * 4, "activation_fn": torch.nn.ReLU},
    )
    episodes: list[dict] = []

    class Clock(BaseCallback):
        """Logs finished episodes and stops training once the wall-time budget is spent."""

        def _on_training_start(self):
            self.t0, self.ret = time.time(), 0.0

        def _on_step(self) -> bool:
            self.ret += float(self.locals["rewards"][0])
            if self.locals["dones"][0]:
                info = self.locals["infos"][0]
                episodes.append(
                    {
                        "env_step": int(self.num_timesteps),
                        "wall_s": round(time.time() - self.t0, 2),
                        "success": bool(info.get("success", False)),
                        "fell": bool(info.get("fell", False)),
                        "return": self.ret,
                        "length": int(info.get("steps", 0)),
                        "height": float(info.get("height", 0.0)),
                    }
                )
                self.ret = 0.0
            return time.time() - self.t0 < minutes * 60.0

    clock = Clock()
    t0 = time.time()
    model.learn(total_timesteps=10**12, callback=clock)
    wall = time.time() - t0
    model.save(out / "sb3_sac.zip")
    (out / "episodes.json").write_text(json.dumps(episodes))
    summary = {
        "env_steps": int(model.num_timesteps),
        "gradient_steps": int(model._n_updates),
        "episodes": len(episodes),
        "wall_s": wall,
        "torch_threads": threads,
        "success_rate_last_50": float(np.mean([e["success"] for e in episodes[-50:]])) if episodes else None,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    env.close()
    return summary


class SB3Policy:
    """A saved SB3 SAC model behind the `act(obs, step)` interface of `eval.run` (deterministic)."""

    def __init__(self, path: str | Path):
        from stable_baselines3 import SAC

        self.model = SAC.load(str(path), device="cpu")
        self.name = f"sb3:{path}"

    def act(self, obs, step):
        action, _ = self.model.predict(np.asarray(obs, dtype=np.float32), deterministic=True)
        return action


def main(argv=None) -> int:
    p = ArgumentParser(prog="python -m eval.peer_sb3", description=__doc__)
    p.add_argument("--minutes", type=float, required=True, help="training wall time [min]")
    p.add_argument("--out", default="runs/peer/sb3", help="output directory")
    p.add_argument("--height-min", type=float, default=0.05, help="lowest training stair height [m]")
    p.add_argument("--height-max", type=float, default=0.15, help="highest training stair height [m]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = p.parse_args(argv)
    try:
        require_positive("--minutes", args.minutes)
        require_positive("--threads", args.threads)
        require_seed("--seed", args.seed)
        check_writable(Path(args.out) / "summary.json", "--out")
    except ValueError as e:
        return fail(e)
    summary = train_sb3(args.minutes, Path(args.out), args.height_min, args.height_max, args.seed, args.threads)
    print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
