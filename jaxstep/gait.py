"""Gait maths of the stable step (paper Algorithm 1): pure array functions for NumPy and JAX.

Shared, unchanged, by the MJX macro-step (`jaxstep.stable_step`) and the CPU MuJoCo twin
(`jaxstep.cpu_step`): both only read measurements out of their `Data`, call `plan_step` once, then per
control tick `tick_targets` -> physics substeps -> `tick_update`. Nothing here imports JAX; the
array namespace follows the inputs (see `kinematics.xp_of`).

A stable step for leg `leg` with (dx, dy, h) runs in control ticks of `substeps` physics steps:
  SHIFT  ticks [0, n_shift): trunk moves (smoothstep) so the CoM goes over the centre of the support
         triangle of the three stance feet, `stand_height` over the feet's mean height (lowered with
         `stand_drop` where the front feet stand higher: `stand_z`), levelled (or, with `pitch_gain`,
         pitched with the feet's slope: `feet_pitch`); all four feet held in place
         (IK of all legs).
  SETTLE ticks [n_shift, n_shift + n_settle): hold.
  SWING  then: the foot follows a parabola of apex h from its start to start + (dx, dy) in the world
         frame, then a bounded vertical extension downwards (the ground may be lower). After the apex,
         the first tick whose vertical foot force exceeds `force_threshold` is the touchdown.
  EDGE   (with `edge_nz` > 0) a touchdown whose contact normal leans further from the vertical than
         `edge_nz` (its z) is a foot on a stair's nose, not on a tread: the foot, still unloaded, is lifted
         by `edge_lift` and moved `edge_shift` on along the swing's direction in `n_replace` ticks, then
         lowered (the same bounded extension); the next touchdown is accepted as it comes. Blind: it reads
         the foot's contact force direction, not the terrain.
  HOLD   n_hold ticks at the touchdown point to take the load, then the step is done.
Every phase has a static bound, so a vmapped batch always finishes.

Shapes: every function also takes leading batch dimensions (feet (..., 4, 3), leg (...), flags (...)),
so the CPU twin steps a batch of robots through the same code in NumPy that MJX vmaps in JAX.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from jaxstep import kinematics as K
from jaxstep.kinematics import xp_of

# Outcome codes of a stable step.
TOUCHDOWN, NO_CONTACT, FELL, COM_OUTSIDE = 0, 1, 2, 3
OUTCOME_NAMES = ("touchdown", "no_contact", "fell", "com_outside")

FRONT_LEGS, REAR_LEGS = np.array([0, 1]), np.array([2, 3])  # FR, FL and RR, RL (kinematics.LEG_NAMES)
STANCE_LEGS = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])  # (4, 3) stance legs per swing leg


@dataclasses.dataclass(frozen=True)
class StableStepConfig:
    """Parameters of the stable step (shared by the MJX and CPU paths)."""

    substeps: int = 5  # physics steps per control tick (5 x 4 ms = 20 ms)
    n_shift: int = 30  # ticks of CoM shift (0.6 s: faster shifts rock the robot off its feet)
    n_settle: int = 10  # ticks of hold before the swing
    n_swing: int = 35  # ticks along the parabola
    n_extend: int = 15  # ticks of the downward extension after the parabola
    n_hold: int = 10  # ticks of load transfer after touchdown
    extend_depth: float = 0.25  # [m] how far below the start height the extension reaches
    force_threshold: float = 5.0  # [N] eps: vertical foot force that ends the swing
    com_gain: float = 1.0  # trunk displacement per unit of required CoM displacement
    max_shift: float = 0.15  # [m] largest trunk shift in one step
    max_yaw_correction: float = 0.05  # [rad] heading correction towards +x per step
    stand_height: float = (
        K.STAND_HEIGHT
    )  # [m] trunk height over the feet's mean height after the shift (lower: more reach on a flight)
    stand_drop: float = 0.0  # trunk lowered by this share of the front feet's rise over the rear feet (`stand_z`); 0: stand_height always
    pitch_gain: float = (
        0.0  # trunk pitch per unit of the feet's slope (front pair vs rear pair; `feet_pitch`); 0: level
    )
    max_pitch: float = 0.35  # [rad] largest trunk pitch the shift commands
    edge_nz: float = (
        0.0  # touchdown contact normals with a z under this are a foot on an edge, re-placed (`replace_target`); 0: off
    )
    edge_shift: float = 0.04  # [m] how far an edge re-placement moves the foot on along the swing
    edge_lift: float = 0.02  # [m] apex of an edge re-placement over the foot's touchdown point
    n_replace: int = 15  # ticks of an edge re-placement's arc (its descent then takes up to n_extend more)
    fall_tilt: float = 0.6  # [rad] trunk tilt that counts as a fall
    fall_height: float = 0.12  # [m] trunk height above the lowest foot that counts as a fall
    unroll_substeps: bool = False  # MJX only: unroll the substep loop (faster on GPU, slower to compile)
    dx_range: tuple = (0.05, 0.2)  # [m] paper section 3.6
    dy_range: tuple = (-0.05, 0.05)  # [m]
    h_range: tuple = (0.05, 0.2)  # [m]

    @property
    def swing_start(self) -> int:
        return self.n_shift + self.n_settle

    @property
    def max_ticks(self) -> int:
        """Static bound on the number of control ticks of one stable step."""
        replace = self.n_replace + self.n_extend if self.edge_nz > 0 else 0
        return self.swing_start + self.n_swing + self.n_extend + replace + self.n_hold


class Measurement(NamedTuple):
    """What the step reads from the simulator after forward kinematics (world frame)."""

    trunk_pos: object  # (3,) [m]
    trunk_quat: object  # (4,) (w, x, y, z)
    com: object  # (3,) whole-body CoM [m]
    feet: object  # (4, 3) foot centres [m]
    foot_fz: object  # (4,) vertical foot force [N]
    foot_nz: object  # (4,) z of each foot's most upright contact normal (1: on a tread, under 1: an edge, 0: none)
    trunk_contact: object  # () bool, trunk touches terrain
    ctrl: object  # (12,) joint targets in force [rad] (they hold the servos' preload)


class StepPlan(NamedTuple):
    """Constants of one stable step, fixed at its start."""

    leg: object  # () int
    feet0: object  # (4, 3) commanded foot positions held during the step [m]
    trunk0: object  # (3,) trunk start position [m]
    trunk1: object  # (3,) trunk position after the shift [m]
    quat0: object  # (4,) trunk start orientation
    quat1: object  # (4,) trunk orientation after the shift (level, heading corrected)
    swing_end: object  # (3,) end of the parabola [m]
    apex: object  # () h [m]


class TickState(NamedTuple):
    """Evolving flags of one stable step (all arrays, so a loop can carry them)."""

    tick: object  # () int, next tick to run
    touched: object  # () bool
    touch_tick: object  # () int, tick of touchdown (max_ticks if none)
    hold_pos: object  # (3,) swing-foot target at touchdown [m]
    fell: object  # () bool
    min_margin: object  # () smallest stability margin seen during the swing [m]
    touch_force: object  # () vertical foot force at touchdown [N]
    replace_tick: object  # () int, first tick of the edge re-placement (max_ticks if none)
    replace_pos: object  # (3,) swing-foot target where it touched the edge [m]
    ik_clipped: object  # () int, ticks whose IK had to clip
    done: object  # () bool


# --- support polygon -----------------------------------------------------------------------------


def pick_leg(x, leg):
    """x: (..., 4, K) per-leg rows; leg: (...) int -> (..., K) the row of leg `leg`."""
    xp = xp_of(x, leg)
    return xp.take_along_axis(x, xp.asarray(leg)[..., None, None], axis=-2)[..., 0, :]


def support_triangle(feet, leg):
    """feet: (..., 4, 3) [m]; leg: (...) swing leg -> (..., 3, 2) xy of the three stance feet [m]."""
    xp = xp_of(feet, leg)
    stance = xp.asarray(STANCE_LEGS)[xp.asarray(leg)]  # (..., 3)
    return xp.take_along_axis(feet[..., :2], stance[..., None], axis=-2)


def polygon_centre(tri):
    """tri: (..., 3, 2) [m] -> (..., 2) centroid of the support triangle (the paper's CoP) [m]."""
    return tri.mean(axis=-2)


def stability_margin(tri, p):
    """Signed distance [m] (...) of point p (..., 2) to the nearest edge of triangle tri (..., 3, 2); > 0 inside."""
    xp = xp_of(tri, p)
    a, b = tri, xp.roll(tri, -1, axis=-2)
    e = b - a
    w = p[..., None, :] - a
    cross = e[..., 0] * w[..., 1] - e[..., 1] * w[..., 0]
    orient = xp.sign(
        (tri[..., 1, 0] - tri[..., 0, 0]) * (tri[..., 2, 1] - tri[..., 0, 1])
        - (tri[..., 1, 1] - tri[..., 0, 1]) * (tri[..., 2, 0] - tri[..., 0, 0])
    )
    dist = orient[..., None] * cross / xp.maximum(xp.linalg.norm(e, axis=-1), 1e-9)
    return dist.min(axis=-1)


# --- trajectories --------------------------------------------------------------------------------


def smoothstep(s):
    """s: () phase -> () 3s^2 - 2s^3 on [0, 1], clipped."""
    xp = xp_of(s)
    s = xp.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def swing_point(start, end, apex, s, extend):
    """Swing-foot target [m] (..., 3): parabola from start (..., 3) to end (..., 3) with apex height
    `apex` (...) over the start at phase s (...) in [0, 1]; for s > 1, `extend` [m] (...) lowers it
    vertically below `end`."""
    xp = xp_of(start, end, s)
    sc = xp.clip(s, 0.0, 1.0)
    p = start + sc[..., None] * (end - start)
    lift = 4.0 * apex * sc * (1.0 - sc)
    zero = 0.0 * (sc + lift)
    return p + xp.stack([zero, zero, lift - extend + zero], axis=-1)


def yaw_of(quat):
    """quat: (..., 4) (w, x, y, z) -> (...) heading [rad]."""
    xp = xp_of(quat)
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return xp.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def tilt_of(quat):
    """quat: (..., 4) -> (...) angle between the trunk z axis and world z [rad]."""
    xp = xp_of(quat)
    zz = 1.0 - 2.0 * (quat[..., 1] ** 2 + quat[..., 2] ** 2)
    return xp.arccos(xp.clip(zz, -1.0, 1.0))


def foot_normal_z(foot_geoms, con_geom, con_normal_z, con_active):
    """|z| of each foot's most upright contact normal (..., 4); 0 for a foot without contact.

    foot_geoms: (4,) geom ids; con_geom: (..., C, 2) contact geom ids; con_normal_z: (..., C) z of each
    contact normal; con_active: (..., C) bool (a batch pads its rows with inactive contacts). 1 on a
    tread, ~0 against a riser, in between on a stair's nose. Times the touch-sensor normal force, it is
    the foot's vertical force (`Measurement.foot_fz`): ~0 for a foot pressed against a riser.
    """
    xp = xp_of(con_normal_z)
    feet = foot_geoms[:, None]
    mine = (con_geom[..., None, :, 0] == feet) | (con_geom[..., None, :, 1] == feet)  # (..., 4, C)
    nz = xp.where(mine & con_active[..., None, :], xp.abs(con_normal_z)[..., None, :], 0.0)
    return nz.max(axis=-1) if con_normal_z.shape[-1] else nz.sum(axis=-1)


def clip_action(leg, dx, dy, h, cfg: StableStepConfig):
    """Clips (leg, dx, dy, h) into the valid ranges; NaN/inf become the range's lower end / leg 0."""
    xp = xp_of(dx, dy, h, leg)

    def fix(v, lo, hi):
        v = xp.where(xp.isfinite(v), v, lo)
        return xp.clip(v, lo, hi)

    leg = xp.clip(xp.asarray(leg), 0, 3)
    return leg, fix(dx, *cfg.dx_range), fix(dy, *cfg.dy_range), fix(h, *cfg.h_range)


def nlerp(q0, q1, a):
    """Normalised linear interpolation of unit quaternions q0, q1 (..., 4) at a (...) in [0, 1]."""
    xp = xp_of(q0, q1)
    q1 = xp.where((q0 * q1).sum(axis=-1, keepdims=True) < 0.0, -q1, q1)
    q = q0 + a[..., None] * (q1 - q0)
    return q / xp.linalg.norm(q, axis=-1, keepdims=True)


def commanded_feet(meas: Measurement):
    """(..., 4, 3) world foot positions that the joint targets in force command from the current trunk pose.

    Holding these (rather than the measured feet) keeps each loaded servo's preload: re-commanding
    the measured, sagged joint angles would unload every leg at once and rock the robot."""
    xp = xp_of(meas.ctrl)
    feet_trunk = K.leg_fk(xp.reshape(meas.ctrl, meas.ctrl.shape[:-1] + (4, 3)))
    return K.trunk_to_world(feet_trunk, meas.trunk_pos, K.quat_to_mat(meas.trunk_quat))


def front_over_rear(feet):
    """feet: (..., 4, 3) [m] -> ((...) rise, (...) run) [m]: the front pair's mean position over the rear
    pair's, up and forward (the run at least 1 mm)."""
    xp = xp_of(feet)
    front, rear = feet[..., FRONT_LEGS, :].mean(axis=-2), feet[..., REAR_LEGS, :].mean(axis=-2)
    return front[..., 2] - rear[..., 2], xp.maximum(front[..., 0] - rear[..., 0], 1e-3)


def feet_pitch(feet, cfg: StableStepConfig):
    """feet: (..., 4, 3) [m] -> (...) nose-up trunk pitch [rad] that follows the slope from the rear feet
    to the front feet (`pitch_gain` of it, clipped to +-`max_pitch`): on a flight, a level trunk would
    ask the rear legs for more than their reach."""
    xp = xp_of(feet)
    rise, run = front_over_rear(feet)
    return xp.clip(cfg.pitch_gain * xp.arctan2(rise, run), -cfg.max_pitch, cfg.max_pitch)


MIN_STAND_HEIGHT = 0.22  # [m] `stand_z` lowers the trunk no further (the crawl climbs every 15 cm flight at 0.23)


def stand_z(feet, cfg: StableStepConfig):
    """feet: (..., 4, 3) [m] -> (...) trunk height [m] the shift ends at: `stand_height` over the feet's
    mean height, less `stand_drop` x the front feet's rise over the rear ones (down to
    `MIN_STAND_HEIGHT`). On a flight the front feet stand up to two risers above the rear ones, and the
    rear legs then lack reach at the nominal height; on flat ground the height is `stand_height`."""
    xp = xp_of(feet)
    rise, _ = front_over_rear(feet)
    drop = xp.clip(cfg.stand_drop * rise, 0.0, max(cfg.stand_height - MIN_STAND_HEIGHT, 0.0))
    return feet[..., 2].mean(axis=-1) + cfg.stand_height - drop


# Limits of the gait settings a user may set (train.sac, the eval tools, the Gymnasium env): a commanded
# pitch stays below `fall_tilt`; a trunk under 0.20 m folds the knees near their limit, one over 0.30 m leaves a
# leg on the lower steps of a flight no reach to spare; `stand_drop` past 0.5 takes the trunk to its floor
# (`MIN_STAND_HEIGHT`) on a single 10 cm stair.
GAIT_LIMITS = {
    "pitch_gain": (0.0, 1.0),
    "max_pitch": (0.0, 0.5),
    "stand_height": (0.20, 0.30),  # [1], [rad], [m]
    "stand_drop": (0.0, 0.5),  # [1]
    "edge_nz": (0.0, 1.0),
}  # [1] 0: no edge re-placement


def check_gait(cfg: StableStepConfig, flags: bool = True) -> None:
    """ValueError naming the setting (as a `--flag`, or as the field where `flags` is False) if one of
    `GAIT_LIMITS`'s settings of `cfg` is out of its limits."""
    for name, (lo, hi) in GAIT_LIMITS.items():
        value = getattr(cfg, name)
        if not (np.isfinite(value) and lo <= value <= hi):
            shown = "--" + name.replace("_", "-") if flags else name
            raise ValueError(f"{shown} must be in [{lo:g}, {hi:g}], got {value}")


def trunk_quat(half_yaw, half_pitch):
    """Heading then nose-up pitch (half angles (...) [rad]) -> (..., 4) unit quaternion (w, x, y, z)."""
    xp = xp_of(half_yaw, half_pitch)
    cy, sy, cp, sp = xp.cos(half_yaw), xp.sin(half_yaw), xp.cos(half_pitch), -xp.sin(half_pitch)
    return xp.stack([cy * cp, -sy * sp, cy * sp, sy * cp], axis=-1)


def plan_step(meas: Measurement, leg, dx, dy, h, cfg: StableStepConfig) -> StepPlan:
    """The step's constants from the measurement at its start; (leg, dx, dy, h) already clipped."""
    xp = xp_of(meas.feet, dx)
    feet_cmd = commanded_feet(meas)
    tri = support_triangle(meas.feet, leg)
    shift = cfg.com_gain * (polygon_centre(tri) - meas.com[..., :2])
    norm = xp.linalg.norm(shift, axis=-1, keepdims=True)
    shift = shift * xp.minimum(1.0, cfg.max_shift / xp.maximum(norm, 1e-9))
    z1 = stand_z(feet_cmd, cfg)
    trunk1 = xp.stack([meas.trunk_pos[..., 0] + shift[..., 0], meas.trunk_pos[..., 1] + shift[..., 1], z1], axis=-1)
    yaw0 = yaw_of(meas.trunk_quat)
    half_yaw1 = 0.5 * (yaw0 - xp.clip(yaw0, -cfg.max_yaw_correction, cfg.max_yaw_correction))
    quat1 = trunk_quat(half_yaw1, 0.5 * feet_pitch(feet_cmd, cfg))
    swing_end = pick_leg(feet_cmd, leg) + xp.stack([dx, dy, 0.0 * dx], axis=-1)
    return StepPlan(
        leg=leg,
        feet0=feet_cmd,
        trunk0=meas.trunk_pos,
        trunk1=trunk1,
        quat0=meas.trunk_quat,
        quat1=quat1,
        swing_end=swing_end,
        apex=h,
    )


def init_tick_state(plan: StepPlan, cfg: StableStepConfig) -> TickState:
    """Flags at the start of a step (each of the batch shape of `plan.leg`)."""
    xp = xp_of(plan.feet0)
    zero = xp.zeros_like(xp.asarray(plan.leg))
    false = zero != zero
    return TickState(
        tick=zero,
        touched=false,
        touch_tick=zero + cfg.max_ticks,
        hold_pos=pick_leg(plan.feet0, plan.leg),
        fell=false,
        min_margin=xp.full(zero.shape, np.inf, dtype=plan.feet0.dtype),
        touch_force=0.0 * plan.apex,
        replace_tick=zero + cfg.max_ticks,
        replace_pos=pick_leg(plan.feet0, plan.leg),
        ik_clipped=zero,
        done=false,
    )


def swing_target(plan: StepPlan, tick, cfg: StableStepConfig):
    """Swing-foot target [m] (..., 3) on the trajectory at control tick `tick` (...) (before touchdown)."""
    xp = xp_of(plan.feet0)
    k = tick - cfg.swing_start
    s = (k + 1) / cfg.n_swing
    ext = cfg.extend_depth * xp.clip((k + 1 - cfg.n_swing) / cfg.n_extend, 0.0, 1.0)
    return swing_point(pick_leg(plan.feet0, plan.leg), plan.swing_end, plan.apex, s, ext)


def replace_target(plan: StepPlan, st: TickState, cfg: StableStepConfig):
    """Swing-foot target [m] (..., 3) of an edge re-placement at tick st.tick: an arc of apex `edge_lift`
    from where the foot touched the edge to `edge_shift` further along the swing's horizontal direction,
    then the bounded extension downwards."""
    xp = xp_of(plan.feet0)
    k = st.tick - st.replace_tick
    s = (k + 1) / cfg.n_replace
    ext = cfg.extend_depth * xp.clip((k + 1 - cfg.n_replace) / cfg.n_extend, 0.0, 1.0)
    way = (plan.swing_end - pick_leg(plan.feet0, plan.leg)) * xp.asarray([1.0, 1.0, 0.0])
    way = way / xp.maximum(xp.linalg.norm(way, axis=-1, keepdims=True), 1e-9)
    return swing_point(st.replace_pos, st.replace_pos + cfg.edge_shift * way, cfg.edge_lift + 0.0 * k, s, ext)


def tick_targets(plan: StepPlan, st: TickState, cfg: StableStepConfig):
    """Joint targets (..., 12) [rad] for tick st.tick, the swing foot's target (..., 3) and whether IK
    clipped (...)."""
    xp = xp_of(plan.feet0)
    a = smoothstep((st.tick + 1) / cfg.n_shift)
    trunk = plan.trunk0 + a[..., None] * (plan.trunk1 - plan.trunk0)
    mat = K.quat_to_mat(nlerp(plan.quat0, plan.quat1, a))
    swinging = st.tick >= cfg.swing_start
    moving = swing_target(plan, st.tick, cfg)
    if cfg.edge_nz > 0:
        moving = xp.where((st.tick >= st.replace_tick)[..., None], replace_target(plan, st, cfg), moving)
    target = xp.where(st.touched[..., None], st.hold_pos, moving)
    foot = xp.where(swinging[..., None], target, pick_leg(plan.feet0, plan.leg))
    is_leg = (xp.arange(4) == xp.asarray(plan.leg)[..., None])[..., None]
    feet = xp.where(is_leg, foot[..., None, :], plan.feet0)
    q, clipped = K.body_ik(feet, trunk, mat)
    return q, foot, clipped.any(axis=-1)


def tick_update(
    plan: StepPlan, st: TickState, meas: Measurement, foot_cmd, clipped, cfg: StableStepConfig
) -> TickState:
    """Flags after the physics substeps of tick st.tick, from the new measurement."""
    xp = xp_of(plan.feet0)
    swinging = st.tick >= cfg.swing_start
    replacing = st.tick >= st.replace_tick
    past_apex = xp.where(
        replacing,
        st.tick - st.replace_tick + 1 >= cfg.n_replace // 2,
        st.tick - cfg.swing_start + 1 >= cfg.n_swing // 2,
    )
    fz = pick_leg(meas.foot_fz[..., None], plan.leg)[..., 0]
    contact = swinging & past_apex & (~st.touched) & (fz > cfg.force_threshold)
    nz = pick_leg(meas.foot_nz[..., None], plan.leg)[..., 0]
    on_edge = contact & (nz < cfg.edge_nz) & (st.replace_tick >= cfg.max_ticks)  # once per step
    new_touch = contact & ~on_edge
    touched = st.touched | new_touch
    tilt = tilt_of(meas.trunk_quat)
    low = meas.trunk_pos[..., 2] - meas.feet[..., 2].min(axis=-1) < cfg.fall_height
    fell = st.fell | (tilt > cfg.fall_tilt) | low | meas.trunk_contact
    margin = stability_margin(support_triangle(meas.feet, plan.leg), meas.com[..., :2])
    min_margin = xp.where(swinging & ~st.touched, xp.minimum(st.min_margin, margin), st.min_margin)
    touch_tick = xp.where(new_touch, st.tick, st.touch_tick)
    done = fell | (touched & (st.tick >= touch_tick + cfg.n_hold)) | (st.tick + 1 >= cfg.max_ticks)
    return TickState(
        tick=st.tick + 1,
        touched=touched,
        touch_tick=touch_tick,
        hold_pos=xp.where(new_touch[..., None], foot_cmd, st.hold_pos),
        fell=fell,
        min_margin=min_margin,
        touch_force=xp.where(new_touch, fz, st.touch_force),
        replace_tick=xp.where(on_edge, st.tick + 1, st.replace_tick),
        replace_pos=xp.where(on_edge[..., None], foot_cmd, st.replace_pos),
        ik_clipped=st.ik_clipped + xp.where(clipped, 1, 0),
        done=done,
    )


def outcome(st: TickState):
    """() outcome code of a finished step: FELL > COM_OUTSIDE > TOUCHDOWN > NO_CONTACT."""
    xp = xp_of(st.min_margin)
    return xp.where(
        st.fell, FELL, xp.where(st.min_margin < 0.0, COM_OUTSIDE, xp.where(st.touched, TOUCHDOWN, NO_CONTACT))
    )


class StepResult(NamedTuple):
    """Summary of one stable step."""

    outcome: object  # () int, one of TOUCHDOWN, NO_CONTACT, FELL, COM_OUTSIDE
    physics_steps: object  # () int, physics steps the step used
    stability_margin: object  # () smallest static stability margin during the swing [m]
    touch_force: object  # () vertical swing-foot force at touchdown [N] (0 if none)
    ik_clipped: object  # () int, control ticks whose IK clipped a target
    edge_replaced: object  # () bool, the swing foot first touched a stair's edge and was re-placed (`edge_nz`)


def result_of(st: TickState, cfg: StableStepConfig) -> StepResult:
    """The StepResult of a finished step's flags."""
    return StepResult(
        outcome=outcome(st),
        physics_steps=st.tick * cfg.substeps,
        stability_margin=st.min_margin,
        touch_force=st.touch_force,
        ik_clipped=st.ik_clipped,
        edge_replaced=st.replace_tick < cfg.max_ticks,
    )
