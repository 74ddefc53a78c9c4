"""Environments. Importing this package registers them with gymnasium.

Every id builds with ``gymnasium.make(id)`` alone, with the papers' settings as defaults;
keyword arguments override them (those of the env's class):

``xar/KeyDoor-v0``
    the key/door world of Sakai et al. (:class:`KeyDoorEnv`): 7 x 7, symbolic observations,
    one key, the room drawn anew every episode, e.g. ``gymnasium.make(KEYDOOR_ID, size=9,
    observation="egocentric")``.
``xar/GridWorld-v0``, ``xar/GridWorldStochastic-v0``
    Cruz et al.'s 3 x 4 grid world (:class:`~xar_pipeline.envs.gridworld.GridWorldEnv`), the
    deterministic task and the stochastic one (slip 0.2); ``world=GridWorld(...)`` for another.
``xar/AiboSurvival-v0``, ``xar/AiboPreferences-v0``
    the pet robot of Castro-González et al. (:mod:`xar_pipeline.envs.petrobot`): battery survival,
    and user A's preferences (``mdp=Preferences(SimulatedUser(...))`` for another user).
"""

from xar_pipeline.envs.keydoor import KeyDoorEnv, KeyDoorLayout
from xar_pipeline.envs.registry import (
    AIBO_PREFERENCES_ID,
    AIBO_SURVIVAL_ID,
    ENVS,
    GRIDWORLD_ID,
    GRIDWORLD_STOCHASTIC_ID,
    KEYDOOR_ID,
)

__all__ = ["AIBO_PREFERENCES_ID", "AIBO_SURVIVAL_ID", "ENVS", "GRIDWORLD_ID",
           "GRIDWORLD_STOCHASTIC_ID", "KEYDOOR_ID", "KeyDoorEnv", "KeyDoorLayout"]
