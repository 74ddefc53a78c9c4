"""Action concepts (Sakai, Nagai & Abe 2023, Appendix B).

An action concept is the change a step makes in the agent's *subjective* view,
``δs = s_{t+1} - s_t`` (Eq. B.1), restricted to the features the policy relies on: feature
``j`` is part of the concept when it changes and its importance exceeds ``alpha`` times the
largest importance in ``s_t`` or in ``s_{t+1}`` (Eq. B.2). Importance is the magnitude of the
kernel SHAP value (the ``shap`` package) of that feature for the policy's probability of the
action it chose in that state.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from xar_pipeline.types import ActionConcept, Changes, ConceptObject


def shap_importance(
    policy_on_features: Callable[[np.ndarray], np.ndarray],
    background: np.ndarray,
    features: np.ndarray,
    actions: Sequence[int],
    nsamples: int | None = None,
    fixed: Sequence[int] = (),
    seed: int = 0,
) -> np.ndarray:
    """Kernel SHAP values of each feature for the probability of the chosen action.

    Parameters
    ----------
    policy_on_features
        Maps an ``(n, n_features)`` batch to ``(n, n_actions)`` action probabilities.
    background
        Reference rows SHAP fills absent features from (the states the agent visits).
    features, actions
        The states to explain, one row each, and the action chosen in each.
    nsamples
        Coalitions per explanation. The default, ``2**n_features``, enumerates every
        coalition, which makes the values exact for the background and independent of
        shap's sampling. Fewer (a 7x7 view has 2**49) are drawn by shap from numpy's global
        RNG, seeded here with ``seed`` and restored after; every varying feature stays a
        player (no ``l1_reg`` selection: shap's default would keep 10 of 49 cells; Eq.
        B.2's ``alpha`` is the selection).
    fixed
        Columns that are not players: every background row takes the explained row's value
        there, so they keep it in every coalition and get a SHAP value of 0 (the frame the
        other features are measured in, such as the agent's heading in an egocentric view).

    Returns
    -------
    ndarray of shape ``(n, n_features)``
        Signed SHAP values; the concept uses their magnitudes.
    """
    import shap  # here, not at the top: it takes seconds to import, and manifests need none

    features = np.atleast_2d(np.asarray(features, dtype=float))
    n_features = features.shape[1]
    sampling = {} if nsamples is None else {"l1_reg": False}
    nsamples = nsamples or 2 ** n_features
    fixed = list(fixed)
    values = np.zeros_like(features)
    saved = np.random.get_state()
    try:
        if sampling:
            np.random.seed(seed)
        for rows in _explainer_groups(actions, bool(fixed)):
            action = int(actions[rows[0]])
            reference = np.array(background, dtype=float)
            reference[:, fixed] = features[rows[0], fixed]
            explainer = shap.KernelExplainer(
                lambda x, action=action: policy_on_features(x)[:, action], reference)
            values[rows] = explainer.shap_values(features[rows], nsamples=nsamples, silent=True,
                                                 **sampling)
    finally:
        np.random.set_state(saved)
    return values


def _explainer_groups(actions: Sequence[int], fixed: bool) -> list[list[int]]:
    """The rows that share one explainer: with fixed columns each row has a background of its
    own; without, the rows that chose the same action share one."""
    if fixed:
        return [[i] for i in range(len(actions))]
    return [[i for i, a in enumerate(actions) if int(a) == action]
            for action in sorted(set(int(a) for a in actions))]


def action_concept(
    before: np.ndarray,
    after: np.ndarray,
    importance_before: np.ndarray,
    importance_after: np.ndarray,
    feature_names: Sequence[str],
    alpha: float,
    namer: Callable[[Changes, dict, dict], str],
    groups: Sequence[Sequence[str]] = (),
    about: Callable[[Changes, dict, dict], tuple[ConceptObject, ...]] | None = None,
) -> ActionConcept:
    """Eq. B.2: the changed features important in ``s_t`` or ``s_{t+1}``.

    ``importance_*`` are magnitudes (``|SHAP|``) per feature in each state. Features listed
    together in ``groups`` (the two coordinates of one object's position) count as one
    feature whose importance is the sum of theirs, as one cell of the egocentric view would:
    a concept names a whole position. Features in no group stand alone.
    ``namer(changes, before, after)`` gets the full feature values by name as well;
    ``about``, called the same way, gives the objects the concept is about (the view's).
    """
    index = {n: i for i, n in enumerate(feature_names)}
    grouped = {n for group in groups for n in group}
    units = [tuple(g) for g in groups] + [(n,) for n in feature_names if n not in grouped]
    weight_before = np.array([sum(importance_before[index[n]] for n in u) for u in units])
    weight_after = np.array([sum(importance_after[index[n]] for n in u) for u in units])
    important = ((weight_before > alpha * weight_before.max())
                 | (weight_after > alpha * weight_after.max()))
    chosen = {n for unit, keep in zip(units, important)
              if keep and any(before[index[n]] != after[index[n]] for n in unit)
              for n in unit}
    changes = tuple((n, float(b), float(a)) for n, b, a in zip(feature_names, before, after)
                    if n in chosen)
    named_before = dict(zip(feature_names, map(float, before)))
    named_after = dict(zip(feature_names, map(float, after)))
    objects = None if about is None else about(changes, named_before, named_after)
    return ActionConcept(changes, namer(changes, named_before, named_after), objects)
