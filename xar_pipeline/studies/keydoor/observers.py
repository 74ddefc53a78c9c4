"""The key/door room's question 1 (§IV-B) as simulated observers answer it, on the shared
machinery of :mod:`xar_pipeline.evaluation.question`.

- :func:`candidate_rooms` — the rooms a participant chooses among: the robot's room first
  (the right answer), the user's maps, then other rooms of the scenario's family;
  :func:`candidate_maps` — their world models, each edge listing the shown concepts it
  realizes in that room.
- :func:`study_scenario` — one scenario of ``results.json`` (its scenes and the six
  conditions' choices) as a :class:`~xar_pipeline.evaluation.StudyScenario`.
- :func:`panel_facts` — what each panel of an explanation tells, as
  :func:`xar_pipeline.present.panels.render_strip` draws it. A panel is about one action
  concept ("take the key", "turn toward the key"): its tinted cells are the moves that realize
  the concept in the robot's model; a cell it crosses (first panel only) has no key or door,
  where the user's map has one. A panel without a concept shows its step's outcomes as plain
  moves.

What a move *means* depends on the room: turning left at (2, 3) "turns toward the key" only
where the key lies that way. So a concept fact is checked in each candidate map with that
map's own subjective view (:class:`~xar_pipeline.envs.keydoor.KeyDoorView`), as
:meth:`~xar_pipeline.present.ModelView.realizations` finds them.

A picture shows where the agent is, which way it faces, whether it holds a key and whether the
door is open, but not *which* of two keys it holds. The abstract state numbers the key taken
(``key_taken = i + 1``), so the same move reads ``key_taken = 1`` in a one-key room and
``2`` in a two-key room whose other key sorts first; maps and facts are therefore compared in
:func:`observed_state`, with ``key_taken`` reduced to holding or not. Without it, any scene
after taking the key would rule out every two-key map, which no person could tell from the
pictures.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Iterable, Sequence

from xar_pipeline.envs.grid import ahead_of
from xar_pipeline.envs.keydoor import KeyDoorDynamics, KeyDoorLayout
from xar_pipeline.evaluation import question
from xar_pipeline.evaluation.observers import Fact, StudyScenario
from xar_pipeline.present.conditions import Edge, ModelView
from xar_pipeline.types import ActionConcept, State, WorldModel
from xar_pipeline.user_model.candidates import candidate_layouts
from xar_pipeline.views.keydoor import KeyDoorView
from xar_pipeline.world_model import enumerate_world_model

if TYPE_CHECKING:
    from xar_pipeline.importance import SubjectiveView
    from xar_pipeline.scenario.results import ScenarioResult


def observed_state(state: State) -> State:
    """``(x, y, direction, holding a key 0/1, door open 0/1)``: a state as a picture shows it."""
    x, y, direction, key_taken, door_open = state
    return (x, y, direction, int(key_taken > 0), door_open)


def observed_map(graph: WorldModel, concepts: dict[Edge, set] | None = None) -> WorldModel:
    """``graph`` in :func:`observed_state`\\ s, each edge with the ``concepts`` it realizes."""
    return question.observed_map(graph, concepts, observed_state)


def candidate_rooms(room: KeyDoorLayout, family: str, believed: Sequence[KeyDoorLayout] = (),
                    n_maps: int = 4) -> list[KeyDoorLayout]:
    """The ``n_maps`` rooms a question 1 offers, each once, without agent start: ``room`` (the
    right answer), then those in ``believed``, then the other rooms of ``family``."""
    rooms: dict[str, KeyDoorLayout] = {}
    for layout in (room, *believed, *candidate_layouts(room, family)):
        rooms.setdefault(layout.room.layout_id, layout.room)
    return list(rooms.values())[:n_maps]


def candidate_maps(room: KeyDoorLayout, family: str, believed: Sequence[KeyDoorLayout] = (),
                   concepts: Iterable[ActionConcept] = (), n_maps: int = 4,
                   view_of: Callable[[KeyDoorLayout], SubjectiveView] = KeyDoorView
                   ) -> dict[str, WorldModel]:
    """The ``n_maps`` maps of a question 1, by layout id: observed ideal world models whose
    edges list which of ``concepts`` (those the explanations show) they realize there.

    The robot's ``room`` (the scenario's layout; its agent start, if any, rules out
    alternatives with a key there) comes first: it is the right answer. Then the rooms in
    ``believed`` (the user's map, the user model's estimate), then the other rooms of
    ``family`` in :func:`~xar_pipeline.user_model.candidate_layouts`' order, until there are
    ``n_maps``. ``view_of(room)`` is how the agent sees a room (the concepts are in its
    features: the symbolic view or the egocentric one).
    """
    concepts = list(concepts)
    maps = {}
    for layout in candidate_rooms(room, family, believed, n_maps):
        graph = enumerate_world_model(KeyDoorDynamics(layout))
        view = view_of(layout)
        maps[layout.layout_id] = question.realized_map(
            graph, ModelView.seen(graph, view), concepts, observed_state)
    return maps


def panel_facts(panels: Sequence[tuple[ActionConcept | None, Iterable[Edge]]],
                impossible: Iterable[Edge] = ()) -> list[list[Fact]]:
    """The facts of each panel ``(concept, edges)``, in observed states
    (:func:`xar_pipeline.evaluation.question.panel_facts`); ``impossible``: the raw moves a
    cross denies."""
    return question.panel_facts(panels, question.observed_edges(impossible, observed_state),
                                observed_state)


def crossed_edges(user_room: KeyDoorLayout, crossed: Iterable[tuple[int, int]]) -> set[Edge]:
    """What a red cross at a cell denies: taking a key there or opening a door there, as the
    moves that would do it in ``user_room`` (the map the cross answers)."""
    cells = {tuple(c) for c in crossed}
    return {(s, a, t) for s, t, a in enumerate_world_model(KeyDoorDynamics(user_room))
            .edges(keys=True) if a in ("pickup", "open") and s != t and ahead_of(s) in cells}


def study_scenario(scenario: ScenarioResult, learned: ModelView, n_maps: int = 4,
                   view_of: Callable[[KeyDoorLayout], SubjectiveView] = KeyDoorView
                   ) -> StudyScenario | None:
    """One scenario of the key/door study as question 1 asks it, or None without a user model
    or conditions: :func:`candidate_maps` of the scenario's room, with the user's map and the
    estimate first after it, and each condition's facts (``learned``: the robot's learned
    model of the room, :func:`~xar_pipeline.evaluation.question.question_scenario`)."""
    user = scenario.user_model
    if not user:
        return None
    room = scenario.layout.room
    return question.question_scenario(
        scenario, learned,
        lambda cells: question.observed_edges(crossed_edges(user.estimate.room, cells),
                                              observed_state),
        lambda concepts: candidate_maps(scenario.layout, user.family,
                                        [user.true, user.estimate.room], concepts, n_maps,
                                        view_of),
        room.layout_id, observed_state)
