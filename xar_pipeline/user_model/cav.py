"""Queries, the concept they express, and its concept activation vector (TCAV style).

A query says "action a should be chosen in state s" (§IV-B step 2). Its concept: the
candidate world models in which ``a`` is an optimal first action at ``s`` (by planning on that
candidate), against those in which it is not. The CAV is the unit normal of a linear
classifier separating the two groups in the embedding space.

A user who holds candidate ``c`` and asks about the agent's room asks about an action that is
optimal in ``c`` but not in the agent's room: a *discriminating* query of ``c``
(:func:`discriminating_queries`); how many ``c`` has is what the posterior estimate weighs.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from xar_pipeline.envs.grid import DIRECTION_NAMES
from xar_pipeline.envs.keydoor import (
    ACTION_NAMES,
    KeyDoorDynamics,
    KeyDoorLayout,
    cell_at,
    transition,
)
from xar_pipeline.errors import QueryError, short_text, shown
from xar_pipeline.types import State
from xar_pipeline.world_model import enumerate_world_model, steps_to_end


@dataclass(frozen=True)
class Query:
    """"``action`` should be chosen in ``state``"."""

    state: State
    action: str

    def to_dict(self) -> dict:
        return {"state": list(self.state), "action": self.action}


#: A query longer than this is refused before it is matched: a real one is about 60 characters.
MAX_QUERY_LENGTH = 200
#: Digits allowed in a coordinate (a room is at most 32 cells wide); checked before int(), which
#: refuses more than 4,300 digits with a ValueError.
MAX_COORDINATE_DIGITS = 3

_TEXT = re.compile(
    r"^\s*(?:why\s+not\s+)?(?P<action>\w+)\s+at\s+"
    r"\(\s*(?P<x>-?[0-9]+)\s*,\s*(?P<y>-?[0-9]+)\s*\)"
    r"(?:\s*,?\s*facing\s+(?P<dir>\w+))?"
    r"(?P<rest>(?:\s*,?\s*(?:with\s+the\s+key|door\s+open))*)\s*\??\s*$", re.IGNORECASE)


def parse_query(text: str, layout: KeyDoorLayout) -> Query:
    """Read a short text query, e.g. ``"why not left at (1,3) facing east?"``.

    Optional words: ``with the key`` (key 1 held), ``door open``. The query is checked against
    ``layout`` (:func:`check_query`). Any text is safe to pass: a wrong one, an overlong one
    (over :data:`MAX_QUERY_LENGTH` characters) or one with an overlong number raises
    :class:`QueryError`.
    """
    short_text(text, "query", MAX_QUERY_LENGTH,
               "a text such as 'why not left at (1,3) facing east?'", QueryError)
    match = _TEXT.match(text)
    if not match:
        raise QueryError(f"query {text!r}: expected e.g. 'why not left at (1,3) facing east "
                         "with the key, door open?' (the last three parts optional; actions: "
                         f"{', '.join(ACTION_NAMES)}; directions: {', '.join(DIRECTION_NAMES)})")
    direction = (match["dir"] or "east").lower()
    if direction not in DIRECTION_NAMES:
        raise QueryError(f"query {text!r}: direction {direction!r} is not one of "
                         f"{', '.join(DIRECTION_NAMES)}")
    for axis in ("x", "y"):
        if len(match[axis].lstrip("-")) > MAX_COORDINATE_DIGITS:
            raise QueryError(f"query {shown(text)}: {axis} = {shown(match[axis])} has "
                             f"{len(match[axis].lstrip('-'))} digits; allowed: a cell of the "
                             f"{layout.size}x{layout.size} grid, 0..{layout.size - 1}")
    rest = " ".join(match["rest"].lower().split())
    state = (int(match["x"]), int(match["y"]), DIRECTION_NAMES.index(direction),
             1 if "with the key" in rest else 0, 1 if "door open" in rest else 0)
    return check_query(Query(state, match["action"].lower()), layout)


def check_query(query: Query, layout: KeyDoorLayout) -> Query:
    """Return ``query`` or raise :class:`QueryError` naming what is wrong with it."""
    if query.action not in ACTION_NAMES:
        raise QueryError(f"query action {query.action!r} does not exist; allowed: "
                         f"{', '.join(ACTION_NAMES)}")
    x, y, d, key_taken, door_open = query.state
    if not (0 <= x < layout.size and 0 <= y < layout.size):
        raise QueryError(f"query state ({x},{y}) is off the {layout.size}x{layout.size} grid")
    where = cell_at(layout, query.state, x, y)
    if where in ("wall", "door", "key", "goal"):
        raise QueryError(f"query state ({x},{y}) is on a {where} cell; the agent can stand on "
                         "free floor only (or in the open door)")
    if (d not in range(4) or key_taken not in range(len(layout.keys) + 1)
            or door_open not in (0, 1) or query.state not in distances_to_goal(layout)):
        raise QueryError(f"query state {list(query.state)} cannot occur in this room (say, right "
                         "of a closed door, or the door open without a key)")
    return query


def optimal_first_actions(layout: KeyDoorLayout, state: State) -> set[str]:
    """The actions that start a shortest way to the goal from ``state`` in ``layout``;
    empty if ``state`` is not a state of that layout or the goal cannot be reached."""
    return set(optimal_actions(layout).get(state, ()))


_OPTIMAL: dict[KeyDoorLayout, dict[State, frozenset[str]]] = {}


def optimal_actions(layout: KeyDoorLayout) -> dict[State, frozenset[str]]:
    """:func:`optimal_first_actions` of every state from which ``layout``'s goal can be
    reached, computed once per layout (the likelihoods ask for every state of every
    candidate)."""
    if layout not in _OPTIMAL:
        distance = distances_to_goal(layout)
        table = {}
        for state in distance:
            steps = {}
            for a, name in enumerate(ACTION_NAMES):
                nxt, reached = transition(layout, state, a)
                steps[name] = 1 if reached else 1 + distance.get(nxt, np.inf)
            shortest = min(steps.values())
            table[state] = frozenset(name for name, n in steps.items()
                                     if n == shortest and np.isfinite(n))
        _OPTIMAL[layout] = table
    return _OPTIMAL[layout]


def discriminating_queries(true: KeyDoorLayout, own: KeyDoorLayout) -> list[Query]:
    """The queries a user who holds ``true`` would ask about the agent's room ``own``: a state
    of both and an action optimal there in ``true`` but not in ``own``; sorted."""
    mine, theirs = optimal_actions(own), optimal_actions(true)
    return [Query(s, a) for s in sorted(theirs.keys() & mine.keys())
            for a in sorted(theirs[s] - mine[s])]


_DISTANCES: dict[KeyDoorLayout, dict[State, int]] = {}


def distances_to_goal(layout: KeyDoorLayout) -> dict[State, int]:
    """Steps to the goal from every state of ``layout`` (reverse breadth-first search)."""
    if layout not in _DISTANCES:
        graph = enumerate_world_model(KeyDoorDynamics(layout.room))
        _DISTANCES[layout] = steps_to_end(graph, lambda data: data["terminated"])
    return _DISTANCES[layout]


def query_labels(candidates: list[KeyDoorLayout], query: Query) -> np.ndarray:
    """For each candidate, whether the query's action is optimal at its state there."""
    return np.array([query.action in optimal_first_actions(c, query.state) for c in candidates])


def concept_activation_vector(embeddings: np.ndarray, labels: np.ndarray,
                              seed: int = 0) -> np.ndarray:
    """Unit normal of a logistic-regression boundary between candidates with and without the
    concept, pointing toward those with it. All alike: no direction (zeros)."""
    if labels.all() or not labels.any():
        return np.zeros(embeddings.shape[1])
    from sklearn.linear_model import LogisticRegression  # here: `xar validate` parses queries

    classifier = LogisticRegression(C=1.0, max_iter=1000, random_state=seed)
    classifier.fit(embeddings, labels.astype(int))
    normal = classifier.coef_[0]
    return normal / np.linalg.norm(normal)
