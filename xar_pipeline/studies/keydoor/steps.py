"""The kinds of step of a key/door plan: what its explanations should find important (the key,
the door, the goal) and the moves that lead to them. The robustness benchmark and the sweep's
figures count them."""

from __future__ import annotations

from typing import Sequence

#: the kinds of step of a plan (:func:`step_kinds`): what the explanations should find important
#: (the key, the door, the goal) and the moves that lead to them
STEP_KINDS = ("key", "door", "goal", "plain before key", "other")
PLAIN_MOVES = ("forward", "left", "right")


def step_kinds(transitions: Sequence) -> list[str]:
    """The kind of each step of a plan (each with ``state``, ``action`` (a name),
    ``next_state``, ``terminated``), one of :data:`STEP_KINDS`: the step that takes the first
    key, the one that opens the door, the one that reaches the goal, a plain move before the
    key step, or another."""
    key_step = next((t for t, tr in enumerate(transitions)
                     if tr.state[3] == 0 and tr.next_state[3] > 0), len(transitions))

    def kind(t: int, tr) -> str:
        if t == key_step:
            return "key"
        if tr.state[4] == 0 and tr.next_state[4] == 1:
            return "door"
        if tr.terminated:
            return "goal"
        return "plain before key" if t < key_step and tr.action in PLAIN_MOVES else "other"

    return [kind(t, tr) for t, tr in enumerate(transitions)]
