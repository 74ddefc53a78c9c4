"""The importance of an action by removing it, with known answers on a two-state MDP."""

import networkx as nx
import numpy as np
import pytest

from xar_pipeline.importance.removal import (
    MAX_HORIZON,
    NEGLIGIBLE_WEIGHT,
    discount_horizon,
    removal_importance,
)

ACTIONS = ("stay", "end")
A, B = (0,), (1,)  # in A: stay (reward 1, back to A) or end (reward 5, terminal); B: only stay


class Preferring:
    """Takes the first allowed action of ``order``, with probability exactly 1."""

    def __init__(self, order):
        self.order = order

    def action_probs(self, observations, allowed=None):
        probs = np.zeros((len(observations), len(ACTIONS)))
        for i, mask in enumerate(allowed):
            probs[i, next(a for a in self.order if mask[a])] = 1.0
        return probs


def two_states() -> nx.MultiDiGraph:
    graph = nx.MultiDiGraph()
    graph.add_edge(A, A, key="stay", prob=1.0, reward=1.0, terminated=False)
    graph.add_edge(A, A, key="end", prob=1.0, reward=5.0, terminated=True)
    graph.add_edge(B, A, key="stay", prob=1.0, reward=0.0, terminated=False)
    return graph


ALLOWED = np.array([[True, True], [True, False]])


def importance(order, gamma=0.5, states=(A, B)):
    return removal_importance(two_states(), Preferring(order), ALLOWED, lambda s: s[0], states,
                              ACTIONS, gamma)


def test_the_horizon_ends_where_the_discount_makes_a_step_negligible():
    assert discount_horizon(0.9) == 132 and discount_horizon(0.8) == 62
    h = discount_horizon(0.9)
    assert 0.9 ** h <= NEGLIGIBLE_WEIGHT < 0.9 ** (h - 1)
    assert discount_horizon(1.0) == MAX_HORIZON == 1000
    assert discount_horizon(0.0) == discount_horizon(NEGLIGIBLE_WEIGHT) == 1


def test_removing_the_chosen_action_costs_the_return_of_the_next_best():
    # The policy ends at once (5); without "end" it stays for the whole horizon: 1 + 1/2 + ...
    table = importance(order=(1, 0))
    staying = sum(0.5 ** (t - 1) for t in range(1, discount_horizon(0.5) + 1))
    assert staying == pytest.approx(2 * (1 - 2 ** -20))
    assert table[0, 1] == pytest.approx(5 - staying)
    # An action never taken costs nothing to remove, exactly.
    assert table[0, 0] == 0.0


def test_removing_an_action_can_gain_and_lone_actions_are_not_measured():
    table = importance(order=(0, 1))  # the policy stays forever; without "stay" it ends: 5
    assert table[0, 0] == pytest.approx(2 * (1 - 2 ** -20) - 5) and table[0, 0] < 0
    assert table[0, 1] == 0.0
    # B has one allowed action: nothing else could be done there, so nothing is measured.
    assert np.isnan(table[1]).all()
    assert np.isnan(importance(order=(1, 0), states=(B,))).all()  # A: not asked


def test_a_given_horizon_replaces_the_discount_s():
    table = removal_importance(two_states(), Preferring((1, 0)), ALLOWED, lambda s: s[0], (A,),
                               ACTIONS, gamma=1.0, horizon=3)
    assert table[0, 1] == 5 - 3  # three undiscounted stays
    assert table[0, 0] == 0.0
