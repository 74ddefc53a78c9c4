"""xar's env ids, each with its entry point and default keyword arguments (:data:`ENVS`),
registered with gymnasium when this module is first imported (importing
:mod:`xar_pipeline.envs` imports it)."""

import gymnasium

from xar_pipeline.envs.gridworld import GridWorld

KEYDOOR_ID = "xar/KeyDoor-v0"
GRIDWORLD_ID = "xar/GridWorld-v0"
GRIDWORLD_STOCHASTIC_ID = "xar/GridWorldStochastic-v0"
AIBO_SURVIVAL_ID = "xar/AiboSurvival-v0"
AIBO_PREFERENCES_ID = "xar/AiboPreferences-v0"

#: id -> (entry point, default keyword arguments)
ENVS = {
    KEYDOOR_ID: ("xar_pipeline.envs.keydoor:KeyDoorEnv", {}),
    GRIDWORLD_ID: ("xar_pipeline.envs.gridworld:GridWorldEnv", {}),
    # the slip of experiments/gridworld.yaml: 10 % to each side
    GRIDWORLD_STOCHASTIC_ID: ("xar_pipeline.envs.gridworld:GridWorldEnv",
                              {"world": GridWorld(slip=0.2)}),
    AIBO_SURVIVAL_ID: ("xar_pipeline.envs.petrobot:SurvivalEnv", {}),
    AIBO_PREFERENCES_ID: ("xar_pipeline.envs.petrobot:PreferenceEnv", {}),
}

for _id, (_entry, _kwargs) in ENVS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry, kwargs=_kwargs)
