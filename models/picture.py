"""Renders the robot standing before a stair to a PNG (the README's picture).

    MUJOCO_GL=egl python -m models.picture --height 0.10 --out docs/robot_stairs.png

Needs an OpenGL backend for MuJoCo's offscreen renderer: `MUJOCO_GL=egl` (libEGL, e.g. Debian's
libegl1 + libgl1-mesa-dri) or `MUJOCO_GL=osmesa` (libosmesa6).
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from models import stairs  # noqa: E402


def render_still(
    m: mujoco.MjModel, d: mujoco.MjData, camera: str = "side", width: int = 960, height: int = 540
) -> np.ndarray:
    """One RGB frame (height, width, 3) uint8 of `d` from the named camera."""
    with mujoco.Renderer(m, height=height, width=width) as renderer:
        renderer.update_scene(d, camera=camera)
        return renderer.render()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--height", type=float, default=0.10, help="stair height [m]")
    p.add_argument("--stairs", type=int, default=1, help="number of stairs")
    p.add_argument("--tread", type=float, default=0.3, help="tread of a flight [m]")
    p.add_argument("--out", default="docs/robot_stairs.png", help="PNG to write")
    args = p.parse_args(argv)
    try:
        cfg = stairs.StairsConfig(n_stairs=args.stairs, tread=args.tread)
        m = stairs.build_model(cfg)
        d = mujoco.MjData(m)
        stairs.reset_standing(m, d, args.height, cfg)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    from PIL import Image

    Image.fromarray(render_still(m, d)).save(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
