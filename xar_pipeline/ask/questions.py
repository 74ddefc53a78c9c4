"""A person's question about the key/door robot: why it does an action in a state, why it
does not, or why one rather than another.

    why not left at (2,3) facing east?           the user expected left there
    why forward at (1,2) facing south with the key?
    why right rather than forward at (1,3) facing north, door open?

The state part is the query grammar of the study's manifests
(:func:`~xar_pipeline.user_model.cav.parse_query`): ``at (x,y)``, ``facing`` a direction
(default east), ``with the key``, ``door open``. A "why not A" says the user expected ``A``
there, and so does the ``B`` of "why A rather than B": both are queries the user-model
estimate learns from. A plain "why A" says nothing of the user's map.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from xar_pipeline.envs.keydoor import ACTION_NAMES, DIRECTION_NAMES, KeyDoorLayout
from xar_pipeline.errors import QueryError, XarError, short_text, shown
from xar_pipeline.types import State
from xar_pipeline.user_model.cav import MAX_QUERY_LENGTH, Query, parse_query

KINDS = ("why", "why_not")
EXAMPLES = ("'why not left at (2,3) facing east?', 'why forward at (1,2) facing south with the "
            "key?', 'why right rather than forward at (1,3) facing north?'")

_QUESTION = re.compile(
    r"^\s*why\s+(?P<not>not\s+)?(?P<action>[a-z_]+)"
    r"(?:\s+(?:rather\s+than|instead\s+of)\s+(?P<other>[a-z_]+))?\s+(?P<where>at\b.*)$",
    re.IGNORECASE | re.DOTALL)


class AskError(XarError):
    """A question the robot cannot answer, or a run folder it cannot answer from."""


@dataclass(frozen=True)
class Question:
    """``kind`` "why" or "why_not" of ``action`` in ``state``; ``rather_than`` the action the
    user expected instead, for a "why A rather than B"."""

    kind: str
    state: State
    action: str
    rather_than: str | None = None

    @property
    def expected(self) -> Query | None:
        """What the user expected the robot to do, if the question says: the query the user
        model learns from."""
        if self.kind == "why_not":
            return Query(self.state, self.action)
        return Query(self.state, self.rather_than) if self.rather_than else None

    @property
    def text(self) -> str:
        x, y, d, key, door = self.state
        return question_text(self.kind, self.action, x, y, DIRECTION_NAMES[d], bool(key),
                             bool(door), self.rather_than)


def parse_question(text: str, room: KeyDoorLayout) -> Question:
    """Read ``text`` (see the module docstring); a question that is malformed, names an
    action that does not exist or a state that cannot occur in ``room`` is an
    :class:`AskError` saying so."""
    short_text(text, "question", MAX_QUERY_LENGTH, f"e.g. {EXAMPLES}", AskError)
    match = _QUESTION.match(text)
    if not match:
        raise AskError(f"question {text!r}: expected a why or why-not question, e.g. {EXAMPLES}")
    if match["not"] and match["other"]:
        raise AskError(f"question {text!r}: 'why not A rather than B' asks two things; ask "
                       "'why not A ...?' or 'why B rather than A ...?'")
    try:
        query = parse_query(f"{match['action']} {match['where']}", room)
    except QueryError as exc:
        raise AskError(f"question {text!r}: {exc}") from None
    other = match["other"].lower() if match["other"] else None
    if other is not None and other not in ACTION_NAMES:
        raise AskError(f"question {text!r}: action {other!r} does not exist; allowed: "
                       f"{', '.join(ACTION_NAMES)}")
    if other == query.action:
        raise AskError(f"question {text!r}: asks why {other} rather than itself")
    return Question("why_not" if match["not"] else "why", query.state, query.action, other)


def question_text(kind: str, action: str, x: int, y: int, direction: str, key: bool = False,
                  door_open: bool = False, rather_than: str | None = None) -> str:
    """The text of a question given by its parts (the ask page's controls)."""
    if kind not in KINDS:
        raise AskError(f"kind: got {shown(kind)}; allowed: {', '.join(KINDS)}")
    if kind == "why_not" and rather_than:
        raise AskError("rather_than: only with kind 'why' ('why A rather than B?')")
    head = f"why not {action}" if kind == "why_not" else f"why {action}"
    if rather_than:
        head += f" rather than {rather_than}"
    extras = [part for part, on in (("with the key", key), ("door open", door_open)) if on]
    return f"{head} at ({x},{y}) facing {direction}{' ' + ', '.join(extras) if extras else ''}?"

