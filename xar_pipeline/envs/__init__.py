"""Environments. Importing this package registers them with gymnasium.

``gymnasium.make("xar/KeyDoor-v0", size=7, observation="symbolic")`` builds the key/door world.
"""

import gymnasium

from xar_pipeline.envs.keydoor import KeyDoorEnv, KeyDoorLayout

KEYDOOR_ID = "xar/KeyDoor-v0"

if KEYDOOR_ID not in gymnasium.registry:
    gymnasium.register(id=KEYDOOR_ID, entry_point="xar_pipeline.envs.keydoor:KeyDoorEnv")

__all__ = ["KEYDOOR_ID", "KeyDoorEnv", "KeyDoorLayout"]
