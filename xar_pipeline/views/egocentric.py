"""MiniGrid's egocentric view as the importance stage's subjective view (Sakai, Nagai & Abe
2023, Appendix B: the policy's SHAP values on "partial observations of 7 x 7 squares in front
of the agent").

Features
    One per cell of the view, 49, named ``view_X_Y`` after MiniGrid's ``image[X, Y]``. A
    cell's value is one integer code of MiniGrid's (object type, colour, state) triple
    (:func:`encode`), so kernel SHAP, filling an absent cell from a background row, puts a
    whole cell of another state's view there, never a mix of codes that no view shows; the
    policy is queried on the decoded images (:func:`decode`), the ``(n, 7, 7, 3)`` uint8
    arrays MiniGrid's ``ImgObsWrapper`` gives.

Geometry
    MiniGrid draws the view in the agent's frame: the agent at ``(3, 6)`` facing up (toward
    ``Y = 0``), so a cell's offset from the agent is ``(ahead, right) = (6 - Y, X - 3)``; the
    agent's own cell shows what it carries (empty when nothing). There is no compass: the
    frame is the heading.

Concepts
    Named from the objects of the changed cells (:func:`name_concept`): "pick up the yellow
    key" (the key comes into the agent's own cell), "open the yellow door", "reach the goal",
    "go through the yellow door", "step past the lava", "move toward the yellow key", "turn
    toward the goal"; what the agent did is read off the two views (:func:`motion`).

The view is built from any function ``state -> image``: the key/door env's egocentric mode
(:func:`xar_pipeline.envs.keydoor.egocentric_images`) or a MiniGrid env's ``gen_obs``
(:func:`xar_pipeline.envs.minigrid_world.observation`).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
from minigrid.core.constants import COLOR_TO_IDX, IDX_TO_COLOR, IDX_TO_OBJECT, STATE_TO_IDX

from xar_pipeline.types import ConceptObject, State

VIEW = 7
AGENT = (VIEW // 2, VIEW - 1)  # the agent's own cell, facing up
CELL_NAMES: tuple[str, ...] = tuple(f"view_{x}_{y}" for x in range(VIEW) for y in range(VIEW))
AGENT_CELL = f"view_{AGENT[0]}_{AGENT[1]}"
_COLOURS, _STATES = len(COLOR_TO_IDX), len(STATE_TO_IDX)
#: Kernel SHAP's coalitions per explained view: shap's own budget for 49 players, 2 M + 2048.
#: On real steps of a trained key/door policy the concepts it gives are the same for two
#: seeds of shap's draw (README, "How importance is computed").
SHAP_SAMPLES = 2 * len(CELL_NAMES) + 2048
#: what a cell shows that is the room rather than a thing a concept is about
ROOM_KINDS = frozenset({"unseen", "empty", "floor", "wall"})
#: which thing a name is about when several changed: the goal, then doors, keys, ...
PRIORITY = ("goal", "door", "key", "box", "ball", "lava")
COLOURED = frozenset({"key", "door", "box", "ball"})  # MiniGrid's goal and lava have one colour

Cell = tuple[int, int]
Offset = tuple[int, int]
Thing = tuple[str, str]  # (kind, colour)


def encode(images: np.ndarray) -> np.ndarray:
    """``(n, 7, 7, 3)`` MiniGrid images -> ``(n, 49)`` integer codes, in :data:`CELL_NAMES`'
    order: ``(type * colours + colour) * states + state``."""
    images = np.asarray(images, dtype=np.int64)
    codes = (images[..., 0] * _COLOURS + images[..., 1]) * _STATES + images[..., 2]
    return codes.reshape(len(images), -1)


def decode(codes: np.ndarray) -> np.ndarray:
    """The inverse of :func:`encode`: ``(n, 49)`` codes (floats from SHAP are rounded) ->
    ``(n, 7, 7, 3)`` uint8 images."""
    codes = np.rint(np.asarray(codes, dtype=float)).astype(np.int64).reshape(-1, VIEW, VIEW)
    return np.stack([codes // (_COLOURS * _STATES), codes // _STATES % _COLOURS,
                     codes % _STATES], axis=-1).astype(np.uint8)


def offset_of(cell: Cell) -> Offset:
    """``(ahead, right)`` of view cell ``(X, Y)`` from the agent."""
    return AGENT[1] - cell[1], cell[0] - AGENT[0]


def cell_of(offset: Offset) -> Cell:
    """The view cell at ``(ahead, right)`` from the agent (possibly outside the view)."""
    return AGENT[0] + offset[1], AGENT[1] - offset[0]


def seen(code: float) -> tuple[str, str, int]:
    """``(kind, colour, state)`` of one cell code."""
    code = int(round(code))
    return (IDX_TO_OBJECT[code // (_COLOURS * _STATES)],
            IDX_TO_COLOR[code // _STATES % _COLOURS], code % _STATES)


class EgocentricView:
    """The agent's egocentric view of a world's states, as the importance stage needs it
    (:class:`~xar_pipeline.importance.SubjectiveView`). ``image_of(state)`` is the 7 x 7 x 3
    image the policy sees in ``state``."""

    feature_names = CELL_NAMES
    feature_groups: tuple = ()  # one cell is one feature already
    #: what the agent carries marks the task's phase (before the key, with it)
    context_features = (AGENT_CELL,)
    frame_features: tuple = ()  # the view is drawn in the agent's frame: no compass
    shap_samples = SHAP_SAMPLES

    def __init__(self, image_of: Callable[[State], np.ndarray]):
        self.image_of = image_of
        self._codes: dict[State, np.ndarray] = {}  # world models ask for the same states often

    def features(self, states: Sequence[State]) -> np.ndarray:
        for state in states:
            if state not in self._codes:
                self._codes[state] = encode(np.asarray(self.image_of(state))[None])[0]
        # floats, as SHAP and the concepts' (before, after) values are
        return np.array([self._codes[s] for s in states], dtype=float).reshape(
            len(states), len(CELL_NAMES))

    def observations(self, features: np.ndarray) -> np.ndarray:
        return decode(features)

    def name(self, changes: Sequence[tuple[str, float, float]], before: dict, after: dict
             ) -> str:
        return name_concept(changes, before, after)

    def objects(self, changes: Sequence[tuple[str, float, float]], before: dict, after: dict
                ) -> tuple[ConceptObject, ...]:
        return concept_objects(changes, before, after)


def dynamics_view(dynamics) -> EgocentricView:
    """The view of a MiniGrid room's states: MiniGrid's own 7 x 7 image of each
    (``dynamics.observation(state)["image"]``, as ``ImgObsWrapper`` gives it)."""
    return EgocentricView(lambda state: dynamics.observation(state)["image"])


# -- reading two views -------------------------------------------------------------------------

def _grid(values: dict) -> np.ndarray:
    """A view's codes by cell, ``grid[X, Y]``, from its features by name."""
    return np.array([values[n] for n in CELL_NAMES]).reshape(VIEW, VIEW)


def _cell(name: str) -> Cell:
    _, x, y = name.split("_")
    return int(x), int(y)


def _thing(code: float) -> Thing | None:
    kind, colour, _ = seen(code)
    return None if kind in ROOM_KINDS else (kind, colour)


def _in_view(cell: Cell) -> bool:
    return 0 <= cell[0] < VIEW and 0 <= cell[1] < VIEW


def nearest(grid: np.ndarray, thing: Thing) -> Offset | None:
    """The offset of the nearest cell showing ``thing`` (Manhattan), or None: out of view."""
    offsets = [offset_of((x, y)) for x in range(VIEW) for y in range(VIEW)
               if _thing(grid[x, y]) == thing]
    return min(offsets, key=lambda o: (abs(o[0]) + abs(o[1]), o), default=None)


#: where a cell at offset (ahead, right) lies after each motion of the agent, and before it
MOTIONS: dict[str, tuple[Callable[[int, int], Offset], Callable[[int, int], Offset]]] = {
    "still": (lambda a, r: (a, r), lambda a, r: (a, r)),
    "forward": (lambda a, r: (a - 1, r), lambda a, r: (a + 1, r)),
    "left": (lambda a, r: (-r, a), lambda a, r: (r, -a)),
    "right": (lambda a, r: (r, -a), lambda a, r: (-r, a))}


def motion(before: np.ndarray, after: np.ndarray) -> str:
    """How the agent moved between two views (``grid[X, Y]`` codes): the motion under which
    most of what it saw (walls and things, not bare floor) is where that motion puts it in
    the other view, of the cells in view both times, checked both ways (a turn brings only a
    quarter of one view into the other): "still", "forward", "left", "right", or "turn" where
    the view is too symmetric to tell left from right. Ties go to standing still."""
    shares = {}
    for name, (forth, back) in MOTIONS.items():
        matched, compared = (sum(pair) for pair in zip(_agreement(before, after, forth),
                                                       _agreement(after, before, back)))
        shares[name] = matched / (compared + 1)  # + 1: 7 of 7 cells agreeing beats 2 of 2
    best = max(shares, key=lambda name: shares[name])  # the first of equals: still
    if best in ("left", "right") and shares["left"] == shares["right"]:
        return "turn"  # a symmetric view (a corridor) cannot tell which way
    return best


def _agreement(first: np.ndarray, second: np.ndarray, move: Callable[[int, int], Offset]
               ) -> tuple[int, int]:
    """(agreeing, compared): the cells of ``first`` showing a wall or a thing whose place
    under ``move`` is in view in ``second``, and how many of them show the same there."""
    matched = compared = 0
    for x in range(VIEW):
        for y in range(VIEW):
            if (x, y) == AGENT or seen(first[x, y])[0] in ("unseen", "empty"):
                continue
            target = cell_of(move(*offset_of((x, y))))
            if not _in_view(target) or target == AGENT or seen(second[target])[0] == "unseen":
                continue
            compared += 1
            matched += second[target] == first[x, y]
    return matched, compared


def _things(cells: Sequence[Cell], before: np.ndarray, after: np.ndarray) -> list[Thing]:
    """The things the changed ``cells`` show before or after, in :data:`PRIORITY` order."""
    found = {t for c in cells for t in (_thing(before[c]), _thing(after[c])) if t}
    rank = {kind: i for i, kind in enumerate(PRIORITY)}
    return sorted(found, key=lambda t: (rank.get(t[0], len(PRIORITY)), t))


def label(thing: Thing) -> str:
    """ "yellow key", "goal": MiniGrid's words for a thing."""
    kind, colour = thing
    return f"{colour} {kind}" if kind in COLOURED else kind


# -- naming ------------------------------------------------------------------------------------

AHEAD = cell_of((1, 0))
#: what stepping onto a thing is called (others: "step onto the ...")
STEP_ONTO = {"goal": "reach the goal", "door": "go through the {}", "lava": "step into the lava"}
#: what a door's change of state is called, by its state after (MiniGrid: 0 open, 1 closed,
#: 2 locked) and before
DOOR_CHANGES = {(0, 1): "open", (0, 2): "open", (1, 0): "close", (1, 2): "unlock",
                (2, 1): "lock", (2, 0): "lock"}
#: what a step with no thing among its changed cells is called, by the motion
PLAIN = {"still": "stay in place", "forward": "go straight", "left": "turn left",
         "right": "turn right", "turn": "turn"}


def name_concept(changes: Sequence[tuple[str, float, float]], before: dict, after: dict) -> str:
    """A readable name for an action concept of the egocentric view.

    ``changes`` are the concept's ``(cell, before, after)`` codes; ``before`` and ``after``
    all cells by name. What the agent did comes first: a thing coming into (or leaving) its
    own cell is picking it up (dropping it); a door changing state in place is opening
    (closing, locking) it. Then how it moved (:func:`motion`): forward onto the thing that
    was straight ahead is reaching the goal, going through a door, stepping into lava; forward
    with lava among the changed cells is stepping past it; otherwise moving or turning toward
    a thing of the changed cells (the first by :data:`PRIORITY`), else away from one, by its
    distance (a move) or by how far ahead it lies (a turn). A concept of cells an act revealed
    (the room behind a door opened) is named by that act, seen in the whole view.
    """
    if not changes:
        return "no change that matters to the policy"
    grids = _grid(before), _grid(after)
    cells = [_cell(name) for name, _, _ in changes]
    things = _things(cells, *grids)
    move = motion(*grids)
    acted = _acted_on(cells, things, *grids, move)
    if acted:
        return acted
    if move == "forward":
        ahead = _thing(grids[0][AHEAD])
        if ahead in things:
            return STEP_ONTO.get(ahead[0], "step onto the {}").format(label(ahead))
        if any(kind == "lava" for kind, _ in things):
            return "step past the lava"
    headings = []  # (not nearer, name), in PRIORITY order
    for thing in things:
        heading = _heading(move, nearest(grids[0], thing), nearest(grids[1], thing))
        if heading:
            headings.append((not heading[1], heading[0].format(label(thing))))
    if headings:
        # what the agent heads for says more than what it leaves (the paper's "approaching
        # the key"): the first thing it comes nearer, else the first it leaves
        return min(headings, key=lambda h: h[0])[1]
    if move == "still":  # the concept is what the act revealed (cells behind a door opened)
        every = [(int(x), int(y)) for x, y in zip(*np.nonzero(grids[0] != grids[1]))]
        return _acted_on(every, _things(every, *grids), *grids, move) or PLAIN[move]
    return PLAIN[move]


def _acted_on(cells: Sequence[Cell], things: Sequence[Thing], before: np.ndarray,
              after: np.ndarray, move: str) -> str | None:
    """Picking up or dropping a thing (the agent's own cell), opening or closing a door in
    place; None where the step did neither."""
    held = _thing(before[AGENT]), _thing(after[AGENT])
    if held[1] and held[1] != held[0] and (AGENT in cells or held[1] in things):
        return f"pick up the {label(held[1])}"
    if held[0] and not held[1] and (AGENT in cells or held[0] in things):
        return f"drop the {label(held[0])}"
    for cell in cells:
        (kind, colour, was), (kind_after, colour_after, now) = seen(before[cell]), seen(after[cell])
        if kind == kind_after == "door" and colour == colour_after and (now, was) in DOOR_CHANGES:
            if move == "still":
                return f"{DOOR_CHANGES[now, was]} the {label((kind, colour))}"
    return None


def _heading(move: str, before: Offset | None, after: Offset | None
             ) -> tuple[str, bool] | None:
    """How a thing's place changed for the agent, as a phrase for its label ("move toward
    the {}") and whether the agent came nearer it; None where that says nothing (out of view
    both times, or no change)."""
    if before is None and after is None:
        return None
    if move == "still":  # it stood still and the view opened or closed (a door ahead)
        return ("bring the {} into view", True) if before is None else (
            "lose sight of the {}", False)
    verb = "move" if move == "forward" else "turn"
    if before is None or after is None:  # came into view, or left it
        nearer = before is None
    elif move == "forward":
        distance = [abs(o[0]) + abs(o[1]) for o in (before, after)]
        if distance[0] == distance[1]:
            return None
        nearer = distance[1] < distance[0]
    else:  # a turn keeps the distance: whether it comes to lie more ahead
        if before[0] == after[0]:
            return None
        nearer = after[0] > before[0]
    return f"{verb} {'toward' if nearer else 'away from'} the {{}}", nearer


def concept_objects(changes: Sequence[tuple[str, float, float]], before: dict, after: dict
                    ) -> tuple[ConceptObject, ...]:
    """The things a concept's changed cells show, in :data:`PRIORITY` order, each placed
    where it lay before the step: at the nearest changed cell that showed it, else at the
    nearest cell of the view before that shows it (the key about to be picked up), else
    nowhere (it came into view)."""
    grids = _grid(before), _grid(after)
    cells = [_cell(name) for name, _, _ in changes]
    things = _things(cells, *grids)
    if not things and motion(*grids) == "still":
        # cells an act revealed (the room behind a door opened): the concept is the act's, as
        # name_concept says, so it is about what the act changed in the whole view
        cells = [(int(x), int(y)) for x, y in zip(*np.nonzero(grids[0] != grids[1]))]
        things = _things(cells, *grids)
    found = []
    for thing in things:
        showing = [offset_of(c) for c in cells if _thing(grids[0][c]) == thing]
        place = (min(showing, key=lambda o: (abs(o[0]) + abs(o[1]), o)) if showing
                 else nearest(grids[0], thing))
        found.append(ConceptObject(thing[0], thing[1], place))
    return tuple(found)
