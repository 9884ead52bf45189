"""Shared test set-up. JAX runs on the CPU in tests, with 64-bit off (as in training).

A persistent XLA compilation cache in a fresh temporary directory is shared by this test session and
the CLI subprocesses it starts (they inherit the environment), so identical programs (the env step,
the training chunk) compile once per session instead of once per process.
"""

import os
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("MUJOCO_GL", "egl")
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:  # set once by the first process: pytest-xdist's workers inherit it
    os.environ["JAX_COMPILATION_CACHE_DIR"] = tempfile.mkdtemp(prefix="jaxstep-test-jit-cache-")
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")
