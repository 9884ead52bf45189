"""The CPU MuJoCo twin of `jaxstep.stable_step`: the same gait maths on `mujoco.MjData`, no JAX.

Same functions (`jaxstep.gait`), parameters and tick/substep schedule as the MJX macro-step; only
the measurement read-out and the physics calls differ. `tests/test_stable_step.py` holds the two
together.

The twin steps a *batch* of robots (one `MjData` each, one shared `MjModel`) in lockstep, as MJX's
vmap does: every control tick runs the gait maths once for the whole batch (NumPy, batch axis first),
then each robot's `substeps` physics steps in C (`mj_step(..., nstep)`), then one vectorised read-out
of all robots' contacts. A robot whose step is done is no longer stepped, and its flags stay frozen.
Each robot's arithmetic is the same whatever else is in its batch, so a batch of one (`stable_step`)
gives the same result as the same robot in any batch.
"""

from __future__ import annotations

import mujoco
import numpy as np

from jaxstep import gait
from models.stairs import SceneIds


class Reader:
    """Reads the step's measurement out of a batch of `MjData` into preallocated arrays (positions as
    of the last forward pass). Contacts are padded per robot with inactive rows."""

    def __init__(self, ids: SceneIds, n: int, contacts: int = 16):
        self.ids, self.n = ids, n
        self.trunk_pos, self.trunk_quat, self.com = np.zeros((n, 3)), np.zeros((n, 4)), np.zeros((n, 3))
        self.feet, self.touch, self.ctrl = np.zeros((n, 4, 3)), np.zeros((n, 4)), np.zeros((n, 12))
        self._alloc_contacts(contacts)

    def _alloc_contacts(self, cap: int):
        self.con_geom = np.full((self.n, cap, 2), -1, dtype=np.int64)
        self.con_nz, self.con_active = np.zeros((self.n, cap)), np.zeros((self.n, cap), dtype=bool)

    def read(self, datas, rows, ctrl: bool = False) -> None:
        """Refreshes rows `rows` (indices into `datas` and the arrays) from their data; the joint targets
        in force only with `ctrl` (a step plans from them, its ticks do not read them)."""
        ids, t = self.ids, self.ids.trunk_body
        cap = self.con_geom.shape[1]
        if rows.size and max(datas[i].ncon for i in rows) > cap:
            old = (self.con_geom, self.con_nz, self.con_active)
            self._alloc_contacts(2 * max(datas[i].ncon for i in rows))
            self.con_geom[:, :cap], self.con_nz[:, :cap], self.con_active[:, :cap] = old
        for i in rows:
            d = datas[i]
            self.trunk_pos[i], self.trunk_quat[i], self.com[i] = d.xpos[t], d.xquat[t], d.subtree_com[t]
            self.feet[i], self.touch[i] = d.site_xpos[ids.foot_sites], d.sensordata[ids.foot_sensor_adr]
            if ctrl:
                self.ctrl[i] = d.ctrl
            n = d.ncon
            self.con_active[i, n:] = False
            if n:
                con = d.contact
                self.con_geom[i, :n] = con.geom
                self.con_nz[i, :n] = con.frame[:, 2]
                self.con_active[i, :n] = con.dist < 0.0

    def measurement(self, rows=slice(None)) -> gait.Measurement:
        """The measurement of rows `rows` (leading axis: the batch), as copies."""
        ids = self.ids
        geom, active = self.con_geom[rows], self.con_active[rows]
        nz = gait.foot_normal_z(ids.foot_geoms, geom, self.con_nz[rows], active)
        trunk_contact = np.any(active & np.any(geom == ids.trunk_geom, axis=-1), axis=-1)
        return gait.Measurement(
            trunk_pos=self.trunk_pos[rows].copy(),
            trunk_quat=self.trunk_quat[rows].copy(),
            com=self.com[rows].copy(),
            feet=self.feet[rows].copy(),
            foot_fz=self.touch[rows] * nz,
            foot_nz=nz,
            trunk_contact=trunk_contact,
            ctrl=self.ctrl[rows].copy(),
        )


def measure(ids: SceneIds, m: mujoco.MjModel, d: mujoco.MjData) -> gait.Measurement:
    """The measurement of one robot (arrays without a batch axis)."""
    reader = Reader(ids, 1)
    reader.read([d], np.arange(1), ctrl=True)
    return gait.Measurement(*(np.asarray(x)[0] for x in reader.measurement()))


def _keep(done, old, new):
    """`new` where a robot's step is still running, `old` where it was already done."""
    return np.where(np.reshape(done, done.shape + (1,) * (np.ndim(new) - done.ndim)), old, new)


def stable_step_batch(
    m, datas, leg_id, dx, dy, h, cfg: gait.StableStepConfig, ids: SceneIds, reader: Reader | None = None, on_tick=None
) -> gait.StepResult:
    """One stable step of each robot `datas[i]` (in place): leg_id (B,) int, dx, dy, h (B,) [m].
    `m`: the `MjModel` of all robots, or a sequence of one per robot (per-episode physics).

    Same contract as `jaxstep.stable_step.stable_step`, batched: returns a `gait.StepResult` of (B,)
    arrays. `reader`: a `Reader` for len(datas) robots, reused across calls to save allocations.
    `on_tick(i, d)`, if given, is called for every robot still stepping after every control tick."""
    n = len(datas)
    models = list(m) if isinstance(m, (list, tuple)) else [m] * n
    reader = reader or Reader(ids, n)
    rows = np.arange(n)
    reader.read(datas, rows, ctrl=True)
    leg, dx, dy, h = gait.clip_action(
        np.asarray(leg_id, dtype=np.int64),
        np.asarray(dx, dtype=np.float64),
        np.asarray(dy, dtype=np.float64),
        np.asarray(h, dtype=np.float64),
        cfg,
    )
    plan = gait.plan_step(reader.measurement(), leg, dx, dy, h, cfg)
    st = gait.init_tick_state(plan, cfg)
    while not st.done.all():
        q, foot, clipped = gait.tick_targets(plan, st, cfg)
        live = rows[~st.done]
        for i in live:
            d = datas[i]
            d.ctrl[:] = q[i]
            mujoco.mj_step(models[i], d, cfg.substeps)
            if on_tick is not None:
                on_tick(i, d)
        reader.read(datas, live)
        new = gait.tick_update(plan, st, reader.measurement(), foot, clipped, cfg)
        st = gait.TickState(*(_keep(st.done, old, x) for old, x in zip(st, new)))
    return gait.result_of(st, cfg)


def stable_step(
    m: mujoco.MjModel, d: mujoco.MjData, leg_id, dx, dy, h, cfg: gait.StableStepConfig, ids: SceneIds, on_tick=None
) -> gait.StepResult:
    """Runs one stable step in place on `d`; same contract as `jaxstep.stable_step.stable_step`.
    `on_tick(d)`, if given, is called after every control tick (e.g. to render a frame)."""
    tick = None if on_tick is None else (lambda i, data: on_tick(data))
    res = stable_step_batch(
        m,
        [d],
        np.reshape(leg_id, (1,)),
        np.reshape(dx, (1,)),
        np.reshape(dy, (1,)),
        np.reshape(h, (1,)),
        cfg,
        ids,
        on_tick=tick,
    )
    return gait.StepResult(*(np.asarray(v)[0].item() for v in res))
