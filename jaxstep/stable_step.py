"""The stable step (paper Algorithm 1) as a jittable, vmappable MJX macro-step.

One `lax.while_loop` whose body is a single control tick: joint targets as a pure function of the
tick index and the step's flags (`gait.tick_targets`), then `substeps` calls of `mjx.step` in a
`fori_loop`, then the flags update (`gait.tick_update`). One copy of `mjx.step` is compiled for all
phases, the loop is statically bounded by `cfg.max_ticks`, and no value leaves the device.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from mujoco import mjx

from jaxstep import gait
from models.stairs import SceneIds


def measure(ids: SceneIds, d: mjx.Data) -> gait.Measurement:
    """Reads the step's measurement out of MJX data (positions as of the last forward pass)."""
    contact = d._impl.contact  # mjx 3.17 keeps contacts in the implementation-specific part
    active = contact.dist < 0.0
    touch = d.sensordata[ids.foot_sensor_adr]
    nz = gait.foot_normal_z(jnp.asarray(ids.foot_geoms), contact.geom, contact.frame[:, 0, 2], active)
    trunk_contact = jnp.any(active & jnp.any(contact.geom == ids.trunk_geom, axis=1))
    t = ids.trunk_body
    return gait.Measurement(
        trunk_pos=d.xpos[t],
        trunk_quat=d.xquat[t],
        com=d.subtree_com[t],
        feet=d.site_xpos[ids.foot_sites],
        foot_fz=touch * nz,
        foot_nz=nz,
        trunk_contact=trunk_contact,
        ctrl=d.ctrl,
    )


def stable_step(model: mjx.Model, data: mjx.Data, leg_id, dx, dy, h, cfg: gait.StableStepConfig, ids: SceneIds):
    """Runs one stable step of leg `leg_id` (0..3: FR, FL, RR, RL) by (dx, dy) [m] with apex h [m].

    Inputs out of range (or NaN) are clipped to the configured ranges before they reach the physics.
    `ids` are the scene's names resolved once (`SceneIds.from_model`). Returns (data, gait.StepResult).
    """
    leg, dx, dy, h = gait.clip_action(
        jnp.asarray(leg_id, jnp.int32),
        jnp.asarray(dx, jnp.float32),
        jnp.asarray(dy, jnp.float32),
        jnp.asarray(h, jnp.float32),
        cfg,
    )
    plan = gait.plan_step(measure(ids, data), leg, dx, dy, h, cfg)

    def tick(carry):
        d, st = carry
        q, foot, clipped = gait.tick_targets(plan, st, cfg)
        d = d.replace(ctrl=q.astype(d.ctrl.dtype))
        d = jax.lax.fori_loop(0, cfg.substeps, lambda _, x: mjx.step(model, x), d, unroll=cfg.unroll_substeps)
        return d, gait.tick_update(plan, st, measure(ids, d), foot, clipped, cfg)

    data, st = jax.lax.while_loop(lambda c: ~c[1].done, tick, (data, gait.init_tick_state(plan, cfg)))
    return data, gait.result_of(st, cfg)
