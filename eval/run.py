"""Evaluate a policy on the stair task in CPU MuJoCo (no JAX needed for the baseline or an exported policy).

    python -m eval.run --height 0.13 --episodes 100                     # the shipped SAC policy
    python -m eval.run --policy baseline --height 0.10 --episodes 100 --seed 0 --json out.json
    python -m eval.run --policy baseline --height 0.07 --stairs 3 --tread 0.3 --episodes 20
    python -m eval.run --height 0.10 --stairs 8 --goal-horizon 1.5 --episodes 20   # a flight past its training

Prints a one-line summary; --json writes {policy, height, stairs, tread, friction, payload, gait (the
stable step's settings the episodes ran on), goal_horizon (the one a policy file's actor read; null for a
scripted crawl or a world-frame actor), episodes, success_rate, falls, mean_steps, records: [...]}.
Episode i uses seed (seed + i).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

from jaxstep import cpu_episode
from eval import baseline, parallel
from jaxstep import gait
from jaxstep.cli import ArgumentParser, check_writable, fail, parse_bool, require_positive, require_seed, write_atomic
from models import stairs


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(
        prog="python -m eval.run", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--policy", default="sac", help=POLICY_HELP)
    p.add_argument("--height", type=float, default=0.10, help="step height [m]")
    p.add_argument("--stairs", type=int, default=1, help=f"number of stairs of the flight (1 to {stairs.MAX_FLIGHT})")
    p.add_argument(
        "--tread",
        type=float,
        default=0.3,
        help=f"tread of the flight [m] ({stairs.MIN_TREAD} to {stairs.MAX_TREAD}); the target is 1 m past the last riser",
    )
    add_physics_flags(p)
    add_gait_flags(p)
    add_goal_horizon_flag(p)
    p.add_argument("--episodes", type=int, default=100, help="number of episodes")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    p.add_argument("--json", dest="json_out", default=None, help="write the results to this JSON file")
    add_worker_flags(p)
    return p


def add_physics_flags(p: argparse.ArgumentParser, frictions: bool = False) -> None:
    """--friction (or, `frictions`, a comma list --frictions) and --payload, shared by the evaluation tools."""
    lo, hi = stairs.FRICTION_LIMITS
    if frictions:
        p.add_argument(
            "--frictions",
            default="",
            help=f"comma list of sliding frictions of feet, stairs and floor "
            f"({lo} to {hi}; '': the model's, 1.0); several give a heat map over (height x friction)",
        )
    else:
        p.add_argument(
            "--friction",
            type=float,
            default=None,
            help=f"sliding friction of feet, stairs and floor ({lo} to {hi}; default: the model's, 1.0)",
        )
    p.add_argument(
        "--payload",
        type=float,
        default=0.0,
        help=f"point mass on the trunk [kg] ({stairs.PAYLOAD_LIMITS[0]:g} to {stairs.PAYLOAD_LIMITS[1]:g}; the robot is 12.5 kg)",
    )


def flight(n_stairs: int, tread: float) -> stairs.StairsConfig:
    """The flight of --stairs steps of --tread [m]; ValueError naming the flag out of its range."""
    if not 1 <= n_stairs <= stairs.MAX_FLIGHT:
        raise ValueError(f"--stairs must be 1 to {stairs.MAX_FLIGHT} steps, got {n_stairs}")
    if not stairs.MIN_TREAD <= tread <= stairs.MAX_TREAD:
        raise ValueError(f"--tread must be in [{stairs.MIN_TREAD}, {stairs.MAX_TREAD}] m, got {tread}")
    return stairs.StairsConfig(n_stairs=n_stairs, tread=tread)


def check_physics(friction: float | None, payload: float) -> None:
    """ValueError naming --friction or --payload where it is out of `stairs.FRICTION_LIMITS` / `PAYLOAD_LIMITS`."""
    (f_lo, f_hi), (p_lo, p_hi) = stairs.FRICTION_LIMITS, stairs.PAYLOAD_LIMITS
    if friction is not None and not f_lo <= friction <= f_hi:
        raise ValueError(f"--friction must be in [{f_lo}, {f_hi}], got {friction}")
    if not p_lo <= payload <= p_hi:
        raise ValueError(f"--payload must be in [{p_lo:g}, {p_hi:g}] kg, got {payload}")


def add_gait_flags(p: argparse.ArgumentParser) -> None:
    """--pitch-gain, --max-pitch, --stand-height, --stand-drop and --edge-nz (`gait.GAIT_LIMITS`): the stable step of the scripted
    crawls, shared by the evaluation tools."""
    d, lim = gait.StableStepConfig(), gait.GAIT_LIMITS
    p.add_argument(
        "--pitch-gain",
        type=float,
        default=None,
        help="scripted crawls: trunk pitch per unit of the feet's slope (jaxstep.gait.feet_pitch; "
        f"{lim['pitch_gain'][0]:g} to {lim['pitch_gain'][1]:g}; default: {d.pitch_gain}, a level "
        "trunk, or beside a policy file the gait it records). A policy file always runs on the gait "
        "it was trained with",
    )
    p.add_argument(
        "--max-pitch",
        type=float,
        default=None,
        help=f"scripted crawls: largest trunk pitch [rad] ({lim['max_pitch'][0]:g} to "
        f"{lim['max_pitch'][1]:g}; default: {d.max_pitch}, or the policy file's)",
    )
    p.add_argument(
        "--stand-height",
        type=float,
        default=None,
        help=f"scripted crawls: trunk height over the feet [m] ({lim['stand_height'][0]:g} to "
        f"{lim['stand_height'][1]:g}; default: {d.stand_height}, or the policy file's)",
    )
    p.add_argument(
        "--stand-drop",
        type=float,
        default=None,
        help="scripted crawls: the trunk is lowered by this share of the front feet's rise over the rear "
        f"feet (jaxstep.gait.stand_z; {lim['stand_drop'][0]:g} to {lim['stand_drop'][1]:g}; default: "
        f"{d.stand_drop}, or the policy file's)",
    )
    p.add_argument(
        "--edge-nz",
        type=float,
        default=None,
        help="scripted crawls: a touchdown contact normal with a z under this is a foot on a stair's nose, "
        f"lifted and set down {d.edge_shift:g} m further on (jaxstep.gait.replace_target; "
        f"{lim['edge_nz'][0]:g} to {lim['edge_nz'][1]:g}; default: {d.edge_nz}, off, or the policy file's)",
    )


def add_goal_horizon_flag(p: argparse.ArgumentParser) -> None:
    """--goal-horizon, shared by the evaluation tools (`eval.policy.Policy.with_goal_horizon`)."""
    p.add_argument(
        "--goal-horizon",
        type=float,
        default=None,
        metavar="H",
        help="a policy file's actor reads its body-frame goal - CoM clipped to +-H [m] instead of the "
        "horizon it was trained with (zero-shot; its name gets _hH; default: the file's). A nearer "
        "horizon, e.g. 1.5, climbs flights longer than the policy's training (docs/RESULTS.md)",
    )


def gait_flags(args) -> dict:
    """The gait flags of `add_gait_flags` that `args` sets: {StableStepConfig field: value}."""
    return {k: float(getattr(args, k)) for k in gait.GAIT_LIMITS if getattr(args, k, None) is not None}


def crawl_gait(args, policy=None) -> gait.StableStepConfig:
    """The stable step of the scripted crawls: that of `policy` (a policy file beside them) or the default,
    with the gait flags `args` sets (`gait_flags`); ValueError out of range."""
    cfg = dataclasses.replace(getattr(policy, "step_cfg", gait.StableStepConfig()), **gait_flags(args))
    gait.check_gait(cfg)
    return cfg


def load_beside_crawls(spec: str, args, layout: stairs.StairsConfig | None = None):
    """(the policy `spec` names, the stable step of the scripted crawls beside it): a policy file runs
    on its recorded gait, the crawls on it too unless the gait flags (in `args`) say otherwise."""
    policy = load_policy(spec, layout, crawl_gait(args), getattr(args, "goal_horizon", None))
    return policy, crawl_gait(args, policy)


def add_worker_flags(p: argparse.ArgumentParser) -> None:
    """--workers and --progress, shared by the evaluation tools."""
    p.add_argument(
        "--workers",
        type=int,
        default=parallel.default_workers(),
        help="processes running episodes (default: all cores); the records do not depend on it",
    )
    p.add_argument(
        "--progress",
        type=parse_bool,
        default=True,
        metavar="BOOL",
        help="progress bar on stderr for evaluations of 20 episodes or more (default: true)",
    )


def check_run_flags(args: argparse.Namespace) -> None:
    """Raises ValueError unless --episodes and --workers are positive and --seed is a valid seed."""
    require_positive("--episodes", args.episodes)
    require_positive("--workers", args.workers)
    require_seed("--seed", args.seed)


SCRIPTED = {"baseline": baseline.BaselinePolicy, "edge-aware": baseline.EdgeAwareCrawl}
SHIPPED = Path(__file__).resolve().parents[1] / "models" / "sac_policy.npz"  # the trained policy that ships
POLICY_HELP = (
    "'sac' (the shipped trained policy, models/sac_policy.npz; the default), 'baseline' (the fixed "
    "scripted crawl), 'edge-aware' (the crawl with edge-aware foot placement) or the path of an "
    "exported policy (.npz)"
)


def scripted(name: str, layout: stairs.StairsConfig | None = None, step_cfg: gait.StableStepConfig | None = None):
    """The scripted crawl `name` on the stable step `step_cfg` (None: the default); the edge-aware one
    is told where the risers of `layout` are."""
    kw = {} if step_cfg is None else {"step_cfg": step_cfg}
    if name == "edge-aware" and layout is not None:
        kw["stairs_cfg"] = layout
    return SCRIPTED[name](**kw)


def scripted_policies(
    names: str,
    exclude: str = "",
    layout: stairs.StairsConfig | None = None,
    step_cfg: gait.StableStepConfig | None = None,
) -> list:
    """The scripted crawls of a comma list ('baseline', 'edge-aware'), less `exclude`, for the stairs of
    `layout`, on the stable step `step_cfg`; ValueError on others."""
    wanted = [n for n in names.split(",") if n and n != exclude]
    unknown = [n for n in wanted if n not in SCRIPTED]
    if unknown:
        raise ValueError(f"--compare takes {', '.join(SCRIPTED)}; got {', '.join(unknown)}")
    return [scripted(n, layout, step_cfg) for n in wanted]


def load_policy(
    spec: str,
    layout: stairs.StairsConfig | None = None,
    step_cfg: gait.StableStepConfig | None = None,
    goal_horizon: float | None = None,
):
    """'sac' (the shipped policy, named 'sac'), 'baseline', 'edge-aware' (for the stairs of `layout`, on the
    stable step `step_cfg`) or the path of an exported policy file (on the gait it records, named by the
    file's stem, so that two files' rows in a table or sweep tell apart; with `goal_horizon` [m], reading
    its goal within it: `Policy.with_goal_horizon`). ValueError for a `goal_horizon` beside a scripted crawl,
    which reads no goal."""
    if spec in SCRIPTED:
        if goal_horizon is not None:
            raise ValueError(f"--goal-horizon sets a policy file's goal read; {spec} is a scripted crawl")
        return scripted(spec, layout, step_cfg)
    path = SHIPPED if spec == "sac" else Path(spec)
    if not path.is_file():
        raise ValueError(f"policy file not found: {path}")
    from eval import policy as np_policy  # NumPy-only loader of exported policies

    policy = np_policy.Policy.load(path)
    if spec != "sac":
        policy.name = path.stem
    return policy if goal_horizon is None else policy.with_goal_horizon(goal_horizon)


def evaluate(
    policy, cfg: cpu_episode.EpisodeConfig, episodes: int, seed: int, workers: int = 1, progress: bool = False
) -> dict:
    """Episodes seed .. seed + episodes - 1 on `workers` processes: summary and records."""
    records = parallel.run_seeds(policy, cfg, range(seed, seed + episodes), workers, progress and episodes >= 20)
    return {**cpu_episode.summarize(records), "records": records}


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        check_run_flags(args)
        if args.json_out:
            check_writable(args.json_out, "--json")
        if not math.isfinite(args.height):
            raise ValueError(f"--height must be a number, got {args.height}")
        scfg = flight(args.stairs, args.tread)
        check_physics(args.friction, args.payload)
        if not 0.0 <= args.height <= scfg.max_height:
            raise ValueError(f"--height must be in [0, {scfg.max_height}] m, got {args.height}")
        cfg = cpu_episode.EpisodeConfig(height=args.height, stairs=scfg, friction=args.friction, payload=args.payload)
        policy = load_policy(args.policy, scfg, crawl_gait(args), args.goal_horizon)
        if args.policy not in SCRIPTED and gait_flags(args):
            raise ValueError(
                "--pitch-gain / --max-pitch / --stand-height / --stand-drop set the scripted crawls' gait; a policy "
                "file runs on the gait it was trained with"
            )
    except (ValueError, OSError) as e:
        return fail(e)
    result = evaluate(policy, cfg, args.episodes, args.seed, args.workers, args.progress)
    summary = {
        "policy": args.policy,
        "height": args.height,
        "stairs": args.stairs,
        "tread": args.tread,
        "friction": args.friction,
        "payload": args.payload,
        "gait": cpu_episode.gait_record(policy, cfg),
        "goal_horizon": policy.goal_horizon if getattr(policy, "frame", None) == "body" else None,
        **{k: result[k] for k in ("episodes", "success_rate", "falls", "mean_steps")},
    }
    print(json.dumps(summary))
    if args.json_out:
        write_atomic(args.json_out, json.dumps({**summary, "records": result["records"]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
