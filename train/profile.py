"""Where a training step's time goes: physics (the batched macro-step) against the learner (gradient
updates), for several env counts and recipes. A benchmark script, not a test.

    python -m train.profile --num-envs 1024,4096 \
        --recipe "old=--grad-updates-per-step 256 --batch-size 512" \
        --recipe "new=--grad-updates-per-step 16 --batch-size 8192 --critic-layer-norm true" --json prof.json

For each env count: seconds per batched env step of acting alone (policy + macro-step + replay insert,
no updates). For each recipe (any `train.sac` flags): seconds of its `grad_updates_per_step` updates,
which do not depend on the env count. Then, per (env count, recipe), the learner's share of a training
step and the env steps/s that follow; with --full, also a measured training chunk at the largest env
count as a check. Times are medians over --reps calls after a compiling one, each synced on its result.
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import sys
import time

from jaxstep.cli import ArgumentParser, fail


def _timed(fn, state, reps: int):
    """(median seconds of `state = fn(state)` over reps calls after a compiling one, compile seconds,
    the last state)."""
    import jax

    t = time.perf_counter()
    state = jax.block_until_ready(fn(state))
    compile_s = time.perf_counter() - t
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        state = jax.block_until_ready(fn(state))
        times.append(time.perf_counter() - t)
    times.sort()
    return times[len(times) // 2], compile_s, state


def _config(flags: str, num_envs: int, steps_per_chunk: int):
    from train.config import parse_args

    return parse_args(
        [
            *shlex.split(flags),
            "--num-envs",
            str(num_envs),
            "--steps-per-chunk",
            str(steps_per_chunk),
            "--backend",
            "mjx",
            "--out",
            "/tmp/jaxstep-profile",
            "--progress",
            "false",
        ]
    )


def _chunk(parts):
    """The training chunk as state -> state (it donates its input)."""
    from train import learner

    chunk = learner.make_chunk(parts)
    return lambda rs: chunk(rs)[0]


def _with_demo_buffer(parts, rs):
    """A fresh state of `parts` with the online buffer of `rs` and a demo buffer for `parts` (if its recipe has one) holding online transitions as stand-ins:
    the learner's cost does not depend on what the transitions are."""
    import jax

    from train import learner

    rs = learner.init_state(parts, 0, env_state=rs.env)._replace(buffer=rs.buffer)  # this recipe's networks
    if parts.demo_replay is None:
        return rs
    _, batch = parts.replay.sample(rs.buffer)
    room = parts.cfg.demo_steps * parts.cfg.num_envs
    batch = jax.tree.map(lambda x: x[:room], batch)
    return rs._replace(demo=parts.demo_replay.insert(parts.demo_replay.init(rs.key), batch))


def profile(
    env_counts, recipes: dict[str, str], reps: int, steps_per_chunk: int, full: bool, save=lambda partial: None
) -> dict:
    """The measurements; `save(partial_result)` is called after each one (a run cut short keeps them)."""
    import dataclasses

    import jax

    from train import learner

    rows, acting, learning, states = [], {}, {}, {}
    first = next(iter(recipes.values()))

    def measure_acting(n):  # acting alone: a chunk that never learns (min_replay above what it collects)
        cfg = dataclasses.replace(_config(first, n, steps_per_chunk), demo_ratio=0.0, demo_steps=0)
        parts = learner.build(dataclasses.replace(cfg, min_replay=cfg.replay_size))
        sec, comp, states[n] = _timed(_chunk(parts), learner.init_state(parts, 0), reps)
        acting[n] = {"s_per_batched_step": sec / steps_per_chunk, "compile_s": comp}
        print(json.dumps({"acting": n, **acting[n]}), flush=True)
        save({"acting": acting, "learning": learning, "rows": rows})

    n_fill = min(env_counts)
    measure_acting(n_fill)  # the smallest first: the learners then train on what it collected
    for name, flags in recipes.items():  # the learner alone, on the transitions the acting run collected
        cfg = _config(flags, n_fill, steps_per_chunk)
        parts = learner.build(cfg)

        def learn(rs, parts=parts):
            ts, buffer, demo, _ = learner.update(parts, rs.training, rs.buffer, rs.demo, rs.key)
            return rs._replace(training=ts, buffer=buffer, demo=demo, key=jax.random.split(rs.key)[0])

        rs = _with_demo_buffer(parts, states[n_fill])
        sec, comp, _ = _timed(jax.jit(learn), rs, reps)
        learning[name] = {
            "s_per_batched_step": sec,
            "compile_s": comp,
            "updates": cfg.grad_updates_per_step,
            "batch_size": cfg.batch_size,
            "flags": flags,
        }
        print(json.dumps({"learning": name, **learning[name]}), flush=True)
        save({"acting": acting, "learning": learning, "rows": rows})
    for n in env_counts:
        if n not in acting:
            measure_acting(n)
    for n in env_counts:
        for name, flags in recipes.items():
            a, s = acting[n]["s_per_batched_step"], learning[name]["s_per_batched_step"]
            row = {
                "num_envs": n,
                "recipe": name,
                "acting_s": a,
                "learner_s": s,
                "learner_share": s / (a + s),
                "env_steps_per_s": n / (a + s),
            }
            if full and n == max(env_counts):  # one measured training chunk as a check of the sum
                cfg = dataclasses.replace(_config(flags, n, steps_per_chunk), min_replay=0)
                parts = learner.build(cfg)
                sec, comp, states[n] = _timed(_chunk(parts), _with_demo_buffer(parts, states[n]), reps)
                row.update(
                    measured_step_s=sec / steps_per_chunk,
                    measured_env_steps_per_s=n * steps_per_chunk / sec,
                    measured_compile_s=comp,
                )
            rows.append(row)
            print(json.dumps(row), flush=True)
    return {"acting": acting, "learning": learning, "rows": rows}


def main(argv=None) -> int:
    p = ArgumentParser(
        prog="python -m train.profile", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--num-envs", default="1024,4096", help="comma list of env counts")
    p.add_argument("--recipe", action="append", default=[], help="NAME=FLAGS (train.sac flags); repeatable")
    p.add_argument("--reps", type=int, default=3, help="timed calls per measurement")
    p.add_argument("--steps-per-chunk", type=int, default=4, help="batched env steps per timed chunk")
    p.add_argument("--full", action="store_true", help="also time whole training chunks at the largest env count")
    p.add_argument("--json", dest="json_out", default=None)
    args = p.parse_args(argv)
    try:
        env_counts = [int(x) for x in args.num_envs.split(",")]
        recipes = dict(r.split("=", 1) for r in args.recipe) or {"default": ""}
        if min(env_counts) <= 0 or args.reps <= 0 or args.steps_per_chunk <= 0:
            raise ValueError("--num-envs, --reps and --steps-per-chunk must be > 0")
    except ValueError as e:
        return fail(e)
    import jax

    about = {
        "date": time.strftime("%Y-%m-%d"),
        "device": str(jax.devices()[0].device_kind),
        "backend": jax.default_backend(),
        "jax": jax.__version__,
        "python": platform.python_version(),
    }

    def save(partial: dict) -> None:
        if args.json_out:
            with open(args.json_out, "w") as f:
                json.dump({**partial, **about}, f, indent=1)

    save(profile(env_counts, recipes, args.reps, args.steps_per_chunk, args.full, save))
    return 0


if __name__ == "__main__":
    sys.exit(main())
