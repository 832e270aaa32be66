"""Gymnasium environments on armlab's compiled loop (``pip install armlab[gym]``).

Importing this package registers

* ``armlab/ArmTrack-v0`` (:class:`ArmTrackEnv`; vector form :class:`ArmTrackVectorEnv`):
  track a scenario's joint reference;
* ``armlab/ArmReach-v0`` (:class:`ArmReachEnv`; :class:`ArmReachVectorEnv`): bring the
  tip to a Cartesian target drawn per episode.

>>> import gymnasium as gym
>>> import armlab.gym
>>> env = gym.make("armlab/ArmTrack-v0", scenario="thesis_dist2", residual="smc")
>>> envs = gym.make_vec("armlab/ArmTrack-v0", num_envs=1024,
...                     vectorization_mode="vector_entry_point")   # doctest: +SKIP

``gym.make("armlab.gym:armlab/ArmTrack-v0")`` imports the package itself (Gymnasium's
``module:id`` form).  Gymnasium 1.x no longer loads plugins from an entry-point group
(``gymnasium.envs``, gym 0.26 and gymnasium < 1.0), so the import is what registers them.
Observations, actions, rewards and units: ``docs/gym.md``.
"""

from __future__ import annotations

try:
    import gymnasium as _gym
except ModuleNotFoundError as e:  # an optional dependency: say how to get it
    raise ModuleNotFoundError(
        "armlab.gym needs Gymnasium, which is not installed: pip install 'armlab[gym]' "
        "(or pip install 'gymnasium>=1.0')",
        name=e.name,
    ) from e

from armlab.gym.arms import Rewards
from armlab.gym.envs import ArmReachEnv, ArmTrackEnv
from armlab.gym.vector import ArmReachVectorEnv, ArmTrackVectorEnv

__all__ = [
    "ENV_IDS",
    "ArmReachEnv",
    "ArmReachVectorEnv",
    "ArmTrackEnv",
    "ArmTrackVectorEnv",
    "Rewards",
    "register_envs",
]

#: The registered ids.
ENV_IDS = ("armlab/ArmTrack-v0", "armlab/ArmReach-v0")


def register_envs() -> None:
    """Register both environments with Gymnasium (done on import; idempotent)."""
    entries = {
        "armlab/ArmTrack-v0": ("ArmTrackEnv", "ArmTrackVectorEnv"),
        "armlab/ArmReach-v0": ("ArmReachEnv", "ArmReachVectorEnv"),
    }
    for env_id, (single, vector) in entries.items():
        if env_id in _gym.registry:
            continue
        _gym.register(
            id=env_id,
            entry_point=f"armlab.gym.envs:{single}",
            vector_entry_point=f"armlab.gym.vector:{vector}",
        )


register_envs()
