"""Orbax checkpoints of the whole run state (networks, optimisers, alpha, counters, envs, replay).

Orbax writes each checkpoint into a temporary directory and renames it into place when complete,
so a run killed mid-save leaves at most a temporary directory, which `CheckpointManager` ignores.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import jax
import numpy as np
import orbax.checkpoint as ocp

from train.learner import RunState


LAST_FINITE = "last-finite"  # the run directory's copy of its latest checkpoint whose state was all finite
BEST = "best"  # the run directory's copy of the checkpoint whose actor scored best on the evaluation grid


def manager(out: str | Path, keep: int, name: str = "checkpoints") -> ocp.CheckpointManager:
    """The orbax manager of `out/name` (`checkpoints`; `LAST_FINITE` to read that copy)."""
    path = (Path(out) / name).absolute()
    own = {}
    if jax.process_count() > 1:  # several processes (train.devices): each saves its own state, on its own
        i = jax.process_index()
        own["multiprocessing_options"] = ocp.options.MultiprocessingOptions(primary_host=i, active_processes={i})
    return ocp.CheckpointManager(path, options=ocp.CheckpointManagerOptions(max_to_keep=keep, create=True, **own))


def _tree(rs: RunState, with_buffer: bool) -> dict:
    tree = {"training": rs.training, "env": rs.env, "key": rs.key, "demo": rs.demo}  # demos are always kept
    if with_buffer:
        tree["buffer"] = rs.buffer
    return tree


def _pack(tree) -> dict:
    """Leaves by index, without the zero-size ones (MJX data has some; orbax cannot store them)."""
    return {f"{i:05d}": x for i, x in enumerate(jax.tree.leaves(tree)) if np.size(x) > 0}


def _unpack(packed: dict, template):
    leaves, treedef = jax.tree.flatten(template)
    if len(packed) != sum(np.size(x) > 0 for x in leaves):
        raise ValueError("checkpoint does not match this configuration's state layout")
    return jax.tree.unflatten(treedef, [packed.get(f"{i:05d}", x) for i, x in enumerate(leaves)])


def buffer_megabytes(rs: RunState) -> float:
    return sum(x.nbytes for x in jax.tree.leaves(rs.buffer)) / 2**20


def save(mngr: ocp.CheckpointManager, step: int, rs: RunState, meta: dict, with_buffer: bool) -> None:
    """Saves at `step` (env steps) and waits until it is on disk; a step already saved is kept."""
    if mngr.latest_step() == step:
        return
    meta = {**meta, "with_buffer": with_buffer}
    mngr.save(
        step,
        args=ocp.args.Composite(
            state=ocp.args.StandardSave(_pack(_tree(rs, with_buffer))), meta=ocp.args.JsonSave(meta)
        ),
        force=True,
    )
    mngr.wait_until_finished()


def _link_or_copy(src: str, dst: str) -> None:
    """A hard link (a saved checkpoint's files never change), or a copy where the file system has none."""
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def complete_steps(root: Path) -> list[int]:
    """The steps of the complete checkpoints in an orbax directory (orbax renames a checkpoint into its step
    number once it is complete)."""
    if not root.is_dir():
        return []
    return sorted(int(p.name) for p in root.iterdir() if p.name.isdigit() and (p / "_CHECKPOINT_METADATA").exists())


def keep_last_finite(mngr: ocp.CheckpointManager, step: int, out: Path) -> Path:
    """Makes `out/last-finite/STEP` the checkpoint `step` of `mngr` (`keep_copy`), so that the rotation of
    --keep-checkpoints never takes the last state known to be finite."""
    return keep_copy(mngr, step, out, LAST_FINITE)


def keep_copy(mngr: ocp.CheckpointManager, step: int, out: Path, name: str) -> Path:
    """Makes `out/name/STEP` the checkpoint `step` of `mngr` (hard-linked: no second write) and removes the
    older one there. The copy is an orbax directory as `checkpoints/` (`manager(out, 1, name)` reads it)."""
    root = Path(out) / name
    dst = root / str(step)
    if step not in complete_steps(root):
        tmp = root / f".{step}.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        root.mkdir(parents=True, exist_ok=True)
        shutil.copytree(Path(mngr.directory) / str(step), tmp, copy_function=_link_or_copy)
        shutil.rmtree(dst, ignore_errors=True)
        tmp.rename(dst)
    for p in root.iterdir():
        if p != dst and p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        elif p != dst:
            p.unlink(missing_ok=True)
    return dst


def latest_meta(mngr: ocp.CheckpointManager) -> dict:
    """The metadata (config, counters, episodes) of the latest complete checkpoint."""
    step = mngr.latest_step()
    if step is None:
        raise FileNotFoundError(f"no complete checkpoint in {mngr.directory}")
    return mngr.restore(step, args=ocp.args.Composite(meta=ocp.args.JsonRestore()))["meta"]


def restore(mngr: ocp.CheckpointManager, template: RunState) -> tuple[RunState, dict, int]:
    """The latest checkpoint restored into the structure of `template`; (state, meta, step)."""
    step = mngr.latest_step()
    meta = latest_meta(mngr)
    template_tree = _tree(template, meta["with_buffer"])
    abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, _pack(template_tree))
    packed = mngr.restore(step, args=ocp.args.Composite(state=ocp.args.StandardRestore(abstract)))["state"]
    tree = _unpack(packed, template_tree)
    rs = RunState(
        training=tree["training"],
        env=tree["env"],
        buffer=tree.get("buffer", template.buffer),
        demo=tree["demo"],
        key=tree["key"],
    )
    return rs, meta, step


def dump_json(path: Path, obj) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1))
    tmp.replace(path)
