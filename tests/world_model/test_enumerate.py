from xar_pipeline.envs.keydoor import KeyDoorDynamics
from xar_pipeline.world_model import enumerate_world_model


def test_tiny_room_has_the_hand_counted_states(tiny_layout):
    # Before the key: agent on (1,2) or (1,3), 4 directions       ->  8
    # Key held, door closed: (1,1), (1,2), (1,3)                  -> 12
    # Door open: (1,1), (1,2), (1,3), door (2,2), (3,1), (3,2)     -> 24
    # The goal, entered only from (3,2) facing south              ->  1
    graph = enumerate_world_model(KeyDoorDynamics(tiny_layout.room))
    assert graph.number_of_nodes() == 8 + 12 + 24 + 1
    # every non-terminal state has one edge per action; the goal has none
    assert graph.number_of_edges() == 44 * 5
    goal = (3, 3, 1, 1, 1)
    assert graph.out_degree(goal) == 0
    assert graph.edges[(3, 2, 1, 1, 1), goal, "forward"]["terminated"] is True
    assert all(p == 1.0 for *_, p in graph.edges(data="prob"))


def test_a_fixed_start_reaches_the_same_states(tiny_layout):
    fixed = enumerate_world_model(KeyDoorDynamics(tiny_layout))
    assert fixed.number_of_nodes() == 45


def test_steps_to_end_counts_back_from_the_ending_edges():
    """A hand-drawn graph: a -> b -> c (ends), b -> d (ends, but not the kind asked for),
    e -> e: c is one step from b, two from a; e never gets there."""
    import networkx as nx

    from xar_pipeline.world_model import steps_to_end

    graph = nx.MultiDiGraph()
    graph.add_edge("a", "b", key="go", terminated=False, reward=0.0)
    graph.add_edge("b", "c", key="go", terminated=True, reward=1.0)
    graph.add_edge("b", "d", key="jump", terminated=True, reward=0.0)
    graph.add_edge("e", "e", key="stay", terminated=False, reward=0.0)
    rewarded = steps_to_end(graph, lambda data: data["terminated"] and data["reward"] > 0)
    assert rewarded == {"b": 1, "a": 2}
    assert steps_to_end(graph, lambda data: data["terminated"]) == {"b": 1, "a": 2}
