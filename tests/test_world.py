"""The world seam (xar_pipeline/world.py): the key/door room and MiniGrid each implement every
part of the World protocol, and a scenario's typed results read back through either."""

import inspect

import pytest

from xar_pipeline import world as seam
from xar_pipeline.run import parse_manifest
from xar_pipeline.run.registry import STUDIES, world_of
from xar_pipeline.studies.keydoor.world import KeyDoorWorld
from xar_pipeline.studies.minigrid.world import MiniGridWorld

KEYDOOR = {"name": "k", "env": {"size": 5},
           "scenarios": [{"id": "a", "layout": {"keys": [[1, 1]], "door": [2, 2],
                                                "agent": [1, 3, 3]}}]}
MINIGRID = {"name": "m", "env": {"id": "minigrid", "name": "MiniGrid-DoorKey-5x5-v0"},
            "scenarios": [{"id": "s", "env_seed": 0}]}
#: every method and attribute the protocol names
MEMBERS = sorted(name for name, _ in inspect.getmembers(seam.World)
                 if not name.startswith("_")) + ["action_names", "study"]


@pytest.mark.parametrize("data, kind", [(KEYDOOR, KeyDoorWorld), (MINIGRID, MiniGridWorld)])
def test_each_world_implements_the_whole_protocol(data, kind):
    world = world_of(parse_manifest(data))
    assert type(world) is kind and isinstance(world, seam.World)
    missing = [name for name in MEMBERS if not hasattr(world, name)]
    assert not missing
    assert world.study == data["env"].get("id", "keydoor")


@pytest.mark.parametrize("data", [KEYDOOR, MINIGRID])
def test_a_layout_and_the_query_grammar_read_back(data):
    world = world_of(parse_manifest(data))
    layout = world.scenario_layout(parse_manifest(data).scenarios[0])
    assert world.read_layout(layout.to_dict()) == layout
    room = world.room(layout)
    start = world.start_state(layout)
    assert world.parse_query(f"left {world.state_words(room, start)}", room).state == start


def test_only_the_scenario_pipelines_studies_have_a_world():
    assert {name for name, study in STUDIES.items() if study.has_world} == {"keydoor",
                                                                          "minigrid"}
