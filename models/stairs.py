"""Stairs scenes around `models/quadruped.xml`, built with MjSpec.

Every step of the stair is a long box on a **mocap body**. Its pose lives in `Data.mocap_pos`, not in
the model, so each parallel MJX environment can carry its own stair height (and tread) in its own
`Data` with one compiled model: no rebuild, no recompilation, and nothing batched in `Model`.
We chose mocap bodies over batched model fields (`in_axes` on `Model`, as MuJoCo Playground does for
domain randomisation) because the height then resets with the rest of the state, is visible in the
state the agent's environment carries, and needs no custom vmap axes in Brax's training loop.

Box i (0-based) has its riser at `riser_x + i * tread` and its top at `(i + 1) * height`; it runs on
past the target, so the last box is the top platform that holds the target `target_past` beyond the
last riser (the paper's x = 1.5 m for its single stair, eq. 4). Boxes reach below the floor; terrain geoms never collide with each other
(contype=1 conaffinity=0), robot geoms only with terrain (contype=0 conaffinity=1).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from jaxstep.kinematics import xp_of

ROBOT_XML = Path(__file__).with_name("quadruped.xml")
BOX_HALF_LENGTH = 2.0  # [m] x half-extent of each stair box: it runs well past the target
BOX_HALF_HEIGHT = 0.5  # [m] z half-extent: the box bottom stays below the floor for any height
BOX_HALF_WIDTH = 1.5  # [m]
PARK_DEPTH = 1.0  # [m] how far under the floor the top of a box unused by the episode's flight sits


MAX_FLIGHT = 10  # most steps a flight may have (the range tested)
MIN_TREAD, MAX_TREAD = 0.2, 0.6  # [m] treads a flight may have (the robot's stance is ~0.4 m long)
FRICTION_LIMITS = (0.05, 3.0)  # sliding friction a randomised episode may draw
NOMINAL_FRICTION = 1.0  # sliding friction of feet, stairs and floor in the model as built (quadruped.xml)
PAYLOAD_LIMITS = (0.0, 10.0)  # [kg] trunk payload a randomised episode may draw


@dataclasses.dataclass(frozen=True)
class StairsConfig:
    """Static layout of a stairs scene: the compiled model has `n_stairs` stair boxes.

    What changes per environment (in `Data`, no recompilation) is the step height, the tread and the
    number of steps actually used (a flight of k <= n_stairs steps: the k-th box is the top platform, and
    the boxes past it are parked `PARK_DEPTH` under the floor, out of reach). The target sits
    `target_past` past the flight's last riser, on the top platform: the paper's single stair (riser at
    0.5 m) puts it at x = 1.5 m."""

    n_stairs: int = 1  # number of stair boxes; 1 is the paper's single stair onto a platform
    riser_x: float = 0.5  # [m] x of the first riser; the front feet start at x ~ 0.19 m
    tread: float = 0.3  # [m] default tread of a flight (unused for a single step)
    target_past: float = 1.0  # [m] the target's x past the flight's last riser (paper eq. 4: x = 1.5 m)
    max_height: float = 0.25  # [m] largest step height the scene is meant for (validation only)

    @property
    def last_riser_x(self) -> float:
        """[m] x of the last riser (the edge of the top platform) of a full flight at the default tread."""
        return self.riser_x + (self.n_stairs - 1) * self.tread

    @property
    def target_x(self) -> float:
        """[m] x of the goal of a full flight at the default tread."""
        return self.last_riser_x + self.target_past

    def __post_init__(self):
        if not 1 <= self.n_stairs <= MAX_FLIGHT:
            raise ValueError(f"n_stairs must be in [1, {MAX_FLIGHT}], got {self.n_stairs}")
        if not MIN_TREAD <= self.tread <= MAX_TREAD:
            raise ValueError(f"tread must be in [{MIN_TREAD}, {MAX_TREAD}] m, got {self.tread}")
        if not 0.35 <= self.target_past <= 2 * BOX_HALF_LENGTH - 0.5:
            raise ValueError(
                f"target_past must leave room for the robot on the top platform: in [0.35, "
                f"{2 * BOX_HALF_LENGTH - 0.5}] m, got {self.target_past}"
            )


def course_steps(cfg: StairsConfig, steps=None):
    """Number of steps of a flight: `steps` (...) or, if None, the scene's `n_stairs`."""
    return cfg.n_stairs if steps is None else steps


def risers_x(tread, cfg: StairsConfig, steps=None):
    """tread (...) [m], steps (...) or None -> (..., n_stairs) x [m] of each box's riser. Box i >= steps
    takes the flight's last riser (it is parked under the floor there: `stair_mocap_pos`)."""
    xp = xp_of(tread)
    i = xp.arange(cfg.n_stairs)
    k = xp.minimum(i, xp.asarray(course_steps(cfg, steps))[..., None] - 1)
    return cfg.riser_x + k * xp.asarray(tread)[..., None]


def last_riser_x(tread, cfg: StairsConfig, steps=None):
    """(...) x [m] of the flight's last riser (the top platform's edge)."""
    xp = xp_of(tread)
    return cfg.riser_x + (xp.asarray(course_steps(cfg, steps)) - 1) * xp.asarray(tread)


class FlightEdges(NamedTuple):
    """Where each stair of a flight is: per box, (..., n_stairs) each (NumPy or JAX)."""

    riser_x: object  # [m] x of the box's riser
    top_z: object  # [m] height of its top
    used: object  # bool: the box is a stair of the flight (the others are parked under the floor)


def flight_edges(height, tread, cfg: StairsConfig, steps=None) -> FlightEdges:
    """height, tread (...) [m], steps (...) or None (the scene's n_stairs) -> the flight's `FlightEdges`."""
    xp = xp_of(height, tread)
    i = xp.arange(cfg.n_stairs)
    return FlightEdges(
        riser_x=risers_x(tread, cfg, steps),
        top_z=(i + 1) * xp.asarray(height)[..., None],
        used=i < xp.asarray(course_steps(cfg, steps))[..., None],
    )


def stair_mocap_pos(height, tread, cfg: StairsConfig, steps=None):
    """Mocap positions of the stair boxes and the target marker.

    height, tread: (...) step height and tread [m]; steps: (...) number of stairs of the flight, 1 to
    `cfg.n_stairs` (None: all). NumPy or JAX, traceable.
    Returns (..., n_stairs + 1, 3) positions [m]: the boxes' centres, then the target (on the top surface).
    The boxes past the flight are parked with their tops `PARK_DEPTH` under the floor: boxes stacked
    onto the last step instead would give every foot on the platform doubled contacts.
    """
    xp = xp_of(height, tread)
    edges = flight_edges(height, tread, cfg, steps)
    top = xp.where(edges.used, edges.top_z, -PARK_DEPTH)
    box = xp.stack([edges.riser_x + BOX_HALF_LENGTH, 0.0 * top, top - BOX_HALF_HEIGHT], axis=-1)
    target = goal_position(height, cfg, tread, steps)
    return xp.concatenate([box, target[..., None, :]], axis=-2)


def goal_position(height, cfg: StairsConfig, tread=None, steps=None):
    """height (...) [m] (tread (...) [m] and steps (...) of the flight; None: the scene's) -> (..., 3)
    goal in the world frame [m]: `target_past` beyond the last riser, on top of the platform."""
    xp = xp_of(height)
    height = xp.asarray(height)
    tread = cfg.tread + 0.0 * height if tread is None else xp.asarray(tread) + 0.0 * height
    x = last_riser_x(tread, cfg, steps) + cfg.target_past
    return xp.stack([x, 0.0 * height, xp.asarray(course_steps(cfg, steps)) * height], axis=-1)


@dataclasses.dataclass(frozen=True)
class Courses:
    """The ranges each training episode's course is drawn from, uniformly: stair height [m], tread [m]
    and the number of stairs of the flight (integers, both ends included).

    A share `focus_share` of the episodes instead draws its height, tread and steps from the sub-ranges
    `focus_heights` x `focus_treads` x `focus_stairs` (a static curriculum: the corner of the courses a
    policy learns slowest, e.g. tall, long flights of deep treads, gets more of the experience)."""

    heights: tuple[float, float] = (0.05, 0.15)
    treads: tuple[float, float] = (0.3, 0.3)
    stairs: tuple[int, int] = (1, 1)
    focus_share: float = 0.0
    focus_heights: tuple[float, float] | None = None  # None: `heights`
    focus_stairs: tuple[int, int] | None = None  # None: `stairs`
    focus_treads: tuple[float, float] | None = None  # None: `treads`
    levels: int = (
        0  # levels of the adaptive curriculum (`jaxstep.curriculum`); 0: every course drawn from the full ranges
    )
    height_share: float = 1.0  # share of the curriculum's episodes whose level bands the riser (`banded_axis`)
    full_share: float = 0.0  # share of the curriculum's episodes drawn from the full ranges, the level held
    per_axis: bool = False  # a level per course axis (`curriculum.AXES`), only the banded one's moving
    demote_progress: float = 0.0  # a fall demotes below this share of the flight passed (`curriculum.fell_short`)
    init_level: int = 0  # the highest level an env starts at, drawn uniformly (`curriculum.initial_level`)
    whole_stairs: bool = False  # every level draws the flight's stairs from their whole range, not up to its cap

    def banded_others(self, frictions: tuple[float, float] | None) -> tuple[int, ...]:
        """The curriculum's axes besides the riser that have a range to band: stairs 1, tread 2, friction 3."""
        ranged = (self.stairs[1] > self.stairs[0], self.treads[1] > self.treads[0], frictions is not None)
        return tuple(axis for axis, on in zip((1, 2, 3), ranged) if on)

    @property
    def focus(self) -> tuple[tuple[float, float], tuple[float, float], tuple[int, int]]:
        """(heights, treads, stairs) the focus share of the episodes draws from."""
        return self.focus_heights or self.heights, self.focus_treads or self.treads, self.focus_stairs or self.stairs

    def check(self, layout: StairsConfig) -> None:
        """Raises ValueError unless every course of these ranges fits the scene `layout`."""
        (lo, hi), (t_lo, t_hi), (n_lo, n_hi) = self.heights, self.treads, self.stairs
        (f_lo, f_hi), (ft_lo, ft_hi), (fn_lo, fn_hi) = self.focus
        if not 0.0 <= self.focus_share <= 1.0:
            raise ValueError(f"need 0 <= focus share <= 1, got {self.focus_share}")
        if not (0.0 <= self.height_share <= 1.0 and 0.0 <= self.full_share < 1.0):
            raise ValueError(
                f"need 0 <= curriculum height share <= 1 and 0 <= full share < 1, got {self.height_share} and "
                f"{self.full_share}"
            )
        if self.per_axis and not (self.levels and self.height_share < 1.0):
            raise ValueError(
                f"per-axis curriculum levels need levels and a height share below 1, got {self.levels} levels and "
                f"height share {self.height_share}"
            )
        if self.whole_stairs and not self.levels:
            raise ValueError("whole stairs of the curriculum need curriculum levels, got 0 levels")
        if not 0.0 <= self.demote_progress <= 1.0:
            raise ValueError(f"need 0 <= curriculum demote progress <= 1, got {self.demote_progress}")
        if not 0 <= self.init_level < max(self.levels, 1):
            raise ValueError(f"need 0 <= initial curriculum level < levels (0 without), got {self.init_level}")
        if self.levels < 0 or (self.levels and self.focus_share):
            raise ValueError(
                f"curriculum levels must be >= 0 and go without a focus share, got {self.levels} levels "
                f"and focus share {self.focus_share}"
            )
        if self.focus_share > 0 and not (
            lo <= f_lo <= f_hi <= hi and t_lo <= ft_lo <= ft_hi <= t_hi and n_lo <= fn_lo <= fn_hi <= n_hi
        ):
            raise ValueError(
                f"the focus courses (heights [{f_lo}, {f_hi}] m, treads [{ft_lo}, {ft_hi}] m, stairs "
                f"[{fn_lo}, {fn_hi}]) must lie within the courses (heights [{lo}, {hi}] m, treads "
                f"[{t_lo}, {t_hi}] m, stairs [{n_lo}, {n_hi}])"
            )
        if not 0.0 <= lo <= hi <= layout.max_height:
            raise ValueError(f"need 0 <= height_min <= height_max <= {layout.max_height} m, got [{lo}, {hi}]")
        if not MIN_TREAD <= t_lo <= t_hi <= MAX_TREAD:
            raise ValueError(f"need {MIN_TREAD} <= tread_min <= tread_max <= {MAX_TREAD} m, got [{t_lo}, {t_hi}]")
        if not 1 <= n_lo <= n_hi <= layout.n_stairs:
            raise ValueError(
                f"need 1 <= stairs_min <= stairs_max <= {layout.n_stairs} (the scene's stair boxes), got [{n_lo}, {n_hi}]"
            )

    def farthest_target_x(self, layout: StairsConfig) -> float:
        """[m] x of the goal of the longest course (most steps at the longest tread)."""
        return float(last_riser_x(np.float64(self.treads[1]), layout, np.int64(self.stairs[1])) + layout.target_past)

    def draw_at(self, rng: np.random.Generator, level, frictions: tuple[float, float] | None = None):
        """(height [m], tread [m], steps, friction (None without `frictions`), full, axis) of one episode at
        curriculum `level` (`jaxstep.curriculum`; int, or (4,) with `per_axis`), drawn from `rng` (NumPy; the
        MJX env draws its own); `full`: drawn from the full ranges instead (`full_share`); `axis`: the axis its
        level banded (-1: none)."""
        full = self.full_share > 0 and rng.uniform() < self.full_share  # no draws at the defaults: the same stream
        a = rng.uniform() if self.height_share < 1.0 else 0.0
        h, t, n, f = self.course_of(np.asarray(level, np.int64), rng.uniform(size=4), rng.uniform(), a, frictions, full)
        axis = int(self.banded(a, full, frictions))
        return float(h), float(t), int(n), None if f is None else float(f), bool(full), axis

    def banded(self, a, full, frictions: tuple[float, float] | None = None):
        """a, full (...) -> (...) int: the axis an episode's level bands (`curriculum.banded_axis`; -1 where
        `full`, drawn from the full ranges)."""
        from jaxstep import curriculum

        xp = xp_of(a, full)
        return xp.where(
            xp.asarray(full), -1, curriculum.banded_axis(a, self.height_share, self.banded_others(frictions))
        )

    def course_of(self, level, u, side, a, frictions: tuple[float, float] | None = None, full=False):
        """(height [m], tread [m], steps, friction (None without `frictions`)) at curriculum `level` (...) int
        (with `per_axis`, (..., 4): a level per axis), from uniform draws in [0, 1): u (..., 4) (the axes'
        difficulties), side (...) (the tread's side) and a (...) (the axis the level bands,
        `curriculum.banded_axis`); where `full` (...), from the full ranges. NumPy or JAX, as the draws are."""
        from jaxstep import curriculum

        xp = xp_of(u)
        full = xp.asarray(full)
        top = xp.where(full[..., None] if self.per_axis else full, self.levels - 1, level)
        banded = self.banded(a, full, frictions)
        d = curriculum.difficulty(top, u, self.levels, banded, self.per_axis, self.whole_stairs)
        return curriculum.course_at(d, side, self.heights, self.stairs, self.treads, frictions)

    def draw(self, rng: np.random.Generator) -> tuple[float, float, int]:
        """(height [m], tread [m], steps) of one episode, drawn from `rng` (NumPy; the MJX env draws its own)."""
        focus = self.focus_share > 0 and rng.uniform() < self.focus_share  # no draw without a focus: same stream
        heights, treads, n_stairs = self.focus if focus else (self.heights, self.treads, self.stairs)
        return (
            float(rng.uniform(*heights)),
            float(rng.uniform(*treads)),
            int(rng.integers(n_stairs[0], n_stairs[1] + 1)),
        )


def build_spec(cfg: StairsConfig = StairsConfig()) -> mujoco.MjSpec:
    """The robot on flat ground with `cfg.n_stairs` mocap stair boxes and a target marker."""
    spec = mujoco.MjSpec.from_file(str(ROBOT_XML))
    spec.modelname = f"stairs_{cfg.n_stairs}"
    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.82, 0.84, 0.86],
        rgb2=[0.70, 0.72, 0.75],
        width=512,
        height=512,
    )
    spec.add_material(name="grid", textures=["", "grid"], texrepeat=[8, 8], reflectance=0.0)
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.55, 0.7, 0.9],
        rgb2=[0.95, 0.97, 1.0],
        width=256,
        height=256,
    )
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    world = spec.worldbody
    world.add_light(name="sun", pos=[0.5, -1.0, 3.0], dir=[0, 0.3, -1], diffuse=[0.8, 0.8, 0.8], castshadow=True)
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 0.05],
        material="grid",
        contype=1,
        conaffinity=0,
        condim=3,
    )
    for i in range(cfg.n_stairs):
        body = world.add_body(name=f"stair_{i}", mocap=True)
        shade = 0.45 + 0.08 * (i % 2)
        body.add_geom(
            name=f"stair_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[BOX_HALF_LENGTH, BOX_HALF_WIDTH, BOX_HALF_HEIGHT],
            rgba=[shade, shade + 0.05, shade + 0.12, 1],
            contype=1,
            conaffinity=0,
            condim=3,
        )
    target = world.add_body(name="target", mocap=True)
    target.add_geom(
        name="target",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.06, 0.002, 0],
        rgba=[0.9, 0.15, 0.15, 1],
        contype=0,
        conaffinity=0,
        group=2,
    )
    world.add_camera(name="side", pos=[0.55, -1.7, 0.55], xyaxes=[1, 0, 0, 0, 0.3, 0.95])
    return spec


def build_model(cfg: StairsConfig = StairsConfig()) -> mujoco.MjModel:
    """Compiled scene; set each environment's height with `set_stairs` (CPU) or `stair_mocap_pos`."""
    return build_spec(cfg).compile()


@dataclasses.dataclass(frozen=True)
class SceneIds:
    """Ids resolved once from names (never hard-coded indices)."""

    trunk_body: int
    foot_sites: np.ndarray  # (4,) FR, FL, RR, RL
    foot_geoms: np.ndarray  # (4,)
    foot_sensor_adr: np.ndarray  # (4,) sensordata index of each touch sensor
    trunk_geom: int
    stair_geoms: np.ndarray  # (n_stairs,)
    floor_geom: int
    mocap_ids: np.ndarray  # (n_stairs + 1,) mocap rows of stair_0.., target
    trunk_chain: np.ndarray  # (nbody,) bool: the trunk and the bodies above it (whose subtree holds it)

    @classmethod
    def from_model(cls, m: mujoco.MjModel, n_stairs: int | None = None) -> "SceneIds":
        obj = mujoco.mjtObj
        legs = ("FR", "FL", "RR", "RL")

        def ident(kind, name):
            i = mujoco.mj_name2id(m, kind, name)
            if i < 0:
                raise KeyError(f"model has no {kind.name} named {name!r}")
            return i

        if n_stairs is None:
            n_stairs = sum(1 for b in range(m.nbody) if m.body(b).name.startswith("stair_"))
        bodies = [ident(obj.mjOBJ_BODY, f"stair_{i}") for i in range(n_stairs)] + [ident(obj.mjOBJ_BODY, "target")]
        sensors = [ident(obj.mjOBJ_SENSOR, f"{leg}_foot_force") for leg in legs]
        return cls(
            trunk_body=ident(obj.mjOBJ_BODY, "trunk"),
            foot_sites=np.array([ident(obj.mjOBJ_SITE, f"{leg}_foot") for leg in legs]),
            foot_geoms=np.array([ident(obj.mjOBJ_GEOM, f"{leg}_foot") for leg in legs]),
            foot_sensor_adr=np.array([m.sensor_adr[s] for s in sensors]),
            trunk_geom=ident(obj.mjOBJ_GEOM, "trunk_collision"),
            stair_geoms=np.array([ident(obj.mjOBJ_GEOM, f"stair_{i}") for i in range(n_stairs)]),
            floor_geom=ident(obj.mjOBJ_GEOM, "floor"),
            mocap_ids=np.array([m.body_mocapid[b] for b in bodies]),
            trunk_chain=_chain(m, ident(obj.mjOBJ_BODY, "trunk")),
        )


def _chain(m: mujoco.MjModel, body: int) -> np.ndarray:
    """(nbody,) bool: `body` and its ancestors up to the world body."""
    chain = np.zeros(m.nbody, dtype=bool)
    while True:
        chain[body] = True
        if body == 0:
            return chain
        body = int(m.body_parentid[body])


@dataclasses.dataclass(frozen=True)
class Physics:
    """Physics drawn per episode, each range off (None) or uniform: the sliding friction of the feet,
    stairs and floor (all set to the drawn value; the model's is 1.0) and a payload on the trunk [kg]
    (a point mass at the trunk's CoM: mass only, inertia unchanged; the robot is 12.5 kg). They change
    per-env model fields (`physics_fields`), never the compiled model, and never the observation."""

    friction: tuple[float, float] | None = None
    payload: tuple[float, float] | None = None

    def __post_init__(self):
        for name, rng, (a, b) in (
            ("friction", self.friction, FRICTION_LIMITS),
            ("payload", self.payload, PAYLOAD_LIMITS),
        ):
            if rng is not None and not a <= rng[0] <= rng[1] <= b:
                raise ValueError(f"need {a} <= {name}_min <= {name}_max <= {b}, got {list(rng)}")

    @property
    def randomised(self) -> bool:
        return self.friction is not None or self.payload is not None

    def draw(self, rng: np.random.Generator, nominal_friction: float) -> tuple[float, float]:
        """(friction, payload [kg]) of one episode (NumPy); the nominal values where a range is off."""
        f = float(rng.uniform(*self.friction)) if self.friction is not None else nominal_friction
        return f, float(rng.uniform(*self.payload)) if self.payload is not None else 0.0


def physics_fields(geom_friction, body_mass, body_subtreemass, ids: SceneIds, friction, payload):
    """The nominal model's (ngeom, 3) geom_friction, (nbody,) body_mass and body_subtreemass -> the same
    three for one episode: sliding friction `friction` on the feet, stairs and floor, `payload` [kg] on
    the trunk (and in the subtree masses of its chain, which C MuJoCo and MJX read for the CoM)."""
    xp = xp_of(geom_friction, friction)
    geoms = np.concatenate([ids.foot_geoms, ids.stair_geoms, [ids.floor_geom]])
    hit = np.zeros(geom_friction.shape[0], dtype=bool)
    hit[geoms] = True
    slide = xp.where(xp.asarray(hit), friction, geom_friction[:, 0])
    trunk = np.arange(body_mass.shape[0]) == ids.trunk_body
    return (
        xp.concatenate([slide[:, None], geom_friction[:, 1:]], axis=1),
        body_mass + payload * xp.asarray(trunk),
        body_subtreemass + payload * xp.asarray(ids.trunk_chain),
    )


def check_course(cfg: StairsConfig, height: float, tread: float | None = None, steps: int | None = None) -> None:
    """Raises ValueError unless (height, tread, steps) is a flight the scene `cfg` can hold."""
    if not 0.0 <= height <= cfg.max_height:
        raise ValueError(f"stair height must be in [0, {cfg.max_height}] m, got {height}")
    if tread is not None and not MIN_TREAD <= tread <= MAX_TREAD:
        raise ValueError(f"tread must be in [{MIN_TREAD}, {MAX_TREAD}] m, got {tread}")
    if steps is not None and not 1 <= steps <= cfg.n_stairs:
        raise ValueError(f"a flight of this scene has 1 to {cfg.n_stairs} steps, got {steps}")


def set_stairs(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    height: float,
    cfg: StairsConfig,
    tread: float | None = None,
    steps: int | None = None,
) -> None:
    """CPU MuJoCo: put the stair boxes and target of `d` at step height `height` [m], tread `tread` [m]
    and `steps` steps (None: the scene's defaults)."""
    check_course(cfg, height, tread, steps)
    ids = SceneIds.from_model(m, cfg.n_stairs)
    d.mocap_pos[ids.mocap_ids] = stair_mocap_pos(
        np.float64(height),
        np.float64(cfg.tread if tread is None else tread),
        cfg,
        None if steps is None else np.int64(steps),
    )


def reset_standing(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    height: float,
    cfg: StairsConfig,
    tread: float | None = None,
    steps: int | None = None,
) -> None:
    """CPU MuJoCo: the standing keyframe at x = 0 in front of the stairs (`set_stairs`)."""
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand"))
    set_stairs(m, d, height, cfg, tread, steps)
    mujoco.mj_forward(m, d)
