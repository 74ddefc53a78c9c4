"""The scenes of a plan: :func:`explain_plan`, the importance stage's entry, and its steps
(SHAP per step in the agent's subjective view, the exact importance of blocking each
concept by both measures, the random-search baseline, the optional Monte Carlo check)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from xar_pipeline.agents.evaluate import RememberedPolicy, Rollouts
from xar_pipeline.importance.ate import (
    MarkovChainModel,
    RandomSearchBaseline,
    blocked_actions,
    concept_importance,
    exact_expected_reward,
    monte_carlo_expected_rewards,
)
from xar_pipeline.importance.concepts import ActionConcept, action_concept, shap_importance
from xar_pipeline.importance.config import ImportanceConfig, RewardModel, SubjectiveView
from xar_pipeline.importance.replan import (
    ReplanModel,
    optimal_expected_reward,
    replan_importance,
)
from xar_pipeline.types import MonteCarloCheck, Policy, Scene, State, Transition, WorldModel
from xar_pipeline.world_model.enumerate import Dynamics


def explain_plan(
    plan: Sequence[Transition],
    policy: Policy,
    view: SubjectiveView,
    world_model: WorldModel,
    action_names: Sequence[str],
    rewards: RewardModel,
    config: ImportanceConfig,
    seed: int,
    monte_carlo: tuple[Callable[[int], Rollouts], Dynamics] | None = None,
) -> list[Scene]:
    """The scenes of ``plan`` (its first state is the query state, at episode step 0).

    ``world_model`` is the model the exact importance is computed on, by both measures
    (``importance_policy``, ``importance_replan``; ``config.measure`` picks the one that
    marks a scene important); a seeded sample of its states is SHAP's background.
    ``monte_carlo`` = (make_rollouts, dynamics) adds rollout estimates of the policy measure,
    with 95% intervals.
    """
    rng = np.random.default_rng(seed)
    states = [t.state for t in plan] + [plan[-1].next_state]
    actions = [action_names.index(t.action) for t in plan]
    model, model_features, probs = _policy_on_model(policy, view, world_model, action_names,
                                                    rewards.edge_reward)
    features = view.features(states)
    magnitudes = step_feature_importance(policy, view, features, actions, model_features,
                                         config.background, rng)
    exact = _ExactImportance.at(model, probs, states[0], rewards)
    random_search = RandomSearchBaseline.on(model, probs)
    concepts = [action_concept(features[t], features[t + 1], *magnitudes[t], view.feature_names,
                               config.alpha, view.name, view.feature_groups, view.objects)
                for t in range(len(plan))]
    checks: list[MonteCarloCheck | None] = [None] * len(plan)
    if monte_carlo is not None and config.monte_carlo_rollouts:
        checks = _rollout_checks(*monte_carlo, policy, states[0], config.monte_carlo_rollouts,
                                 concepts, view, rng)
    scenes = []
    for t, (transition, concept) in enumerate(zip(plan, concepts)):
        measured = exact.of_blocking(blocked_actions(
            model, *concept.endpoints(model_features, view.feature_names)))
        importance = measured[config.measure]
        baseline = random_search.importance(transition.state, rewards.horizon - t,
                                            rewards.time_weight, config.baseline_depth,
                                            first_step=t + 1)
        scenes.append(Scene(step=t + 1, transition=transition, concept=concept,
                            importance=importance,
                            important=importance > config.threshold * exact.best,
                            baseline_importance=baseline,
                            importance_policy=measured["policy"],
                            importance_replan=measured["replan"], measure=config.measure,
                            best_reward=exact.best, monte_carlo=checks[t]))
    return scenes


def _policy_on_model(policy: Policy, view: SubjectiveView, world_model: WorldModel,
                     action_names: Sequence[str], edge_reward: Callable[[dict], float]
                     ) -> tuple[MarkovChainModel, np.ndarray, np.ndarray]:
    """The world model as a Markov chain, its states' subjective features, and the policy's
    action probabilities in each of them."""
    model = MarkovChainModel.from_world_model(world_model, action_names, edge_reward)
    model_features = view.features(model.states)
    return model, model_features, policy.action_probs(view.observations(model_features))


@dataclass(frozen=True)
class _ExactImportance:
    """What blocking a concept costs from the query state, exactly on the world model, by
    both measures: Eq. C.3 under the agent's policy (``"policy"``) and the loss of an optimal
    re-plan (``"replan"``). The unblocked rewards, ``allowed`` and ``best``, are computed
    once."""

    model: MarkovChainModel
    probs: np.ndarray
    replan_model: ReplanModel
    start: State
    rewards: RewardModel
    allowed: float  # E[r | pi] from start, nothing blocked
    best: float  # V*(start), the best reward the task can still give

    @classmethod
    def at(cls, model: MarkovChainModel, probs: np.ndarray, start: State,
           rewards: RewardModel) -> "_ExactImportance":
        allowed = exact_expected_reward(model, probs, start, rewards.horizon, rewards.time_weight)
        replan_model = ReplanModel.from_chain(model)
        best = optimal_expected_reward(replan_model, start, rewards.horizon, rewards.time_weight)
        return cls(model, probs, replan_model, start, rewards, allowed, best)

    def of_blocking(self, blocked: np.ndarray) -> dict[str, float]:
        horizon, weight = self.rewards.horizon, self.rewards.time_weight
        return {"policy": concept_importance(self.model, self.probs, self.start, horizon, weight,
                                             blocked, allowed_reward=self.allowed),
                "replan": replan_importance(self.replan_model, self.start, horizon, weight,
                                            blocked, best_reward=self.best)}


def _rollout_checks(make_rollouts: Callable[[int], Rollouts], dynamics: Dynamics,
                    policy: Policy, start: State, n_rollouts: int,
                    concepts: Sequence[ActionConcept], view: SubjectiveView,
                    rng: np.random.Generator) -> list[MonteCarloCheck | None]:
    """Eq. C.3 by rollouts in the real env from the query state, with its 95% interval, for
    each concept that changes something (None for the others): the policy's return, drawn
    once, against a fresh draw with the concept blocked. Every estimate's rollouts run in one
    batch; each is seeded from ``rng``, in the order of the plan's steps."""
    checked = [t for t, concept in enumerate(concepts) if concept.changes]
    seeds = [int(rng.integers(2**31)) for _ in range(1 + len(checked))]
    estimates = [(seeds[0], None)] + [(seed, concept_realizer(concepts[t], view))
                                      for seed, t in zip(seeds[1:], checked)]
    allowed, *blocked = monte_carlo_expected_rewards(
        make_rollouts, RememberedPolicy(policy), dynamics, start, 1, n_rollouts, estimates)
    checks: list[MonteCarloCheck | None] = [None] * len(concepts)
    for t, without in zip(checked, blocked):
        # independent samples: the half-widths add in quadrature
        half = np.hypot(allowed.high - allowed.mean, without.high - without.mean)
        diff = allowed.mean - without.mean
        checks[t] = MonteCarloCheck(diff, diff - half, diff + half, n_rollouts)
    return checks


def step_feature_importance(policy: Policy, view: SubjectiveView, features: np.ndarray,
                            actions: Sequence[int], model_features: np.ndarray,
                            background_size: int, rng: np.random.Generator
                            ) -> list[tuple[np.ndarray, np.ndarray]]:
    """``val(z_t)`` and ``val(z_{t+1})`` of Eq. B.2 for every step: |kernel SHAP| of each
    feature for the probability of the action the policy chose there (zero in the target
    state, where it chose none).

    SHAP measures a feature against a background of other states. Drawn from the whole room,
    the background makes a feature that marks the task's phase (holding the key, the door
    open) outweigh everything else in every state of a later phase, and steps toward the goal
    would lose their concept. So each step's background is drawn from the world-model states
    in the phase of ``s_t`` or of ``s_{t+1}`` (equal on ``view.context_features``): a step
    that changes the phase (taking the key) still sees that feature matter, one inside a
    phase sees what it is about. One seeded background per combination of phases.
    ``view.frame_features`` (the agent's heading) are held at each explained state's value:
    the frame the other features are measured in, not a player. Where ``view.shap_samples``
    samples coalitions, each step's draw is seeded from ``rng``.
    """
    context = [view.feature_names.index(n) for n in view.context_features]
    frame = [view.feature_names.index(n) for n in view.frame_features]
    phase_of_node = [tuple(row) for row in model_features[:, context]]

    def policy_on_features(batch: np.ndarray) -> np.ndarray:
        return policy.action_probs(view.observations(batch))

    backgrounds: dict[frozenset, np.ndarray] = {}
    explained: dict[tuple[int, frozenset], np.ndarray] = {}  # (row, phases) -> |SHAP|
    result = []
    for t in range(len(actions)):
        phases = frozenset({tuple(features[t, context]), tuple(features[t + 1, context])})
        if phases not in backgrounds:
            pool = [i for i, phase in enumerate(phase_of_node) if phase in phases]
            picked = rng.choice(len(pool), size=min(background_size, len(pool)), replace=False)
            backgrounds[phases] = model_features[[pool[i] for i in sorted(picked)]]
        # s_t was explained as step t-1's end where that step had the same background
        rows = [r for r in ([t, t + 1] if t + 1 < len(actions) else [t])
                if (r, phases) not in explained]
        if rows:
            # drawn only when sampling, so that exact views keep the rng's other draws
            seed = int(rng.integers(2**31)) if view.shap_samples else 0
            values = np.abs(shap_importance(policy_on_features, backgrounds[phases],
                                            features[rows], [actions[r] for r in rows],
                                            view.shap_samples, frame, seed))
            explained.update(((r, phases), v) for r, v in zip(rows, values))
        after = (explained[t + 1, phases] if t + 1 < len(actions)
                 else np.zeros(features.shape[1]))
        result.append((explained[t, phases], after))
    return result


def concept_realizer(concept: ActionConcept, view: SubjectiveView
                     ) -> Callable[[State, State], bool]:
    """``realizes(state, next_state)`` for rollouts, with each state's features computed once."""
    cache: dict[State, np.ndarray] = {}

    def features(state: State) -> np.ndarray:
        if state not in cache:
            cache[state] = view.features([state])[0]
        return cache[state]

    return lambda s, t: concept.realized_by(features(s), features(t), view.feature_names)
