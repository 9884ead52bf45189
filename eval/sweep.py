"""Generalisation sweep: success and falls against stair height, or over a grid of (height x stairs) or
(height x friction).

    python -m eval.sweep --heights 0.03:0.20:0.01 --episodes 20 --backend cpu    # the shipped policy and both crawls
    python -m eval.sweep --policy runs/sac/policy.npz --heights 0.03:0.20:0.01 --episodes 20 --backend mjx
    python -m eval.sweep --policy baseline --heights 0.05:0.15:0.02 --episodes 10 --backend cpu
    python -m eval.sweep --heights 0.05:0.15:0.02 --stairs 1,2,3,4 --tread 0.3 --backend cpu   # heat map
    python -m eval.sweep --heights 0.05,0.10,0.15 --frictions 0.4,0.6,0.8,1.0 --payload 2 --backend cpu

`--backend mjx` runs every (height, episode) pair as one vmapped batch (GPU if present, else CPU);
`--backend cpu` runs the batched CPU MuJoCo twin on --workers processes. Episode i of every height uses seed
(seed + i), with the same start perturbation on both backends. The scripted policies named by
--compare (default: both crawls) are swept beside it. Writes OUT/sweep.csv (a row per policy and cell, with the
gait it ran on) and OUT/sweep.png: success rate and falls against height with the policy's training height
range shaded or, for several --stairs (or --frictions), a heat map of success over (height x number of stairs)
(or x sliding friction) per policy.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import sys
from pathlib import Path

import numpy as np

from jaxstep import cpu_episode
from eval import baseline, parallel
from eval.run import (
    POLICY_HELP,
    SCRIPTED,
    add_gait_flags,
    add_goal_horizon_flag,
    add_physics_flags,
    add_worker_flags,
    check_run_flags,
    check_physics,
    flight,
    load_beside_crawls,
    scripted,
    scripted_policies,
)
from jaxstep.cli import (
    ArgumentParser,
    check_writable,
    fail,
    pyplot,
    save_figure,
    write_atomic,
)
from models import stairs


def parse_heights(text: str, flag: str = "--heights") -> np.ndarray:
    """'lo:hi:step' (inclusive of hi) or 'h1,h2,...' [m]; an error names `flag`."""
    try:
        if ":" in text:
            lo, hi, step = (float(x) for x in text.split(":"))
            if step <= 0 or hi < lo:
                raise ValueError
            heights = np.round(np.arange(lo, hi + step / 2, step), 6)
        else:
            heights = np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise ValueError(f"{flag}: expected lo:hi:step or a comma list of heights in m, got {text!r}") from None
    if len(heights) == 0 or not np.all(np.isfinite(heights)) or heights.min() < 0 or heights.max() > 0.25:
        raise ValueError(f"{flag} must lie in [0, 0.25] m, got {text!r}")
    return heights


def parse_stairs(text: str) -> list[int]:
    """'1,2,4' -> [1, 2, 4] (numbers of stairs of the flights swept)."""
    try:
        flights = [int(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"--stairs: expected a comma list of step counts, got {text!r}") from None
    if not flights or not all(1 <= n <= stairs.MAX_FLIGHT for n in flights):
        raise ValueError(f"--stairs: each flight has 1 to {stairs.MAX_FLIGHT} steps, got {text!r}")
    return flights


def parse_frictions(text: str) -> list[float | None]:
    """'' -> [None] (the model's friction); '0.5,1' -> [0.5, 1.0] (sliding frictions swept)."""
    if not text:
        return [None]
    try:
        frictions = [float(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"--frictions: expected a comma list of frictions, got {text!r}") from None
    lo, hi = stairs.FRICTION_LIMITS
    if not all(lo <= f <= hi for f in frictions):
        raise ValueError(f"--frictions: each friction lies in [{lo}, {hi}], got {text!r}")
    return frictions


def _row(policy, height, cfg: cpu_episode.EpisodeConfig, records):
    s, layout = cpu_episode.summarize(records), cfg.stairs
    return {
        "policy": policy.name,
        "height": float(height),
        "stairs": layout.n_stairs,
        "tread": layout.tread,
        "friction": stairs.NOMINAL_FRICTION if cfg.friction is None else cfg.friction,
        "payload": cfg.payload,
        **cpu_episode.gait_record(policy, cfg),
        "episodes": s["episodes"],
        "success_rate": s["success_rate"],
        "falls": s["falls"],
        "mean_steps": s["mean_steps"],
    }


def sweep_cpu(
    policy, heights, episodes: int, seed: int, base: cpu_episode.EpisodeConfig, workers: int = 1, progress: bool = False
) -> list[dict]:
    """Each height of `heights` on the course and physics of `base`, on the batched CPU twin."""
    cfgs = [dataclasses.replace(base, height=float(h)) for h in heights]
    jobs = [(policy, c, range(seed, seed + episodes)) for c in cfgs]
    results = parallel.run_jobs(jobs, workers, progress, desc=f"sweep {policy.name}")
    return [_row(policy, h, c, records) for h, c, records in zip(heights, cfgs, results)]


def _jax_policy(policy):
    """(obs (B, obs size), step) -> actions (B, 4) in JAX, the same arithmetic as the NumPy policy."""
    import jax.numpy as jnp

    from jaxstep import task

    if isinstance(policy, (baseline.BaselinePolicy, baseline.EdgeAwareCrawl)):
        return policy.actions
    ws = [jnp.asarray(w, jnp.float32) for w in policy.weights]
    bs = [jnp.asarray(b, jnp.float32) for b in policy.biases]
    mean, std = jnp.asarray(policy.obs_mean, jnp.float32), jnp.asarray(policy.obs_std, jnp.float32)

    def act(obs, step):
        x = (task.policy_input(obs, policy.frame, policy.goal_horizon, policy.goal_rise) - mean) / std
        for i, (w, b) in enumerate(zip(ws, bs)):
            x = x @ w + b
            x = jnp.maximum(x, 0.0) if i < len(ws) - 1 else x
        return jnp.tanh(x[:, : policy.action_size])

    return act


def sweep_mjx(
    policy, heights, episodes: int, seed: int, base: cpu_episode.EpisodeConfig, workers: int = 1, progress: bool = False
) -> list[dict]:
    """All (height, episode) pairs on the course and physics of `base` as one vmapped MJX batch
    (`workers` and `progress` are for the CPU backend)."""
    import jax
    import jax.numpy as jnp

    from jaxstep.env import EnvConfig, StairClimbEnv

    layout = base.stairs
    fixed = base.physics
    physics = stairs.Physics() if fixed is None else stairs.Physics(friction=(fixed[0],) * 2, payload=(fixed[1],) * 2)
    own = cpu_episode.on_own_gait(policy, base)  # the policy's stable step and observation
    env = StairClimbEnv(
        EnvConfig(
            height_min=0.0, height_max=float(max(heights)), stairs=layout, physics=physics, step=own.step, task=own.task
        )
    )
    ph = (
        env.nominal_physics()
        if fixed is None
        else {"friction": jnp.float32(fixed[0]), "payload": jnp.float32(fixed[1])}
    )
    model = env.episode_model(ph)
    cfgs = [dataclasses.replace(base, height=float(h)) for h in heights]
    noise = [cpu_episode.start_noise(c, seed + i) for c in cfgs for i in range(episodes)]
    xy = jnp.asarray(np.array([n[0] for n in noise]), jnp.float32)
    yaw = jnp.asarray(np.array([n[1] for n in noise]), jnp.float32)
    hs = jnp.asarray(np.repeat(heights, episodes), jnp.float32)
    keys = jax.random.split(jax.random.PRNGKey(seed), len(noise))
    state = jax.jit(
        jax.vmap(lambda a, b, h, k: env.state_from(env.start_data_at(a, b, h, model=model), h, k, physics=ph))
    )(xy, yaw, hs, keys)
    act = _jax_policy(policy)
    step_fn = jax.jit(lambda s, k: jax.vmap(env.step)(s, act(s.obs, k)))
    n = len(noise)
    done, success, fell, steps = (np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, int))
    for k in range(env.cfg.episode_steps):
        state = step_fn(state, k)
        d, s, f = (
            np.asarray(state.done) > 0,
            np.asarray(state.metrics["success"]) > 0,
            np.asarray(state.metrics["fell"]) > 0,
        )
        new = d & ~done
        success[new], fell[new], steps[new] = s[new], f[new], k + 1
        done |= d
        if done.all():
            break
    steps[~done] = env.cfg.episode_steps
    rows = []
    for j, h in enumerate(heights):
        sl = slice(j * episodes, (j + 1) * episodes)
        records = [
            {"success": bool(a), "fell": bool(b), "steps": int(c)} for a, b, c in zip(success[sl], fell[sl], steps[sl])
        ]
        rows.append(_row(policy, h, cfgs[j], records))
    return rows


def plot(rows: list[dict], path: Path, train_range=(0.05, 0.15)) -> None:
    """Success and falls against height (one flight length), or a heat map per policy (several)."""
    plt = pyplot()

    if len({(r["stairs"], r["friction"]) for r in rows}) > 1:
        return heat_map(rows, path, plt)
    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.axvspan(100 * train_range[0], 100 * train_range[1], color="0.9", label="training heights")
    for name in dict.fromkeys(r["policy"] for r in rows):
        rs = [r for r in rows if r["policy"] == name]
        h = [100 * r["height"] for r in rs]
        (line,) = ax.plot(h, [100 * r["success_rate"] for r in rs], "o-", label=f"{name}: success")
        ax.plot(
            h, [100 * r["falls"] / r["episodes"] for r in rs], "x--", color=line.get_color(), label=f"{name}: falls"
        )
    ax.set(xlabel="stair height [cm]", ylabel="% of episodes", ylim=(-3, 103), title="Height generalisation")
    ax.legend(fontsize=8, loc="center left")
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)


def grid_axis(rows: list[dict]) -> str:
    """The row field besides the height that the sweep varies: 'stairs' or 'friction' ('stairs' if neither)."""
    return "friction" if len({r["friction"] for r in rows}) > 1 else "stairs"


def heat_map(
    rows: list[dict],
    path: Path,
    plt,
    ylabel: str | None = None,
    title: str | None = None,
    panel_title: str = "{}: success [%]",
) -> None:
    """Success [%] over (height x number of stairs, or x friction), one panel per row "policy" (a policy, or any
    other name of a panel: `panel_title` formats it), each cell labelled; `ylabel` replaces the first panel's
    and `title` heads the figure."""
    names = list(dict.fromkeys(r["policy"] for r in rows))
    heights = sorted({r["height"] for r in rows})
    axis = grid_axis(rows)
    flights = sorted({r[axis] for r in rows})
    fig, axes = plt.subplots(
        1,
        len(names),
        figsize=(1.5 + max(0.7 * len(heights), 2.6) * len(names), 1.6 + 0.5 * len(flights)),
        squeeze=False,
        sharey=True,
    )
    for ax, name in zip(axes[0], names):
        grid = np.full((len(flights), len(heights)), np.nan)
        for r in rows:
            if r["policy"] == name:
                grid[flights.index(r[axis]), heights.index(r["height"])] = 100 * r["success_rate"]
        im = ax.imshow(grid, origin="lower", cmap="RdYlGn", vmin=0, vmax=100, aspect="auto")
        for (i, j), v in np.ndenumerate(grid):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.0f}", ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(heights)), [f"{100 * h:g}" for h in heights], fontsize=7)
        ax.set_yticks(range(len(flights)), [f"{n:g}" for n in flights])
        ax.set(xlabel="stair height [cm]", title=panel_title.format(name))
    r0 = rows[0]
    axes[0][0].set_ylabel(
        ylabel
        or (
            f"stairs of the flight (tread {r0['tread']:g} m)"
            if axis == "stairs"
            else f"sliding friction ({r0['stairs']} step(s), payload {r0['payload']:g} kg)"
        )
    )
    if title:
        fig.suptitle(title, y=1.0 + 0.12 / (1.6 + 0.5 * len(flights)))
    fig.colorbar(im, ax=axes[0].tolist(), label="success [%]", shrink=0.9)
    save_figure(fig, path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def main(argv=None) -> int:
    p = ArgumentParser(
        prog="python -m eval.sweep", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--policy", default="sac", help=POLICY_HELP)
    p.add_argument(
        "--compare",
        default="baseline,edge-aware",
        help="comma list of scripted policies swept beside it ('baseline', 'edge-aware'; '' for none)",
    )
    p.add_argument("--heights", default="0.03:0.20:0.01", help="lo:hi:step or a comma list [m]")
    p.add_argument(
        "--stairs",
        default="1",
        help=f"comma list of flight lengths (1 to {stairs.MAX_FLIGHT} steps); "
        "several give a heat map over (height x stairs)",
    )
    p.add_argument(
        "--tread", type=float, default=0.3, help=f"tread of the flights [m] ({stairs.MIN_TREAD} to {stairs.MAX_TREAD})"
    )
    add_physics_flags(p, frictions=True)
    add_gait_flags(p)
    add_goal_horizon_flag(p)
    p.add_argument("--episodes", type=int, default=20, help="episodes per height (per cell)")
    p.add_argument("--backend", choices=("mjx", "cpu"), default="mjx")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="sweep", help="output directory")
    add_worker_flags(p)
    args = p.parse_args(argv)
    try:
        heights = parse_heights(args.heights)
        layouts = [flight(n, args.tread) for n in parse_stairs(args.stairs)]
        frictions = parse_frictions(args.frictions)
        check_physics(None, args.payload)
        if len(layouts) > 1 and len(frictions) > 1:
            raise ValueError("--stairs and --frictions: a heat map varies one of them, give the other one value")
        bases = [
            cpu_episode.EpisodeConfig(stairs=layout, friction=f, payload=args.payload)
            for layout in layouts
            for f in frictions
        ]
        check_run_flags(args)
        out = check_writable(args.out, "--out", directory=True)
        for name in ("sweep.csv", "sweep.png"):
            check_writable(out / name, "--out")
        policy, crawl_step = load_beside_crawls(args.policy, args, layouts[0])
        scripted_policies(args.compare, exclude=args.policy)  # names checked before any work
    except (ValueError, OSError) as e:
        return fail(e)
    run = sweep_mjx if args.backend == "mjx" else sweep_cpu
    rows = []
    for base in bases:  # the scripted crawls are told each flight's risers; a learnt policy is blind
        own = (
            scripted(args.policy, base.stairs, crawl_step) if args.policy in SCRIPTED else policy
        )  # a file is read once
        pols = [own] + scripted_policies(args.compare, args.policy, base.stairs, crawl_step)
        rows += [
            r for pol in pols for r in run(pol, heights, args.episodes, args.seed, base, args.workers, args.progress)
        ]
    order = list(dict.fromkeys(r["policy"] for r in rows))  # the policy first, then the crawls
    rows.sort(key=lambda r: (order.index(r["policy"]), r["stairs"], r["friction"], r["height"]))
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_atomic(out / "sweep.csv", text.getvalue())
    tc = getattr(policy, "header", {}).get("train_config") or {}
    plot(rows, out / "sweep.png", (tc.get("height_min", 0.05), tc.get("height_max", 0.15)))
    for r in rows:
        print(
            f"{r['policy']:>10} {100 * r['height']:5.1f} cm x {r['stairs']:2d}  mu {r['friction']:4.2f}  "
            f"+{r['payload']:g} kg  success {100 * r['success_rate']:5.1f} %  "
            f"falls {r['falls']}/{r['episodes']}"
        )
    print(f"wrote {out / 'sweep.csv'} and {out / 'sweep.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
