import ast
import copy
import sys
from pathlib import Path

import gymnasium as gym
import networkx as nx
import numpy as np
import pytest
from minigrid.core.constants import OBJECT_TO_IDX
from minigrid.envs.empty import EmptyEnv

from xar_pipeline.envs.minigrid_world import (
    CARRIED,
    GONE,
    IN_BOX,
    MiniGridDynamics,
    MiniGridTask,
    capture,
    check_env_name,
    layout_signatures,
    make_env,
    minigrid_ids,
    observation,
    restore,
    state_fields,
    state_label,
    tracked_objects,
)
from xar_pipeline.errors import LayoutError, ManifestError
from xar_pipeline.world_model import enumerate_world_model

DOORKEY = "MiniGrid-DoorKey-5x5-v0"
DOOR, KEY_X, KEY_Y = 5, 6, 7  # DoorKey's state: agent (5 ints), the door, the key's cell
LOCKED, OPEN = 2, 0


@pytest.fixture(scope="module")
def doorkey():
    dynamics = MiniGridDynamics(DOORKEY, seed=1)
    return dynamics, enumerate_world_model(dynamics, state_label=dynamics.state_label)


def made(name, seed):
    env = gym.make(name)
    env.reset(seed=seed)
    capture(env)  # finds the env's objects, which must be before any step
    return env


def test_empty_room_has_the_hand_counted_states():
    # 3 x 3 inner cells, the goal at (3,3): 8 cells x 4 directions     -> 32 states
    # the goal, entered from (2,3) facing east or (3,2) facing south   ->  2 terminal states
    # nothing to carry, no door: the state is the agent's alone
    graph = enumerate_world_model(MiniGridDynamics("MiniGrid-Empty-5x5-v0", seed=0))
    assert graph.number_of_nodes() == 32 + 2
    # every non-terminal state has one edge per action (7, MiniGrid's Actions); goals none
    assert graph.number_of_edges() == 32 * 7
    for goal in [(3, 3, 0, 0, 0), (3, 3, 1, 0, 0)]:
        assert graph.out_degree(goal) == 0
    assert graph.edges[(2, 3, 0, 0, 0), (3, 3, 0, 0, 0), "forward"]["reward"] == 1.0
    assert sum(r for *_, r in graph.edges(data="reward")) == 2


def test_doorkey_has_the_hand_counted_states(doorkey):
    # The wall is at x=2 with the door in it; left L = x 1, y 1-3 (3 cells); right R = (3,1),
    # (3,2), the goal (3,3). The key can be dropped on any free cell of L or R, never on the
    # door or the goal (a drop needs an empty cell).
    # Door locked, agent in L:  key carried 3 x 4 = 12; key on L, agent on another L cell
    #                           3 x 2 x 4 = 24                                          36
    # Door unlocked (open or closed; the agent stands in the door only while it is open):
    #   key carried:            (5 cells x 2 door states + the door cell) x 4 = 44
    #   key on a cell k of L/R: 5 k x (4 other cells x 2 + the door cell) x 4 = 180    224
    # Terminal: the goal, entered from (3,2) facing south, the key carried or on one of
    #   the 4 cells of L and (3,1), the door open or closed: 5 x 2                      10
    _, graph = doorkey
    assert graph.number_of_nodes() == 36 + 224 + 10
    assert graph.number_of_edges() == (36 + 224) * 7
    terminal = {v for _, v, _, t in graph.edges(keys=True, data="terminated") if t}
    assert len(terminal) == 10 and all(graph.out_degree(v) == 0 for v in terminal)
    assert all(v[:3] == (3, 3, 1) for v in terminal)


def test_doorkey_reaches_key_door_and_goal(doorkey):
    dynamics, graph = doorkey
    edges = list(graph.edges(keys=True, data=True))
    picks = [(u, v) for u, v, a, _ in edges if a == "pickup" and u != v]
    assert picks and all(v[KEY_X:] == CARRIED and v[3:5] == (OBJECT_TO_IDX["key"], 4)
                         for _, v in picks)  # 4: yellow
    unlocks = [(u, v) for u, v, a, _ in edges if a == "toggle" and u[DOOR] == LOCKED != v[DOOR]]
    assert unlocks and all(u[KEY_X:] == CARRIED and v[DOOR] == OPEN for u, v in unlocks)
    goals = [d for *_, d in edges if d["reward"] > 0]
    assert goals and all(d["terminated"] and d["reward"] == 1.0 for d in goals)
    assert "yellow_key carried" in graph.nodes[picks[0][1]]["label"]


@pytest.mark.slow
def test_every_edge_is_what_minigrid_does(doorkey):
    # Each state is reached by MiniGrid alone (its shortest action path from the reset, no
    # restore), then each action is stepped in a copy: the edge's next state, reward and end
    # must be what came out, and observation() of the next state MiniGrid's observation.
    dynamics, graph = doorkey
    paths = nx.single_source_shortest_path(graph, dynamics.start_states()[0])
    action = {name: i for i, name in enumerate(dynamics.action_names)}
    env, other = gym.make(DOORKEY), made(DOORKEY, dynamics.seed)
    for u in graph.nodes:
        env.reset(seed=dynamics.seed)
        capture(env)
        for a, b in zip(paths[u], paths[u][1:]):
            env.step(action[next(iter(graph[a][b]))])
        assert capture(env) == u
        for _, v, name, data in graph.out_edges(u, keys=True, data=True):
            stepped = copy.deepcopy(env)
            obs, reward, terminated, _, _ = stepped.step(action[name])
            assert (capture(stepped), reward > 0, terminated) == (
                v, data["reward"] > 0, data["terminated"])
            seen = observation(other, v)
            assert np.array_equal(seen["image"], obs["image"])
            assert seen["direction"] == obs["direction"]


@pytest.mark.parametrize("name", [
    *(pytest.param(name, marks=pytest.mark.slow) for name in (  # over 0.1 s each
        "MiniGrid-DoorKey-5x5-v0", "MiniGrid-DoorKey-8x8-v0", "MiniGrid-Unlock-v0",
        "MiniGrid-KeyCorridorS3R1-v0", "MiniGrid-ObstructedMaze-1Dlh-v0")),
    "MiniGrid-LavaGapS5-v0", "MiniGrid-MultiRoom-N2-S4-v0", "MiniGrid-Empty-5x5-v0"])
def test_restored_state_steps_like_the_real_episode(name):
    rng = np.random.default_rng(0)
    for seed in range(3):
        real, restored = made(name, seed), made(name, seed)
        for _ in range(150):
            restore(restored, capture(real), step_count=real.unwrapped.step_count)
            action = int(rng.integers(real.action_space.n))
            first, second = real.step(action), restored.step(action)
            assert capture(restored) == capture(real)
            assert np.array_equal(first[0]["image"], second[0]["image"])
            assert first[0]["direction"] == second[0]["direction"]
            assert first[1:4] == second[1:4]  # reward, terminated, truncated
            if first[2] or first[3]:
                break


def test_restore_then_capture_is_the_same_state(doorkey):
    dynamics, graph = doorkey
    env = made(DOORKEY, dynamics.seed)  # another env of the same seed: states are values
    for state in graph.nodes:
        restore(env, state)
        assert capture(env) == state
    with pytest.raises(ValueError, match="ints"):
        restore(env, (1, 1, 0))
    late = gym.make(DOORKEY)
    late.reset(seed=dynamics.seed)
    late.step(0)
    with pytest.raises(ValueError, match="right after its reset"):
        capture(late)


def test_an_opened_box_can_be_closed_again():
    env = made("MiniGrid-ObstructedMaze-1Dlh-v0", 0)
    start = capture(env)
    box, key = [o for o in tracked_objects(env) if o.type in ("box", "key")]
    assert key.container == box.name
    (bx, by), grid = box.cell, env.unwrapped.grid
    x, y, direction = next((bx - dx, by - dy, d) for d, (dx, dy) in
                           enumerate([(1, 0), (0, 1), (-1, 0), (0, -1)])
                           if grid.get(bx - dx, by - dy) is None)
    facing = (x, y, direction, *start[3:])
    i = state_fields(env).index(f"{box.name}_x")
    assert facing[i:i + 4] == (bx, by, *IN_BOX)
    restore(env, facing)
    env.step(env.unwrapped.actions.toggle)  # MiniGrid replaces the box by the key
    opened = capture(env)
    assert opened[i:i + 4] == (*GONE, bx, by)
    restore(env, facing)
    assert capture(env) == facing and grid.get(bx, by).type == "box"
    env.step(env.unwrapped.actions.toggle)
    assert capture(env) == opened


def test_lava_ends_the_episode_without_reward():
    graph = enumerate_world_model(MiniGridDynamics("MiniGrid-LavaGapS5-v0", seed=0))
    ends = [d for *_, d in graph.edges(data=True) if d["terminated"]]
    assert any(d["reward"] == 0 for d in ends) and any(d["reward"] == 1 for d in ends)


@pytest.mark.slow
def test_unlocking_is_unlocks_success():
    graph = enumerate_world_model(MiniGridDynamics("MiniGrid-Unlock-v0", seed=0))
    wins = [(u, v, a) for u, v, a, r in graph.edges(keys=True, data="reward") if r > 0]
    assert wins and all(a == "toggle" and v[DOOR] == OPEN for _, v, a in wins)


def test_same_seed_gives_the_same_graph(doorkey):
    _, graph = doorkey
    dynamics = MiniGridDynamics(DOORKEY, seed=1)
    again = enumerate_world_model(dynamics, state_label=dynamics.state_label)
    assert list(again.nodes(data=True)) == list(graph.nodes(data=True))
    assert list(again.edges(keys=True, data=True)) == list(graph.edges(keys=True, data=True))


def test_a_given_agent_pose_starts_the_search(doorkey):
    dynamics, _ = doorkey
    start = dynamics.start_states()[0]
    free = next(cell for cell in [(1, 1), (1, 2), (1, 3)] if cell not in (start[:2], start[KEY_X:]))
    posed = MiniGridDynamics(DOORKEY, seed=1, agent=(*free, 3))
    assert posed.start_states()[0][:3] == (*free, 3)
    for bad in [(0, 0, 0), (3, 3, 1), (1, 1, 4), (9, 9, 0)]:
        with pytest.raises(LayoutError, match="agent"):
            MiniGridDynamics(DOORKEY, seed=1, agent=bad)


@pytest.mark.parametrize("name, says", [
    ("MiniGrid-Dynamic-Obstacles-5x5-v0", "not deterministic"),
    ("BabyAI-GoToRedBall-v0", "BabyAI"),
    ("MiniGrid-NoSuchRoom-v0", "registered MiniGrid env"),
    ("CartPole-v1", "not a MiniGrid env")])
def test_envs_it_cannot_enumerate_are_refused_in_one_line(name, says):
    with pytest.raises(ManifestError) as refused:
        MiniGridDynamics(name, seed=0)
    message = str(refused.value)
    assert message.startswith("env.name: ") and name in message and says in message
    assert "\n" not in message


class CountingRoom(EmptyEnv):
    """An empty room that ends after three left turns: state that MiniGrid's grid does not hold."""

    def reset(self, **kwargs):
        self.turns = 0
        return super().reset(**kwargs)

    def step(self, action):
        self.turns += action == self.actions.left
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, terminated or self.turns >= 3, truncated, info


def test_an_env_with_state_of_its_own_is_refused():
    with pytest.raises(ManifestError, match="CountingRoom's step depends on more than its state"):
        MiniGridDynamics(CountingRoom(size=5), seed=0)


def test_fields_label_and_observation(doorkey):
    dynamics, graph = doorkey
    env = dynamics.env
    assert state_fields(env) == ("agent_x", "agent_y", "agent_dir", "carrying_type",
                                 "carrying_color", "yellow_door_state", "yellow_key_x",
                                 "yellow_key_y")
    start = dynamics.start_states()[0]
    assert state_label(env, start).endswith(
        f"yellow_door locked, yellow_key ({start[KEY_X]},{start[KEY_Y]})")
    held = next(s for s in graph.nodes if s[KEY_X:] == CARRIED)
    seen = observation(env, held)
    assert seen["image"].shape == (7, 7, 3) and seen["direction"] == held[2]
    # MiniGrid shows what the agent carries in its own cell, bottom middle of the view
    assert tuple(seen["image"][3, 6][:2]) == held[3:5]


# --- issue 27, row 1: an env name is checked as text before gymnasium sees it --------------

@pytest.fixture
def probe_module(tmp_path, monkeypatch):
    """A module on the path whose import writes a file: what gymnasium.make imports for a
    ``module:EnvId`` name."""
    flag = tmp_path / "imported"
    (tmp_path / "xar_probe_make.py").write_text(f"open({str(flag)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield flag
    sys.modules.pop("xar_probe_make", None)


def test_every_way_to_make_an_env_refuses_a_module_part_without_importing_it(probe_module):
    name = "xar_probe_make:MiniGrid-Empty-5x5-v0"
    makers = [lambda: make_env(name), lambda: MiniGridDynamics(name, seed=0),
              lambda: MiniGridTask(name, []), lambda: layout_signatures(name, [0]),
              lambda: check_env_name(name)]
    for make in makers:
        with pytest.raises(ManifestError, match=r"^env\.name: got 'xar_probe_make:MiniGrid-"
                           r"Empty-5x5-v0'; allowed: a registered MiniGrid env id \(no module: "
                           r"part, which gymnasium would import\); close: MiniGrid-Empty-5x5-v0"):
            make()
    assert not probe_module.exists() and "xar_probe_make" not in sys.modules


def test_check_env_name_allows_minigrid_s_registered_ids_only():
    ids = minigrid_ids()
    assert DOORKEY in ids and "BabyAI-GoToRedBall-v0" in ids and "CartPole-v1" not in ids
    assert all(":" not in env_id for env_id in ids)
    assert check_env_name(DOORKEY) == DOORKEY
    for name in (None, 7, ["MiniGrid-Empty-5x5-v0"]):
        with pytest.raises(ManifestError, match=r"^env\.name: got "):
            check_env_name(name)


def test_gymnasium_makes_an_env_in_one_place_after_the_check():
    """Every path from a manifest's env.name to an env is make_env: no other call of
    gymnasium's make, make_vec or spec in the package (they import a `module:` name's
    module), found as calls in the code, not in its texts."""
    package = Path(__file__).resolve().parents[2] / "xar_pipeline"
    found = []
    for path in sorted(package.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            func = getattr(node, "func", None) if isinstance(node, ast.Call) else None
            if isinstance(func, ast.Attribute) and func.attr in ("make", "make_vec", "spec"):
                owner = getattr(func.value, "id", getattr(func.value, "attr", ""))
                if owner in ("gym", "gymnasium", "registration") or func.attr == "spec":
                    found.append((path.relative_to(package).as_posix(), node.lineno))
    assert [where for where, _ in found] == ["envs/minigrid_world.py"]
    source = (package / "envs" / "minigrid_world.py").read_text(encoding="utf-8").splitlines()
    line = found[0][1]
    assert source[line - 1].strip() == "env = gym.make(name, **kwargs)"
    assert "check_env_name(name)" in source[line - 3]  # just before it
