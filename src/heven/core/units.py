"""The benchmark's unit of motion (DESIGN.md, Benchmark definitions).

A step is one motion primitive: up to 0.25 m of travel or 30 degrees of rotation. Continuous
motion is counted in those units: a displacement of `d` metres with a heading change of
`dyaw` radians costs max(d / 0.25, |dyaw| / (pi / 6)) steps, so a straight 0.25 m move, a
30-degree turn in place, and a 0.25 m arc that turns 30 degrees each cost one step.
"""

import math

STEP_TRANSLATION_M = 0.25
STEP_ROTATION_RAD = math.radians(30.0)


def motion_steps(distance_m: float, yaw_change_rad: float) -> float:
    """Steps (fractional) spent on one motion of `distance_m` metres turning `yaw_change_rad`."""
    return max(abs(distance_m) / STEP_TRANSLATION_M, abs(yaw_change_rad) / STEP_ROTATION_RAD)
