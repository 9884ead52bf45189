"""An adaptive per-env terrain curriculum over course difficulty, as legged_gym's terrain levels.

Every training env holds a level k in [0, levels). The level is the riser band, as legged_gym's rows: an
episode at level k draws its riser height's difficulty from the k-th band, d in [k / levels, (k + 1) / levels),
and each other axis of its course (stairs of the flight, tread, friction) from [0, (k + 1) / levels), up to the same
cap, so that a level mixes its hardest flights with easier ones. With a height share below 1 (`banded_axis`), the rest
of the episodes put one of the other axes in the level's band instead and cap the riser, so that the top levels
also hold long flights, extreme treads and low grip over low and middle risers. With a full share above 0, that
share of the episodes draws every axis from its whole range, whatever the env's level, and leaves the level as it
is (`next_level`'s `held`), so that the hardest courses stay in the experience before the envs reach them. With
whole stairs, every level draws the flight's length from its whole range instead of up to the level's cap, so
that long flights of low risers come at the low levels, as legged_gym gives each terrain type its own column of
levels. d = 0 is the easiest course of the training
ranges (the lowest riser, one step, the tread nearest `EASY_TREAD`, the highest friction) and d -> 1 the hardest
(the tallest riser, the longest flight, the tread at either end of its range, the lowest friction). After the
episode the env moves up a level on a success and down one on a fall (a time-out keeps it); an env that
succeeds at the top level is sent back to a level drawn uniformly, so that the whole range stays in the
experience. With a demotion progress P above 0, a fall demotes only when its episode passed fewer than a share P
of the flight's stairs (`fell_short`), as legged_gym moves a robot down only when it walked less than half its
tile, so that an env that falls high on a long flight keeps its level. The envs start at level 0, or at levels
drawn up to an initial level (`initial_level`), so that a run of many envs and few episodes each meets the upper
levels from its start.

With per-axis levels, each env holds a level per axis (`AXES`) instead: an episode puts the axis that
`banded_axis` chose in that axis's band, draws each other axis up to its own level's cap, and after the episode
only the banded axis's level moves (`next_axis_levels`), so that an env held back by long flights still climbs
the riser's levels, and the reverse.

The functions are pure and take their uniform draws as arguments, so that the same maths serves the MJX
env (`xp` = jax.numpy, inside the vmapped reset) and the CPU twin's worker processes (`xp` = numpy).
"""

from __future__ import annotations

from jaxstep.kinematics import xp_of

EASY_TREAD = 0.3  # [m] the tread of difficulty 0 (clipped into the tread range): the paper's and Table 4's
AXES = ("riser", "stairs", "tread", "friction")  # the course's axes, in the order of a difficulty's last index


def difficulty(level, u, levels: int, banded=0, per_axis: bool = False, whole_stairs: bool = False):
    """level (...) int (per_axis: (..., A), a level per axis), u (..., A) uniform in [0, 1), banded (...) int
    -> (..., A) difficulty: axis `banded` (0, the riser, unless `banded_axis` chose another; -1: none) in its
    level's band [level / levels, (level + 1) / levels), the other axes in [0, (level + 1) / levels); with
    `whole_stairs`, the stairs' axis (1) in [0, 1) at every level where it is not the banded one."""
    xp = xp_of(u)
    k = xp.asarray(level) if per_axis else xp.asarray(level)[..., None]
    band = (k + u) / levels
    capped = u * (k + 1) / levels
    if whole_stairs:
        capped = xp.where(xp.arange(u.shape[-1]) == 1, u, capped)
    return xp.where(xp.arange(u.shape[-1]) == xp.asarray(banded)[..., None], band, capped)


def banded_axis(a, height_share: float, others: tuple[int, ...]):
    """a (...) uniform in [0, 1) -> (...) int: the axis an episode's level bands, the riser's (0) in a share
    `height_share` of the episodes, else one of `others` (the drawn axes among stairs 1, tread 2 and friction 3),
    each as often."""
    xp = xp_of(a)
    if height_share >= 1.0 or not others:
        return xp.zeros(xp.shape(a), xp.int32)
    pick = xp.floor((a - height_share) / (1.0 - height_share) * len(others)).astype(xp.int32)
    other = xp.asarray(others, xp.int32)[xp.clip(pick, 0, len(others) - 1)]
    return xp.where(a < height_share, 0, other).astype(xp.int32)


def course_at(d, side, heights, stairs, treads, frictions=None):
    """The course of difficulties d (..., 4) (height, stairs, tread, friction axes) in the training ranges
    heights [m], stairs (per flight, both ends included), treads [m] and frictions (None: friction not drawn).

    side (...) uniform in [0, 1): below 0.5 the tread is shorter than `EASY_TREAD`, else longer.
    Returns (height [m], tread [m], stairs (int), friction (None without `frictions`)), each (...)."""
    xp = xp_of(d)
    (h_lo, h_hi), (n_lo, n_hi), (t_lo, t_hi) = heights, stairs, treads
    height = h_lo + d[..., 0] * (h_hi - h_lo)
    steps = xp.minimum(n_lo + xp.floor(d[..., 1] * (n_hi - n_lo + 1)), n_hi).astype(xp.int32)
    t0 = min(max(EASY_TREAD, t_lo), t_hi)
    tread = xp.where(side < 0.5, t0 - d[..., 2] * (t0 - t_lo), t0 + d[..., 2] * (t_hi - t0))
    friction = None if frictions is None else frictions[1] - d[..., 3] * (frictions[1] - frictions[0])
    return height, tread, steps, friction


def initial_level(u, init_level: int):
    """u (...) uniform in [0, 1) -> (...) int: an env's first level, uniform over [0, init_level], as legged_gym's
    `max_init_terrain_level` (0: every env starts at the easiest level)."""
    xp = xp_of(u)
    return xp.floor(xp.asarray(u) * (init_level + 1)).astype(xp.int32)


def fell_short(fell, passed, stairs, progress: float):
    """fell, passed (the stairs of the flight all four feet passed) and stairs (the flight's) (...) -> (...) bool:
    the falls that demote an env, those of episodes that passed fewer than a share `progress` of their flight's
    stairs, as legged_gym demotes a robot that walked less than half its tile (0: every fall)."""
    xp = xp_of(passed, stairs)
    fell = xp.asarray(fell, bool)
    if progress <= 0.0:
        return fell
    return fell & (xp.asarray(passed) < progress * xp.asarray(stairs))


def next_level(level, success, fell, redraw, levels: int, held=False):
    """Each env's level after an episode: level, success, fell, held (...) and redraw (...) uniform in [0, 1)
    -> (...) int. Up one on a success, down one on a fall (not below 0), unchanged on a time-out or where
    `held` (an episode drawn from the full ranges, not at the env's level); a success at the top level sends
    the env to the level floor(redraw x levels)."""
    xp = xp_of(redraw)
    level = xp.asarray(level)
    moved = xp.clip(level + xp.asarray(success, level.dtype) - xp.asarray(fell, level.dtype), 0, levels - 1)
    top = xp.asarray(success, bool) & (level == levels - 1)
    new = xp.where(top, xp.floor(redraw * levels).astype(level.dtype), moved)
    return xp.where(xp.asarray(held, bool), level, new)


def next_axis_levels(level, axis, success, fell, redraw, levels: int, held=False):
    """Per-axis levels after an episode: level (..., A) int, axis (...) int (the axis the episode banded; -1:
    none), success, fell, held and redraw (...) -> (..., A) int. Only the banded axis's level moves, as
    `next_level` moves a level; the other axes' levels stay."""
    xp = xp_of(level, redraw)
    level, axis = xp.asarray(level), xp.asarray(axis)
    moved = next_level(played_level(level, axis), success, fell, redraw, levels, held)
    return xp.where(xp.arange(level.shape[-1]) == axis[..., None], moved[..., None], level)  # -1: none moves


def played_level(level, axis):
    """level (..., A) int per-axis levels, axis (...) int -> (...) int the level of the episode's banded axis
    (the riser's where it banded none, -1)."""
    xp = xp_of(level)
    level = xp.asarray(level)
    one = xp.arange(level.shape[-1]) == xp.maximum(xp.asarray(axis), 0)[..., None]
    return xp.sum(xp.where(one, level, 0), axis=-1)


def level_counts(level, levels: int):
    """level (N,) int -> (levels,) envs at each level (NumPy)."""
    import numpy as np

    return np.bincount(np.asarray(level, dtype=np.int64).ravel(), minlength=levels)[:levels]
