"""Which devices and processes a run trains on (`--devices`, `--coordinator`, `--num-processes`, `--process-id`).

The data parallelism itself is `train.learner`'s (Brax's: pmap over the local devices, gradients and the
observation normaliser averaged over every device of every process). Only process 0 writes files.
"""

from __future__ import annotations

from train.config import TrainConfig


def check_distributed(coordinator: str, num_processes: int, process_id: int) -> None:
    """Raises ValueError naming the flag where `--coordinator`, `--num-processes` and `--process-id` do not fit."""
    if num_processes < 1:
        raise ValueError(f"--num-processes must be >= 1, got {num_processes}")
    if not 0 <= process_id < num_processes:
        raise ValueError(f"--process-id must be in [0, --num-processes - 1], got {process_id} of {num_processes}")
    if coordinator and num_processes == 1:
        raise ValueError("--coordinator needs --num-processes > 1 (one process needs no coordinator)")
    if num_processes > 1:
        host, _, port = coordinator.rpartition(":")
        if not host or not port.isdigit():
            raise ValueError(f"--num-processes > 1 needs --coordinator HOST:PORT (process 0's), got {coordinator!r}")


def initialize(cfg: TrainConfig) -> None:
    """`jax.distributed.initialize` for a run over several processes (`--num-processes` > 1); nothing for one.
    Before any other use of JAX."""
    if cfg.num_processes > 1:
        import jax

        jax.distributed.initialize(
            coordinator_address=cfg.coordinator, num_processes=cfg.num_processes, process_id=cfg.process_id
        )


def writes_files(cfg: TrainConfig) -> bool:
    """Whether this process writes the run's files (checkpoints, policy, curves, logs): process 0 only."""
    return cfg.process_id == 0


def resolve_devices(cfg: TrainConfig, backend: str, local_devices: int) -> int:
    """The local devices the run spreads over (`--devices`; 0: all `local_devices`); ValueError naming the flag
    where they are more than there are, where the envs or the batch do not split evenly over all processes'
    devices, or where the envs are not MJX's."""
    n = cfg.devices or (local_devices if backend == "mjx" else 1)
    if backend != "mjx" and (n > 1 or cfg.num_processes > 1):
        raise ValueError(
            f"--devices {n} / --num-processes {cfg.num_processes}: data parallelism is for --backend mjx"
            f" (this run's envs: {backend})"
        )
    if n > local_devices:
        raise ValueError(f"--devices {n} is more than the {local_devices} local device(s) JAX sees")
    if cfg.num_processes > 1 and n != local_devices:
        raise ValueError(f"--devices {n}: a run over several processes trains on all {local_devices} local devices")
    shards = n * cfg.num_processes
    if cfg.num_envs % shards:
        raise ValueError(
            f"--num-envs {cfg.num_envs} does not divide by the {shards} devices (--devices x --num-processes)"
        )
    for name, size in (("batch-size", cfg.batch_size - cfg.demo_batch), ("demo-ratio", cfg.demo_batch)):
        if size % shards:
            raise ValueError(f"--{name}: {size} transitions of every batch do not split over {shards} devices")
    return n


def process_view(cfg: TrainConfig):
    """(cfg, out) of this process: process 0's as given; another's writes into a temporary directory of its own
    instead of --out, without evaluations or a progress bar."""
    import dataclasses
    import tempfile
    from pathlib import Path

    if writes_files(cfg):
        return cfg, Path(cfg.out)
    out = tempfile.mkdtemp(prefix=f"jaxstep-process{cfg.process_id}-")
    return dataclasses.replace(cfg, out=out, eval_every=0, progress=False), Path(out)
