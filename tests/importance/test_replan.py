"""The re-planned importance: known answers on hand-made world models, and agreement with
Eq. C.3 where the agent's own policy is already optimal."""

import networkx as nx
import numpy as np
import pytest

from xar_pipeline.envs.keydoor import ACTION_NAMES, KeyDoorDynamics, symbolic_observation

from xar_pipeline.views.keydoor import KeyDoorView
from xar_pipeline.errors import ManifestError
from xar_pipeline.importance import ImportanceConfig, RewardModel, explain_plan
from xar_pipeline.importance.ate import (
    MarkovChainModel,
    blocked_actions,
    concept_importance,
    exact_expected_reward,
)
from xar_pipeline.importance.concepts import ActionConcept
from xar_pipeline.importance.replan import (
    ReplanModel,
    optimal_expected_reward,
    replan_importance,
)
from xar_pipeline.run import parse_manifest
from xar_pipeline.types import Transition
from xar_pipeline.world_model import enumerate_world_model

GOAL = (9,)


def world(edges):
    """A world model as enumerate_world_model draws one: ``(state, action, next, prob,
    reward, terminated)`` for each edge."""
    graph = nx.MultiDiGraph(kind="ideal")
    for s, a, t, prob, reward, terminated in edges:
        graph.add_edge((s,), (t,), key=a, count=1, prob=prob, reward=reward,
                       terminated=terminated)
    return graph


def chain(graph, actions=("a", "b")):
    return MarkovChainModel.from_world_model(graph, list(actions), lambda d: d["reward"])


# From 0, "a" is the short way (0 -> 1 -> goal, two steps); "b" is a detour of three steps
# (0 -> 2 -> 3 -> goal). "b" elsewhere goes back to 0.
DETOUR = world([(0, "a", 1, 1.0, 0.0, False), (1, "a", 9, 1.0, 1.0, True),
                (0, "b", 2, 1.0, 0.0, False), (2, "a", 3, 1.0, 0.0, False),
                (3, "a", 9, 1.0, 1.0, True),
                (1, "b", 0, 1.0, 0.0, False), (2, "b", 0, 1.0, 0.0, False),
                (3, "b", 0, 1.0, 0.0, False)])
DETOUR_MODEL = chain(DETOUR)
WEIGHT = lambda t: 1 - t / 10  # noqa: E731  (the reward collected at step t)


def block(model, sources, targets):
    starts = np.array([s[0] in sources for s in model.states])
    ends = np.array([s[0] in targets for s in model.states])
    return blocked_actions(model, starts, ends)


def test_best_reward_is_the_shortest_way_by_hand():
    planner = ReplanModel.from_chain(DETOUR_MODEL)
    # the goal at step 2 by 0 -> 1 -> goal
    assert optimal_expected_reward(planner, (0,), 10, WEIGHT) == pytest.approx(WEIGHT(2))
    values = planner.values(10, WEIGHT)
    assert values[DETOUR_MODEL.index[(3,)]] == pytest.approx(WEIGHT(1))
    assert values[DETOUR_MODEL.index[GOAL]] == 0  # terminal: the episode is over


def test_a_move_with_a_detour_costs_the_detour():
    planner = ReplanModel.from_chain(DETOUR_MODEL)
    blocked = block(DETOUR_MODEL, {0}, {1})
    # re-planned: the detour reaches the goal one step later, at step 3
    assert replan_importance(planner, (0,), 10, WEIGHT, blocked) == pytest.approx(
        WEIGHT(2) - WEIGHT(3))
    # the same block under a policy that only knows "a": stuck in 0, it loses everything
    only_a = np.tile([1.0, 0.0], (len(DETOUR_MODEL.states), 1))
    assert concept_importance(DETOUR_MODEL, only_a, (0,), 10, WEIGHT, blocked) == pytest.approx(
        WEIGHT(2))


def test_a_step_that_must_be_passed_through_costs_the_whole_reward():
    planner = ReplanModel.from_chain(DETOUR_MODEL)
    into_goal = block(DETOUR_MODEL, {0, 1, 2, 3}, {9})
    assert replan_importance(planner, (0,), 10, WEIGHT, into_goal) == pytest.approx(WEIGHT(2))
    # a corridor without a detour: blocking its middle step loses it all too
    corridor = chain(world([(0, "a", 1, 1.0, 0.0, False), (1, "a", 2, 1.0, 0.0, False),
                            (2, "a", 9, 1.0, 1.0, True), (1, "b", 0, 1.0, 0.0, False)]))
    assert replan_importance(ReplanModel.from_chain(corridor), (0,), 10, WEIGHT,
                             block(corridor, {1}, {2})) == pytest.approx(WEIGHT(3))


def test_the_horizon_cuts_the_detour_off():
    planner = ReplanModel.from_chain(DETOUR_MODEL)
    blocked = block(DETOUR_MODEL, {0}, {1})
    # three steps are enough for the detour ...
    assert replan_importance(planner, (0,), 3, WEIGHT, blocked) == pytest.approx(
        WEIGHT(2) - WEIGHT(3))
    # ... two are not: the block costs everything; one is not enough even without it
    assert replan_importance(planner, (0,), 2, WEIGHT, blocked) == pytest.approx(WEIGHT(2))
    assert optimal_expected_reward(planner, (0,), 1, WEIGHT) == 0
    # starting later in the episode (first_step 5: the first step is step 5)
    assert replan_importance(planner, (0,), 10, WEIGHT, blocked, first_step=5) == pytest.approx(
        WEIGHT(6) - WEIGHT(7))


# In 0, "a" ends the episode at a loss; "b" is unknown to the model (the agent stays put).
LOSS = chain(world([(0, "a", 9, 1.0, -1.0, True), (1, "a", 0, 1.0, 0.0, False),
                    (1, "b", 9, 1.0, -1.0, True)]))


def test_an_unknown_action_and_a_fully_blocked_state_wait():
    planner = ReplanModel.from_chain(LOSS)
    start = LOSS.index[(0,)]
    # unknown "b" lets it wait out the horizon rather than take the loss
    assert planner.values(5, WEIGHT)[start] == 0
    # with "b" the only choice left in 0 (unknown), still waiting
    assert optimal_expected_reward(planner, (0,), 5, WEIGHT,
                                   blocked=block(LOSS, {0}, {9})) == 0
    # every action of state 1 blocked: it stays in 1 (no -inf leaks out of the max) ...
    every = np.zeros((len(LOSS.states), 2), dtype=bool)
    every[LOSS.index[(1,)]] = True
    values = planner.values(5, WEIGHT, blocked=every)
    assert np.isfinite(values).all() and values[LOSS.index[(1,)]] == 0
    # ... as it does under the policy measure
    probs = np.full((len(LOSS.states), 2), 0.5)
    assert exact_expected_reward(LOSS, probs, (1,), 5, WEIGHT, blocked=every) == 0
    # and unblocked, state 1 must take a loss sooner or later: "a" to 0 and wait there
    assert planner.values(5, WEIGHT)[LOSS.index[(1,)]] == 0
    # a state of only known, costly actions has no wait: it takes the loss
    no_wait = ReplanModel.from_chain(chain(world([(0, "a", 9, 1.0, -1.0, True),
                                                  (0, "b", 9, 1.0, -2.0, True)])))
    assert optimal_expected_reward(no_wait, (0,), 5, WEIGHT) == pytest.approx(-WEIGHT(1))


def test_stochastic_outcomes_are_expected():
    # "a" from 0 reaches the goal with probability 0.5, else stays
    coin = chain(world([(0, "a", 9, 0.5, 1.0, True), (0, "a", 0, 0.5, 0.0, False)]), ["a"])
    flat = lambda t: 1.0  # noqa: E731
    planner = ReplanModel.from_chain(coin)
    assert optimal_expected_reward(planner, (0,), 3, flat) == pytest.approx(1 - 0.5 ** 3)
    probs = np.ones((len(coin.states), 1))
    assert exact_expected_reward(coin, probs, (0,), 3, flat) == pytest.approx(1 - 0.5 ** 3)


def test_tied_routes_the_policy_splits_between_agree():
    # two routes of two steps from 0: 0 -a-> 1 -a-> goal and 0 -b-> 2 -a-> goal
    model = chain(world([(0, "a", 1, 1.0, 0.0, False), (0, "b", 2, 1.0, 0.0, False),
                         (1, "a", 9, 1.0, 1.0, True), (2, "a", 9, 1.0, 1.0, True)]))
    planner = ReplanModel.from_chain(model)
    split = np.array([[0.5, 0.5], [1.0, 0.0], [1.0, 0.0], [0.5, 0.5]])  # states 0, 1, 2, 9
    # blocked where it splits, the policy renormalizes onto the other route: nothing lost;
    # blocked where both routes pass, everything is lost, by either measure
    for blocked, lost in ((block(model, {0}, {1}), 0.0), (block(model, {1, 2}, {9}), WEIGHT(2))):
        assert concept_importance(model, split, (0,), 10, WEIGHT, blocked) == pytest.approx(lost)
        assert replan_importance(planner, (0,), 10, WEIGHT, blocked) == pytest.approx(lost)
    # (blocked inside one route, half of the policy's walks are stuck there while a re-plan
    # takes the other route: the measures part, as on the key/door policy's plain moves)
    inside = block(model, {1}, {9})
    assert concept_importance(model, split, (0,), 10, WEIGHT, inside) == pytest.approx(
        WEIGHT(2) / 2)
    assert replan_importance(planner, (0,), 10, WEIGHT, inside) == pytest.approx(0.0)


def greedy_optimal(planner, horizon, weight):
    q = planner.q_values(horizon, weight)
    probs = np.zeros_like(q)
    probs[np.arange(len(q)), q.argmax(axis=1)] = 1.0
    return probs


@pytest.mark.parametrize("concept", [
    ActionConcept((("holding_key", 0.0, 1.0),), "take the key"),
    ActionConcept((("door_open", 0.0, 1.0),), "open the door"),
    ActionConcept((("goal_ahead", 1.0, 0.0), ("goal_right", 0.0, 0.0)), "reach the goal"),
    ActionConcept((("direction", 0.0, 3.0),), "turn from east to north"),  # off the way
    ActionConcept((), "nothing"),
])
def test_a_greedy_optimal_policy_on_a_deterministic_room_agrees(tiny_layout, concept):
    view, dynamics = KeyDoorView(tiny_layout), KeyDoorDynamics(tiny_layout)
    model = MarkovChainModel.from_world_model(enumerate_world_model(dynamics), ACTION_NAMES,
                                              lambda d: float(d["terminated"]))
    planner = ReplanModel.from_chain(model)
    weight = lambda t: 1 - 0.9 * t / 100  # noqa: E731
    start = tiny_layout.start_states()[0]
    probs = greedy_optimal(planner, 100, weight)
    best = optimal_expected_reward(planner, start, 100, weight)
    assert exact_expected_reward(model, probs, start, 100, weight) == pytest.approx(best)
    blocked = blocked_actions(model, *concept.endpoints(view.features(model.states),
                                                        view.feature_names))
    replan = replan_importance(planner, start, 100, weight, blocked)
    assert replan == pytest.approx(concept_importance(model, probs, start, 100, weight, blocked))
    must = concept.name in ("take the key", "open the door", "reach the goal")
    assert replan == pytest.approx(best if must else 0.0)


def test_a_turn_the_greedy_policy_cannot_route_around(tiny_layout):
    """Turning right from north to east is on the optimal way (after the key, toward the
    door). Blocked, the greedy policy stays stuck facing north; a re-plan turns left three
    times instead: two steps later, 2 * 0.9 / 100 of the reward."""
    view, dynamics = KeyDoorView(tiny_layout), KeyDoorDynamics(tiny_layout)
    model = MarkovChainModel.from_world_model(enumerate_world_model(dynamics), ACTION_NAMES,
                                              lambda d: float(d["terminated"]))
    planner = ReplanModel.from_chain(model)
    weight = lambda t: 1 - 0.9 * t / 100  # noqa: E731
    start = tiny_layout.start_states()[0]
    turn = ActionConcept((("direction", 3.0, 0.0),), "turn from north to east")
    blocked = blocked_actions(model, *turn.endpoints(view.features(model.states),
                                                     view.feature_names))
    best = optimal_expected_reward(planner, start, 100, weight)
    assert replan_importance(planner, start, 100, weight, blocked) == pytest.approx(2 * 0.009)
    probs = greedy_optimal(planner, 100, weight)
    assert concept_importance(model, probs, start, 100, weight, blocked) == pytest.approx(best)


class GreedyOptimalPolicy:
    """The optimal action of the tiny room where the observation is one of its states (the
    optimum plus a little spread, so SHAP has something to explain), uniform elsewhere."""

    n_actions = 5

    def __init__(self, layout, planner, model, horizon, weight):
        q = planner.q_values(horizon, weight)
        self.action = {tuple(symbolic_observation(layout, s).astype(int)): int(q[i].argmax())
                       for i, s in enumerate(model.states)}

    def action_probs(self, observations):
        probs = np.full((len(observations), 5), 0.2)
        for row, obs in zip(probs, observations):
            best = self.action.get(tuple(np.asarray(obs).astype(int)))
            if best is not None:
                row[:] = 0.02
                row[best] = 0.92
        return probs


@pytest.mark.parametrize("measure", ["policy", "replan"])
@pytest.mark.slow
def test_explain_plan_marks_scenes_by_the_chosen_measure(tiny_layout, measure):
    view, dynamics = KeyDoorView(tiny_layout), KeyDoorDynamics(tiny_layout)
    graph = enumerate_world_model(dynamics)
    model = MarkovChainModel.from_world_model(graph, ACTION_NAMES,
                                              lambda d: float(d["terminated"]))
    planner = ReplanModel.from_chain(model)
    rewards = RewardModel(lambda d: float(d["terminated"]), lambda t: 1 - 0.9 * t / 100, 100)
    policy = GreedyOptimalPolicy(tiny_layout, planner, model, 100, rewards.time_weight)
    state, steps = tiny_layout.start_states()[0], []
    while not steps or not steps[-1].terminated:  # the optimal plan, by the true dynamics
        action = policy.action[tuple(symbolic_observation(tiny_layout, state).astype(int))]
        (next_state, _, reward, terminated), = dynamics.outcomes(state, action)
        steps.append(Transition(state, ACTION_NAMES[action], next_state, reward, terminated))
        state = next_state
    config = ImportanceConfig(background=8, monte_carlo_rollouts=0, measure=measure,
                              threshold=0.5)
    scenes = explain_plan(steps, policy, view, graph, ACTION_NAMES, rewards, config, seed=0)
    best = optimal_expected_reward(planner, steps[0].state, 100, rewards.time_weight)
    assert len(scenes) == len(steps)
    for scene in scenes:
        assert scene.measure == measure and scene.best_reward == pytest.approx(best)
        assert scene.importance == (scene.importance_replan if measure == "replan"
                                    else scene.importance_policy)
        assert scene.important == (scene.importance > 0.5 * best)
        entry = scene.to_dict()
        assert {"importance", "importance_policy", "importance_replan", "measure",
                "best_reward", "important"} <= set(entry)
    # By hand: the plan takes 7 steps, so best = 1 - 0.9 * 7 / 100. Blocking a right turn
    # costs two more steps (three left turns instead): 0.9 * 2 / 100. Every other step (the
    # key, the door, the moves through the door to the goal) has no way around it in this room.
    assert best == pytest.approx(1 - 0.9 * 7 / 100)
    assert [s.transition.action for s in scenes] == [
        "pickup", "right", "open", "forward", "forward", "right", "forward"]
    assert [s.importance_replan for s in scenes] == pytest.approx(
        [0.018 if s.transition.action == "right" else best for s in scenes])
    taking_key = [s for s in scenes if s.transition.action == "pickup"]
    assert taking_key and all(s.important for s in taking_key)


@pytest.mark.parametrize("importance, message", [
    ({"measure": "brittleness"}, r"importance\.measure: got 'brittleness'; allowed: 'policy', "
                                 r"'replan'"),
    ({"threshold": 0.85 * 2}, r"importance\.threshold: got 1\.7; allowed: from 0\.0 to 1\.0"),
])
def test_the_manifest_checks_the_measure_and_the_threshold_share(importance, message):
    data = {"name": "t", "scenarios": [{"id": "s", "layout": {"keys": [[1, 4]], "door": [3, 2]}}],
            "importance": importance}
    with pytest.raises(ManifestError, match=message):
        parse_manifest(data)
    assert parse_manifest({**data, "importance": {}}).importance.measure == "replan"
