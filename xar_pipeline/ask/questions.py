"""A person's question about the robot: why it does an action in a state, why it does not, or
why one rather than another.

    why not left at (2,3) facing east?           the user expected left there
    why forward at (1,2) facing south with the key?
    why right rather than forward at (1,3) facing north, door open?

The state part is the query grammar of the world's manifests (``world.parse_query``): for the
key/door room ``at (x,y)``, ``facing`` a direction (default east), ``with the key``, ``door
open`` (:func:`~xar_pipeline.user_model.cav.parse_query`); for a MiniGrid env ``carrying the
yellow key``, ``with the yellow door open`` (:func:`~xar_pipeline.user_model.minigrid.
parse_minigrid_query`). A "why not A" says the user expected ``A``
there, and so does the ``B`` of "why A rather than B": both are queries the user-model
estimate learns from. A plain "why A" says nothing of the user's map.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from xar_pipeline.errors import QueryError, XarError, short_text, shown
from xar_pipeline.types import State
from xar_pipeline.user_model.cav import MAX_QUERY_LENGTH, Query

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
    #: the state in the world's words ("at (1,2) facing south with the key")
    where: str = ""

    @property
    def expected(self) -> Query | None:
        """What the user expected the robot to do, if the question says: the query the user
        model learns from."""
        if self.kind == "why_not":
            return Query(self.state, self.action)
        return Query(self.state, self.rather_than) if self.rather_than else None

    @property
    def text(self) -> str:
        return question_text(self.kind, self.action, self.where, self.rather_than)


def parse_question(text: str, room, world) -> Question:
    """Read ``text`` (see the module docstring) in ``world``'s grammar; a question that is
    malformed, names an action that does not exist or a state that cannot occur in ``room``
    is an :class:`AskError` saying so."""
    short_text(text, "question", MAX_QUERY_LENGTH, f"e.g. {EXAMPLES}", AskError)
    match = _QUESTION.match(text)
    if not match:
        raise AskError(f"question {text!r}: expected a why or why-not question, e.g. {EXAMPLES}")
    if match["not"] and match["other"]:
        raise AskError(f"question {text!r}: 'why not A rather than B' asks two things; ask "
                       "'why not A ...?' or 'why B rather than A ...?'")
    try:
        query = world.parse_query(f"{match['action']} {match['where']}", room)
    except QueryError as exc:
        raise AskError(f"question {text!r}: {exc}") from None
    other = match["other"].lower() if match["other"] else None
    actions = world.action_names
    if other is not None and other not in actions:
        raise AskError(f"question {text!r}: action {other!r} does not exist; allowed: "
                       f"{', '.join(actions)}")
    if other == query.action:
        raise AskError(f"question {text!r}: asks why {other} rather than itself")
    return Question("why_not" if match["not"] else "why", query.state, query.action, other,
                    world.state_words(room, query.state))


def question_text(kind: str, action: str, where: str, rather_than: str | None = None) -> str:
    """The text of a question given by its parts: ``where`` is the state in the world's
    words (``world.state_words``, ``world.form_words`` of the ask page's controls)."""
    if kind not in KINDS:
        raise AskError(f"kind: got {shown(kind)}; allowed: {', '.join(KINDS)}")
    if kind == "why_not" and rather_than:
        raise AskError("rather_than: only with kind 'why' ('why A rather than B?')")
    head = f"why not {action}" if kind == "why_not" else f"why {action}"
    if rather_than:
        head += f" rather than {rather_than}"
    return f"{head} {where}?"

