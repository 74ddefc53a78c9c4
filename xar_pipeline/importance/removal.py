"""Importance of an action by removing it: Eq. C.3 with the concept "take ``a`` in ``s``".

    I(s, a) = E[G | π, from s] - E[G | π without a in s, from s],   G = sum_t γ^(t-1) r_t

The policy without ``a`` in ``s`` is the same policy with ``a`` no longer allowed in ``s``
(at every visit of ``s``; other states are untouched), recomputed by the policy itself rather
than renormalized from its probabilities, so that a near-greedy softmax, whose other actions
underflow to probability 0, does not become 0 / 0. Both returns are exact on a world model
(:func:`~xar_pipeline.importance.ate.exact_expected_reward`), over one horizon derived from
the discount (:func:`discount_horizon`).

This is the tabular, state-by-state reading of the paper's action-concept importance, for
small finite MDPs whose states are indexed (the pet robot's); the key/door study's concepts
are learnt from SHAP instead (:func:`~xar_pipeline.importance.explain_plan`).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from xar_pipeline.importance.ate import MarkovChainModel, exact_expected_reward
from xar_pipeline.types import State, WorldModel

#: The horizon ends before the first step whose weight γ^(t-1) is below this share of the
#: first step's: both returns of the difference are cut at the same step, and what is cut is
#: at most this share times the largest reward over ``1 - γ`` (for the pet robot's survival,
#: 100 points at γ = 0.9: 0.001 points, against importances of tens of points that the
#: sentences round to whole points or seconds).
NEGLIGIBLE_WEIGHT = 1e-6
#: The most steps a return sums: without a discount (γ = 1) and with a policy that never
#: ends (a robot that charges in time never dies) it would sum forever. 1000 is the survival
#: study's default episode limit (``max_steps``): an undiscounted return is one episode's.
MAX_HORIZON = 1000
#: Below this the difference of two returns is floating-point rounding, not an importance: an
#: action the policy (in effect) never takes costs nothing to remove, and comes out as about
#: ±1e-13 of returns of hundreds (a few units in the last of their 16 digits).
ROUNDING = 1e-9


class MaskedPolicy(Protocol):
    """A policy over indexed states that can be asked with some actions not allowed (the
    tabular agents)."""

    def action_probs(self, observations: Any, allowed: np.ndarray | None = None
                     ) -> np.ndarray: ...


def discount_horizon(gamma: float) -> int:
    """The steps a discounted return sums: the first ``H`` with ``gamma ** H`` (the weight of
    the step after the last one summed) at most :data:`NEGLIGIBLE_WEIGHT`, and at most
    :data:`MAX_HORIZON`.

    Parameters
    ----------
    gamma
        The discount, in ``[0, 1]``.

    Returns
    -------
    int
        ``H``: :data:`MAX_HORIZON` for ``gamma >= 1``; 1 (only the first step counts) for
        ``gamma <= NEGLIGIBLE_WEIGHT``; else ``ceil(log(NEGLIGIBLE_WEIGHT) / log(gamma))``,
        capped (132 for the survival's 0.9, 62 for the preferences' 0.8).
    """
    if gamma >= 1:
        return MAX_HORIZON
    if gamma <= NEGLIGIBLE_WEIGHT:
        return 1
    return min(MAX_HORIZON, math.ceil(math.log(NEGLIGIBLE_WEIGHT) / math.log(gamma)))


def removal_importance(world_model: WorldModel, policy: MaskedPolicy, allowed: np.ndarray,
                       index_of: Callable[[State], int], states: Sequence[State],
                       action_names: Sequence[str], gamma: float, horizon: int | None = None
                       ) -> np.ndarray:
    """``I(s, a)`` for every allowed action of every state of ``states``, exactly on
    ``world_model``.

    Parameters
    ----------
    world_model
        Edges keyed by action name with ``prob``, ``reward`` and ``terminated`` (e.g. an ideal
        world model, :func:`~xar_pipeline.world_model.enumerate_world_model`); every state of
        ``states`` must be one of its nodes.
    policy
        The policy explained; ``policy.action_probs(indices, allowed)`` over state indices.
    allowed
        ``(n_states, n_actions)`` boolean: the actions allowed in each state, rows by state
        index (the policy is asked with these).
    index_of
        The row (state index) of a state.
    states
        The states to measure in.
    action_names
        The world model's action names, in the policy's column order.
    gamma
        The discount of the return.
    horizon
        Steps the returns sum; by default :func:`discount_horizon` of ``gamma``.

    Returns
    -------
    numpy.ndarray
        ``(n_states, n_actions)``: the discounted return lost by removing ``a`` in ``s``
        (negative where removing it gains); NaN where not measured: states not in ``states``,
        actions not allowed, and a state's only allowed action (nothing else could be done
        there, so the robot cannot be kept from it). Differences below :data:`ROUNDING` are 0.
    """
    horizon = discount_horizon(gamma) if horizon is None else horizon
    model = MarkovChainModel.from_world_model(world_model, action_names,
                                              lambda data: data["reward"])
    everywhere = policy.action_probs(np.arange(len(allowed)), allowed)
    probs = everywhere[[index_of(s) for s in model.states]]

    def weight(t: int) -> float:
        return gamma ** (t - 1)

    def expected_return(probs: np.ndarray, state: State) -> float:
        return exact_expected_reward(model, probs, state, horizon, weight)

    table = np.full((len(allowed), len(action_names)), np.nan)
    for state in states:
        row = index_of(state)
        if allowed[row].sum() > 1:
            table[row] = _losses(policy, model, probs, state, row, allowed[row],
                                 expected_return)
    return np.where(np.abs(table) < ROUNDING, 0.0, table)


def _losses(policy: MaskedPolicy, model: MarkovChainModel, probs: np.ndarray, state: State,
            row: int, allowed: np.ndarray,
            expected_return: Callable[[np.ndarray, State], float]) -> np.ndarray:
    """One row of :func:`removal_importance`: for each allowed action the return from
    ``state`` lost when the policy may no longer take it there (NaN for the others)."""
    value = expected_return(probs, state)
    losses = np.full(len(allowed), np.nan)
    for a in np.flatnonzero(allowed):
        without = allowed.copy()
        without[a] = False
        removed = probs.copy()
        removed[model.index[state]] = policy.action_probs([row], [without])[0]
        losses[a] = value - expected_return(removed, state)
    return losses

__all__ = ["MAX_HORIZON", "NEGLIGIBLE_WEIGHT", "ROUNDING", "MaskedPolicy", "discount_horizon",
           "removal_importance"]
