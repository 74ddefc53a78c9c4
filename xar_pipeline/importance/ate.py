"""Importance of an action concept as an average treatment effect (Appendix C, Eq. C.3):

    I(CA) = E[r | π, do(allow(CA) = 1)] - E[r | π, do(allow(CA) = 0)]

``allow(CA) = 0`` blocks every action whose transition realizes the concept: the policy's
probability of such actions is renormalized over the others (if every action is blocked the
agent stays where it is). Two estimators of the same quantity:

- :func:`exact_expected_reward` propagates the state distribution under the (possibly
  blocked) policy through a world model, step by step, with the time-dependent reward:
  no sampling.
- :func:`monte_carlo_expected_reward` runs rollouts in the real environment and gives a 95%
  confidence interval.

And the 2021 baseline (Sakai et al., *Adv. Robot.* 35(17), the paper's ref. [6]):
:class:`RandomSearchBaseline`, the loss of expected reward when the agent, at a step of its
plan, searches randomly for ``depth`` steps before following its greedy policy again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from xar_pipeline.agents.evaluate import Rollouts, pick_actions
from xar_pipeline.types import Policy, State, WorldModel
from xar_pipeline.world_model.enumerate import Dynamics


@dataclass(frozen=True)
class MarkovChainModel:
    """A world model in array form: for each state index and action, its outcomes.

    ``outcomes[i][a]`` is a list of ``(j, prob, reward, terminated)``; an action the model has
    never seen taken in a state is missing (the agent then stays put: nothing is known).
    """

    states: tuple[State, ...]
    index: dict
    outcomes: tuple[tuple[tuple[tuple[int, float, float, bool], ...], ...], ...]

    @classmethod
    def from_world_model(cls, graph: WorldModel, action_names: Sequence[str],
                         edge_reward: Callable[[dict], float]) -> "MarkovChainModel":
        states = tuple(sorted(graph.nodes))
        index = {s: i for i, s in enumerate(states)}
        action_index = {name: k for k, name in enumerate(action_names)}
        table: list[list[list]] = [[[] for _ in action_names] for _ in states]
        for s, t, action, data in graph.edges(keys=True, data=True):
            table[index[s]][action_index[action]].append(
                (index[t], float(data["prob"]), edge_reward(data), bool(data["terminated"])))
        return cls(states, index, tuple(tuple(tuple(o) for o in row) for row in table))


def blocked_actions(model: MarkovChainModel, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """``(n_states, n_actions)`` mask of the actions that realize a concept: taken in a state
    of ``starts``, some outcome of theirs is in ``ends`` (both boolean over model states)."""
    n_actions = len(model.outcomes[0]) if model.outcomes else 0
    mask = np.zeros((len(model.states), n_actions), dtype=bool)
    for i in np.flatnonzero(starts):
        for a, outcomes in enumerate(model.outcomes[i]):
            mask[i, a] = any(ends[j] for j, *_ in outcomes)
    return mask


def restrict(probs: np.ndarray, blocked: np.ndarray | None) -> np.ndarray:
    """The policy with ``blocked`` actions removed and the rest renormalized.

    A row with every action blocked becomes all zeros: the agent stays put."""
    if blocked is None:
        return probs
    allowed = np.where(blocked, 0.0, probs)
    total = allowed.sum(axis=1, keepdims=True)
    return np.divide(allowed, total, out=np.zeros_like(allowed), where=total > 0)


#: Probability mass still in play below which :func:`exact_expected_reward` stops stepping.
#: Mass that reaches a terminal state leaves the chain; under a stochastic policy what is left
#: decays geometrically but never reaches exactly 0. Below this, each step still to go adds at
#: most this mass times its largest reward (of order 1 in the studies): far below any
#: difference the studies read, and the rest of the horizon's sparse products are saved.
NEGLIGIBLE_MASS = 1e-12


def exact_expected_reward(
    model: MarkovChainModel,
    policy_probs: np.ndarray,
    start: State,
    horizon: int,
    time_weight: Callable[[int], float],
    first_step: int = 1,
    blocked: np.ndarray | None = None,
) -> float:
    """E[r] over ``horizon`` steps from ``start``, propagating the state distribution.

    Parameters
    ----------
    policy_probs
        ``(n_states, n_actions)``: the policy in every state of the model.
    time_weight
        Multiplies an edge's reward when it is collected at step ``t`` of the episode
        (key/door: ``1 - 0.9 t / max_steps``).
    first_step
        The episode step number of the first step taken from ``start``.
    blocked
        Actions removed from the policy (``do(allow(CA) = 0)``).
    """
    chain = PolicyChain.of(model, restrict(policy_probs, blocked))
    return chain.expected_reward(start, horizon, time_weight, first_step)


@dataclass(frozen=True)
class PolicyChain:
    """The Markov chain of a policy on a :class:`MarkovChainModel`: ``transition``, the
    sparse matrix of moves between non-terminal states (mass reaching a terminal state
    leaves), transposed so that one step of the distribution is one product; ``reward``, each
    state's expected reward of one step. Built once, stepped from any state."""

    model: MarkovChainModel
    transition: Any
    reward: np.ndarray

    @classmethod
    def of(cls, model: MarkovChainModel, probs: np.ndarray) -> "PolicyChain":
        return cls(model, *_chain(model, probs))

    def expected_reward(self, start: State, horizon: int, time_weight: Callable[[int], float],
                        first_step: int = 1, lead_in: tuple["PolicyChain", int] | None = None
                        ) -> float:
        """E[r] over ``horizon`` steps from ``start`` (see :func:`exact_expected_reward`);
        ``lead_in`` = ``(chain, k)`` follows that chain for the first ``k`` steps instead (the
        random search of the 2021 baseline)."""
        p = np.zeros(len(self.model.states))
        p[self.model.index[start]] = 1.0
        total = 0.0
        for k in range(horizon):
            chain = lead_in[0] if lead_in is not None and k < lead_in[1] else self
            total += time_weight(first_step + k) * float(p @ chain.reward)
            p = chain.transition @ p
            if p.sum() < NEGLIGIBLE_MASS:
                break
        return total


def _chain(model: MarkovChainModel, probs: np.ndarray):
    """The Markov chain of ``probs`` on ``model``: the sparse matrix of moves between
    non-terminal states (mass reaching a terminal state leaves), and each state's expected
    reward of one step."""
    n = len(model.states)
    rows, cols, weights, reward = [], [], [], np.zeros(n)
    for i, row in enumerate(model.outcomes):
        stay = 1.0 - probs[i].sum()  # mass of blocked rows and unknown actions stays put
        for a, outcomes in enumerate(row):
            if not outcomes:
                stay += probs[i, a]
            for j, prob, r, terminated in outcomes:
                weight = probs[i, a] * prob
                reward[i] += weight * r
                if not terminated:
                    rows.append(i), cols.append(j), weights.append(weight)
        rows.append(i), cols.append(i), weights.append(stay)
    from scipy import sparse  # imported where used: `xar validate` stays light

    # Transposed, so that one step of the distribution is a sparse matrix-vector product.
    return sparse.csr_matrix((weights, (cols, rows)), shape=(n, n)), reward


@dataclass(frozen=True)
class MonteCarloEstimate:
    mean: float
    low: float
    high: float
    n_rollouts: int


def monte_carlo_expected_reward(
    make_rollouts: Callable[[int], Rollouts],
    policy: Policy,
    dynamics: Dynamics,
    start: State,
    first_step: int,
    n_rollouts: int,
    seed: int,
    realizes: Callable[[State, State], bool] | None = None,
    reward_bound: float = 1.0,
) -> MonteCarloEstimate:
    """E[r] from ``start`` by ``n_rollouts`` rollouts of the policy in the real environment,
    with a 95% confidence interval: normal, or, when every rollout returned the same, as wide
    as the rule of three allows for returns in ``[0, reward_bound]``.

    ``make_rollouts(n)`` gives ``n`` episodes of the env side by side
    (:class:`~xar_pipeline.agents.evaluate.Rollouts`). With ``realizes``, an action is
    blocked when the true dynamics say it would realize the concept, and the policy
    renormalized. :func:`monte_carlo_expected_rewards` runs several such estimates at once.
    """
    return monte_carlo_expected_rewards(make_rollouts, policy, dynamics, start, first_step,
                                        n_rollouts, [(seed, realizes)], reward_bound)[0]


def monte_carlo_expected_rewards(
    make_rollouts: Callable[[int], Rollouts],
    policy: Policy,
    dynamics: Dynamics,
    start: State,
    first_step: int,
    n_rollouts: int,
    estimates: Sequence[tuple[int, Callable[[State, State], bool] | None]],
    reward_bound: float = 1.0,
) -> list[MonteCarloEstimate]:
    """One :func:`monte_carlo_expected_reward` for each ``(seed, realizes)`` of
    ``estimates``, all their rollouts in one batch: the policy is called once per time step
    for every rollout of every estimate. Each estimate draws from its own seed, so it is the
    estimate it would be alone, for a policy whose answer for a row does not depend on the
    rows beside it (a torch network's can differ in the last bit with the batch: in the
    paper's run that changed no estimate)."""
    rngs = [np.random.default_rng(seed) for seed, _ in estimates]
    blocking = [realizes is not None for _, realizes in estimates]
    blocked = _BlockedActions(dynamics, [realizes for _, realizes in estimates])
    rollouts = make_rollouts(len(estimates) * n_rollouts)
    for e, rng in enumerate(rngs):  # estimate e's rollouts are rows e * n_rollouts onwards
        rows = np.arange(e * n_rollouts, (e + 1) * n_rollouts)
        rollouts.place(rows, [int(rng.integers(2**31)) for _ in rows], start, first_step - 1)
    returns = np.zeros(len(rollouts))
    running = np.arange(len(rollouts))
    while len(running):
        # an owned float copy: the blocked estimates' rows are renormalized in place
        probs = np.array(policy.action_probs(rollouts.observe(running)), dtype=float)
        masks = blocked.of(rollouts.states_of(running)) if any(blocking) else None
        draws = np.empty(len(running))
        # running stays sorted: each estimate's running rows are one slice of it
        bounds = np.searchsorted(running, np.arange(len(estimates) + 1) * n_rollouts)
        for e, (low, high) in enumerate(zip(bounds, bounds[1:])):
            if low == high:
                continue
            if blocking[e]:
                probs[low:high] = restrict(probs[low:high], masks[low:high, e])
            draws[low:high] = rngs[e].random(high - low)
        stuck = probs.sum(axis=1) == 0  # every action blocked: the agent stays put
        actions = pick_actions(probs + stuck[:, None], draws)
        done = np.zeros(len(running), dtype=bool)
        done[stuck] = rollouts.wait(running[stuck])
        moving = ~stuck
        reward, terminated, truncated = rollouts.step(running[moving], actions[moving])
        returns[running[moving]] += reward
        done[moving] = terminated | truncated
        running = running[~done]
    return [_confidence_interval(returns[e * n_rollouts:(e + 1) * n_rollouts], reward_bound)
            for e in range(len(estimates))]


class _BlockedActions:
    """Which actions each estimate's concept blocks in a state, by the true dynamics: looked
    up once per state (for every estimate at once), then read from one table."""

    def __init__(self, dynamics: Dynamics,
                 realizers: Sequence[Callable[[State, State], bool] | None]):
        self.dynamics, self.realizers = dynamics, realizers
        self.row: dict[State, int] = {}
        self.table = np.zeros((0, len(realizers), len(dynamics.action_names)), dtype=bool)

    def of(self, states: Sequence[State]) -> np.ndarray:
        """``(len(states), n_estimates, n_actions)``: the actions blocked in each state."""
        new = [s for s in dict.fromkeys(states) if s not in self.row]
        if new:
            n_actions = len(self.dynamics.action_names)
            masks = [[[realizes is not None and any(
                realizes(s, t) for t, *_ in self.dynamics.outcomes(s, a))
                for a in range(n_actions)] for realizes in self.realizers] for s in new]
            self.row.update({s: i for i, s in enumerate(new, start=len(self.row))})
            self.table = np.concatenate([self.table, np.array(masks, dtype=bool)])
        return self.table[[self.row[s] for s in states]]


def _confidence_interval(returns: np.ndarray, reward_bound: float) -> MonteCarloEstimate:
    """The mean of ``returns`` with its 95% interval (see
    :func:`monte_carlo_expected_reward`)."""
    n_rollouts = len(returns)
    mean = float(returns.mean())
    half = 1.96 * float(returns.std(ddof=1)) / np.sqrt(n_rollouts) if n_rollouts > 1 else 0.0
    # All rollouts alike (typically: none succeeded) gives the normal interval no width; an
    # event rarer than that still fits: the rule of three bounds its rate by 3 / n.
    if np.ptp(returns) == 0:
        half = 3.0 * reward_bound / n_rollouts
    return MonteCarloEstimate(mean, mean - half, mean + half, n_rollouts)


def concept_importance(
    model: MarkovChainModel,
    policy_probs: np.ndarray,
    start: State,
    horizon: int,
    time_weight: Callable[[int], float],
    blocked: np.ndarray,
    first_step: int = 1,
    allowed_reward: float | None = None,
) -> float:
    """Eq. C.3, exactly: expected reward with the concept allowed minus with its ``blocked``
    actions removed. ``allowed_reward`` reuses the first term when it is already known."""
    if allowed_reward is None:
        allowed_reward = exact_expected_reward(model, policy_probs, start, horizon, time_weight,
                                               first_step)
    return allowed_reward - exact_expected_reward(model, policy_probs, start, horizon,
                                                  time_weight, first_step, blocked)


@dataclass(frozen=True)
class RandomSearchBaseline:
    """The 2021 baseline on one model: how much expected reward the greedy plan loses at a
    state when the agent instead searches at random (uniform actions) for ``depth`` steps,
    then follows its greedy policy again. The two chains are built once for every step of a
    plan."""

    greedy: PolicyChain
    uniform: PolicyChain

    @classmethod
    def on(cls, model: MarkovChainModel, policy_probs: np.ndarray) -> "RandomSearchBaseline":
        greedy = np.zeros_like(policy_probs)
        greedy[np.arange(len(greedy)), policy_probs.argmax(axis=1)] = 1.0
        uniform = np.full_like(policy_probs, 1.0 / policy_probs.shape[1])
        return cls(PolicyChain.of(model, greedy), PolicyChain.of(model, uniform))

    def importance(self, state: State, horizon: int, time_weight: Callable[[int], float],
                   depth: int, first_step: int = 1) -> float:
        follow = self.greedy.expected_reward(state, horizon, time_weight, first_step)
        search = self.greedy.expected_reward(state, horizon, time_weight, first_step,
                                             lead_in=(self.uniform, depth))
        return follow - search
