"""Command-line helpers shared by `train.sac` and the `eval` tools (no JAX imported)."""

from __future__ import annotations

import argparse
import sys


class ArgumentParser(argparse.ArgumentParser):
    """argparse that reports a bad command line as one line on stderr and exit status 2."""

    def error(self, message):
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def require_positive(flag: str, value) -> None:
    """Raises ValueError naming `flag` unless value > 0."""
    if not value > 0:
        raise ValueError(f"{flag} must be > 0, got {value}")


def parse_bool(text: str) -> bool:
    """argparse type of a BOOL flag: 1/true/yes/on or 0/false/no/off."""
    if text.lower() in ("1", "true", "yes", "on"):
        return True
    if text.lower() in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true/false, got {text!r}")


def fail(error: Exception) -> int:
    """Prints `error: ...` on one line and returns the exit status 2."""
    print(f"error: {error}", file=sys.stderr)
    return 2


def pyplot():
    """matplotlib.pyplot on the headless Agg backend, imported on first use (so that the tools run without
    matplotlib until they are asked for a figure, and draw on a machine without a display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
