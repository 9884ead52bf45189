"""Evaluation episodes on all cores: blocks of seeds run on the batched CPU twin in worker processes.

A record depends only on its policy, episode config and seed (`cpu_episode.run_episodes` is
batch-invariant), so any number of workers gives the records of one worker, in the same order.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed

from jaxstep import cpu_episode

MAX_BATCH = 32  # envs stepped together in one worker (the twin's efficiency grows with the batch)
_SCENES: dict = {}  # per process: one compiled scene per stairs layout


def default_workers() -> int:
    """All cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _scene(layout) -> cpu_episode.Scene:
    if layout not in _SCENES:
        _SCENES[layout] = cpu_episode.Scene(layout)
    return _SCENES[layout]


def _run_block(policy, cfg: cpu_episode.EpisodeConfig, seeds: list[int]) -> list[dict]:
    return cpu_episode.run_episodes(policy, _scene(cfg.stairs), cfg, seeds, batch=len(seeds))


def _blocks(seeds: list[int], workers: int) -> list[list[int]]:
    """Contiguous blocks of about equal size, at most MAX_BATCH each, at least one per worker."""
    if not seeds:
        return []
    count = workers * math.ceil(len(seeds) / (workers * MAX_BATCH))
    size = math.ceil(len(seeds) / count)
    return [seeds[i : i + size] for i in range(0, len(seeds), size)]


def run_jobs(jobs, workers: int = 1, progress: bool = False, desc: str = "episodes") -> list[list[dict]]:
    """jobs: [(policy, EpisodeConfig, seeds)] -> for each job, its records in seed order.

    workers = 1 runs here; more run in that many spawned processes (never forked: the caller may hold
    JAX or threads). `progress` shows a bar on stderr."""
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    tasks = [(j, block) for j, (_, _, seeds) in enumerate(jobs) for block in _blocks(list(seeds), workers)]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sum(len(b) for _, b in tasks), unit="ep", desc=desc, file=sys.stderr, mininterval=1.0)
    results: dict[tuple[int, int], list[dict]] = {}
    if workers == 1:
        for k, (j, block) in enumerate(tasks):
            policy, cfg, _ = jobs[j]
            results[k] = cpu_episode.run_episodes(
                policy, _scene(cfg.stairs), cfg, block, batch=MAX_BATCH, progress=bar.update if bar else None
            )
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=ctx) as pool:
            futures = {pool.submit(_run_block, jobs[j][0], jobs[j][1], block): k for k, (j, block) in enumerate(tasks)}
            for f in as_completed(futures):
                results[futures[f]] = f.result()
                if bar:
                    bar.update(len(results[futures[f]]))
    if bar:
        bar.close()
    out: list[list[dict]] = [[] for _ in jobs]
    for k, (j, _) in enumerate(tasks):
        out[j].extend(results[k])
    return out


def run_seeds(policy, cfg: cpu_episode.EpisodeConfig, seeds, workers: int = 1, progress: bool = False) -> list[dict]:
    """Records of one episode per seed, in seed order (see `run_jobs`)."""
    return run_jobs([(policy, cfg, list(seeds))], workers, progress)[0]
