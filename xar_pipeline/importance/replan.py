"""Importance of an action concept when the agent re-plans around it: can the task still be
done without the concept, and at what cost?

Eq. C.3 (:mod:`~xar_pipeline.importance.ate`) asks what the agent's *own* policy loses when
a concept is blocked: renormalized over the actions left, a policy that never learnt a second
route turns back and forth in front of a blocked plain move, and the move looks as vital as
taking the key. That measures the policy's brittleness as much as the step. This module asks
the world model instead:

    I_replan(CA) = V*(start) - V*_{do(allow(CA) = 0)}(start)

the best expected reward from the query state minus the best one with every action that
realizes the concept removed, both by finite-horizon value iteration (backward induction)
on the same :class:`~xar_pipeline.importance.ate.MarkovChainModel`, with the same
time-dependent reward. A step that must be passed through (the key, the door, the last move
onto the goal) costs all of ``V*``; a plain move with a detour costs only the detour's delay.

Semantics match :func:`~xar_pipeline.importance.ate.exact_expected_reward`: an action with no
outcomes in the model leaves the agent where it is (so does a state whose every action is
blocked), and reaching a terminal state ends the episode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from xar_pipeline.importance.ate import MarkovChainModel
from xar_pipeline.types import State

if TYPE_CHECKING:
    from scipy import sparse


@dataclass(frozen=True)
class ReplanModel:
    """A :class:`MarkovChainModel` as the arrays of one backward-induction step.

    Attributes
    ----------
    index
        State -> row, as in the chain model.
    transition
        ``(n_actions * n_states, n_states)`` sparse: row ``a * n_states + i`` holds the
        probabilities of the non-terminal outcomes of action ``a`` in state ``i``. An action
        the model has no outcomes for is a self-loop of probability 1 (the agent stays put).
    reward
        ``(n_actions, n_states)``: the expected edge reward of one step, before the time
        weight (terminal outcomes included: their reward is collected, then the episode ends).

    Action-major, so that the best action of every state is an elementwise maximum of
    ``n_actions`` contiguous rows: several times faster than a max along a short last axis,
    and it runs once per step of the horizon.
    """

    index: dict
    transition: sparse.csr_matrix
    reward: np.ndarray

    @property
    def n_states(self) -> int:
        return self.reward.shape[1]

    @property
    def n_actions(self) -> int:
        return self.reward.shape[0]

    @classmethod
    def from_chain(cls, model: MarkovChainModel) -> "ReplanModel":
        """Build the arrays once per world model; every value iteration on it reuses them."""
        n = len(model.states)
        n_actions = len(model.outcomes[0]) if model.outcomes else 0
        rows, cols, probs = [], [], []
        reward = np.zeros((n_actions, n))
        for i, row in enumerate(model.outcomes):
            for a, outcomes in enumerate(row):
                r = a * n + i
                if not outcomes:  # unknown: nothing is known, so the agent stays put
                    rows.append(r), cols.append(i), probs.append(1.0)
                for j, prob, edge_reward, terminated in outcomes:
                    reward[a, i] += prob * edge_reward
                    if not terminated:
                        rows.append(r), cols.append(j), probs.append(prob)
        from scipy import sparse  # imported where used: `xar validate` stays light

        transition = sparse.csr_matrix((probs, (rows, cols)), shape=(n_actions * n, n))
        transition.sum_duplicates()
        return cls(dict(model.index), transition, reward)

    def values(self, horizon: int, time_weight: Callable[[int], float], first_step: int = 1,
               blocked: np.ndarray | None = None) -> np.ndarray:
        """``V*`` of every state with ``horizon`` steps left, the first of them taken at
        episode step ``first_step``.

        Parameters
        ----------
        horizon
            Steps the agent may still take; reward collected after them does not count.
        time_weight
            Multiplies an edge's reward when it is collected at step ``t`` of the episode.
        blocked
            ``(n_states, n_actions)`` mask of removed actions (``do(allow(CA) = 0)``). A state
            with every action removed leaves the agent where it is.

        Returns
        -------
        np.ndarray
            ``(n_states,)`` optimal expected reward.
        """
        n_actions, n = self.reward.shape
        # -inf on removed actions drops them from the max without a mask per step.
        penalty = None if blocked is None else np.where(blocked.T, -np.inf, 0.0)
        stuck = None if blocked is None else np.flatnonzero(blocked.all(axis=1))
        weights = [time_weight(first_step + k) for k in range(horizon)]
        value = np.zeros(n)
        # Backward induction: the value with k steps left from the value with k - 1 left; the
        # last step of the horizon is taken at first_step + horizon - 1.
        for weight in reversed(weights):
            q = (self.transition @ value).reshape(n_actions, n) + weight * self.reward
            if penalty is not None:
                q += penalty
            new = q.max(axis=0) if n_actions else value.copy()
            if stuck is not None and len(stuck):
                new[stuck] = value[stuck]  # every action blocked: it waits
            value = new
        return value

    def q_values(self, horizon: int, time_weight: Callable[[int], float], first_step: int = 1
                 ) -> np.ndarray:
        """``(n_states, n_actions)``: the optimal expected reward of taking each action first
        (at ``first_step``) and acting optimally for the rest of the horizon."""
        after = (self.values(horizon - 1, time_weight, first_step + 1) if horizon > 1
                 else np.zeros(self.n_states))
        return ((self.transition @ after).reshape(self.reward.shape)
                + time_weight(first_step) * self.reward).T


def optimal_expected_reward(
    model: ReplanModel,
    start: State,
    horizon: int,
    time_weight: Callable[[int], float],
    first_step: int = 1,
    blocked: np.ndarray | None = None,
) -> float:
    """``V*(start)``: the best expected reward over ``horizon`` steps from ``start``, with
    ``blocked`` actions removed (see :meth:`ReplanModel.values`)."""
    return float(model.values(horizon, time_weight, first_step, blocked)[model.index[start]])


def replan_importance(
    model: ReplanModel,
    start: State,
    horizon: int,
    time_weight: Callable[[int], float],
    blocked: np.ndarray,
    first_step: int = 1,
    best_reward: float | None = None,
) -> float:
    """The reward lost when the concept's ``blocked`` actions are removed and the agent
    re-plans optimally: ``V*(start)`` minus ``V*`` under the block. ``best_reward`` reuses the
    first term when it is already known."""
    if best_reward is None:
        best_reward = optimal_expected_reward(model, start, horizon, time_weight, first_step)
    return best_reward - optimal_expected_reward(model, start, horizon, time_weight,
                                                 first_step, blocked)


__all__ = ["ReplanModel", "optimal_expected_reward", "replan_importance"]
