"""The stair-climbing Brax environment: one environment step is one stable step (MJX macro-step).

Observation (`task.OBS_LAYOUT`, 22 floats, world frame, blind: no stair height, no terrain map):
  [0:3]   goal position [m]
  [3:6]   whole-body CoM [m]
  [6:18]  foot-tip positions FR, FL, RR, RL, (x, y, z) each [m]
  [18:22] vertical foot forces, divided by the largest of the four (max-normalised, section 3.6)
Action (`task.ACTION_LAYOUT`) in [-1, 1]^4: leg bin, dx, dy, h mapped onto the paper's ranges.
Reward: eqs. 2-6 (`task.step_reward`; forward progress counts from the episode's furthest CoM x,
`TaskConfig.progress_from`), each term in `metrics`. Termination: fall, success, or a
physics blow-up (NaN/inf: counted in `metrics['blowup']`, ended as a fall); `EpisodeWrapper`
truncates at `TaskConfig.max_steps`.

Each episode draws its own course: the stair height from [height_min, height_max] and, where
`tread_range` / `stairs_range` are set, the tread and the number of stairs of the flight (the scene has
`stairs.n_stairs` boxes; a shorter flight stacks the rest onto its last step). All of it lives in the
mocap bodies of `Data`, so nothing is recompiled. With `focus_share` > 0, that share of the episodes
draws its height, tread and steps from the sub-ranges `focus_height` x `focus_tread` x `focus_stairs`
instead (a static curriculum, `stairs.Courses`). Where `physics` sets ranges, each episode also
draws the sliding friction of feet and terrain and a trunk payload, applied to per-env model fields
(`episode_model`: the episode's `mjx.Model` is built inside the vmapped step, one compiled program).
The policy stays blind: the course enters the observation only through the goal, which sits on the
top platform `stairs.target_past` beyond the last riser; the physics not at all (a payload moves the
measured whole-body CoM, as it would on a robot). Brax's `AutoResetWrapper` would restart every
episode from the env's first state (same height forever); `wrap_for_training` uses
`FreshAutoResetWrapper`, which calls `reset` with a new key instead.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
from brax.envs import base as brax_base
from brax.envs.wrappers import training as brax_training
from mujoco import mjx

from jaxstep import curriculum, gait, task
from jaxstep.stable_step import measure, stable_step
from models import stairs
from models.stairs import Physics


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the training task."""

    height_min: float = 0.05  # [m] stair height range, drawn per episode
    height_max: float = 0.15  # [m]
    stairs: stairs.StairsConfig = stairs.StairsConfig()
    step: gait.StableStepConfig = gait.StableStepConfig()
    task: task.TaskConfig = task.TaskConfig()
    tread_range: tuple[float, float] | None = None  # [m] tread drawn per episode; None: stairs.tread
    stairs_range: tuple[int, int] | None = None  # stairs of the flight drawn per episode; None: stairs.n_stairs
    physics: Physics = Physics()  # friction and trunk payload drawn per episode (off by default)
    start_xy_noise: float = 0.02  # [m] uniform perturbation of the start position
    start_yaw_noise: float = 0.03  # [rad] uniform perturbation of the start heading
    focus_share: float = 0.0  # share of the episodes drawn from the focus ranges (`stairs.Courses`)
    focus_height: tuple[float, float] | None = None  # [m] their height range; None: [height_min, height_max]
    focus_stairs: tuple[int, int] | None = None  # their stairs range; None: `stairs_range`
    focus_tread: tuple[float, float] | None = None  # [m] their tread range; None: `treads`
    curriculum_levels: int = 0  # levels of the adaptive curriculum (`jaxstep.curriculum`); 0: off
    curriculum_height_share: float = 1.0  # share of its episodes whose level bands the riser (`Courses`)
    curriculum_full_share: float = 0.0  # share of its episodes drawn from the full ranges, the level held
    curriculum_per_axis: bool = False  # a level per course axis, only the banded axis's moving (`Courses`)
    curriculum_demote_progress: float = 0.0  # a fall demotes below this share of the flight passed (`Courses`)
    curriculum_init_level: int = 0  # the highest level an env's first episode is drawn at (`Courses`)
    curriculum_whole_stairs: bool = False  # every level draws the flight's stairs from their whole range (`Courses`)

    def __post_init__(self):
        self.courses.check(self.stairs)

    @property
    def treads(self) -> tuple[float, float]:
        """[m] the range the tread is drawn from."""
        return self.tread_range or (self.stairs.tread, self.stairs.tread)

    @property
    def courses(self) -> stairs.Courses:
        """The ranges each episode's course is drawn from."""
        return stairs.Courses(
            heights=(self.height_min, self.height_max),
            treads=self.treads,
            stairs=self.stairs_range or (self.stairs.n_stairs, self.stairs.n_stairs),
            focus_share=self.focus_share,
            focus_heights=self.focus_height,
            focus_stairs=self.focus_stairs,
            focus_treads=self.focus_tread,
            levels=self.curriculum_levels,
            height_share=self.curriculum_height_share,
            full_share=self.curriculum_full_share,
            per_axis=self.curriculum_per_axis,
            demote_progress=self.curriculum_demote_progress,
            init_level=self.curriculum_init_level,
            whole_stairs=self.curriculum_whole_stairs,
        )

    @property
    def episode_steps(self) -> int:
        """Macro-steps an episode may take: `task.episode_limit` of the longest course."""
        return task.episode_limit(self.task, self.courses.farthest_target_x(self.stairs))


METRIC_NAMES = task.METRIC_NAMES


class StairClimbEnv(brax_base.Env):
    """Brax environment of the stair task on MJX."""

    def __init__(self, cfg: EnvConfig = EnvConfig()):
        self.cfg = cfg
        self.mj_model = stairs.build_model(cfg.stairs)
        self.ids = stairs.SceneIds.from_model(self.mj_model, cfg.stairs.n_stairs)
        self.mjx_model = mjx.put_model(self.mj_model)
        d = mujoco.MjData(self.mj_model)
        stairs.reset_standing(self.mj_model, d, 0.0, cfg.stairs)
        self._data0 = mjx.put_data(self.mj_model, d)

    @property
    def observation_size(self) -> int:
        return self.cfg.task.obs_width

    @property
    def action_size(self) -> int:
        return task.ACTION_SIZE

    @property
    def backend(self) -> str:
        return "mjx"

    def start_data(self, rng: jax.Array, height: jax.Array, tread=None, steps=None, model=None) -> mjx.Data:
        """Standing keyframe, perturbed by the random start noise, before the stairs (`start_data_at`)."""
        cfg = self.cfg
        k_xy, k_yaw = jax.random.split(rng)
        xy = jax.random.uniform(k_xy, (2,), minval=-cfg.start_xy_noise, maxval=cfg.start_xy_noise)
        yaw = jax.random.uniform(k_yaw, (), minval=-cfg.start_yaw_noise, maxval=cfg.start_yaw_noise)
        return self.start_data_at(xy, yaw, height, tread, steps, model)

    def start_data_at(
        self, xy: jax.Array, yaw: jax.Array, height: jax.Array, tread=None, steps=None, model=None
    ) -> mjx.Data:
        """Standing keyframe moved by xy (2,) [m] and turned by yaw [rad], before a flight of `steps`
        steps (None: the scene's) of `height` [m] and `tread` [m] (None: the scene's), in `model`
        (None: the nominal one; see `episode_model`)."""
        d = self._data0
        quat = jnp.array([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)])
        qpos = d.qpos.at[:2].add(xy).at[3:7].set(_quat_mul(quat, d.qpos[3:7]))
        tread, steps = self._course(height, tread, steps)
        mocap = d.mocap_pos.at[self.ids.mocap_ids].set(stairs.stair_mocap_pos(height, tread, self.cfg.stairs, steps))
        return mjx.forward(self.mjx_model if model is None else model, d.replace(qpos=qpos, mocap_pos=mocap))

    def episode_model(self, info) -> mjx.Model:
        """The model of an episode: the nominal one, with its drawn friction and payload (info) when
        `cfg.physics` randomises them. Per-env fields of a pytree, so nothing recompiles."""
        if not self.cfg.physics.randomised:
            return self.mjx_model
        m = self.mjx_model
        friction, mass, subtree = stairs.physics_fields(
            m.geom_friction, m.body_mass, m.body_subtreemass, self.ids, info["friction"], info["payload"]
        )
        return m.replace(geom_friction=friction, body_mass=mass, body_subtreemass=subtree)

    def _course(self, height, tread, steps):
        """(tread, steps) as arrays, the scene's defaults where None."""
        sc = self.cfg.stairs
        return (
            jnp.asarray(sc.tread if tread is None else tread, jnp.float32) + 0 * height,
            jnp.asarray(sc.n_stairs if steps is None else steps, jnp.int32),
        )

    def _observe(self, data, info, edges=None):
        """(observation, measurement, goal) of `data`; the footholds of `info` join the observation
        where `cfg.task.footholds` (only then does `info` carry them), the course of `info` as the critic reads it
        (`task.privileged_observation`, from the flight's `edges` where given) where `cfg.task.privileged`."""
        meas = measure(self.ids, data)
        goal = stairs.goal_position(info["height"], self.cfg.stairs, info["tread"], info["stairs"])
        obs = task.observation(goal, meas.com, meas.feet, meas.foot_fz, info.get("footholds"))
        if self.cfg.task.privileged:
            if edges is None:
                edges = stairs.flight_edges(info["height"], info["tread"], self.cfg.stairs, info["stairs"])
            course = (info[k] for k in ("height", "tread", "stairs", "friction", "payload"))
            obs = jnp.concatenate([obs, task.privileged_observation(meas.com, meas.feet, edges, *course)], axis=-1)
        return obs, meas, goal

    def reset(self, rng: jax.Array) -> brax_base.State:
        """A fresh episode (where `cfg.curriculum_levels` is set: `reset_at` curriculum level 0, or a level drawn
        up to `cfg.curriculum_init_level`, on every axis with per-axis levels)."""
        if self.cfg.curriculum_levels:
            shape = (len(curriculum.AXES),) if self.cfg.curriculum_per_axis else ()
            level = jnp.zeros(shape, jnp.int32)
            if self.cfg.curriculum_init_level:  # static: no draw at the default, the same stream as before
                rng, k_level = jax.random.split(rng)
                level = curriculum.initial_level(jax.random.uniform(k_level, shape), self.cfg.curriculum_init_level)
            return self.reset_at(rng, level)
        rng, k_h, k_t, k_n, k_f, k_p, k_start = jax.random.split(rng, 7)
        height, tread, steps = self._draw_course(k_h, k_t, k_n)
        physics = self._draw_physics(k_f, k_p)
        model = self.episode_model(physics)
        return self.state_from(
            self.start_data(k_start, height, tread, steps, model), height, rng, tread, steps, physics
        )

    def reset_at(self, rng: jax.Array, level: jax.Array) -> brax_base.State:
        """A fresh episode at curriculum level `level` () int (per-axis levels: (4,), one per
        `curriculum.AXES`): its riser from that level's band and its stairs, tread and friction up to that
        level's cap, or one of those in the band and the riser capped, or, in a full share of the episodes,
        every axis from its whole range (`stairs.Courses.course_of`), its payload as `cfg.physics` draws it.
        `info['level']` is the level of the axis it banded, `info['axis']` that axis (where the riser is not
        always the one) and `info['levels']` the per-axis levels."""
        courses, frictions = self.cfg.courses, self.cfg.physics.friction
        rng, k_u, k_side, k_f, k_p, k_start = jax.random.split(rng, 6)
        a, full = jnp.zeros(()), jnp.zeros((), bool)
        if courses.height_share < 1.0:  # static: at the defaults, the draws of earlier versions
            k_u, k_axis = jax.random.split(k_u)
            a = jax.random.uniform(k_axis, ())
        if courses.full_share > 0.0:
            k_side, k_full = jax.random.split(k_side)
            full = jax.random.uniform(k_full, ()) < courses.full_share
        height, tread, steps, friction = courses.course_of(
            level, jax.random.uniform(k_u, (4,)), jax.random.uniform(k_side, ()), a, frictions, full
        )
        physics = self._draw_physics(k_f, k_p)
        if friction is not None:
            physics["friction"] = friction
        model = self.episode_model(physics)
        state = self.state_from(
            self.start_data(k_start, height, tread, steps, model), height, rng, tread, steps, physics
        )
        axis = courses.banded(a, full, frictions)
        played = curriculum.played_level(level, axis) if courses.per_axis else level
        state.info["level"] = jnp.asarray(played, jnp.int32)
        if courses.per_axis:  # static: the state's layout of earlier versions without per-axis levels
            state.info["levels"] = jnp.asarray(level, jnp.int32)
        if courses.height_share < 1.0:
            state.info["axis"] = jnp.asarray(axis, jnp.int32)
        if courses.full_share > 0.0:  # static: the state's layout of earlier versions at the default
            state.info["full"] = full  # drawn from the full ranges: its outcome leaves the level as it is
        state.metrics["level"] = jnp.asarray(played, jnp.float32)
        return state

    def _draw_course(self, k_h, k_t, k_n):
        """(height [m], tread [m], steps) of one episode: from the focus ranges in a `focus_share` of the
        episodes (`stairs.Courses`), else from the full ones."""
        courses = self.cfg.courses
        (lo, hi), (t_lo, t_hi), (n_lo, n_hi) = (courses.heights, courses.treads, courses.stairs)
        if courses.focus_share > 0:  # static: without a focus, the draws of earlier versions
            k_h, k_focus = jax.random.split(k_h)
            focus = jax.random.uniform(k_focus, ()) < courses.focus_share
            (f_lo, f_hi), (ft_lo, ft_hi), (fn_lo, fn_hi) = courses.focus
            lo, hi = jnp.where(focus, f_lo, lo), jnp.where(focus, f_hi, hi)
            t_lo, t_hi = jnp.where(focus, ft_lo, t_lo), jnp.where(focus, ft_hi, t_hi)
            n_lo, n_hi = jnp.where(focus, fn_lo, n_lo), jnp.where(focus, fn_hi, n_hi)
        height = jax.random.uniform(k_h, (), minval=lo, maxval=hi)
        tread = jax.random.uniform(k_t, (), minval=t_lo, maxval=t_hi)
        return height, tread, jax.random.randint(k_n, (), n_lo, n_hi + 1)

    def nominal_physics(self) -> dict:
        """{'friction', 'payload' [kg]} of the model as built: its feet's sliding friction, no payload."""
        return {
            "friction": jnp.float32(self.mj_model.geom_friction[self.ids.foot_geoms[0], 0]),
            "payload": jnp.float32(0.0),
        }

    def _draw_physics(self, k_f, k_p) -> dict:
        """{'friction', 'payload' [kg]} of one episode: drawn where `cfg.physics` has a range, else nominal."""
        ph, out = self.cfg.physics, self.nominal_physics()
        if ph.friction is not None:
            out["friction"] = jax.random.uniform(k_f, (), minval=ph.friction[0], maxval=ph.friction[1])
        if ph.payload is not None:
            out["payload"] = jax.random.uniform(k_p, (), minval=ph.payload[0], maxval=ph.payload[1])
        return out

    def state_from(
        self, data: mjx.Data, height: jax.Array, rng: jax.Array, tread=None, steps=None, physics=None
    ) -> brax_base.State:
        """The first State of an episode that starts at `data` before a flight of `steps` steps (None:
        the scene's) of `height` [m] and `tread` [m] (None: the scene's), with `physics` ({'friction',
        'payload'}; None: nominal)."""
        tread, steps = self._course(height, tread, steps)
        physics = self.nominal_physics() if physics is None else physics
        info = {
            "rng": rng,
            "height": height,
            "tread": tread,
            "stairs": steps,
            "passed": jnp.array(0, jnp.int32),
            "ep_steps": jnp.zeros((), jnp.int32),
            **physics,
        }
        if self.cfg.task.footholds:  # static; without it, the state of earlier versions (checkpoints restore)
            info["footholds"] = measure(self.ids, data).feet
        obs, meas, _ = self._observe(data, info)
        info["best_x"] = meas.com[0]
        metrics = {name: jnp.zeros(()) for name in METRIC_NAMES}
        metrics.update(
            height=height,
            tread=tread,
            stairs=steps.astype(jnp.float32),
            friction=physics["friction"],
            payload=physics["payload"],
        )
        return brax_base.State(
            pipeline_state=data, obs=obs, reward=jnp.zeros(()), done=jnp.zeros(()), metrics=metrics, info=info
        )

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        cfg, info = self.cfg, state.info
        leg, dx, dy, h = task.action_to_step(action, cfg.step)
        before = measure(self.ids, state.pipeline_state)
        data, res = stable_step(self.episode_model(info), state.pipeline_state, leg, dx, dy, h, cfg.step, self.ids)
        if cfg.task.footholds:
            info = {**info, "footholds": task.update_footholds(info["footholds"], before.feet, leg)}
        edges = stairs.flight_edges(info["height"], info["tread"], cfg.stairs, info["stairs"])
        obs, meas, goal = self._observe(data, info, edges)
        obs, finite = task.finite_observation(obs, data.qpos, data.qvel)
        steps = info["ep_steps"] + 1
        v = task.judge_step(
            before.com,
            meas.com,
            meas.feet,
            goal,
            res.outcome == gait.FELL,
            finite,
            info["passed"],
            info["best_x"],
            steps,
            edges,
            cfg.task,
        )
        done = v.fell | v.success
        metrics = {f"reward/{n}": x for n, x in zip(task.StepReward._fields, v.terms)}
        metrics.update(
            success=v.success.astype(jnp.float32),
            fell=v.fell.astype(jnp.float32),
            blowup=v.blowup.astype(jnp.float32),
            height=info["height"],
            tread=info["tread"],
            stairs=info["stairs"].astype(jnp.float32),
            friction=info["friction"],
            payload=info["payload"],
            com_x=v.com[0],
            physics_steps=res.physics_steps.astype(jnp.float32),
        )
        if "level" in info:
            metrics["level"] = info["level"].astype(jnp.float32)
        info = {**info, "passed": v.passed.astype(jnp.int32), "best_x": v.best_x, "ep_steps": steps}
        return state.replace(
            pipeline_state=data, obs=obs, reward=v.reward, done=done.astype(jnp.float32), metrics=metrics, info=info
        )


def _quat_mul(a, b):
    """Hamilton product of (w, x, y, z) quaternions."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return jnp.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


class FreshAutoResetWrapper(brax_training.Wrapper):
    """Auto-reset that starts each new episode from `reset(new key)`: a new stair height each time.

    Before resetting, the finished episode's summary goes to `info['finished']`
    (done, success, fell, blowup, return, length, height, tread, stairs, passed, level, friction, payload, full, and
    axis where the env's info holds the banded axis) for logging. With the course curriculum
    (`EnvConfig.curriculum_levels`), a finished env first moves up a level on a success or down one on a fall
    (`jaxstep.curriculum.next_level`, or with per-axis levels `next_axis_levels`, the banded axis's level only;
    not after an episode drawn from the full ranges, `info['full']`; with a demotion progress, down only on a fall
    short of it, `fell_short`), and its next episode is drawn at that level (`reset_at`)."""

    def reset(self, rng: jax.Array) -> brax_base.State:
        state = self.env.reset(rng)
        state.info["finished"] = _finished(state, jnp.zeros_like(state.done))
        return state

    def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
        if "steps" in state.info:
            state.info.update(steps=jnp.where(state.done, jnp.zeros_like(state.info["steps"]), state.info["steps"]))
        state = state.replace(done=jnp.zeros_like(state.done))
        state = self.env.step(state, action)
        done = state.done
        finished = _finished(state, done)
        keys = jax.vmap(lambda k: jax.random.split(k)[1])(state.info["rng"])
        cfg = self.env.unwrapped.cfg
        if cfg.curriculum_levels:  # promote on a success, demote on a fall; a fresh episode at the env's new level
            redraw = jax.vmap(lambda k: jax.random.uniform(jax.random.fold_in(k, 1), ()))(keys)
            passed, flight = state.info["passed"], state.info["stairs"]
            fell = curriculum.fell_short(state.metrics["fell"] > 0, passed, flight, cfg.curriculum_demote_progress)
            outcome = (state.metrics["success"] > 0, fell, redraw, cfg.curriculum_levels)
            held = state.info.get("full", False)
            if cfg.curriculum_per_axis:  # only the level of the axis the episode banded moves
                old = state.info["levels"]
                level = curriculum.next_axis_levels(old, state.info["axis"], *outcome, held=held)
                level = jnp.where(done[:, None] > 0, level, old)
            else:
                level = curriculum.next_level(state.info["level"], *outcome, held=held)
                level = jnp.where(done > 0, level, state.info["level"])
            fresh = jax.vmap(self.env.unwrapped.reset_at)(keys, level)
        else:
            fresh = self.env.reset(keys)

        def pick(new, old):
            return jnp.where(jnp.reshape(done, done.shape + (1,) * (old.ndim - done.ndim)) > 0, new, old)

        pipeline_state = jax.tree.map(pick, fresh.pipeline_state, state.pipeline_state)
        obs = pick(fresh.obs, state.obs)
        info = dict(state.info)
        for k in (
            "height",
            "tread",
            "stairs",
            "friction",
            "payload",
            "passed",
            "best_x",
            "ep_steps",
            "footholds",
            "level",
            "levels",
            "axis",
            "full",
        ):
            if k in state.info:
                info[k] = pick(fresh.info[k], state.info[k])
        info["rng"] = pick(fresh.info["rng"], jax.vmap(lambda k: jax.random.split(k)[0])(state.info["rng"]))
        info["finished"] = finished
        return state.replace(pipeline_state=pipeline_state, obs=obs, info=info)


def _finished(state, done):
    em = state.info.get("episode_metrics", {})
    zeros = jnp.zeros_like(done)
    return {
        "done": done,
        "success": state.metrics["success"] * done,
        "fell": state.metrics["fell"] * done,
        "blowup": state.metrics["blowup"] * done,
        "return": em.get("sum_reward", zeros) * done,
        "length": em.get("length", zeros) * done,
        "height": state.info["height"] * done,
        "tread": state.info["tread"] * done,
        "stairs": state.info["stairs"] * done,
        "passed": state.info["passed"] * done,
        "level": state.info.get("level", jnp.zeros_like(done, jnp.int32)) * done,
        "friction": state.info["friction"] * done,
        "payload": state.info["payload"] * done,
        "full": state.info.get("full", jnp.zeros_like(done, bool)) * done,
        **({"axis": state.info["axis"] * done.astype(jnp.int32)} if "axis" in state.info else {}),
    }


def wrap_for_training(env: StairClimbEnv, episode_length: int | None = None) -> brax_training.Wrapper:
    """Vmap + episode limit + fresh auto-reset (new stair height per episode)."""
    env = brax_training.VmapWrapper(env)
    env = brax_training.EpisodeWrapper(env, episode_length or env.unwrapped.cfg.episode_steps, 1)
    return FreshAutoResetWrapper(env)
