"""Throughput benchmark (a script, not a test): raw `mjx.step` versus the stable-step macro-step.

    python -m eval.bench --batch 1,16,64,256 --json bench.json          # this machine's default device
    python -m eval.bench --batch 64,1024,4096,16384 --macro-steps 4    # on a GPU
    python -m eval.bench --skip-mjx --cpu-batch 1,16,64                 # the CPU twin only

For each batch size: raw physics steps/s of `mjx.step` (vmapped, `fori_loop` of --raw-steps) of the
standing robot and of a robot whose joints swing (the solver works harder when things move), and
stable-step macro-steps/s with the physics steps inside them (the steps each env really used, not the
masked ones of finished envs), their ratio to the raw rate (the efficiency the while_loop keeps), and
the spread of per-env step lengths. Also the jit compile time of the macro-step, and, on one thread,
the batched CPU MuJoCo twin (`jaxstep.cpu_step.stable_step_batch`) beside raw C `mj_step` of a robot
standing and walking in place (efficiency = physics steps inside the twin's macro-steps per second /
raw steps/s of the standing robot; and of the moving one). Envs get random stair heights (5-15 cm) and crawl steps with random
dx and h, as in training.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

import jaxstep  # noqa: F401  (first: quiets mujoco.mjx's warp notice, jaxstep.compat.quiet_warp_notice)
from mujoco import mjx

from jaxstep import cpu_step
from eval import baseline
from jaxstep import gait
from jaxstep.cli import check_writable, fail, write_atomic
from jaxstep.stable_step import stable_step
from models import stairs


def _batch_data(m, ids, layout, batch, rng):
    d = mujoco.MjData(m)
    stairs.reset_standing(m, d, 0.0, layout)
    d0 = mjx.put_data(m, d)
    heights = jnp.asarray(rng.uniform(0.05, 0.15, size=batch), jnp.float32)
    mocap = jax.vmap(
        lambda h: d0.mocap_pos.at[ids.mocap_ids].set(stairs.stair_mocap_pos(h, jnp.float32(layout.tread), layout))
    )(heights)
    batched = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch,) + x.shape), d0)
    return batched.replace(mocap_pos=mocap)


def bench_raw(mx, data, n_steps, moving=False):
    """Physics steps/s of `mjx.step`; `moving`: joint targets swing sinusoidally (+-0.15 rad, 2 Hz, a
    random phase per env and joint) so contacts and the solver work as in walking, not standing."""
    ctrl0 = data.ctrl
    phase = jax.random.uniform(jax.random.PRNGKey(0), ctrl0.shape, maxval=2 * np.pi)
    dt = float(mx.opt.timestep)

    def one(d, c0, ph):
        def body(i, x):
            if moving:
                x = x.replace(ctrl=c0 + 0.15 * jnp.sin(2 * np.pi * 2.0 * i * dt + ph))
            return mjx.step(mx, x)

        return jax.lax.fori_loop(0, n_steps, body, d)

    roll = jax.jit(jax.vmap(one))
    jax.block_until_ready(roll(data, ctrl0, phase))
    t = time.perf_counter()
    jax.block_until_ready(roll(data, ctrl0, phase))
    return n_steps * data.qpos.shape[0] / (time.perf_counter() - t)


def bench_macro(mx, ids, cfg, data, n_macro, rng):
    batch = data.qpos.shape[0]
    step = jax.jit(jax.vmap(lambda d, leg, dx, dy, h: stable_step(mx, d, leg, dx, dy, h, cfg, ids)))
    actions = [
        (
            jnp.full(batch, baseline.CRAWL_ORDER[k % 4]),
            jnp.asarray(rng.uniform(0.06, 0.14, batch), jnp.float32),
            jnp.zeros(batch, jnp.float32),
            jnp.asarray(rng.uniform(0.10, 0.18, batch), jnp.float32),
        )
        for k in range(n_macro + 1)
    ]
    t = time.perf_counter()
    data, _ = jax.block_until_ready(step(data, *actions[0]))
    compile_s = time.perf_counter() - t
    used, lengths = 0, []
    t = time.perf_counter()
    for k in range(1, n_macro + 1):
        data, res = step(data, *actions[k])
        steps = np.asarray(res.physics_steps)  # syncs: part of the honest cost
        used += int(steps.sum())
        lengths.append(steps)
    wall = time.perf_counter() - t
    lengths = np.concatenate(lengths)
    return {
        "compile_s": compile_s,
        "macro_steps_per_s": n_macro * batch / wall,
        "physics_steps_in_macro_per_s": used / wall,
        "mean_len": float(lengths.mean()),
        "max_len": int(lengths.max()),
        "min_len": int(lengths.min()),
    }


def bench_raw_cpu(m, layout, moving: bool, n_steps: int = 20000, repeats: int = 3) -> float:
    """C `mj_step` steps/s of one robot, one thread (best of `repeats`): standing, or (`moving`) with its
    joint targets swinging as in `bench_raw`, set every 5 steps as the twin's control ticks do."""
    d = mujoco.MjData(m)
    ctrl0, dt = None, float(m.opt.timestep)
    phase = np.random.default_rng(0).uniform(0, 2 * np.pi, m.nu)
    best = 0.0
    for _ in range(repeats):
        stairs.reset_standing(m, d, 0.10, layout)
        ctrl0 = d.ctrl.copy()
        t = time.perf_counter()
        for i in range(n_steps // 5):
            if moving:
                d.ctrl[:] = ctrl0 + 0.15 * np.sin(2 * np.pi * 2.0 * 5 * i * dt + phase)
            mujoco.mj_step(m, d, 5)
        best = max(best, n_steps // 5 * 5 / (time.perf_counter() - t))
    return best


def bench_cpu_twin(m, ids, layout, cfg, n_macro, batch: int, rng):
    """The batched CPU twin on one thread: `batch` robots on random stairs taking crawl steps with
    random dx and h (as `bench_macro`); macro-steps/s and the physics steps inside them per second."""
    datas = [mujoco.MjData(m) for _ in range(batch)]
    for d in datas:
        stairs.reset_standing(m, d, float(rng.uniform(0.05, 0.15)), layout)
    reader = cpu_step.Reader(ids, batch)
    used = 0
    t = time.perf_counter()
    for k in range(n_macro):
        res = cpu_step.stable_step_batch(
            m,
            datas,
            np.full(batch, baseline.CRAWL_ORDER[k % 4]),
            rng.uniform(0.06, 0.14, batch),
            np.zeros(batch),
            rng.uniform(0.10, 0.18, batch),
            cfg,
            ids,
            reader,
        )
        used += int(np.sum(res.physics_steps))
    wall = time.perf_counter() - t
    return {"batch": batch, "macro_steps_per_s": n_macro * batch / wall, "physics_steps_in_macro_per_s": used / wall}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m eval.bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--batch", default="1,16,64,256", help="comma-separated batch sizes")
    p.add_argument("--raw-steps", type=int, default=200, help="physics steps per raw measurement")
    p.add_argument("--macro-steps", type=int, default=3, help="timed macro-steps per batch size")
    p.add_argument("--cpu-twin", type=int, default=4, help="macro-steps per robot of the CPU twin (0 to skip)")
    p.add_argument("--cpu-batch", default="1,16,64", help="comma-separated batch sizes of the CPU twin")
    p.add_argument("--skip-mjx", action="store_true", help="only the CPU twin (no MJX measurements)")
    p.add_argument("--unroll", action="store_true", help="unroll the macro-step's substep loop")
    p.add_argument("--skip-raw", action="store_true", help="skip the raw mjx.step measurements")
    p.add_argument("--json", dest="json_out", default=None, help="write results here")
    args = p.parse_args(argv)
    if args.json_out:
        try:
            check_writable(args.json_out, "--json")
        except ValueError as e:
            return fail(e)
    batches = [int(b) for b in args.batch.split(",")]
    layout, cfg = stairs.StairsConfig(), gait.StableStepConfig(unroll_substeps=args.unroll)
    m = stairs.build_model(layout)
    ids = stairs.SceneIds.from_model(m)
    mx = mjx.put_model(m)
    rng = np.random.default_rng(0)
    out = {
        "date": time.strftime("%Y-%m-%d"),
        "unroll_substeps": args.unroll,
        "device": str(jax.devices()[0].device_kind),
        "backend": jax.default_backend(),
        "jax": jax.__version__,
        "mujoco": mujoco.__version__,
        "python": platform.python_version(),
        "rows": [],
    }
    for b in [] if args.skip_mjx else batches:
        data = _batch_data(m, ids, layout, b, rng)
        raw = float("nan") if args.skip_raw else bench_raw(mx, data, args.raw_steps)
        raw_moving = float("nan") if args.skip_raw else bench_raw(mx, data, args.raw_steps, moving=True)
        macro = bench_macro(mx, ids, cfg, data, args.macro_steps, rng)
        row = {
            "batch": b,
            "raw_steps_per_s": raw,
            "raw_moving_steps_per_s": raw_moving,
            **macro,
            "efficiency": macro["physics_steps_in_macro_per_s"] / raw,
            "efficiency_vs_moving": macro["physics_steps_in_macro_per_s"] / raw_moving,
        }
        out["rows"].append(row)
        print(json.dumps(row), flush=True)
    if args.cpu_twin:
        raw, raw_moving = bench_raw_cpu(m, layout, False), bench_raw_cpu(m, layout, True)
        out["cpu_twin"] = {"raw_steps_per_s": raw, "raw_moving_steps_per_s": raw_moving, "rows": []}
        print(json.dumps({k: v for k, v in out["cpu_twin"].items() if k != "rows"}), flush=True)
        for b in (int(x) for x in args.cpu_batch.split(",")):
            row = bench_cpu_twin(m, ids, layout, cfg, args.cpu_twin, b, rng)
            row["efficiency"] = row["physics_steps_in_macro_per_s"] / raw
            row["efficiency_vs_moving"] = row["physics_steps_in_macro_per_s"] / raw_moving
            out["cpu_twin"]["rows"].append(row)
            print(json.dumps({"cpu_twin": row}), flush=True)
    if args.json_out:
        write_atomic(args.json_out, json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
