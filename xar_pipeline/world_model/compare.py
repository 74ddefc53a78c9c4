"""Where two world models disagree about what an action does."""

from __future__ import annotations

from dataclasses import dataclass

from xar_pipeline.types import State, WorldModel


@dataclass(frozen=True)
class WorldModelDifference:
    """In ``state``, ``action`` leads to ``only_in_first`` in one model and ``only_in_second``
    in the other. An empty side with nothing in common means that model never saw the action
    taken in that state."""

    state: State
    action: str
    only_in_first: tuple[State, ...]
    only_in_second: tuple[State, ...]

    def to_dict(self) -> dict:
        return {"state": list(self.state), "action": self.action,
                "only_in_first": [list(s) for s in self.only_in_first],
                "only_in_second": [list(s) for s in self.only_in_second]}


def _outcomes(graph: WorldModel) -> dict[tuple[State, str], set[State]]:
    out: dict[tuple[State, str], set[State]] = {}
    for state, next_state, action in graph.edges(keys=True):
        out.setdefault((state, action), set()).add(next_state)
    return out


def compare_world_models(first: WorldModel, second: WorldModel) -> list[WorldModelDifference]:
    """Every (state, action) whose set of next states differs between the two models.

    Probabilities are not compared: a learned model estimates them, an ideal one knows them;
    what matters for an explanation is which transitions each model holds possible.
    The list is sorted by state, then action.
    """
    a, b = _outcomes(first), _outcomes(second)
    differences = []
    for key in sorted(a.keys() | b.keys()):
        left, right = a.get(key, set()), b.get(key, set())
        if left != right:
            differences.append(WorldModelDifference(
                key[0], key[1], tuple(sorted(left - right)), tuple(sorted(right - left))))
    return differences
