"""The CPU MuJoCo twin of `jaxstep.stable_step`: the same gait maths on `mujoco.MjData`, no JAX.

Same functions (`jaxstep.gait`), parameters and tick/substep schedule as the MJX macro-step; only
the measurement read-out and the physics calls differ. `tests/test_parity.py` holds the two together.
"""

from __future__ import annotations

import mujoco
import numpy as np

from jaxstep import gait
from models.stairs import SceneIds


def measure(ids: SceneIds, m: mujoco.MjModel, d: mujoco.MjData) -> gait.Measurement:
    """Reads the step's measurement out of CPU MuJoCo data (positions as of the last forward pass)."""
    n = d.ncon
    con_geom = np.asarray(d.contact.geom[:n]).reshape(n, 2)
    active = np.asarray(d.contact.dist[:n]) < 0.0
    nz = np.asarray(d.contact.frame[:n]).reshape(n, 9)[:, 2]
    touch = d.sensordata[ids.foot_sensor_adr].copy()
    fz = gait.vertical_foot_force(touch, ids.foot_geoms, con_geom, nz, active) if n else 0.0 * touch
    trunk_contact = bool(np.any(active & np.any(con_geom == ids.trunk_geom, axis=1))) if n else False
    t = ids.trunk_body
    return gait.Measurement(trunk_pos=d.xpos[t].copy(), trunk_quat=d.xquat[t].copy(),
                            com=d.subtree_com[t].copy(), feet=d.site_xpos[ids.foot_sites].copy(),
                            foot_fz=fz, trunk_contact=np.asarray(trunk_contact),
                            ctrl=d.ctrl.copy())


def stable_step(m: mujoco.MjModel, d: mujoco.MjData, leg_id, dx, dy, h, cfg: gait.StableStepConfig,
                ids: SceneIds, on_tick=None) -> gait.StepResult:
    """Runs one stable step in place on `d`; same contract as `jaxstep.stable_step.stable_step`.
    `on_tick(d)`, if given, is called after every control tick (e.g. to render a frame)."""
    leg, dx, dy, h = gait.clip_action(np.int64(leg_id), np.float64(dx), np.float64(dy), np.float64(h), cfg)
    plan = gait.plan_step(measure(ids, m, d), int(leg), dx, dy, h, cfg)
    st = gait.init_tick_state(plan, cfg)
    while not st.done:
        q, foot, clipped = gait.tick_targets(plan, st, cfg)
        d.ctrl[:] = q
        for _ in range(cfg.substeps):
            mujoco.mj_step(m, d)
        st = gait.tick_update(plan, st, measure(ids, m, d), foot, clipped, cfg)
        if on_tick is not None:
            on_tick(d)
    res = gait.result_of(st, cfg)
    return gait.StepResult(*(np.asarray(v).item() for v in res))
