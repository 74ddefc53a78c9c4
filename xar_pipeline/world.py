"""The world seam: what a world gives the scenario pipeline (:mod:`xar_pipeline.scenario`).

A *world* is a task the robot acts in and xar explains: the paper's key/door room
(:mod:`xar_pipeline.studies.keydoor.world`) and any MiniGrid env
(:mod:`xar_pipeline.studies.minigrid.world`) implement :class:`World`. The scenario pipeline,
its result types, the report, ``xar ask``, ``xar study`` and the simulated observers know a
world only through this protocol, so a new world (a continuous room abstracted into a graph,
say) joins by implementing it and registering its study (:mod:`xar_pipeline.run.registry`),
never by copying a study.

The protocol groups what a world gives into the stages that use it:

- rooms by id: a scenario's :class:`Layout` (a room with the agent's start) and the split of
  layouts into trained-on and held-out ones;
- the env, for training and evaluation: PPO's vec env, side-by-side rollouts, the spaces;
- dynamics, for the ideal and the learned world models: ``dynamics`` enumerates, and
  ``state_label`` names states in the saved graphs;
- the view SHAP explains (``view``: features and how its concepts are named) and the reward
  the importance stage scores plans by (``rewards``);
- the candidate user maps and the query grammar (``parse_query``, ``user_maps``);
- the panels (``render_room``) and the words of its sentences (``action_words``,
  ``state_words``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Protocol, Sequence, runtime_checkable

from xar_pipeline.types import State, WorldModel

if TYPE_CHECKING:  # the stages' types; this module stays importable without them
    from xar_pipeline.evaluation.observers import StudyScenario
    from xar_pipeline.importance.config import RewardModel, SubjectiveView
    from xar_pipeline.present.conditions import ModelView
    from xar_pipeline.user_model.cav import Query
    from xar_pipeline.user_model.config import UserModelEstimate


class Room(Protocol):
    """A room: its world model's key in the run folder is ``layout_id``."""

    @property
    def layout_id(self) -> str: ...


class Layout(Protocol):
    """A room with the agent's start; ``room`` is the room alone."""

    @property
    def layout_id(self) -> str: ...

    @property
    def room(self) -> Any: ...

    def start_states(self) -> list[State]: ...

    def to_dict(self) -> dict[str, Any]: ...


class UserMap(Protocol):
    """One candidate of the user's map (the robot's own room, or one that differs from it)."""

    def to_dict(self) -> dict[str, Any]: ...

    def describe(self) -> str:
        """The map in a few words, for the report and the terminal."""
        ...


class UserMaps(Protocol):
    """The candidate maps of one scenario, embedded once: ``estimate`` may be called for one
    query set (a run) or many (``xar ask``, question after question)."""

    family: str
    candidates: Sequence[UserMap]

    def estimate(self, queries: Sequence[Query]) -> UserModelEstimate: ...

    def view(self, index: int) -> ModelView:
        """Candidate ``index``'s ideal world model, its states seen as the agent sees them."""
        ...

    def moved(self, index: int) -> list[tuple[str, tuple[int, int]]] | None:
        """Where candidate ``index`` and the robot's room are known to differ, ``[believed,
        actual]`` (see :func:`xar_pipeline.present.explain.explain_scenario`), or None where
        the present stage finds it from the maps' realizations."""
        ...


@runtime_checkable
class World(Protocol):
    """Everything the scenario pipeline asks of one world under one manifest.

    A *layout* is a scenario's room with the agent's start; a *room* (``room(layout)``) is
    what world models are of, and has a ``layout_id`` (the key of its world models in the run
    folder) and ``start_states()``.
    """

    #: the manifest's ``env.id``
    study: str
    #: the agent's actions, by index
    action_names: tuple[str, ...]

    # -- rooms --------------------------------------------------------------------------------
    def scenario_layout(self, scenario: Any) -> Layout:
        """The scenario's room with the agent at its query state."""
        ...

    def room(self, layout: Layout) -> Room:
        """What the layout's world models are of (the key/door room without the agent's
        start; a MiniGrid layout with its pose, restored in MiniGrid)."""
        ...

    def layout_of(self, room: Room) -> Layout:
        """The layout the env resets to for ``room`` (``make_env([layout_of(room)])``)."""
        ...

    def start_state(self, layout: Layout) -> State:
        """The layout's query state, where its plan starts."""
        ...

    def split(self, seed: int) -> tuple[list, list]:
        """The layouts trained on (the scenarios' always among them) and those held out."""
        ...

    # -- the env, for training and evaluation --------------------------------------------------
    def make_env(self, layouts: Sequence) -> Any:
        """A gymnasium env drawing one of ``layouts`` at each reset."""
        ...

    def make_vec_env(self, layouts: Sequence, n_envs: int) -> Any:
        """PPO's training env: ``n_envs`` copies recording every transition (``.experience``)."""
        ...

    def make_rollouts(self, layouts: Sequence, n: int) -> Any:
        """``n`` episodes side by side (:class:`~xar_pipeline.agents.evaluate.Rollouts`)."""
        ...

    def spaces(self) -> tuple[Any, Any]:
        """The observation and action spaces a policy of this world has."""
        ...

    def curriculum(self) -> list[tuple[str, World]]:
        """Easier worlds PPO learns first, in order, each by name, with this world's spaces
        (MiniGrid's smaller rooms of the same task); none for most worlds."""
        ...

    # -- dynamics, for the world models --------------------------------------------------------
    def dynamics(self, room: Room) -> Any:
        """The layout's deterministic dynamics, for breadth-first enumeration and Monte Carlo
        checks (:class:`~xar_pipeline.world_model.enumerate.Dynamics`)."""
        ...

    def ideal_world_model(self, room: Room) -> WorldModel:
        """Every state reachable from the layout's start, with labelled states."""
        ...

    def state_label(self, room: Room) -> Callable[[State], str]:
        """How the saved graphs name a state of ``room``."""
        ...

    # -- the view SHAP explains, and the reward importance weighs ------------------------------
    def view(self, room: Room) -> SubjectiveView:
        """The layout's states as the policy sees them, and how its concepts are named."""
        ...

    def rewards(self, room: Room) -> RewardModel:
        """The reward of world-model edges the importance stage scores plans by."""
        ...

    # -- the user's map ------------------------------------------------------------------------
    def parse_query(self, text: str, room: Room) -> Query:
        """A query in this world's grammar ("why not left at (1,3) facing east?")."""
        ...

    def user_maps(self, scenario: Any, room: Room, learned: WorldModel, seed: int
                  ) -> UserMaps:
        """The candidate maps of the scenario's user (its family), ready to estimate."""
        ...

    def true_map(self, scenario: Any) -> UserMap:
        """The map the scenario's user really holds (the manifest says)."""
        ...

    def read_map(self, data: dict[str, Any] | None) -> UserMap | None:
        """The map :meth:`UserMap.to_dict` wrote (results.json)."""
        ...

    def read_layout(self, data: dict[str, Any]) -> Layout:
        """The layout :meth:`Layout.to_dict` wrote (results.json)."""
        ...

    def map_id(self, user_map: UserMap) -> str:
        """A file-name-safe name of a map (a study's map images, the observers' answers)."""
        ...

    def map_room(self, layout: Layout, user_map: UserMap | None) -> Any:
        """The layout's room as ``user_map`` has it, the agent at its start."""
        ...

    # -- panels and words ---------------------------------------------------------------------
    def render_room(self, layout: Layout, path: Path, user_map: UserMap | None = None,
                    coordinates: bool = False) -> Path:
        """A PNG of the layout at its start (as ``user_map`` has it, if given)."""
        ...

    def panel_grid(self, room: Any, state: State, shown: set[tuple[str, str]]) -> Any:
        """The MiniGrid ``Grid`` a panel of ``state`` draws, with only the ``shown`` objects
        (:class:`~xar_pipeline.present.explain.Depiction`)."""
        ...

    def scene_phrase(self, scene: Any, room: Any, locations: dict, take: str = "get") -> str:
        """One scene as a sentence says it: "get the key at location B"."""
        ...

    def action_words(self, room: Any, state: State, action: str) -> str:
        """``action`` in ``state`` as a sentence says it ("pick up the key", "turn left")."""
        ...

    def futile(self, room: Any, state: State, action: str) -> str | None:
        """Why ``action`` would change nothing in ``state`` ("there is no door ahead"), or
        None where it would change something."""
        ...

    def state_words(self, room: Room, state: State) -> str:
        """The state in the query grammar's words: ``parse_query(f"{action} {words}")``
        reads it back ("at (1,3) facing east with the key")."""
        ...

    def form_words(self, room: Room, x: int, y: int, direction: str, holding: bool,
                   door_open: bool) -> str:
        """The ask page's controls (a cell, a heading, holding, a door open) in the query
        grammar's words."""
        ...

    def page_room(self, layout: Layout) -> dict[str, Any]:
        """The room as the ask page draws it: size, cells by kind, the agent's pose."""
        ...

    # -- the simulated observers ---------------------------------------------------------------
    def observer_scenario(self, scenario: Any, learned: WorldModel) -> StudyScenario | None:
        """One scenario's question 1 (which map is the robot's?) with the facts each
        condition's panels show, or None without a user model or conditions."""
        ...

    def question_maps(self, scenario: Any, n_maps: int = 4) -> list[UserMap]:
        """The maps a question 1 offers: the robot's own first (the right answer), then the
        user's and the estimate, then others of the family."""
        ...
