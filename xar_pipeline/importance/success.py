"""The probability of success ``P_s(s, a)`` of each state–action pair, three ways (Cruz et al.).

All three are fed from one training run of one agent, so they can be set side by side:

- :class:`MemoryBased` — Algorithm 1 (MXRL, Cruz, Dazeley & Vamplew, AI 2019): an episodic list
  of the state–action pairs of the current episode; ``T_t(s, a)`` counts every time a pair was
  taken, ``T_s(s, a)`` every time it was taken in an episode that reached the goal, and
  ``P_s = T_s / T_t``. Also ``N_t(s, a)``, the number of transitions from taking ``a`` in ``s``
  to the goal.
- :class:`LearningBased` — Algorithm 2 (Cruz et al., NCA 2021): a table ``P`` learnt beside Q by
  the TD update ``P(s, a) += alpha * (phi + P(s', a') - P(s, a))``, with the success signal
  ``phi = 1`` on the step that reaches the goal and 0 otherwise, and ``P = 0`` past a terminal
  step (no discount: ``P`` is a probability, not a return).
- :func:`introspection_success` — Algorithm 3 (NCA 2021): ``P̂_s`` straight from Q,
  ``[(1 - sigma) * (1/2 * log10(Q / R^T) + 1)]`` clipped to ``[0, 1]``.

:func:`exact_success` gives the true probability of success of a fixed policy on the ideal
world model (within a horizon of steps, or unbounded), the reference the tests check the
estimators against, and :func:`compare` the Pearson correlation and mean squared error of
two tables (NCA 2021 §5).

Both estimators consume :class:`~xar_pipeline.agents.tabular.Step`, as
:func:`~xar_pipeline.agents.tabular.run_episode` passes them to ``on_step``; a step reached the
goal when its ``info["is_success"]`` is true (the gymnasium convention).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from xar_pipeline.agents.tabular import Step
from xar_pipeline.types import State, WorldModel

NORMALIZATIONS = ("min_max", "none")


class MemoryBased:
    """Algorithm 1 (MXRL): ``P_s = T_s / T_t`` and ``N_t`` from an episodic memory.

    Call :meth:`observe` with every step; an episode closes on its terminal or truncated step
    (a truncated one counts as a failure).

    ``N_t(s, a)`` is read as the number of transitions still to go to the goal: the talk's
    ``pos(s, T_List) + 1`` with positions counted back from the goal, taken at the last time
    the pair occurs in a successful episode (earlier occurrences were followed by a detour back
    to it). The algorithm keeps the latest episode's value; we average over every successful
    episode, which is steadier and does not depend on which episode came last.
    """

    def __init__(self, n_states: int, n_actions: int):
        self.taken = np.zeros((n_states, n_actions), dtype=np.int64)      # T_t
        self.succeeded = np.zeros((n_states, n_actions), dtype=np.int64)  # T_s
        self._to_goal_sum = np.zeros((n_states, n_actions), dtype=np.int64)
        self._to_goal_count = np.zeros((n_states, n_actions), dtype=np.int64)
        self.episode: list[tuple[int, int]] = []                           # T_List

    def observe(self, step: Step) -> None:
        self.episode.append((step.state, step.action))
        self.taken[step.state, step.action] += 1
        if step.terminated or step.truncated:
            self.end_episode(bool(step.info.get("is_success", False)))

    def end_episode(self, success: bool) -> None:
        if success:
            length = len(self.episode)
            last_seen: dict[tuple[int, int], int] = {}
            for position, pair in enumerate(self.episode):
                self.succeeded[pair] += 1
                last_seen[pair] = position
            for pair, position in last_seen.items():
                self._to_goal_sum[pair] += length - position
                self._to_goal_count[pair] += 1
        self.episode = []

    @property
    def p_success(self) -> np.ndarray:
        """``T_s / T_t``; NaN where the pair was never taken."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.taken > 0, self.succeeded / self.taken, np.nan)

    @property
    def n_transitions(self) -> np.ndarray:
        """Mean transitions from the pair to the goal; NaN where it never led to the goal."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self._to_goal_count > 0, self._to_goal_sum / self._to_goal_count,
                            np.nan)


class LearningBased:
    """Algorithm 2: a table ``P`` learnt by TD from the success signal ``phi``.

    ``P(s, a) += alpha * (phi + P(s', a') - P(s, a))`` where ``a'`` is the next action the
    agent chose (so ``P`` estimates the success of the policy it follows, as memory does);
    past a terminal step ``P(s', a')`` is 0. A truncated episode bootstraps, as Q does.
    """

    def __init__(self, n_states: int, n_actions: int, alpha: float):
        self.p = np.zeros((n_states, n_actions))
        self.alpha = alpha

    def observe(self, step: Step) -> None:
        phi = 1.0 if step.info.get("is_success", False) else 0.0
        ahead = 0.0 if step.terminated else self.p[step.next_state, step.next_action]
        self.p[step.state, step.action] += self.alpha * (phi + ahead
                                                         - self.p[step.state, step.action])


def introspection_success(q: np.ndarray, goal_reward: float, sigma: float = 0.0,
                          normalization: str = "min_max",
                          mask: np.ndarray | None = None) -> np.ndarray:
    """Algorithm 3: ``P̂_s = clip((1 - sigma) * (log10(Q / R^T) / 2 + 1), 0, 1)``.

    The formula needs Q and the goal reward ``R^T`` on the same sign (a logarithm of a
    ratio), so Q-values that go negative, as with a step cost and an aversive state, are first
    normalized. We use the min–max normalization of Schroeter, Cruz & Wermter (ACRA 2022,
    proposed "to enable the introspection-based approach on negative and comparatively small
    Q-values"): ``Q' = R^T * (Q - Q_min) / (Q_max - Q_min)``, the minimum and maximum taken over
    the pairs in ``mask`` (those the agent tried; untried ones keep the table's initial value).
    The best pair then gets ``(1 - sigma)``; a pair at ``Q_min`` gets 0.

    Parameters
    ----------
    q
        The Q-table, ``(n_states, n_actions)``.
    goal_reward
        ``R^T``, the reward of reaching the goal (positive).
    sigma
        The stochasticity of the environment: the probability that an action does not do what
        was intended (0 in a deterministic world).
    normalization
        ``"min_max"`` (above) or ``"none"`` (the original formula; ``Q <= 0`` gives 0).
    mask
        Which pairs count for the normalization; all of them by default.

    Returns
    -------
    numpy.ndarray
        ``P̂_s`` in ``[0, 1]``, the shape of ``q``.
    """
    if goal_reward <= 0:
        raise ValueError(f"goal_reward must be positive, got {goal_reward}")
    if normalization not in NORMALIZATIONS:
        raise ValueError(f"normalization: got {normalization!r}; allowed: {NORMALIZATIONS}")
    q = np.asarray(q, dtype=float)
    if normalization == "min_max":
        used = q[np.ones(q.shape, bool) if mask is None else np.asarray(mask, bool)]
        low, high = (used.min(), used.max()) if used.size else (0.0, 0.0)
        q = goal_reward * (q - low) / (high - low) if high > low else np.full(q.shape, goal_reward)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = q / goal_reward
        estimate = np.where(ratio > 0, (1 - sigma) * (0.5 * np.log10(ratio) + 1), 0.0)
    return np.clip(estimate, 0.0, 1.0)


def exact_success(world_model: WorldModel, probs: np.ndarray, index_of: Callable[[State], int],
                  is_goal: Callable[[State], bool], action_names: Sequence[str],
                  horizon: int | None = None) -> np.ndarray:
    """The true probability of reaching the goal after taking ``a`` in ``s`` and then
    following a fixed policy, on an ideal world model.

    ``V(s) = sum_a pi(a|s) P(s, a)`` and ``P(s, a) = sum_s' p(s'|s, a) [goal(s') +
    (1 - terminal(s')) V(s')]``.

    With ``horizon`` ``h``, the goal must be reached within ``h`` steps, the step taking ``a``
    included: ``P_h(s, a) = now(s, a) + later(s, a) · V_{h-1}`` with ``V_0 = 0``, by ``h``
    matrix–vector products. With ``h`` the env's ``max_steps`` this is the env's truncation
    counted as a failure, as the memory-based estimate counts it: exactly the episode's
    success from the start state, and from any other state the chance with a full episode's
    budget of steps still to go (an upper bound on what a visit part-way through an episode
    has left). A policy that loops is no problem: the loop just never reaches the goal.

    Without ``horizon`` it is unbounded: one linear solve over the states from which the
    policy reaches the goal with a positive probability (there ``I - M`` is invertible, the
    chain leaving them for sure); every other state gets ``V = 0``, so a policy that loops
    forever somewhere does not make the system singular.

    Parameters
    ----------
    world_model
        Edges keyed by action name with ``prob`` and ``terminated`` (an ideal world model).
    probs
        ``(n_states, n_actions)`` action probabilities of the policy, rows by state index.
    index_of
        The row of ``probs`` of a state.
    is_goal
        Whether a state is the goal (reaching any other terminal state is a failure).
    action_names
        The edge keys, in the order of the columns of ``probs``.
    horizon
        The most steps allowed to reach the goal (at least 1), or None for no limit.

    Returns
    -------
    numpy.ndarray
        ``P(s, a)`` with the shape of ``probs``; NaN for rows of states not expanded in the
        model (terminal or unreachable ones).
    """
    if horizon is not None and horizon < 1:
        raise ValueError(f"horizon: got {horizon}; allowed: an integer of at least 1, or None")
    expanded, now, later = _goal_chain(world_model, is_goal, action_names)
    pi = probs[[index_of(s) for s in expanded]]
    # V = pi·now + (pi·later) V = b + M V
    b = (pi * now).sum(axis=1)
    m = np.einsum("sa,sat->st", pi, later)
    value = _value_within(b, m, horizon) if horizon is not None else _value_unbounded(b, m)
    table = np.full(probs.shape, np.nan)
    table[[index_of(s) for s in expanded]] = np.clip(now + later @ value, 0.0, 1.0)
    return table


def _goal_chain(world_model: WorldModel, is_goal: Callable[[State], bool],
                action_names: Sequence[str]) -> tuple[list, np.ndarray, np.ndarray]:
    """The expanded states (sorted), and ``now[s, a]``, ``later[s, a, s']`` over them.

    ``P(s, a) = now[s, a] + later[s, a] @ V``: what reaching the goal at once adds, and where
    the chain goes on (a terminal state other than the goal adds nothing).
    """
    column = {name: i for i, name in enumerate(action_names)}
    expanded = sorted({s for s, _, _ in world_model.out_edges(keys=True)})
    row = {s: i for i, s in enumerate(expanded)}
    now = np.zeros((len(expanded), len(action_names)))
    later = np.zeros((len(expanded), len(action_names), len(expanded)))
    for s, nxt, action, data in world_model.edges(keys=True, data=True):
        a = column[action]
        if is_goal(nxt):
            now[row[s], a] += data["prob"]
        elif not data["terminated"]:
            later[row[s], a, row[nxt]] += data["prob"]
    return expanded, now, later


def _value_within(b: np.ndarray, m: np.ndarray, horizon: int) -> np.ndarray:
    """``V_{h-1}`` of ``V_k = b + M V_{k-1}``, ``V_0 = 0``: the chance of reaching the goal
    within the ``horizon - 1`` steps left after the one taking ``a``."""
    value = np.zeros(len(b))
    for _ in range(horizon - 1):
        value = b + m @ value
    return value


def _value_unbounded(b: np.ndarray, m: np.ndarray) -> np.ndarray:
    """The solution of ``V = b + M V``, solved on the states that reach the goal with a
    positive probability and 0 elsewhere (so a policy that loops does not make it singular).
    """
    value = np.zeros(len(b))
    live = _reaches(b > 0, m > 0)
    if live.any():
        value[live] = np.linalg.solve(np.eye(int(live.sum())) - m[np.ix_(live, live)], b[live])
    return value


def _reaches(target: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Which nodes have a path (of zero or more ``edges``) to a node in ``target``."""
    found = target.copy()
    while True:
        more = found | (edges & found[None, :]).any(axis=1)
        if (more == found).all():
            return found
        found = more


def compare(reference: np.ndarray, estimate: np.ndarray,
            mask: np.ndarray | None = None) -> dict[str, float | int | None]:
    """Pearson correlation and mean squared error of ``estimate`` against ``reference``.

    Only pairs in ``mask`` where both are finite count. The correlation is None when either
    side is constant there (it is undefined).
    """
    keep = np.isfinite(reference) & np.isfinite(estimate)
    if mask is not None:
        keep &= np.asarray(mask, bool)
    x, y = reference[keep], estimate[keep]
    pearson = (float(np.corrcoef(x, y)[0, 1])
               if x.size > 1 and x.std() > 0 and y.std() > 0 else None)
    return {"pearson": pearson, "mse": float(np.mean((x - y) ** 2)) if x.size else None,
            "n_pairs": int(x.size)}
