"""Offscreen render of one CPU MuJoCo episode, so you can watch the climb.

    MUJOCO_GL=egl python -m eval.render --policy baseline --height 0.10 --out climb.gif

Writes an animated GIF (Pillow; no video encoder needed), or a folder of PNG frames when --out has no
.gif suffix. Needs an OpenGL backend: MUJOCO_GL=egl (libegl1) or MUJOCO_GL=osmesa (libosmesa6).
"""

from __future__ import annotations

import argparse
import io
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from jaxstep import cpu_episode  # noqa: E402
from eval.run import POLICY_HELP, add_goal_horizon_flag, flight, load_policy  # noqa: E402
from jaxstep.cli import ArgumentParser, check_writable, fail, require_positive, require_seed, write_atomic  # noqa: E402
from models import stairs  # noqa: E402


def tracking_camera(scene: cpu_episode.Scene) -> mujoco.MjvCamera:
    """A camera that follows the trunk from the front left."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = scene.ids.trunk_body
    cam.distance, cam.azimuth, cam.elevation = 1.6, 110.0, -18.0
    return cam


def render_episode(
    policy, cfg: cpu_episode.EpisodeConfig, seed: int, every: int = 25, width: int = 480, height: int = 270
):
    """(frames, record): one frame every `every` control ticks of the episode."""
    scene = cpu_episode.Scene(cfg.stairs)
    frames, tick = [], [0]
    with mujoco.Renderer(scene.model, height=height, width=width) as renderer:

        def on_tick(d):
            if tick[0] % every == 0:
                renderer.update_scene(d, camera=tracking_camera(scene))
                frames.append(renderer.render().copy())
            tick[0] += 1

        record = cpu_episode.run_episode(policy, scene, cfg, seed, on_tick=on_tick)
    return frames, record


def _size(text: str) -> tuple[int, int]:
    """'480x270' -> (480, 270); ValueError unless both are in [16, 1280] x [16, 720] (the offscreen buffer)."""
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size: expected WIDTHxHEIGHT, got {text!r}") from None
    if not (16 <= w <= 1280 and 16 <= h <= 720):
        raise ValueError(f"--size must lie within 16x16 and 1280x720, got {text!r}")
    return w, h


def main(argv=None) -> int:
    p = ArgumentParser(
        prog="python -m eval.render", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--policy", default="sac", help=POLICY_HELP)
    p.add_argument("--height", type=float, default=0.10, help="stair height [m]")
    p.add_argument("--stairs", type=int, default=1, help=f"number of stairs of the flight (1 to {stairs.MAX_FLIGHT})")
    p.add_argument("--tread", type=float, default=0.3, help="tread of the flight [m]")
    add_goal_horizon_flag(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--every", type=int, default=25, help="render one frame every N control ticks (20 ms each)")
    p.add_argument("--out", default="climb.gif", help=".gif file, or a directory for PNG frames")
    p.add_argument("--size", default="480x270", help="frame size WIDTHxHEIGHT [pixels]")
    p.add_argument("--speed", type=float, default=1.0, help="GIF playback speed (1: real time)")
    args = p.parse_args(argv)
    try:
        width, height = _size(args.size)
        layout = flight(args.stairs, args.tread)
        if not 0.0 <= args.height <= layout.max_height:
            raise ValueError(f"--height must be in [0, {layout.max_height}] m, got {args.height}")
        require_positive("--every", args.every)
        require_seed("--seed", args.seed)
        out = check_writable(args.out, "--out", directory=Path(args.out).suffix.lower() != ".gif")
        if not args.speed > 0:
            raise ValueError(f"--speed must be > 0, got {args.speed}")
        policy = load_policy(args.policy, layout, goal_horizon=args.goal_horizon)
    except (ValueError, OSError) as e:
        return fail(e)
    frames, record = render_episode(
        policy, cpu_episode.EpisodeConfig(height=args.height, stairs=layout), args.seed, args.every, width, height
    )
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    if out.suffix.lower() == ".gif":  # 128 colours without dithering: a few MB less than PIL's default
        images = [im.quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE) for im in images]
        buf = io.BytesIO()
        images[0].save(
            buf,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=20 * args.every / args.speed,
            loop=0,
            optimize=True,
        )
        write_atomic(out, buf.getvalue())
    else:
        out.mkdir(parents=True, exist_ok=True)
        for i, im in enumerate(images):
            buf = io.BytesIO()
            im.save(buf, format="PNG")
            write_atomic(out / f"frame_{i:05d}.png", buf.getvalue())
    print(
        f"wrote {out}: {len(frames)} frames; success={record['success']} fell={record['fell']} steps={record['steps']}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
