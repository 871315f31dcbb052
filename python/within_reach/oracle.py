"""The simulator's geometry: what the robot never sees.

For evaluation, tests and a person's tools only (the paper's learner has no model of its body).
No environment of :mod:`within_reach.envs` puts any of this in an observation; ``Reach-v0``
reports the ground truth of reachability in ``info["reachable"]``.
"""

from ._within_reach import (
    Reachability,
    oracle_fixation_angles as fixation_angles,
    oracle_object as object,
    oracle_object_centre as object_centre,
    oracle_overview as overview,
    oracle_palm_centre as palm_centre,
    oracle_project as project,
)

__all__ = [
    "Reachability",
    "fixation_angles",
    "object",
    "object_centre",
    "overview",
    "palm_centre",
    "project",
]
