"""Training environments on the CPU twin: `--num-envs` stair tasks stepped in worker processes.

Each worker process holds its share of the envs as one `jaxstep.cpu_episode.CpuTasks` batch (C MuJoCo and the
batched NumPy gait maths; no JAX) and, per batched env step, takes the actions, runs one stable step of
every env, and auto-resets finished envs with a fresh course (height, tread, steps), physics (friction,
payload; where randomised) and start pose. What it returns
mirrors the Brax env under `jaxstep.env.wrap_for_training`: next observations (a reset env's first
observation), rewards, `done` (fall, success or the episode limit), Brax's `truncation` flag, the
per-step metrics of `jaxstep.task.METRIC_NAMES` and each finished episode's summary. The task is the one
the MJX env uses (`jaxstep.task`), so only where the physics runs differs.

A worker that dies, or does not answer a step within `timeout` seconds (it is then killed), is replaced by
a fresh one: its envs' episodes end as falls (reward r_fall, done), they start again, and `restarts` counts
the event. A physics blow-up inside a worker ends that episode as a fall, as in MJX (`task.judge_step`).

The workers ignore SIGINT and SIGTERM: a Ctrl-C, which the terminal sends to the whole process group, is
the main process's to handle (`train.sac.StopSignal`); it stops them with `close`.
"""

from __future__ import annotations

import atexit
import dataclasses
import multiprocessing
import signal
from typing import NamedTuple

import numpy as np

from jaxstep import cpu_episode, curriculum, task
from models import stairs

FINISHED_FIELDS = (
    "done",
    "success",
    "fell",
    "blowup",
    "return",
    "length",
    "height",
    "tread",
    "stairs",
    "passed",
    "level",
    "friction",
    "payload",
    "full",
)


def finished_fields(courses) -> tuple[str, ...]:
    """The fields of a finished episode's summary: `FINISHED_FIELDS`, and "axis" (the one its level banded)
    where the curriculum bands another axis than the riser in some episodes, as the MJX env's."""
    return FINISHED_FIELDS + (("axis",) if courses.levels and courses.height_share < 1.0 else ())


def initial_levels(n: int, courses, seed: int) -> np.ndarray:
    """(n,) or (n, 4) int: n envs' first curriculum levels, drawn up to `courses.init_level` from a stream of
    `seed` of their own (all 0 at the default init level)."""
    u = np.random.default_rng(np.random.SeedSequence([seed, 1 << 20])).uniform(size=level_shape(n, courses))
    return curriculum.initial_level(u, courses.init_level).astype(np.int64)


def level_shape(n: int, courses) -> tuple[int, ...]:
    """The shape of n envs' curriculum levels: (n,), or (n, 4) with a level per axis (`curriculum.AXES`)."""
    return (n, len(curriculum.AXES)) if courses.per_axis else (n,)


class BatchStep(NamedTuple):
    """One batched env step of all envs, as NumPy arrays with a leading env axis."""

    obs: np.ndarray  # (N, obs size) next observation (the first one of a new episode where done)
    reward: np.ndarray  # (N,)
    done: np.ndarray  # (N,) 1.0 where the episode ended (fall, success or the step limit)
    truncation: np.ndarray  # (N,) 1.0 where it ended at the step limit only (Brax's EpisodeWrapper)
    ep_steps: np.ndarray  # (N,) macro-steps of each env's current episode (0 after a reset)
    course: np.ndarray  # (N, 2) tread [m] and number of steps of each env's current course (the new one where done)
    level: np.ndarray  # (N,) each env's curriculum level, (N, 4) per axis (the new one where done; 0 without)
    metrics: dict  # METRIC_NAMES -> (N,)
    finished: dict  # `finished_fields` -> (N,), zero where no episode ended


@dataclasses.dataclass(frozen=True)
class WorkerSpec:
    """What one worker runs: its envs and the task they share."""

    n: int
    seed: int
    courses: object  # models.stairs.Courses: the ranges each episode's course is drawn from
    episode: object  # jaxstep.cpu_episode.EpisodeConfig (height unused: drawn per episode)
    episode_steps: int  # the episode limit (the MJX env's `EnvConfig.episode_steps`)
    physics: stairs.Physics = stairs.Physics()  # friction and payload ranges (off: None each)


class _Envs:
    """The envs of one worker (runs inside the worker process)."""

    def __init__(self, spec: WorkerSpec):
        self.spec = spec
        self.rng = np.random.default_rng(spec.seed)
        self.tasks = cpu_episode.CpuTasks(cpu_episode.Scene(spec.episode.stairs), spec.episode, spec.n)
        self.nominal_friction = float(self.tasks.friction[0])
        self.ret = np.zeros(spec.n)
        self.obs = np.zeros((spec.n, spec.episode.task.obs_width))
        self.level = np.zeros(level_shape(spec.n, spec.courses), dtype=np.int64)  # per env, or per env and axis
        self.full = np.zeros(spec.n, dtype=bool)  # the episode drawn from the full ranges, its level held
        self.axis = np.zeros(spec.n, dtype=np.int64)  # the axis each env's episode bands (-1: none)

    def reset(self, i: int) -> None:
        courses, ph, friction = self.spec.courses, self.spec.physics, None
        if courses.levels:
            height, tread, steps, friction, self.full[i], self.axis[i] = courses.draw_at(
                self.rng, self.level[i], ph.friction
            )
        else:
            height, tread, steps = courses.draw(self.rng)
        xy, yaw = cpu_episode.draw_start_noise(self.spec.episode, self.rng)
        physics = ph.draw(self.rng, self.nominal_friction) if ph.randomised else None
        if friction is not None:  # the curriculum's friction; the payload stays as drawn
            physics = (friction, physics[1])
        self.obs[i] = self.tasks.reset(i, height, xy, yaw, tread, steps, physics)
        self.ret[i] = 0.0

    def reset_all(self, level: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Fresh episodes in every env, at curriculum levels `level` (n,), or (n, 4) per axis (None: as they
        are): (first observations (n, obs size), courses (n, 2))."""
        if level is not None:
            self.level[:] = level
        for i in range(self.spec.n):
            self.reset(i)
        return self.obs.copy(), self.course()

    def course(self) -> np.ndarray:
        """(n, 2) tread [m] and number of steps of each env's current course."""
        return np.stack([self.tasks.tread, self.tasks.stairs.astype(float)], axis=1)

    def step(self, actions: np.ndarray) -> BatchStep:
        heights, treads = self.tasks.height.copy(), self.tasks.tread.copy()
        friction, payload = self.tasks.friction.copy(), self.tasks.payload.copy()
        flights, axis = self.tasks.stairs.astype(float), self.axis.copy()
        levels = (curriculum.played_level(self.level, axis) if self.level.ndim > 1 else self.level).astype(float)
        out = self.tasks.step(actions)
        v = out.verdict
        self.ret += v.reward
        limit = self.tasks.steps >= self.spec.episode_steps
        ended = v.fell | v.success
        done = ended | limit
        metrics = {f"reward/{n}": np.asarray(x, dtype=np.float64) for n, x in zip(task.StepReward._fields, v.terms)}
        metrics.update(
            success=v.success.astype(float),
            fell=v.fell.astype(float),
            blowup=v.blowup.astype(float),
            height=heights,
            tread=treads,
            stairs=flights,
            friction=friction,
            payload=payload,
            com_x=v.com[:, 0].copy(),
            physics_steps=np.asarray(out.result.physics_steps, dtype=float),
        )
        finished = {
            "done": done.astype(float),
            "success": (v.success & done).astype(float),
            "fell": (v.fell & done).astype(float),
            "blowup": (v.blowup & done).astype(float),
            "return": np.where(done, self.ret, 0.0),
            "length": np.where(done, self.tasks.steps, 0).astype(float),
            "height": np.where(done, heights, 0.0),
            "tread": np.where(done, treads, 0.0),
            "stairs": np.where(done, flights, 0.0),
            "passed": np.where(done, v.passed, 0).astype(float),
            "level": np.where(done, levels, 0.0),
            "friction": np.where(done, friction, 0.0),
            "payload": np.where(done, payload, 0.0),
            "full": (self.full & done).astype(float),
        }
        if "axis" in finished_fields(self.spec.courses):
            finished["axis"] = np.where(done, axis, 0).astype(float)
        if self.spec.courses.levels:
            courses = self.spec.courses
            fell = curriculum.fell_short(v.fell[done], v.passed[done], flights[done], courses.demote_progress)
            outcome = (v.success[done], fell, self.rng.uniform(size=int(done.sum())), courses.levels)
            if self.level.ndim > 1:  # per axis: only the level of the axis each episode banded moves
                self.level[done] = curriculum.next_axis_levels(self.level[done], axis[done], *outcome, self.full[done])
            else:
                self.level[done] = curriculum.next_level(self.level[done], *outcome, held=self.full[done])
        self.obs[:] = out.obs
        for i in np.flatnonzero(done):
            self.reset(i)
        return BatchStep(
            obs=self.obs.copy(),
            reward=np.asarray(v.reward, dtype=float),
            done=done.astype(float),
            truncation=(limit & ~ended).astype(float),
            ep_steps=self.tasks.steps.copy(),
            course=self.course(),
            level=self.level.copy(),
            metrics=metrics,
            finished=finished,
        )


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)  # the main process's to handle: the workers ignore them


def _worker(conn, spec: WorkerSpec) -> None:
    for sig in STOP_SIGNALS:  # first: one sent while this process started (blocked until now) is dropped
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    envs = _Envs(spec)
    while True:
        try:
            cmd, arg = conn.recv()
        except (EOFError, ConnectionError, OSError):  # the main process is gone
            return
        if cmd == "reset":
            conn.send(envs.reset_all(arg))
        elif cmd == "step":
            conn.send(envs.step(arg))
        else:
            conn.close()
            return


START_TIMEOUT = 600.0  # [s] the longest a worker may take to start and answer its first reset


class CpuEnvPool:
    """`num_envs` CPU-twin envs split over `workers` processes (spawned, so the caller may hold JAX).
    `timeout` [s]: the longest a worker may take to answer a step before it is killed and replaced."""

    def __init__(
        self,
        num_envs: int,
        workers: int,
        seed: int,
        courses,
        episode_cfg,
        episode_steps: int,
        physics: stairs.Physics = stairs.Physics(),
        timeout: float = 120.0,
    ):
        if not 1 <= workers <= num_envs:
            raise ValueError(f"--workers must be in [1, --num-envs], got {workers}")
        bounds = np.linspace(0, num_envs, workers + 1).round().astype(int)
        self.slices = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
        self.num_envs, self.seed, self.restarts, self.timeout = num_envs, seed, 0, timeout
        self._closed = False
        self.episode_cfg = episode_cfg
        self._specs = [
            WorkerSpec(
                n=s.stop - s.start,
                seed=0,
                courses=courses,
                physics=physics,
                episode=episode_cfg,
                episode_steps=episode_steps,
            )
            for s in self.slices
        ]
        self._ctx = multiprocessing.get_context("spawn")
        self._procs, self._conns = [None] * workers, [None] * workers
        self._starts = [0] * workers
        self.ep_steps = np.zeros(num_envs, dtype=np.int64)
        self.course = np.zeros((num_envs, 2))  # tread [m] and steps of each env's current course
        self.level = initial_levels(num_envs, courses, seed)  # each env's curriculum level(s)
        for w in range(workers):
            self._start(w)
        # after the first start, which registers multiprocessing's own exit handler: this one runs before it
        # (that one would wait forever for a worker that ignores its SIGTERM)
        atexit.register(self.close)

    def _start(self, w: int) -> None:
        """(Re)starts worker w with a seed of its own for each start. SIGINT and SIGTERM stay blocked while it
        starts, so that it is born with them blocked until `_worker` ignores them (no KeyboardInterrupt in its
        start-up); this process receives any that came meanwhile once they are unblocked here."""
        seed = int(np.random.SeedSequence([self.seed, w, self._starts[w]]).generate_state(1)[0])
        spec = dataclasses.replace(self._specs[w], seed=seed)
        self._starts[w] += 1
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_worker, args=(child, spec), daemon=True)
        old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            proc.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        child.close()
        self._procs[w], self._conns[w] = proc, parent

    def reset(self, level: np.ndarray | None = None) -> np.ndarray:
        """Fresh episodes in every env, at curriculum levels `level` (N,), or (N, 4) per axis (None: as they
        are, e.g. restored on a resume); (N, obs size) first observations."""
        if level is not None:
            self.level = np.asarray(level, dtype=np.int64).copy()
        for c, sl in zip(self._conns, self.slices):
            c.send(("reset", self.level[sl]))
        self.ep_steps[:] = 0
        parts = [self._recv(w, None, START_TIMEOUT) for w in range(len(self._conns))]
        self.course = np.concatenate([c for _, c in parts])
        return np.concatenate([o for o, _ in parts])

    def _recv(self, w: int, sent_actions, timeout: float | None = None):
        """Worker w's answer; a fresh worker's (`_replace`) where it died or gave none within `timeout` [s]
        (None: `self.timeout`)."""
        conn = self._conns[w]
        try:
            if conn.poll(self.timeout if timeout is None else timeout):
                return conn.recv()
        except (EOFError, ConnectionError, OSError):
            return self._replace(w, sent_actions)
        return self._replace(w, sent_actions)  # no answer: hung

    def _replace(self, w: int, sent_actions):
        """Worker w died or hung: it is killed, a fresh one takes its envs, and their episodes end as falls."""
        self.restarts += 1
        self._conns[w].close()
        self._procs[w].kill()  # a hung one; a dead one is reaped
        self._procs[w].join(timeout=5)
        self._start(w)
        self._conns[w].send(("reset", self.level[self.slices[w]]))
        if not self._conns[w].poll(START_TIMEOUT):
            raise RuntimeError(f"a fresh CPU env worker gave no first observation within {START_TIMEOUT:.0f} s")
        obs, course = self._conns[w].recv()
        if sent_actions is None:
            return obs, course
        n = obs.shape[0]
        sl = self.slices[w]
        r_fall = np.full(n, self.episode_cfg.task.r_fall)
        zeros, ones = np.zeros(n), np.ones(n)
        metrics = {name: zeros.copy() for name in task.METRIC_NAMES}
        metrics.update({"reward/fall": r_fall, "fell": ones})
        finished = {name: zeros for name in finished_fields(self._specs[w].courses)}
        if "axis" in finished:
            finished["axis"] = -ones  # cut short by the restart: no axis's outcome
        finished.update({"done": ones, "fell": ones, "return": r_fall, "length": (self.ep_steps[sl] + 1).astype(float)})
        return BatchStep(
            obs=obs,
            reward=r_fall,
            done=ones,
            truncation=zeros,
            ep_steps=np.zeros(n, dtype=np.int64),
            course=course,
            level=self.level[sl].copy(),
            metrics=metrics,
            finished=finished,
        )

    def step(self, actions: np.ndarray) -> BatchStep:
        """One stable step of every env for actions (N, 4); finished envs restart."""
        self.send(actions)
        return self.recv()

    def send(self, actions: np.ndarray) -> None:
        """Starts one stable step of every env for actions (N, 4); `recv` returns its results (the caller
        may compute meanwhile)."""
        self._sent = np.asarray(actions, dtype=np.float64)
        for w, sl in enumerate(self.slices):
            try:
                self._conns[w].send(("step", self._sent[sl]))
            except (BrokenPipeError, ConnectionError, OSError):
                pass  # the receive finds the worker dead and replaces it

    def recv(self) -> BatchStep:
        """The results of the step `send` started."""
        parts = [self._recv(w, self._sent[sl]) for w, sl in enumerate(self.slices)]
        out = BatchStep(
            obs=np.concatenate([p.obs for p in parts]),
            reward=np.concatenate([p.reward for p in parts]),
            done=np.concatenate([p.done for p in parts]),
            truncation=np.concatenate([p.truncation for p in parts]),
            ep_steps=np.concatenate([p.ep_steps for p in parts]),
            course=np.concatenate([p.course for p in parts]),
            level=np.concatenate([p.level for p in parts]),
            metrics={k: np.concatenate([p.metrics[k] for p in parts]) for k in parts[0].metrics},
            finished={k: np.concatenate([p.finished[k] for p in parts]) for k in parts[0].finished},
        )
        self.ep_steps, self.course, self.level = out.ep_steps.copy(), out.course.copy(), out.level.copy()
        return out

    def kill_worker(self, w: int) -> None:
        """Kills worker w as a crash would (for tests of the recovery)."""
        self._procs[w].kill()
        self._procs[w].join(timeout=5)

    def close(self) -> None:
        """Stops the workers (asked to end; killed after 5 s). Idempotent."""
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        for c in self._conns:
            try:
                c.send(("close", None))
            except (BrokenPipeError, ConnectionError, OSError):
                pass
        for c, p in zip(self._conns, self._procs):
            p.join(timeout=5)
            if p.is_alive():
                p.kill()
                p.join(timeout=5)
            c.close()
