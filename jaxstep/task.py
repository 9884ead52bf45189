"""The stair-climbing task (paper sections 3.6-3.7): action mapping, observation, rewards, termination.

Pure array functions for NumPy and JAX, used unchanged by the Brax/MJX environment and by the CPU
MuJoCo evaluation, so both define the very same task. Every constant is in `TaskConfig`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from jaxstep import gait
from jaxstep import kinematics as K
from jaxstep.kinematics import xp_of

# Observation layout: (name, width, units). World frame throughout (section 3.6).
OBS_LAYOUT = (
    ("goal", 3, "m"),  # goal position
    ("com", 3, "m"),  # whole-body centre of mass
    ("feet", 12, "m"),  # FR, FL, RR, RL foot-tip positions, (x, y, z) each
    ("foot_forces", 4, "1"),  # vertical foot forces divided by their largest absolute value
)
OBS_SIZE = sum(w for _, w, _ in OBS_LAYOUT)
# With `TaskConfig.footholds`, the observation goes on with each foot's previous foothold (`update_footholds`):
# a blind robot's memory of where its feet last stood, so that a rear foot can follow a front one onto a
# stair whose edge it cannot see (docs/RESULTS.md).
FOOTHOLDS_FIELD = ("footholds", 12, "m")  # FR, FL, RR, RL: the tip before that foot's last swing, (x, y, z)
OBS_SIZE_FOOTHOLDS = OBS_SIZE + FOOTHOLDS_FIELD[1]
# With `TaskConfig.privileged`, the env's observation ends with what a blind robot cannot know about its course
# (`privileged_observation`), for the critic alone: the actor, and every exported policy, read the rest.
PRIVILEGED_LAYOUT = (
    ("edge_dx", 4, "m"),  # FR, FL, RR, RL: foot x - the nearest riser's x, clipped to +- EDGE_CLIP
    ("clearance", 4, "m"),  # FR, FL, RR, RL: foot z - the top of the tread under the foot
    ("course", 5, "m, m, 1, 1, kg"),  # riser height, tread, stairs, friction, payload
    ("stairs_ahead", 1, "1"),  # risers ahead of the CoM
)
PRIVILEGED_SIZE = sum(w for _, w, _ in PRIVILEGED_LAYOUT)
EDGE_CLIP = 0.5  # [m]


def obs_layout(footholds: bool) -> tuple:
    """The actor's observation layout: OBS_LAYOUT, followed by `FOOTHOLDS_FIELD` where `footholds`."""
    return OBS_LAYOUT + ((FOOTHOLDS_FIELD,) if footholds else ())


def obs_size(footholds: bool, privileged: bool = False) -> int:
    """Width of the env's observation: OBS_SIZE, or OBS_SIZE_FOOTHOLDS with `footholds`, and PRIVILEGED_SIZE
    more with `privileged`. The actor reads the first `obs_size(footholds)`."""
    return (OBS_SIZE_FOOTHOLDS if footholds else OBS_SIZE) + (PRIVILEGED_SIZE if privileged else 0)


def obs_slice(name: str) -> slice:
    """Where the observation field `name` (of OBS_LAYOUT, or `FOOTHOLDS_FIELD` after it) lies in the
    observation vector."""
    start = 0
    for field, width, _ in OBS_LAYOUT + (FOOTHOLDS_FIELD,):
        if field == name:
            return slice(start, start + width)
        start += width
    raise KeyError(f"no observation field {name!r}")


# The frames a policy may read the observation in (`policy_input`); the environment always emits "world".
POLICY_FRAMES = ("world", "body")


def policy_input(obs, frame: str = "world", goal_horizon: float = 0.5, goal_rise: float | None = None):
    """obs (..., OBS_SIZE) world-frame observation -> (..., OBS_SIZE) what the policy reads, same layout.

    "world": the observation itself (the paper's section 3.6). "body": free of the position on the
    course, so that every stair of a flight looks alike: goal - CoM with each component clipped to
    [-goal_horizon, goal_horizon] [m] (a far goal reads the same on any course; its height, the climb
    still ahead, stays: without it a CPU run learnt neither stairs nor flights, docs/RESULTS.md);
    CoM - mean foot tip [m] (the CoM over its support, and the trunk's height above the feet); foot
    tips - CoM [m]; forces as they are. `goal_rise` [m], where set, caps the goal's height over the CoM
    lower still (a flight's climb ahead then reads the same beyond that rise, as a far goal does beyond
    the horizon). An observation of OBS_SIZE_FOOTHOLDS keeps its footholds, in the body frame as
    footholds - CoM [m]. `frame`, `goal_horizon` and `goal_rise` are static."""
    if frame == "world":
        return obs
    if frame != "body":
        raise ValueError(f"frame must be one of {POLICY_FRAMES}, got {frame!r}")
    xp = xp_of(obs)
    goal, com = obs[..., obs_slice("goal")], obs[..., obs_slice("com")]
    feet = xp.reshape(obs[..., obs_slice("feet")], obs.shape[:-1] + (4, 3))
    rise = goal_horizon if goal_rise is None else min(goal_horizon, goal_rise)
    rel_goal = xp.clip(goal - com, -goal_horizon, xp.asarray([goal_horizon, goal_horizon, rise], dtype=obs.dtype))
    rel_feet = xp.reshape(feet - com[..., None, :], obs.shape[:-1] + (12,))
    parts = [rel_goal, com - feet.mean(axis=-2), rel_feet, obs[..., obs_slice("foot_forces")]]
    if obs.shape[-1] == OBS_SIZE_FOOTHOLDS:  # static: the width of the observation
        holds = xp.reshape(obs[..., obs_slice("footholds")], obs.shape[:-1] + (4, 3))
        parts.append(xp.reshape(holds - com[..., None, :], obs.shape[:-1] + (12,)))
    return xp.concatenate(parts, axis=-1)


ACTION_LAYOUT = (
    ("leg", "[-1, 1] -> four equal bins: FR, FL, RR, RL"),
    ("dx", "[-1, 1] -> dx_range [m]"),
    ("dy", "[-1, 1] -> dy_range [m]"),
    ("h", "[-1, 1] -> h_range [m]"),
)
ACTION_SIZE = len(ACTION_LAYOUT)


STAIR_BONUSES = ("each", "top", "rate")  # how eq. 6 pays on a flight (`TaskConfig.stair_bonus`)


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """Rewards (eqs. 2-6), termination and episode limits."""

    r_fall: float = -0.3  # eq. 2
    r_y: float = -0.3  # eq. 3, when |y - y_target| > y_tolerance
    y_tolerance: float = 0.25  # [m]
    r_x_scale: float = 10.0  # eq. 4: r_x = scale * exp(rate * (x / target_x - 1))
    r_x_rate: float = 5.0
    r_nm: float = -0.1  # eq. 5, when forward progress < min_progress
    min_progress: float = 0.015  # [m]
    # Forward progress is measured from the furthest CoM x of the episode so far ("best"), and r_x is
    # paid only for a step that made progress (eq. 5 pays r_nm instead). The literal reading - progress
    # from the previous step, r_x on every step: progress_from="previous", forward_needs_progress=False -
    # pays a robot for standing still (r_x > |r_nm| past x ~ 0.2 m) and, gated per step only, for
    # rocking its CoM back and forth; our first H100 run learnt exactly that (docs/RESULTS.md).
    progress_from: str = "best"  # "best" | "previous"
    forward_needs_progress: bool = True
    r_stair: float = 200.0  # eq. 6: r_stair / steps when all four feet have passed the stair
    # On a flight, eq. 6 is paid for each stair the four feet pass ("each": r_stair / steps), once, for
    # the top platform ("top"), or for each stair at the rate of the climb so far ("rate": the k-th stair,
    # passed at macro-step s, pays r_stair / (s / k), so that a later stair pays as the first one does
    # for the same steps per stair, where "each" pays it less and less); on the paper's single stair the
    # three are the same.
    stair_bonus: str = "each"  # "each" | "top" | "rate"
    max_steps: int = 120  # macro-steps per episode on the paper's course (target `course_m` ahead)
    course_m: float = 1.5  # [m] the paper's course: a longer one gets max_steps per course_m (`episode_limit`)
    success_tolerance: float = 0.0  # [m] CoM x >= target_x - tolerance counts as reaching it
    footholds: bool = False  # the observation goes on with each foot's previous foothold (`FOOTHOLDS_FIELD`)
    privileged: bool = False  # the observation ends with the course as the critic reads it (`PRIVILEGED_LAYOUT`)

    @property
    def obs_width(self) -> int:
        """Width of the env's observation under this config (`obs_size`)."""
        return obs_size(self.footholds, self.privileged)

    def __post_init__(self):
        if self.progress_from not in ("best", "previous"):
            raise ValueError(f"progress_from must be 'best' or 'previous', got {self.progress_from!r}")
        if self.stair_bonus not in STAIR_BONUSES:
            raise ValueError(f"stair_bonus must be one of {', '.join(STAIR_BONUSES)}, got {self.stair_bonus!r}")


def episode_limit(cfg: TaskConfig, target_x: float) -> int:
    """Macro-steps an episode may take when the target is `target_x` [m] ahead of the start: `max_steps`
    per `course_m` of course, and never fewer than `max_steps` (the paper's single stair: 120)."""
    return max(cfg.max_steps, math.ceil(cfg.max_steps * target_x / cfg.course_m - 1e-9))


class StepReward(NamedTuple):
    """Reward terms of one macro-step (each one of eqs. 2-6)."""

    fall: object
    lateral: object
    forward: object
    no_move: object
    stair: object

    def total(self):
        return self.fall + self.lateral + self.forward + self.no_move + self.stair


def action_to_step(action, cfg: gait.StableStepConfig):
    """action: (..., 4) in [-1, 1] (clipped; NaN and inf treated as -1) -> (leg, dx, dy, h [m]), each (...)."""
    xp = xp_of(action)
    a = xp.clip(xp.where(xp.isfinite(action), action, -1.0), -1.0, 1.0)
    u = 0.5 * (a + 1.0)
    leg = xp.clip(xp.floor(u[..., 0] * 4.0), 0, 3).astype(xp.int32)

    def scale(v, rng):
        return rng[0] + v * (rng[1] - rng[0])

    return leg, scale(u[..., 1], cfg.dx_range), scale(u[..., 2], cfg.dy_range), scale(u[..., 3], cfg.h_range)


def finite_observation(obs, qpos, qvel):
    """(obs, finite): obs (..., OBS_SIZE) zeroed unless obs, qpos and qvel (..., n) are all finite (a
    physics blow-up); finite (...)."""
    xp = xp_of(obs, qpos, qvel)
    finite = xp.all(xp.isfinite(obs), axis=-1) & xp.all(xp.isfinite(qpos), axis=-1) & xp.all(xp.isfinite(qvel), axis=-1)
    return xp.where(finite[..., None], obs, xp.zeros_like(obs)), finite


def observation(goal, com, feet, foot_fz, footholds=None):
    """goal (..., 3), com (..., 3), feet (..., 4, 3) [m], foot_fz (..., 4) [N], footholds None or (..., 4, 3)
    [m] -> (..., OBS_SIZE) observation, or (..., OBS_SIZE_FOOTHOLDS) with the footholds."""
    xp = xp_of(com, feet, foot_fz)
    scale = xp.maximum(xp.abs(foot_fz).max(axis=-1, keepdims=True), 1e-6)
    parts = [goal, com, xp.reshape(feet, feet.shape[:-2] + (12,)), foot_fz / scale]
    if footholds is not None:
        parts.append(xp.reshape(footholds, footholds.shape[:-2] + (12,)))
    return xp.concatenate(parts, axis=-1)


def privileged_observation(com, feet, edges, height, tread, steps, friction, payload):
    """What the critic alone reads of the course (`PRIVILEGED_LAYOUT`). com (..., 3), feet (..., 4, 3) [m];
    edges: `models.stairs.FlightEdges` (..., n); height, tread [m], steps, friction, payload [kg] (...) ->
    (..., PRIVILEGED_SIZE). The tread under a foot is the top of the last used riser behind it (0: the floor)."""
    xp = xp_of(com, feet)
    riser_x, used = edges.riser_x[..., None, :], edges.used[..., None, :]  # (..., 1, n) against the feet
    dx = feet[..., :, None, 0] - riser_x  # (..., 4, n)
    far = xp.where(used, xp.abs(dx), xp.inf)
    nearest = xp.take_along_axis(dx, xp.argmin(far, axis=-1)[..., None], axis=-1)[..., 0]
    behind = used & (dx > 0)
    support = xp.max(xp.where(behind, edges.top_z[..., None, :], 0.0), axis=-1)
    ahead = xp.sum(edges.used & (edges.riser_x > com[..., None, 0]), axis=-1)
    course = [xp.asarray(v, dtype=feet.dtype) + 0 * com[..., 0] for v in (height, tread, steps, friction, payload)]
    return xp.concatenate(
        [
            xp.clip(nearest, -EDGE_CLIP, EDGE_CLIP),
            feet[..., 2] - support,
            xp.stack(course, axis=-1),
            xp.asarray(ahead, dtype=feet.dtype)[..., None],
        ],
        axis=-1,
    )


def update_footholds(footholds, feet_before, leg):
    """footholds (..., 4, 3), feet_before (..., 4, 3) [m] foot tips when the macro-step began, leg (...) int:
    the foot it swings -> (..., 4, 3): that foot's foothold becomes where it stood; the others' stay. At an
    episode's start, each foot's foothold is where it stands."""
    xp = xp_of(footholds, feet_before)
    swung = xp.arange(4) == xp.asarray(leg)[..., None]
    return xp.where(swung[..., None], feet_before, footholds)


def feet_on_top(feet, last_riser_x, top_z):
    """(...) bool: every foot (..., 4, 3) [m] is past the last riser (last_riser_x (...) [m]) and resting
    on the top platform (top_z (...) [m])."""
    xp = xp_of(feet)
    past = feet[..., 0] > xp.asarray(last_riser_x)[..., None] + K.FOOT_RADIUS
    high = feet[..., 2] > xp.asarray(top_z)[..., None] + 0.5 * K.FOOT_RADIUS
    return xp.all(past & high, axis=-1)


def risers_passed(feet, edges):
    """feet (..., 4, 3) [m], edges: `models.stairs.FlightEdges` (..., n) -> (...) int, the flight's
    stairs that all four feet are past and above (`feet_on_top` of each stair's riser and top)."""
    xp = xp_of(feet)
    over = feet_on_top(feet[..., None, :, :], edges.riser_x, edges.top_z)
    return xp.sum(over & edges.used, axis=-1)


def step_reward(ref_x, com_after, goal, fell, passed_now, steps, cfg: TaskConfig) -> StepReward:
    """Reward terms of one macro-step, each (...). ref_x: (...) the x [m] progress counts from
    (`progress_reference`); com_after (..., 3), goal (..., 3) [m]; `passed_now` (...): the stairs eq. 6
    pays for in this step (bool or count; for "rate", the sum of their 1-based indices in the flight);
    steps (...): macro-steps taken in the episode so far, this one included."""
    xp = xp_of(com_after)
    zero = 0.0 * com_after[..., 0]
    lateral = xp.where(xp.abs(com_after[..., 1] - goal[..., 1]) > cfg.y_tolerance, cfg.r_y, zero)
    stood_still = com_after[..., 0] - ref_x < cfg.min_progress
    forward = cfg.r_x_scale * xp.exp(cfg.r_x_rate * (com_after[..., 0] / goal[..., 0] - 1.0))
    if cfg.forward_needs_progress:
        forward = xp.where(stood_still, zero, forward)
    no_move = xp.where(stood_still, cfg.r_nm, zero)
    stair = xp.asarray(passed_now) * (cfg.r_stair / xp.maximum(steps, 1)) + zero
    return StepReward(
        fall=xp.where(fell, cfg.r_fall, zero), lateral=lateral, forward=forward, no_move=no_move, stair=stair
    )


def reached_goal(com, goal, on_top, cfg: TaskConfig):
    """(...) bool: the CoM (..., 3) reached the target x with all four feet on the top platform."""
    return (com[..., 0] >= goal[..., 0] - cfg.success_tolerance) & on_top


# Per-step metrics of every training env (the Brax env's `metrics`, the CPU workers' likewise).
METRIC_NAMES = tuple(f"reward/{n}" for n in StepReward._fields) + (
    "success",
    "fell",
    "blowup",
    "height",
    "tread",
    "stairs",
    "friction",
    "payload",
    "com_x",
    "physics_steps",
)


class Verdict(NamedTuple):
    """The task's verdict on one macro-step (shared by the MJX, CPU and Gymnasium environments)."""

    terms: StepReward  # eqs. 2-6
    reward: object  # their sum; r_fall alone after a physics blow-up
    com: object  # (3,) CoM [m] after the step (the one before it after a blow-up)
    fell: object  # () bool, the stable step fell or the physics blew up
    blowup: object  # () bool, non-finite state
    success: object  # () bool
    passed: object  # () int, the most stairs of the flight all four feet have passed (this step or before)
    best_x: object  # () furthest CoM x of the episode so far [m]


def progress_reference(com_before, best_x, cfg: TaskConfig):
    """(...) the x [m] a step's forward progress counts from: the episode's furthest x, or the last one."""
    return best_x if cfg.progress_from == "best" else com_before[..., 0]


def judge_step(
    com_before, com_after, feet, goal, step_fell, finite, passed_before, best_x, steps, edges, cfg: TaskConfig
) -> Verdict:
    """Rewards and termination of one macro-step. com_before/after (..., 3), feet (..., 4, 3), goal
    (..., 3) [m]; step_fell (...): the stable step's outcome was FELL; finite (...): the new state is all
    finite; passed_before (...) int: `Verdict.passed` of the step before (0 at an episode's start);
    best_x (...): furthest CoM x so far [m] (the start x at an episode's start); steps (...): macro-steps
    so far, this one included; edges: the flight's `models.stairs.FlightEdges` (..., n_stairs).
    Leading dimensions are batch dimensions."""
    xp = xp_of(com_after, feet)
    blowup = xp.logical_not(xp.asarray(finite))
    com = xp.where(blowup[..., None], com_before, com_after)
    fell = xp.logical_or(step_fell, blowup)
    passed_before = xp.asarray(passed_before).astype(int)
    count = xp.where(blowup, 0, risers_passed(feet, edges))
    flight = xp.sum(edges.used, axis=-1)
    on_top = count >= flight  # past the last riser, on the top platform
    if cfg.stair_bonus == "each":
        passed_now = xp.maximum(count - passed_before, 0)
    elif cfg.stair_bonus == "rate":  # stairs passed_before + 1 .. count, each weighted by its index
        total = xp.maximum(count, passed_before)
        passed_now = (total * (total + 1) - passed_before * (passed_before + 1)) // 2
    else:
        passed_now = on_top & (passed_before < flight)
    terms = step_reward(progress_reference(com_before, best_x, cfg), com, goal, fell, passed_now, steps, cfg)
    success = xp.logical_and(reached_goal(com, goal, on_top, cfg), xp.logical_not(fell))
    reward = xp.where(blowup, cfg.r_fall, terms.total())
    return Verdict(
        terms=terms,
        reward=reward,
        com=com,
        fell=fell,
        blowup=blowup,
        success=success,
        passed=xp.maximum(passed_before, count),
        best_x=xp.maximum(best_x, com[..., 0]),
    )


def step_to_action(leg, dx, dy, h, cfg: gait.StableStepConfig):
    """Inverse of `action_to_step` (leg at its bin's centre): -> (4,) action in [-1, 1]."""
    xp = xp_of(dx, dy, h)

    def unscale(v, rng):
        return 2.0 * (v - rng[0]) / (rng[1] - rng[0]) - 1.0

    return xp.stack(
        [
            xp.asarray((leg + 0.5) / 2.0 - 1.0, dtype=xp.asarray(dx).dtype),
            unscale(dx, cfg.dx_range),
            unscale(dy, cfg.dy_range),
            unscale(h, cfg.h_range),
        ]
    )
