"""Every condition's explanation of one scenario (:func:`explain_scenario`, the stage's
entry), what each scene's panel marks (:func:`scene_marks`) and the objects a user's map and
the agent's model place differently (:func:`object_differences`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping, Protocol, Sequence

from xar_pipeline.envs.grid import ahead_of, cell_at_offset
from xar_pipeline.present.conditions import ACTED_ON, Choice, Edge, ModelView, choose_scenes
from xar_pipeline.types import ActionConcept, Explanation, Scene


class Depiction(Protocol):
    """How a world's room is drawn in a panel and its scenes said in a sentence (the world
    gives it: :class:`~xar_pipeline.world.World`)."""

    def panel_grid(self, room: Any, state: tuple, shown: set[tuple[str, str]]) -> Any:
        """The MiniGrid ``Grid`` a panel of ``state`` draws, with only the ``shown``
        ``(kind, colour)`` objects (:func:`~xar_pipeline.present.panels.shown_objects`)."""
        ...

    def scene_phrase(self, scene: Scene, room: Any, locations: Mapping[str, tuple[int, int]],
                     take: str = "get") -> str:
        """One scene as a sentence says it: "get the key at location B"."""
        ...


def explain_scenario(scenes: Sequence[Scene], room, learned: ModelView, ideal: ModelView,
                     user: ModelView | None, locations: Mapping[str, tuple[int, int]],
                     folder: Path, seed: int, moved: Sequence[ObjectAt] | None = None, *,
                     depiction: Depiction) -> dict[str, tuple[Explanation, Choice]]:
    """Every condition's explanation of one scenario: its scenes, its sentence, its panels
    (``folder/<condition>_<n>.png``), and the choice behind it; ``depiction`` draws the
    room and says its scenes.

    Panels mark where each scene's change is possible in the agent's learned world model,
    the robot's own recognition of the room. Where a condition's scene differs for the user,
    its first panel crosses, and its sentence names, the objects the user's map implies that
    the condition's model of the room does not (and says where the model has one the user
    does not expect). ``moved``: where the user's map and the room are known to differ,
    ``(believed, actual)``, the object the user believes elsewhere at each of its cells (or
    ``()``: the user holds the room as it is); a scene about that kind of object that differs
    names them. None: found from the realizations, as for the key/door room, whose objects
    never move. In a MiniGrid room a key can be dropped anywhere, so every model's
    realizations of "pick up the key" cover cells no map starts a key on.
    """
    from xar_pipeline.present.panels import (  # MiniGrid rendering, only when drawing
        render_strip,
        shown_objects,
    )
    from xar_pipeline.present.verbal import explain_choice

    by_step = {s.step: s for s in scenes}
    models = {"learned": learned, "ideal": ideal}
    explanations = {}
    for condition, choice in choose_scenes(scenes, learned, ideal, user, seed).items():
        shown = [by_step[step] for step in choice.steps]
        possible = [scene_marks(s, learned)[1] for s in shown]
        differs = bool(choice.missing or choice.unexpected)
        if moved is None:
            denied, revealed = (object_differences(shown[0].concept, choice,
                                                   models[choice.model], user)
                                if differs else ((), ()))
        else:
            about = {kind for kind, _ in shown_objects(shown[0])} if shown else set()
            known = differs and moved and moved[0][0] in about
            denied, revealed = ([moved[0]], [moved[1]]) if known else ((), ())
        crossed = tuple(cell for _, cell in denied)
        panels = render_strip(room, shown, possible, crossed, folder, condition,
                              depiction.panel_grid)
        text = explain_choice(choice, scenes, room, locations, denied, revealed,
                              say=depiction.scene_phrase)
        explanations[condition] = (
            Explanation(condition, tuple(shown), text, tuple(panels), crossed), choice)
    return explanations


def scene_marks(scene: Scene, learned: ModelView) -> tuple[ActionConcept | None, frozenset]:
    """What the panel of ``scene`` tints: the moves realizing its concept in the robot's
    learned model, or, where none does, the step's own outcomes as plain moves (concept
    None). Simulated observers read panels through this too."""
    concept = scene.concept
    realized = learned.realizations(concept)
    if realized:
        return concept, realized
    return None, learned.outcomes(scene.transition.state, scene.transition.action)


#: (object, cell): "a key at (1, 4)"
ObjectAt = tuple[str, tuple[int, int]]


def object_cells(edges: Iterable[Edge], concept: ActionConcept) -> set[ObjectAt]:
    """Where the objects of a concept lie, as each edge realizing it implies: an object the
    concept places (its offset from the agent before the step, as the view found it) lies at
    that offset from the edge's state; where the concept places none, taking a key or
    opening a door puts it in the cell ahead."""
    placed = [obj for obj in concept.objects or () if obj.offset is not None]
    cells = set()
    for state, action, _ in edges:
        for obj in placed:
            cells.add((obj.kind, cell_at_offset(state, *obj.offset)))
        if not placed and action in ACTED_ON:
            cells.add((ACTED_ON[action], ahead_of(state)))
    return cells


def object_differences(concept: ActionConcept, choice: Choice, agent: ModelView,
                       user: ModelView) -> tuple[list[ObjectAt], list[ObjectAt]]:
    """``(denied, revealed)``: objects the user's realizations of the scene imply and the
    agent's model (the one the condition compared) knows nowhere there, and the reverse."""
    mine = object_cells(agent.realizations(concept), concept)
    theirs = object_cells(user.realizations(concept), concept)
    denied = object_cells(choice.missing, concept) - mine
    revealed = object_cells(choice.unexpected, concept) - theirs
    return sorted(denied), sorted(revealed)
