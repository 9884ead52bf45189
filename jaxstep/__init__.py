"""jaxstep: the quasi-static stable step (Algorithm 1 of the paper) in MJX, and SAC on top of it.

Pure gait maths live in `jaxstep.kinematics`, shared with the CPU MuJoCo twin in `eval/`.
"""

__version__ = "0.1.0"


def _register_gymnasium() -> None:
    """Registers `jaxstep/StairClimb-v0` (the CPU MuJoCo twin, `eval.gym_env`) when Gymnasium is installed."""
    try:
        import gymnasium
    except ImportError:
        return
    if "jaxstep/StairClimb-v0" not in gymnasium.registry:
        gymnasium.register(id="jaxstep/StairClimb-v0", entry_point="eval.gym_env:StairClimbGymEnv")


_register_gymnasium()

from jaxstep import compat as _compat  # noqa: E402  (imports no JAX)

_compat.quiet_warp_notice()  # before any `from mujoco import mjx`: its warp notice off stdout
