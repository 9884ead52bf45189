"""Train SAC over the MJX stable step or its CPU twin: `python -m train.sac [--preset NAME] [flags]` (see `--help`).

The flags become a `train.config.TrainConfig` (a preset of `train.presets` with the given flags over it, or
`--like FILE`'s recorded config), which `train.trainer.train` runs; the learner is `train.learner`. Exit status
0 when the run ends, 1 when it diverges, 2 with one line for a bad flag or path.
"""

from __future__ import annotations

import sys

from jaxstep.cli import fail
from train.config import parse_args
from train.trainer import Diverged, train


def main(argv=None) -> int:
    cfg = parse_args(argv)
    try:
        train(cfg)
    except (ValueError, FileNotFoundError) as e:
        return fail(e)
    except Diverged as e:
        print(f"error: {e}", file=sys.stderr, flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
