"""Episodes of the stair task in CPU MuJoCo: the CPU stable step with the shared task definition."""

from __future__ import annotations

import copy
import dataclasses
from typing import NamedTuple

import mujoco
import numpy as np

from jaxstep import cpu_step
from jaxstep import gait, task
from models import stairs


@dataclasses.dataclass(frozen=True)
class EpisodeConfig:
    """What an evaluation episode is."""

    height: float = 0.10  # [m] step height
    stairs: stairs.StairsConfig = stairs.StairsConfig()
    step: gait.StableStepConfig = gait.StableStepConfig()
    task: task.TaskConfig = task.TaskConfig()
    start_xy_noise: float = 0.02  # [m] uniform perturbation of the start position
    start_yaw_noise: float = 0.03  # [rad] uniform perturbation of the start heading
    friction: float | None = None  # sliding friction of feet, stairs and floor (None: the model's, 1.0)
    payload: float = 0.0  # [kg] point mass on the trunk (`stairs.Physics`)

    def __post_init__(self):
        (f_lo, f_hi), (p_lo, p_hi) = stairs.FRICTION_LIMITS, stairs.PAYLOAD_LIMITS
        if self.friction is not None and not f_lo <= self.friction <= f_hi:
            raise ValueError(f"friction must be in [{f_lo}, {f_hi}], got {self.friction}")
        if not p_lo <= self.payload <= p_hi:
            raise ValueError(f"payload must be in [{p_lo}, {p_hi}] kg, got {self.payload}")

    @property
    def physics(self) -> tuple[float, float] | None:
        """(friction, payload [kg]) of the episode, or None where both are the model's own."""
        if self.friction is None and self.payload == 0.0:
            return None
        return (stairs.NOMINAL_FRICTION if self.friction is None else self.friction), self.payload

    @property
    def episode_steps(self) -> int:
        """Macro-steps an episode may take on this course (`task.episode_limit`)."""
        return task.episode_limit(self.task, self.stairs.target_x)


class Scene:
    """A compiled CPU scene for one stairs layout; names resolved once."""

    def __init__(self, cfg: stairs.StairsConfig):
        self.cfg = cfg
        self.model = stairs.build_model(cfg)
        self.data = mujoco.MjData(self.model)
        self.ids = stairs.SceneIds.from_model(self.model, cfg.n_stairs)


def draw_start_noise(cfg: EpisodeConfig, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """A start perturbation drawn from `rng`: (xy offset (2,) [m], yaw [rad])."""
    xy = rng.uniform(-cfg.start_xy_noise, cfg.start_xy_noise, size=2)
    return xy, float(rng.uniform(-cfg.start_yaw_noise, cfg.start_yaw_noise))


def start_noise(cfg: EpisodeConfig, seed: int) -> tuple[np.ndarray, float]:
    """The seeded start perturbation of episode `seed`: (xy offset (2,) [m], yaw [rad]).
    Shared by the CPU episodes and the MJX sweep, so both start episode `seed` identically."""
    return draw_start_noise(cfg, np.random.default_rng(seed))


def start_pose(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    cfg: stairs.StairsConfig,
    height: float,
    xy,
    yaw: float,
    tread: float | None = None,
    steps: int | None = None,
) -> None:
    """Standing keyframe moved by xy (2,) [m] and turned by yaw [rad], in front of a flight of `steps`
    steps of `height` [m] and `tread` [m] (None: the layout's)."""
    stairs.reset_standing(m, d, height, cfg, tread, steps)
    d.qpos[0:2] += xy
    rot = np.zeros(4)
    mujoco.mju_mulQuat(rot, np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]), d.qpos[3:7].copy())
    d.qpos[3:7] = rot
    mujoco.mj_forward(m, d)


class StepOutcome(NamedTuple):
    """What one macro-step of `CpuTask` (or, batched over its rows, `CpuTasks`) gives back."""

    obs: np.ndarray  # (cfg.task.obs_width,) float64
    verdict: task.Verdict
    result: gait.StepResult


class CpuTasks:
    """A batch of `n` episodes of the stair task in CPU MuJoCo, one `MjData` each (env 0 uses
    `scene.data`), stepped together by the batched twin (`cpu_step.stable_step_batch`) and judged by
    `task.judge_step`: the same definition as the Brax env's. Each env resets on its own."""

    def __init__(self, scene: Scene, cfg: EpisodeConfig, n: int = 1):
        self.scene, self.cfg, self.n = scene, cfg, n
        self.datas = [scene.data] + [mujoco.MjData(scene.model) for _ in range(n - 1)]
        self.models = [scene.model] * n  # an env gets a model of its own once its physics is drawn
        self.friction = np.full(n, float(scene.model.geom_friction[scene.ids.foot_geoms[0], 0]))
        self.payload = np.zeros(n)
        self.reader = cpu_step.Reader(scene.ids, n)
        self.height, self.goal, self.steps = np.zeros(n), np.zeros((n, 3)), np.zeros(n, dtype=np.int64)
        self.tread, self.stairs = np.full(n, cfg.stairs.tread), np.full(n, cfg.stairs.n_stairs, dtype=np.int64)
        self.passed, self.best_x, self.com = np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros((n, 3))
        self.feet, self.footholds = np.zeros((n, 4, 3)), np.zeros((n, 4, 3))  # [m] as last measured; `update_footholds`

    def reset(
        self,
        i: int,
        height: float,
        xy=(0.0, 0.0),
        yaw: float = 0.0,
        tread: float | None = None,
        steps: int | None = None,
        physics: tuple[float, float] | None = None,
    ) -> np.ndarray:
        """Starts env i's episode before a flight of `steps` steps (None: the layout's) of `height` [m]
        and `tread` [m] (None: the layout's), with `physics` = (friction, payload [kg]) (None: the
        model's own, `stairs.Physics`); returns its first observation."""
        layout = self.cfg.stairs
        if physics is not None:
            self._set_physics(i, *physics)
        tread = layout.tread if tread is None else float(tread)
        steps = layout.n_stairs if steps is None else int(steps)
        start_pose(self.models[i], self.datas[i], layout, height, np.asarray(xy, dtype=np.float64), yaw, tread, steps)
        self.height[i], self.steps[i], self.passed[i] = float(height), 0, 0
        self.tread[i], self.stairs[i] = tread, steps
        self.goal[i] = stairs.goal_position(np.float64(height), layout, np.float64(tread), np.int64(steps))
        obs, meas = self._observe(np.array([i]), start=True)
        self.com[i] = meas.com[0]
        self.best_x[i] = meas.com[0, 0]
        return obs[0]

    def _set_physics(self, i: int, friction: float, payload: float) -> None:
        """Env i's model: the scene's, with the sliding friction of feet and terrain and a trunk payload."""
        base = self.scene.model
        if self.models[i] is base:
            self.models[i] = copy.copy(base)
        m = self.models[i]
        m.geom_friction[:], m.body_mass[:], m.body_subtreemass[:] = stairs.physics_fields(
            base.geom_friction, base.body_mass, base.body_subtreemass, self.scene.ids, float(friction), float(payload)
        )
        self.friction[i], self.payload[i] = friction, payload

    def _observe(self, rows: np.ndarray, start: bool = False):
        """(observations, measurement) of envs `rows`; `start`: at an episode's start, where each foot's
        foothold is where it stands. The footholds join the observation where `cfg.task.footholds`, the course
        as the critic reads it (`task.privileged_observation`) where `cfg.task.privileged`."""
        self.reader.read(self.datas, rows)
        meas = self.reader.measurement(rows)
        if start:
            self.footholds[rows] = meas.feet
        self.feet[rows] = meas.feet
        holds = self.footholds[rows] if self.cfg.task.footholds else None
        obs = task.observation(self.goal[rows], meas.com, meas.feet, meas.foot_fz, holds)
        if self.cfg.task.privileged:
            h, t, n = self.height[rows], self.tread[rows], self.stairs[rows]
            edges = stairs.flight_edges(h, t, self.cfg.stairs, n)
            extra = task.privileged_observation(
                meas.com, meas.feet, edges, h, t, n, self.friction[rows], self.payload[rows]
            )
            obs = np.concatenate([obs, extra], axis=-1)
        return obs, meas

    def step(self, actions, rows=None, on_tick=None) -> StepOutcome:
        """One macro-step of envs `rows` (default: all) for actions (len(rows), 4) in [-1, 1]; returns
        their observations, verdicts and step results, batched over `rows`. `on_tick(i, data)` after
        every control tick of every env i still stepping."""
        sc, cfg = self.scene, self.cfg
        rows = np.arange(self.n) if rows is None else np.asarray(rows)
        leg, dx, dy, h = task.action_to_step(np.asarray(actions, dtype=np.float64), cfg.step)
        datas = [self.datas[i] for i in rows]
        tick = None if on_tick is None else (lambda j, d: on_tick(rows[j], d))
        res = cpu_step.stable_step_batch(
            [self.models[i] for i in rows],
            datas,
            leg,
            dx,
            dy,
            h,
            cfg.step,
            sc.ids,
            cpu_step.Reader(sc.ids, len(rows)),
            tick,
        )
        self.steps[rows] += 1
        self.footholds[rows] = task.update_footholds(self.footholds[rows], self.feet[rows], leg)
        obs, meas = self._observe(rows)
        obs, finite = task.finite_observation(obs, np.stack([d.qpos for d in datas]), np.stack([d.qvel for d in datas]))
        finite &= ~np.array([_blew_up(d) for d in datas])
        v = task.judge_step(
            self.com[rows],
            meas.com,
            meas.feet,
            self.goal[rows],
            res.outcome == gait.FELL,
            finite,
            self.passed[rows],
            self.best_x[rows],
            self.steps[rows],
            stairs.flight_edges(self.height[rows], self.tread[rows], cfg.stairs, self.stairs[rows]),
            cfg.task,
        )
        self.passed[rows], self.best_x[rows], self.com[rows] = v.passed, v.best_x, meas.com
        return StepOutcome(obs=obs, verdict=v, result=res)


_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)


def _blew_up(d: mujoco.MjData) -> bool:
    """C MuJoCo met a non-finite state since the episode's reset (it then resets the data itself and
    warns, so the state it leaves is finite: the warning counters tell)."""
    return any(d.warning[w].number > 0 for w in _BAD_STATE)


class CpuTask:
    """One episode at a time of the stair task in CPU MuJoCo (`CpuTasks` of one env, unbatched
    arrays). Used by the Gymnasium env and for rendering."""

    def __init__(self, scene: Scene, cfg: EpisodeConfig):
        self.scene, self.cfg = scene, cfg
        self._tasks = CpuTasks(scene, cfg, 1)

    @property
    def steps(self) -> int:
        return int(self._tasks.steps[0])

    @property
    def height(self) -> float:
        return float(self._tasks.height[0])

    @property
    def com(self) -> np.ndarray:
        """(3,) CoM [m] as last measured."""
        return self._tasks.com[0].copy()

    def reset(
        self, height: float, xy=(0.0, 0.0), yaw: float = 0.0, tread: float | None = None, steps: int | None = None
    ) -> np.ndarray:
        """Starts an episode before a flight of `steps` steps (None: the layout's) of `height` [m] and
        `tread` [m] (None: the layout's); returns the first observation."""
        return self._tasks.reset(0, height, xy, yaw, tread, steps)

    @property
    def course(self) -> tuple[float, float, int]:
        """(height [m], tread [m], steps) of the current episode."""
        t = self._tasks
        return float(t.height[0]), float(t.tread[0]), int(t.stairs[0])

    def step(self, action, on_tick=None) -> StepOutcome:
        """One macro-step for action (4,) in [-1, 1]; `on_tick(data)` after every control tick."""
        tick = None if on_tick is None else (lambda i, d: on_tick(d))
        out = self._tasks.step(np.asarray(action, dtype=np.float64)[None], on_tick=tick)
        return StepOutcome(
            obs=out.obs[0],
            verdict=task.Verdict(*(_first(x) for x in out.verdict)),
            result=gait.StepResult(*(np.asarray(x)[0].item() for x in out.result)),
        )


def _first(x):
    """Row 0 of a batched verdict field (StepReward: row 0 of each term)."""
    if isinstance(x, task.StepReward):
        return task.StepReward(*(np.asarray(t)[0] for t in x))
    return np.asarray(x)[0]


class _Episode:
    """Book-keeping of one episode in a batch slot."""

    def __init__(self, seed: int, com_x: float):
        self.seed, self.ret, self.outcomes, self.physics_steps = seed, 0.0, [0, 0, 0, 0], 0
        self.terms = {name: 0.0 for name in task.StepReward._fields}
        self.success = self.fell = False
        self.com_x = com_x

    def add(self, j: int, out: StepOutcome) -> bool:
        """Adds row j of a batched step; returns whether the episode ended."""
        v = out.verdict
        self.physics_steps += int(out.result.physics_steps[j])
        self.outcomes[int(out.result.outcome[j])] += 1
        for name, x in zip(task.StepReward._fields, v.terms):
            self.terms[name] += float(x[j])
        self.ret += float(v.reward[j])
        self.fell, self.success, self.com_x = bool(v.fell[j]), bool(v.success[j]), float(v.com[j, 0])
        return self.fell or self.success

    def record(self, cfg: EpisodeConfig, steps: int) -> dict:
        return {
            "seed": self.seed,
            "height": cfg.height,
            "success": self.success,
            "fell": self.fell,
            "steps": steps,
            "physics_steps": self.physics_steps,
            "final_x": self.com_x,
            "return": self.ret,
            "reward_terms": dict(self.terms),
            "outcomes": dict(zip(gait.OUTCOME_NAMES, self.outcomes)),
        }


def on_own_gait(policy, cfg: EpisodeConfig) -> EpisodeConfig:
    """`cfg` with the stable step that `policy` acts for: its `step_cfg` (an exported policy's recorded
    gait, `eval.policy.step_config`; a scripted crawl's own), else `cfg.step`; and with the observation it
    reads: footholds (`task.TaskConfig.footholds`) where the policy says so (`footholds`), else `cfg`'s."""
    footholds = getattr(policy, "footholds", cfg.task.footholds)
    return dataclasses.replace(
        cfg, step=getattr(policy, "step_cfg", cfg.step), task=dataclasses.replace(cfg.task, footholds=bool(footholds))
    )


def gait_record(policy, cfg: EpisodeConfig) -> dict:
    """The gait settings (`gait.GAIT_LIMITS` fields) that `policy`'s episodes of `cfg` run on
    (`on_own_gait`), for an evaluation's records: {field: value} for pitch_gain, max_pitch, stand_height and
    stand_drop."""
    step = on_own_gait(policy, cfg).step
    return {k: float(getattr(step, k)) for k in gait.GAIT_LIMITS}


def run_episodes(
    policy, scene: Scene, cfg: EpisodeConfig, seeds, batch: int = 16, on_tick=None, progress=None
) -> list[dict]:
    """One episode per seed (in order of `seeds`), `batch` at a time on the batched twin: a finished
    episode's slot takes the next seed. Returns their records (as `run_episode`). The policy acts on
    each env's observation alone, so a record does not depend on the batch it ran in.
    `on_tick(i, data)` after every control tick of slot i; `progress(n)` after n more episodes ended.
    The episodes run on the policy's own stable step (`on_own_gait`)."""
    seeds = list(seeds)
    cfg = on_own_gait(policy, cfg)
    n = max(1, min(batch, len(seeds)))
    env = CpuTasks(scene, cfg, n)
    records: dict[int, dict] = {}
    slots: list[tuple[int, _Episode] | None] = [None] * n
    obs = np.zeros((n, cfg.task.obs_width))
    queue = iter(enumerate(seeds))

    def refill(i):
        nxt = next(queue, None)
        slots[i] = None
        if nxt is not None:
            k, seed = nxt
            xy, yaw = start_noise(cfg, seed)
            obs[i] = env.reset(i, cfg.height, xy, yaw, physics=cfg.physics)
            slots[i] = (k, _Episode(seed, float(env.com[i, 0])))

    for i in range(n):
        refill(i)
    while any(s is not None for s in slots):
        rows = np.array([i for i, s in enumerate(slots) if s is not None])
        actions = np.stack([policy.act(obs[i], int(env.steps[i])) for i in rows])
        out = env.step(actions, rows, on_tick)
        for j, i in enumerate(rows):
            k, ep = slots[i]
            obs[i] = out.obs[j]
            if ep.add(j, out) or env.steps[i] >= cfg.episode_steps:
                records[k] = ep.record(cfg, int(env.steps[i]))
                if progress is not None:
                    progress(1)
                refill(i)
    return [records[k] for k in range(len(seeds))]


def run_episode(policy, scene: Scene, cfg: EpisodeConfig, seed: int, on_tick=None) -> dict:
    """One episode; returns its record (success, fall, macro-steps, return, reward terms, outcomes).
    `on_tick(data)` is called after every control tick of every stable step (rendering)."""
    tick = None if on_tick is None else (lambda i, d: on_tick(d))
    return run_episodes(policy, scene, cfg, [seed], batch=1, on_tick=tick)[0]


def summarize(records: list[dict]) -> dict:
    """Success rate, falls and mean macro-steps of the successful episodes."""
    n = len(records)
    wins = [r for r in records if r["success"]]
    return {
        "episodes": n,
        "success_rate": len(wins) / n if n else 0.0,
        "falls": sum(r["fell"] for r in records),
        "mean_steps": float(np.mean([r["steps"] for r in wins])) if wins else None,
    }
