"""Shared fixtures. JAX runs on the CPU in tests, with 64-bit off (as in training)."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")
