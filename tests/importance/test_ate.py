import numpy as np
import pytest

from xar_pipeline.agents.evaluate import EnvRollouts, RememberedPolicy
from xar_pipeline.envs.keydoor import KeyDoorDynamics, KeyDoorEnv, transition
from xar_pipeline.views.keydoor import KeyDoorView
from xar_pipeline.envs.keydoor_batch import KeyDoorBatch
from xar_pipeline.importance.ate import (
    MarkovChainModel,
    RandomSearchBaseline,
    blocked_actions,
    concept_importance,
    exact_expected_reward,
    monte_carlo_expected_reward,
    monte_carlo_expected_rewards,
)
from xar_pipeline.importance.concepts import ActionConcept
from xar_pipeline.types import Transition
from xar_pipeline.world_model import build_world_model, enumerate_world_model

# A toy MDP: from 0, "a" goes to 1 and "b" stays; from 1, "a" reaches the goal 2 (reward 1)
# and "b" goes back to 0.
TOY = build_world_model([
    Transition((0,), "a", (1,), 0.0, False),
    Transition((0,), "b", (0,), 0.0, False),
    Transition((1,), "a", (2,), 1.0, True),
    Transition((1,), "b", (0,), 0.0, False),
])
MODEL = MarkovChainModel.from_world_model(TOY, ["a", "b"], lambda d: d["reward"])
# states are sorted: (0,), (1,), (2,); in 0 a coin flip, in 1 always "a"
POLICY = np.array([[0.5, 0.5], [1.0, 0.0], [0.5, 0.5]])


def test_expected_reward_of_the_toy_mdp_by_hand():
    # horizon 3: goal at step 2 with prob 1/2, at step 3 with prob 1/4
    assert exact_expected_reward(MODEL, POLICY, (0,), 3, lambda t: 1.0) == pytest.approx(0.75)
    weight = lambda t: 1 - t / 10  # noqa: E731
    assert exact_expected_reward(MODEL, POLICY, (0,), 3, weight) == pytest.approx(
        0.5 * 0.8 + 0.25 * 0.7)


def test_ate_of_the_toy_mdp_by_hand():
    # Blocking the step 0 -> 1 leaves only "b" in state 0: the goal is never reached.
    def block(source, target):
        starts = np.array([s == source for s in MODEL.states])
        ends = np.array([s == target for s in MODEL.states])
        return blocked_actions(MODEL, starts, ends)

    assert block((0,), (1,)).tolist() == [[True, False], [False, False], [False, False]]
    assert concept_importance(MODEL, POLICY, (0,), 3, lambda t: 1.0,
                              block((0,), (1,))) == pytest.approx(0.75)
    # Blocking 1 -> 0, which the policy never takes, changes nothing.
    assert concept_importance(MODEL, POLICY, (0,), 3, lambda t: 1.0,
                              block((1,), (0,))) == pytest.approx(0)


def test_random_search_baseline_of_the_toy_mdp_by_hand():
    # Greedy (argmax, "a" on ties) from 0 reaches the goal at step 2: 1.
    # One uniform step first: to 1 or stay (1/2 each); then greedy: goal by step 3 either way
    # within horizon 3, so nothing is lost ...
    baseline = RandomSearchBaseline.on(MODEL, POLICY)
    assert baseline.importance((0,), 3, lambda t: 1.0, 1) == pytest.approx(0)
    # ... but within horizon 2, staying loses the goal: half of it is lost.
    assert baseline.importance((0,), 2, lambda t: 1.0, 1) == pytest.approx(0.5)


def uniform_reward_by_stepping(layout, horizon):
    """E[1 - 0.9 t / horizon at the goal] of uniformly random actions from the start, by pushing
    the state distribution forward through the env's own ``transition``: no world model, no
    Markov chain."""
    probs, total = {layout.start_states()[0]: 1.0}, 0.0
    for t in range(1, horizon + 1):
        after = {}
        for state, p in probs.items():
            for action in range(5):
                nxt, reached_goal = transition(layout, state, action)
                if reached_goal:
                    total += p / 5 * (1 - 0.9 * t / horizon)
                else:
                    after[nxt] = after.get(nxt, 0.0) + p / 5
        probs = after
    return total


class UniformPolicy:
    n_actions = 5

    def action_probs(self, observations):
        return np.full((len(observations), 5), 0.2)


@pytest.mark.parametrize("concept", [
    ActionConcept((("holding_key", 0.0, 1.0),), "take the key"),
    ActionConcept((("key_ahead", 1.0, 2.0), ("key_right", 0.0, 0.0)), "move away from the key"),
])
@pytest.mark.slow
def test_exact_importance_lies_in_the_monte_carlo_interval(tiny_layout, concept):
    view, dynamics = KeyDoorView(tiny_layout), KeyDoorDynamics(tiny_layout)
    model = MarkovChainModel.from_world_model(enumerate_world_model(dynamics), dynamics.action_names,
                                              lambda d: float(d["terminated"]))
    policy = UniformPolicy()
    probs = policy.action_probs(np.zeros((len(model.states), 9)))

    def realizes(s, t):
        return concept.realized_by(view.features([s])[0], view.features([t])[0],
                                   view.feature_names)

    weight = lambda t: 1 - 0.9 * t / 100  # noqa: E731
    start = tiny_layout.start_states()[0]
    exact = [exact_expected_reward(model, probs, start, 100, weight, blocked=b)
             for b in (None, blocked_actions(model, *concept.endpoints(
                 view.features(model.states), view.feature_names)))]
    for value, blocker in zip(exact, (None, realizes)):
        mc = monte_carlo_expected_reward(lambda n: KeyDoorBatch([tiny_layout], n, max_steps=100),
                                         policy, dynamics, start, 1, 2000, 0, blocker)
        assert mc.low <= value <= mc.high
    assert exact[0] == pytest.approx(uniform_reward_by_stepping(tiny_layout, 100), abs=1e-12)
    if concept.name == "take the key":  # without the key the door stays shut
        assert exact[1] == 0.0


@pytest.mark.slow
def test_batched_estimates_are_each_the_estimate_alone(tiny_layout):
    """Several estimates in one batch of rollouts give what each gives alone, and the room as
    arrays gives what the env stepped one by one gives."""
    view, dynamics = KeyDoorView(tiny_layout), KeyDoorDynamics(tiny_layout)
    concept = ActionConcept((("holding_key", 0.0, 1.0),), "take the key")

    def realizes(s, t):
        return concept.realized_by(view.features([s])[0], view.features([t])[0],
                                   view.feature_names)

    start = tiny_layout.start_states()[0]
    estimates = [(3, None), (4, realizes), (5, None)]
    as_arrays = lambda n: KeyDoorBatch([tiny_layout], n, max_steps=60)  # noqa: E731
    one_by_one = lambda n: EnvRollouts([KeyDoorEnv(size=5, layouts=[tiny_layout],  # noqa: E731
                                                   max_steps=60) for _ in range(n)])
    together = monte_carlo_expected_rewards(as_arrays, UniformPolicy(), dynamics, start, 1, 200,
                                            estimates)
    alone = [monte_carlo_expected_reward(make, UniformPolicy(), dynamics, start, 1, 200, seed,
                                         blocker)
             for seed, blocker in estimates for make in (as_arrays, one_by_one)]
    assert alone == [estimate for estimate in together for _ in range(2)]
    assert together[0] != together[2]  # another seed, another draw
    assert together[1].mean == 0.0  # the key never taken: the door never opens


def test_a_remembered_policy_asks_each_observation_once():
    asked = []

    class Counting:
        def action_probs(self, observations):
            asked.append(len(observations))
            return np.tile(observations[:, :1], (1, 3)) / 3

    policy = RememberedPolicy(Counting())
    batch = np.array([[1.0, 0], [2.0, 0], [1.0, 0]])
    assert np.array_equal(policy.action_probs(batch), Counting().action_probs(batch))
    assert np.array_equal(policy.action_probs(batch[::-1]), Counting().action_probs(batch[::-1]))
    assert asked == [2, 3, 3]  # 2 distinct rows asked once; the direct calls: 3 each
