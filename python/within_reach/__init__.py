"""within-reach for Python: the robot of de La Bourdonnaye et al., "Within Reach? Learning to
touch objects without prior models" (ICDL-EpiRob 2019), and its three tasks as Gymnasium
environments.

- :class:`World`: the simulator as the learner sees it (joint angles, camera images, touch).
- :mod:`within_reach.oracle`: the simulator's geometry (positions, projections, the ground
  truth of reachability), for evaluation and tests only; no environment puts it in an
  observation.
- Importing the package registers ``WithinReach/Fixation-v0``, ``WithinReach/HandEye-v0`` and
  ``WithinReach/Reach-v0`` with Gymnasium (``gymnasium.make`` and ``gymnasium.make_vec``);
  the classes are in :mod:`within_reach.envs`.
"""

from ._within_reach import Error, World
from . import envs, oracle

__all__ = ["Error", "World", "envs", "oracle", "register_envs"]


def register_envs() -> None:
    """Registers the three environments with Gymnasium (done on import; safe to call again)."""
    import gymnasium

    for name, single, vector in (
        ("Fixation-v0", "FixationEnv", "FixationVectorEnv"),
        ("HandEye-v0", "HandEyeEnv", "HandEyeVectorEnv"),
        ("Reach-v0", "ReachEnv", "ReachVectorEnv"),
    ):
        env_id = f"WithinReach/{name}"
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point=f"within_reach.envs:{single}",
            vector_entry_point=f"within_reach.envs:{vector}",
        )


register_envs()
