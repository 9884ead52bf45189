"""The stair task as a Gymnasium env on the CPU MuJoCo twin: `gymnasium.make("jaxstep/StairClimb-v0")`.

Same observation, action mapping, rewards and termination as the Brax env (`jaxstep.env`): both step
through `jaxstep.task` (`action_to_step`, `observation`, `judge_step`), only the physics differ (CPU
MuJoCo here, MJX there). One env step is one stable step. Each episode draws its stair height
uniformly from `height_range` unless `reset(options={"height": h})` fixes it; likewise the tread from
`tread_range` (default: `tread` always) and the number of stairs from `stairs_range` (default: `stairs`
always), or `options={"tread": t, "stairs": n}`. The target is 1 m past the last riser. `pitch_gain`
pitches the trunk with the feet's slope (`jaxstep.gait.feet_pitch`; 0: level), at most `max_pitch` [rad];
`stand_height` [m] is the trunk's height over the feet, lowered by `stand_drop` x the front feet's rise over
the rear ones (`jaxstep.gait.stand_z`) (the shipped policy's gait: 1.0, 0.5, 0.27, 0.3). `edge_nz` > 0
lifts a foot whose touchdown contact normal has a z under it (a foot on a stair's nose) and sets it down
again further on (`jaxstep.gait.replace_target`; 0: off). `footholds=True`
appends each foot's previous foothold to the observation (`jaxstep.task.FOOTHOLDS_FIELD`).

    import gymnasium, jaxstep  # importing jaxstep registers the id
    env = gymnasium.make("jaxstep/StairClimb-v0", height_range=(0.05, 0.15), stairs=1, render_mode="rgb_array")
    env = gymnasium.make("jaxstep/StairClimb-v0", stairs_range=(2, 4), tread_range=(0.25, 0.35), pitch_gain=0.7,
                         stand_height=0.25)

`render_mode="rgb_array"` renders the current state offscreen with MuJoCo's renderer (set
MUJOCO_GL=egl or osmesa before MuJoCo is first imported on a machine without a display).
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from jaxstep import cpu_episode
from jaxstep import task
from jaxstep.gait import StableStepConfig, check_gait
from models.stairs import Courses, StairsConfig


POSITION_BOUND = 10.0  # [m] |world coordinate| bound of the observation space (the scene is a few metres)


class StairClimbGymEnv(gymnasium.Env):
    """Gymnasium env of the stair task (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        height_range: tuple[float, float] = (0.05, 0.15),
        stairs: int = 1,
        tread: float = 0.3,
        start_xy_noise: float = 0.02,
        start_yaw_noise: float = 0.03,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 270,
        stairs_range: tuple[int, int] | None = None,
        tread_range: tuple[float, float] | None = None,
        pitch_gain: float = 0.0,
        max_pitch: float = StableStepConfig().max_pitch,
        stand_height: float = StableStepConfig().stand_height,
        stand_drop: float = StableStepConfig().stand_drop,
        footholds: bool = False,
        edge_nz: float = StableStepConfig().edge_nz,
    ):
        n_stairs = tuple(int(n) for n in (stairs_range or (stairs, stairs)))
        treads = tuple(float(t) for t in (tread_range or (tread, tread)))
        scfg = StairsConfig(n_stairs=max(n_stairs[1], 1), tread=treads[0])
        lo, hi = (float(x) for x in height_range)
        if not 0.0 <= lo <= hi <= scfg.max_height:
            raise ValueError(f"need 0 <= height_range[0] <= height_range[1] <= {scfg.max_height} m, got {height_range}")
        self.courses = Courses(heights=(lo, hi), treads=treads, stairs=n_stairs)
        self.courses.check(scfg)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.height_range, self.render_mode = self.courses.heights, render_mode
        step = StableStepConfig(
            pitch_gain=float(pitch_gain),
            max_pitch=float(max_pitch),
            stand_height=float(stand_height),
            stand_drop=float(stand_drop),
            edge_nz=float(edge_nz),
        )
        check_gait(step, flags=False)
        self.cfg = cpu_episode.EpisodeConfig(
            stairs=scfg,
            start_xy_noise=start_xy_noise,
            start_yaw_noise=start_yaw_noise,
            step=step,
            task=task.TaskConfig(footholds=bool(footholds)),
        )
        self.max_steps = task.episode_limit(self.cfg.task, self.courses.farthest_target_x(scfg))
        self.scene = cpu_episode.Scene(scfg)
        self.task = cpu_episode.CpuTask(self.scene, self.cfg)
        bound = np.concatenate(
            [
                np.full(w, 1.0 if unit == "1" else POSITION_BOUND, dtype=np.float32)
                for _, w, unit in task.obs_layout(footholds)
            ]
        )  # metres, or max-normalised forces
        self.observation_space = spaces.Box(-bound, bound, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(task.ACTION_SIZE,), dtype=np.float32)
        self._size, self._renderer = (width, height), None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        h, t, n = self.courses.draw(self.np_random)
        h, t, n = float(options.get("height", h)), float(options.get("tread", t)), int(options.get("stairs", n))
        obs = self.task.reset(h, *cpu_episode.draw_start_noise(self.cfg, self.np_random), tread=t, steps=n)
        return obs.astype(np.float32), {"height": h, "tread": t, "stairs": n}

    def step(self, action):
        out = self.task.step(np.asarray(action, dtype=np.float64))
        v = out.verdict
        terminated = bool(v.fell or v.success)
        truncated = not terminated and self.task.steps >= self.max_steps
        height, tread, steps = self.task.course
        info = {
            "height": height,
            "tread": tread,
            "stairs": steps,
            "success": bool(v.success),
            "fell": bool(v.fell),
            "blowup": bool(v.blowup),
            "outcome": int(out.result.outcome),
            "steps": self.task.steps,
            "physics_steps": int(out.result.physics_steps),
            "reward_terms": {n: float(x) for n, x in zip(task.StepReward._fields, v.terms)},
        }
        return out.obs.astype(np.float32), float(v.reward), terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        import mujoco

        from eval.render import tracking_camera

        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.scene.model, height=self._size[1], width=self._size[0])
        self._renderer.update_scene(self.scene.data, camera=tracking_camera(self.scene))
        return self._renderer.render().copy()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
