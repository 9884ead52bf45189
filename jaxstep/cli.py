"""Command-line helpers shared by `train.sac` and the `eval` tools (no JAX imported)."""

from __future__ import annotations

import argparse
import io
import os
import sys
import tempfile
from pathlib import Path


class ArgumentParser(argparse.ArgumentParser):
    """argparse that reports a bad command line as one line on stderr and exit status 2."""

    def error(self, message):
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def require_positive(flag: str, value) -> None:
    """Raises ValueError naming `flag` unless value > 0."""
    if not value > 0:
        raise ValueError(f"{flag} must be > 0, got {value}")


MAX_SEED = 2**63 - 1  # the largest seed both NumPy's and JAX's generators take


def require_seed(flag: str, value) -> None:
    """Raises ValueError naming `flag` unless value is a seed NumPy and JAX take: an integer in [0, MAX_SEED]."""
    if not 0 <= value <= MAX_SEED:
        raise ValueError(f"{flag} must be an integer from 0 to {MAX_SEED}, got {value}")


def _nearest_existing(path: Path) -> Path:
    """`path` or its nearest ancestor that exists."""
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_writable(path, flag: str, directory: bool = False) -> Path:
    """`path` as a Path if a file (`directory`: a directory) can be written there: it is not a directory (not
    a file), and its parent directory exists or can be made in a writable directory (tried with a temporary
    file there). Raises ValueError naming `flag` and `path` otherwise; creates nothing that stays."""
    path = Path(path)
    if path.is_dir() and not directory:
        raise ValueError(f"{flag} {path}: is a directory, expected a file")
    if path.exists() and not path.is_dir() and directory:
        raise ValueError(f"{flag} {path}: is a file, expected a directory")
    base = _nearest_existing(path if directory else path.parent)
    if not base.is_dir():
        raise ValueError(f"{flag} {path}: {base} is not a directory")
    try:
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as e:
        raise ValueError(f"{flag} {path}: cannot write in {base} ({e.strerror or e})") from None
    return path


def write_atomic(path, data: str | bytes) -> Path:
    """Writes `data` (text or bytes) to `path` through a temporary file in its directory (made if missing)
    renamed over it, so that `path` is either its old self or complete, never half written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # the mode a plain open() would have given, not mkstemp's 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def save_figure(fig, path, **kw) -> Path:
    """`fig.savefig(path, **kw)` through `write_atomic` (the format from the suffix, else PNG)."""
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".").lower() or "png", **kw)
    return write_atomic(path, buf.getvalue())


def check_figure(path, flag: str) -> Path:
    """`check_writable`, and the suffix of `path` is a format matplotlib writes (none: PNG)."""
    path = check_writable(path, flag)
    suffix = path.suffix.lstrip(".").lower()
    if suffix:
        from matplotlib.backend_bases import FigureCanvasBase

        if suffix not in FigureCanvasBase.get_supported_filetypes():
            raise ValueError(
                f"{flag} {path}: matplotlib writes no .{suffix} files "
                f"({', '.join(sorted(FigureCanvasBase.get_supported_filetypes()))})"
            )
    return path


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
