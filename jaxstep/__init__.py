"""jaxstep: the quasi-static stable step (Algorithm 1 of the paper) in MJX, and SAC on top of it.

Pure gait maths live in `jaxstep.kinematics`, shared with the CPU MuJoCo twin in `eval/`.
"""

__version__ = "0.1.0"
