import numpy as np
import pytest

from xar_pipeline.envs.keydoor import Action, KeyDoorLayout, symbolic_observation, transition

from xar_pipeline.views.keydoor import KeyDoorView, name_concept, symbolic_from_subjective
from xar_pipeline.importance.concepts import action_concept, shap_importance


@pytest.mark.slow
def test_kernel_shap_of_an_additive_policy_is_exact():
    # P(chosen action) = 0.1 + 0.2 x0 - 0.1 x2: Shapley values are w_j (x_j - E[x_j]).
    weights = np.array([0.2, 0.0, -0.1])

    def policy(x):
        p = 0.1 + x @ weights
        return np.stack([p, 1 - p], axis=1)

    background = np.random.default_rng(0).integers(0, 3, size=(10, 3)).astype(float)
    x = np.array([[2.0, 1.0, 0.0], [0.0, 2.0, 2.0]])
    values = shap_importance(policy, background, x, actions=[0, 0])
    np.testing.assert_allclose(values, weights * (x - background.mean(axis=0)), atol=1e-8)
    # the other action's probability is 1 - p: the values flip sign
    np.testing.assert_allclose(shap_importance(policy, background, x, [1, 1]), -values, atol=1e-8)


@pytest.mark.slow
def test_shap_leaves_numpy_global_rng_alone():
    np.random.seed(5)
    expected = np.random.random()
    np.random.seed(5)
    shap_importance(lambda x: np.stack([x[:, 0], 1 - x[:, 0]], 1) / 3,
                    np.eye(3), np.ones((1, 3)), [0])
    assert np.random.random() == expected


def step_concept(layout, state, action, key_weight=1.0):
    """The concept of one step when the policy cares about the key's position most."""
    view = KeyDoorView(layout)
    after = transition(layout, state, action)[0]
    before_f, after_f = view.features([state, after])
    importance = np.array([key_weight, key_weight, 0.1, 0.1, 0.2, 0.2, 0.3, 0.1, 0.1])
    return action_concept(before_f, after_f, importance, importance, view.feature_names, 0.8,
                          view.name, view.feature_groups), view, (before_f, after_f)


def test_same_relation_at_two_places_gives_the_same_concept():
    layout = KeyDoorLayout(7, ((3, 1), (3, 4)), (4, 3))
    # Two places two cells west of a key, facing it (east): one step forward.
    first, view, _ = step_concept(layout, (1, 1, 0, 0, 0), Action.forward)
    second, _, features = step_concept(layout, (1, 4, 0, 0, 0), Action.forward)
    assert first == second
    assert first.name == "move toward the key"
    # the key's cell: where it lies and whether it is held, as one thing
    assert first.changes == (("key_ahead", 2.0, 1.0), ("key_right", 0.0, 0.0),
                             ("holding_key", 0.0, 0.0))
    assert second.realized_by(*features, view.feature_names)


def test_only_important_changed_features_enter_the_concept():
    names = ("a", "b", "c")
    before, after = np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 0.0])
    concept = action_concept(before, after, np.array([1.0, 0.5, 2.0]), np.array([0, 0, 0.0]),
                             names, 0.4, lambda c, b, a: "x")
    # a: changed, 1.0 > 0.4 * 2.0; b: changed but 0.5 < 0.8; c: important but unchanged
    assert concept.changes == (("a", 0.0, 1.0),)


def test_opening_the_door_is_about_the_door_even_when_its_place_matters_most():
    """The door's cell counts as one thing: its place and whether it is open. A policy that
    opens because the door lies ahead credits the door's place, not its state; the step
    still has the concept of opening that door."""
    layout = KeyDoorLayout(7, ((1, 1),), (4, 3))
    view = KeyDoorView(layout)
    state = (3, 3, 0, 1, 0)  # west of the door, facing it, holding the key
    before, after = view.features([state, transition(layout, state, Action.open)[0]])
    weight = dict.fromkeys(view.feature_names, 0.05) | {"door_ahead": 1.0, "door_right": 0.3}
    importance = np.array([weight[n] for n in view.feature_names])
    concept = action_concept(before, after, importance, np.zeros_like(importance),
                             view.feature_names, 0.8, view.name, view.feature_groups)
    assert concept.name == "open the door"
    assert concept.changes == (("door_ahead", 1.0, 1.0), ("door_right", 0.0, 0.0),
                               ("door_open", 0.0, 1.0))


@pytest.mark.parametrize("changes, before, after, name", [
    ((("holding_key", 0, 1),), {"holding_key": 0}, {"holding_key": 1}, "take the key"),
    # the key coming into the agent's own cell is taking it, as in an egocentric view
    ((("key_ahead", 1, 0), ("key_right", 0, 0)), {"key_ahead": 1, "key_right": 0,
     "holding_key": 0}, {"key_ahead": 0, "key_right": 0, "holding_key": 1}, "take the key"),
    ((("door_open", 0, 1),), {"door_open": 0}, {"door_open": 1}, "open the door"),
    ((("goal_ahead", 1, 0), ("goal_right", 0, 0)), {"goal_ahead": 1, "goal_right": 0},
     {"goal_ahead": 0, "goal_right": 0}, "reach the goal"),
    # into the door's cell: passing through it, though the goal comes nearer too
    ((("goal_ahead", 3, 2), ("goal_right", 1, 1), ("door_ahead", 1, 0), ("door_right", 0, 0)),
     {"goal_ahead": 3, "goal_right": 1, "door_ahead": 1, "door_right": 0},
     {"goal_ahead": 2, "goal_right": 1, "door_ahead": 0, "door_right": 0}, "go through the door"),
    ((("door_ahead", 2, 3), ("door_right", 0, 0)), {"door_ahead": 2, "door_right": 0},
     {"door_ahead": 3, "door_right": 0}, "move away from the door"),
    ((("key_ahead", 0, 2), ("key_right", 2, 0)), {"key_ahead": 0, "key_right": 2},
     {"key_ahead": 2, "key_right": 0}, "turn toward the key"),
    ((), {}, {}, "no change that matters to the policy"),
])
def test_concept_names(changes, before, after, name):
    assert name_concept(changes, before, after) == name


def test_subjective_view_recodes_the_symbolic_observation_one_to_one():
    layout = KeyDoorLayout(7, ((1, 4),), (3, 2))
    view = KeyDoorView(layout)
    states = [(x, y, d, k, o) for x in (1, 2) for y in (1, 3, 5) for d in range(4)
              for k, o in ((0, 0), (1, 0), (1, 1)) if (x, y) != (1, 4)]
    recoded = symbolic_from_subjective(view.features(states), 7)
    np.testing.assert_array_equal(recoded, [symbolic_observation(layout, s) for s in states])


class _PhaseView:
    """Two features: the phase of a task (0 or 1) and a position (0..3); identity coding."""
    feature_names = ("phase", "position")
    feature_groups = ()
    context_features = ("phase",)
    frame_features = ()
    shap_samples = None

    def observations(self, features):
        return features


class _PhasePolicy:
    """P(action 0) = 0.1 + 0.6 * phase + 0.05 * position: the phase outweighs the position."""
    n_actions = 2

    def action_probs(self, observations):
        p = 0.1 + 0.6 * observations[:, 0] + 0.05 * observations[:, 1]
        return np.stack([p, 1 - p], axis=1)


@pytest.mark.slow
def test_background_of_a_step_is_drawn_from_its_phases():
    from xar_pipeline.importance import step_feature_importance

    room = np.array([[phase, position] for phase in (0, 1) for position in range(4)], float)
    # a step inside phase 1, then one that enters phase 1 from phase 0
    inside = np.array([[1, 1], [1, 2], [1, 3]], float)
    (before, after), _ = step_feature_importance(
        _PhasePolicy(), _PhaseView(), inside, [0, 0], room, 8, np.random.default_rng(0))
    # inside one phase the background holds that phase only: the phase gets no credit
    np.testing.assert_allclose(before, [0.0, 0.05 * abs(1 - 1.5)], atol=1e-9)
    np.testing.assert_allclose(after, [0.0, 0.05 * abs(2 - 1.5)], atol=1e-9)
    entering = np.array([[0, 1], [1, 1]], float)
    ((before, after),) = step_feature_importance(
        _PhasePolicy(), _PhaseView(), entering, [0], room, 8, np.random.default_rng(0))
    # a step across phases sees both, so the phase matters (0.6 * |0 - 0.5|)
    np.testing.assert_allclose(before, [0.3, 0.05 * abs(1 - 1.5)], atol=1e-9)
    np.testing.assert_allclose(after, 0.0)


@pytest.mark.slow
def test_a_fixed_column_is_the_frame_not_a_player():
    """P(action 0) = 0.1 + 0.1 * heading * position: with the heading fixed to the explained
    row's value, the position's Shapley value is 0.1 * heading * (position - mean position of
    the background), and the heading gets none."""
    background = np.array([[heading, position] for heading in (0, 1, 2, 3)
                           for position in (0, 2)], float)

    def policy(x):
        p = 0.1 + 0.1 * x[:, 0] * x[:, 1] / 6
        return np.stack([p, 1 - p], axis=1)

    rows = np.array([[3, 2], [1, 0]], float)
    values = shap_importance(policy, background, rows, [0, 0], fixed=[0])
    np.testing.assert_allclose(values, [[0.0, 0.1 * 3 * (2 - 1) / 6],
                                        [0.0, 0.1 * 1 * (0 - 1) / 6]], atol=1e-9)
    # As a player, the heading takes half the interaction's credit, by hand: with v(S) the
    # mean of f over the background with the features in S set to the row's (3, 2),
    # phi_heading = 1/2 [(v(h) - v()) + (v(h, pos) - v(pos))]
    #             = 0.1 / 6 * 1/2 [(3 * 1 - 1.5 * 1) + (3 * 2 - 1.5 * 2)] = 0.0375,
    # and the position the same (the two sum to f(row) - v() = 0.1 * (6 - 1.5) / 6).
    np.testing.assert_allclose(shap_importance(policy, background, rows[:1], [0]),
                               [[0.0375, 0.0375]], atol=1e-9)


# -- the egocentric 7x7 view: one SHAP feature per cell -----------------------------------------

def _cells_showing(images, kind):
    """(n, 49): 1 where a cell of the decoded view shows ``kind``."""
    from minigrid.core.constants import OBJECT_TO_IDX

    return (images[..., 0] == OBJECT_TO_IDX[kind]).reshape(len(images), -1).astype(float)


@pytest.mark.slow
def test_kernel_shap_of_an_additive_policy_on_7x7_views_is_its_terms_minus_the_background():
    """P(action 0) = 0.2 + sum_c w_c [cell c shows a key]: additive in the cells, so each
    cell's Shapley value is w_c ([x_c is a key] - share of background rows with a key there).
    Additive, the regression of kernel SHAP fits it exactly from sampled coalitions too: with
    the view's budget (2 * 49 + 2048 of 2**49) every one of the 20 weighted cells is found,
    none is dropped by feature selection, and the 29 others get nothing."""
    from xar_pipeline.views.egocentric import SHAP_SAMPLES, decode, encode

    rng = np.random.default_rng(1)
    triples = np.array([[1, 0, 0], [2, 5, 0], [5, 4, 0], [8, 1, 0]])  # empty, wall, key, goal
    images = triples[rng.integers(len(triples), size=(13, 7, 7))].astype(np.uint8)
    background, rows = encode(images[:10]), encode(images[10:])
    weights = np.zeros(49)
    weights[rng.choice(49, size=20, replace=False)] = rng.uniform(-0.02, 0.02, size=20)

    def policy(codes):
        p = 0.2 + _cells_showing(decode(codes), "key") @ weights
        return np.stack([p, 1 - p], axis=1)

    values = shap_importance(policy, background, rows, [0, 0, 0], nsamples=SHAP_SAMPLES, seed=0)
    key_row, key_background = (_cells_showing(decode(c), "key") for c in (rows, background))
    np.testing.assert_allclose(values, weights * (key_row - key_background.mean(axis=0)),
                               atol=1e-9)


class _KeyAheadPolicy:
    """Picks up (action 3) with probability 0.1 + 0.8 [a key straight ahead], on images."""
    n_actions = 5

    def action_probs(self, images):
        from minigrid.core.constants import OBJECT_TO_IDX

        pickup = 0.1 + 0.8 * (images[:, 3, 5, 0] == OBJECT_TO_IDX["key"])
        rest = (1 - pickup) / 4
        return np.stack([rest, rest, rest, pickup, rest], axis=1)


@pytest.mark.slow
def test_eq_b2_on_the_egocentric_view_finds_the_key_cell_and_names_it():
    """SHAP on the 49 cells of real views of the key/door room: for a policy that picks up
    when a key lies ahead, the concept of taking the key is that cell (the key leaving it),
    named from MiniGrid's objects, with the key placed straight ahead."""
    from xar_pipeline.views.egocentric import EgocentricView
    from xar_pipeline.envs.keydoor import KeyDoorDynamics
    from xar_pipeline.envs.keydoor import egocentric_images
    from xar_pipeline.importance import step_feature_importance
    from xar_pipeline.world_model import enumerate_world_model

    layout = KeyDoorLayout(7, ((1, 4),), (3, 2))
    view = EgocentricView(egocentric_images(layout))
    states = [(1, 3, 1, 0, 0), (1, 3, 1, 1, 0)]  # facing the key, then holding it
    model_features = view.features(list(enumerate_world_model(KeyDoorDynamics(layout)).nodes))
    ((before, after),) = step_feature_importance(_KeyAheadPolicy(), view, view.features(states),
                                                 [3], model_features, 16,
                                                 np.random.default_rng(0))
    assert view.feature_names[int(before.argmax())] == "view_3_5"
    features = view.features(states)
    concept = action_concept(features[0], features[1], before, after, view.feature_names, 0.8,
                             view.name, view.feature_groups, view.objects)
    assert [name for name, _, _ in concept.changes] == ["view_3_5"]
    assert concept.name == "pick up the yellow key"
    (key,) = concept.objects
    assert (key.kind, key.colour, key.offset) == ("key", "yellow", (1, 0))
