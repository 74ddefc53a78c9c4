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
    the pet robot of Castro-González et al. (:mod:`xar_pipeline.envs.aibo`): battery survival,
    and user A's preferences (``mdp=Preferences(SimulatedUser(...))`` for another user).
"""

import gymnasium

from xar_pipeline.envs.gridworld import GridWorld
from xar_pipeline.envs.keydoor import KeyDoorEnv, KeyDoorLayout

KEYDOOR_ID = "xar/KeyDoor-v0"
GRIDWORLD_ID = "xar/GridWorld-v0"
GRIDWORLD_STOCHASTIC_ID = "xar/GridWorldStochastic-v0"
AIBO_SURVIVAL_ID = "xar/AiboSurvival-v0"
AIBO_PREFERENCES_ID = "xar/AiboPreferences-v0"

#: id -> (entry point, default keyword arguments)
ENVS = {
    KEYDOOR_ID: ("xar_pipeline.envs.keydoor:KeyDoorEnv", {}),
    GRIDWORLD_ID: ("xar_pipeline.envs.gridworld:GridWorldEnv", {}),
    # the slip of experiments/cruz_gridworld.yaml: 10 % to each side
    GRIDWORLD_STOCHASTIC_ID: ("xar_pipeline.envs.gridworld:GridWorldEnv",
                              {"world": GridWorld(slip=0.2)}),
    AIBO_SURVIVAL_ID: ("xar_pipeline.envs.aibo:SurvivalEnv", {}),
    AIBO_PREFERENCES_ID: ("xar_pipeline.envs.aibo:PreferenceEnv", {}),
}

for _id, (_entry, _kwargs) in ENVS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry, kwargs=_kwargs)

__all__ = ["AIBO_PREFERENCES_ID", "AIBO_SURVIVAL_ID", "ENVS", "GRIDWORLD_ID",
           "GRIDWORLD_STOCHASTIC_ID", "KEYDOOR_ID", "KeyDoorEnv", "KeyDoorLayout"]
