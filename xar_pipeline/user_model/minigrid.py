"""Stage 2 for the rooms of any registered MiniGrid env: "one object elsewhere".

A user who asks "why not toggle at (2,3) facing east?" may believe that one object of the room
lies elsewhere: the key, ball, box or goal on another free floor cell, or a door at another
cell of its wall. :func:`candidate_rooms` lists those rooms (the agent's own first, as
``None``); :class:`MovedObjectEnv` builds each one from MiniGrid's own reset, so that its ideal
world model is MiniGrid's own ``step`` too; :func:`estimate_minigrid_user_model` estimates
which one the user holds with the key/door room's estimators (Graph2Vec embeddings, a CAV per
query, the posterior, AND-search), reused as they are.

A query's state is a state of the agent's room (:func:`parse_minigrid_query`). Each candidate
reads it with the same agent pose, carried object and door states, and with each movable
object where *that candidate* has it, unless the query moved it (say, carries it):
:class:`StateMap`.
"""

from __future__ import annotations

import copy
import itertools
import re
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import gymnasium as gym
import numpy as np
from minigrid.core.constants import COLOR_TO_IDX, OBJECT_TO_IDX, STATE_TO_IDX
from minigrid.core.world_object import Wall

from xar_pipeline.envs.grid import DIRECTION_NAMES
from xar_pipeline.envs.minigrid_world import (
    CARRIED,
    DOOR_STATE_NAMES,
    Cell,
    MiniGridDynamics,
    TrackedObject,
    make_env,
    restore,
    tracked_objects,
)
from xar_pipeline.errors import LayoutError, QueryError, short_text, shown
from xar_pipeline.types import State, WorldModel
from xar_pipeline.user_model.cav import MAX_COORDINATE_DIGITS, MAX_QUERY_LENGTH, Query
from xar_pipeline.user_model.config import UserModelConfig, UserModelEstimate
from xar_pipeline.user_model.embed import labelled_graph
from xar_pipeline.user_model.maps import embed_candidates, estimate_embedded
from xar_pipeline.world_model import enumerate_world_model, steps_to_end

#: At most this many candidates, the agent's own room included, taken in
#: :func:`candidate_rooms`'s order (doors, then movable objects, then goals): every candidate
#: is a whole ideal world model to enumerate and embed (see the README of this stage).
MAX_CANDIDATES = 200

_N_AGENT_FIELDS = 5  # agent x, y, direction, carried type, carried colour


@dataclass(frozen=True)
class MovedObject:
    """One candidate: the agent's room with the object ``name`` (as :func:`tracked_objects`
    names it, or ``"goal"``) at ``cell``. The agent's own room is the candidate ``None``."""

    name: str
    cell: Cell

    def to_dict(self) -> dict:
        return {"name": self.name, "cell": list(self.cell)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "MovedObject":
        """The inverse of :meth:`to_dict`; a malformed one raises :class:`LayoutError`."""
        cell = data.get("cell") if isinstance(data, Mapping) else None
        name = data.get("name") if isinstance(data, Mapping) else None
        if (not isinstance(name, str) or not isinstance(cell, (list, tuple)) or len(cell) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in cell)):
            raise LayoutError(f"moved object {shown(data)}; allowed: "
                              "{'name': 'yellow_key', 'cell': [x, y]}")
        return cls(name, (cell[0], cell[1]))

    def describe(self) -> str:
        """``"the yellow key at (1,3)"``."""
        return f"the {self.name.replace('_', ' ')} at ({self.cell[0]},{self.cell[1]})"


@dataclass(frozen=True)
class RoomAsIs:
    """The candidate that is the agent's own room, every object where it is, where a result
    needs a value for the candidate ``None`` (``results.json``, the report)."""

    def to_dict(self) -> dict:
        return {"name": None, "cell": None}

    def describe(self) -> str:
        return "every object where it is"


# -- the candidates -----------------------------------------------------------------------------

def candidate_rooms(name: str, kwargs: Mapping[str, Any] | None, env_seed: int,
                    agent: Sequence[int] | None = None) -> list[MovedObject | None]:
    """The room itself (``None``) first, then each room with one object elsewhere.

    In this order, at most :data:`MAX_CANDIDATES` in all: each door at every other cell of its
    wall line (:func:`door_cells`); each key, ball or box (not one inside a box) on every other
    free floor cell; each goal on every other free floor cell. Free floor: an empty cell that
    is not the agent's start cell (``agent``'s, nor the reset's); whether the agent can reach
    it does not matter. Cells are taken row by row, MiniGrid's own order.
    """
    env = make_env(name, **dict(kwargs or {}))
    try:
        env.reset(seed=env_seed)
        base = env.unwrapped
        # neither the agent's cell nor the reset's: the reset's agent stands there while an
        # object is moved (move_object), before the scenario's pose is put in
        starts = {tuple(int(v) for v in base.agent_pos)}
        starts |= {tuple(int(v) for v in agent[:2])} if agent is not None else set()
        free = [c for c in _cells(base.grid) if base.grid.get(*c) is None and c not in starts]
        options: list[MovedObject | None] = [None]
        for obj in tracked_objects(env):
            if obj.type == "door":
                options += [MovedObject(obj.name, c) for c in door_cells(base.grid, obj.cell)]
        for obj in tracked_objects(env):
            if obj.type != "door" and obj.container is None:
                options += [MovedObject(obj.name, c) for c in free]
        for goal, _ in named_goals(base.grid):
            options += [MovedObject(goal, c) for c in free]
    finally:
        env.close()
    return options[:MAX_CANDIDATES]


def _cells(grid) -> list[Cell]:
    return [(x, y) for y in range(grid.height) for x in range(grid.width)]


def named_goals(grid) -> list[tuple[str, Cell]]:
    """Each goal's name (``goal``; ``goal_1``, ``goal_2`` ... when several) and cell."""
    cells = [c for c in _cells(grid) if (o := grid.get(*c)) is not None and o.type == "goal"]
    if len(cells) == 1:
        return [("goal", cells[0])]
    return [(f"goal_{i}", c) for i, c in enumerate(cells, 1)]


def door_cells(grid, door: Cell) -> list[Cell]:
    """The other cells the door at ``door`` could be in: wall cells of its wall line (the
    walls either side of it, followed up to a junction or the outer wall) with a wall on both
    sides along the line and no wall or lava on either side across it, so that the door still
    joins the two sides."""
    def wall(cell: Cell) -> bool:
        x, y = cell
        inside = 0 <= x < grid.width and 0 <= y < grid.height
        return inside and (cell == door or isinstance(grid.get(x, y), Wall))

    def open_side(cell: Cell) -> bool:
        x, y = cell
        inside = 0 <= x < grid.width and 0 <= y < grid.height
        return inside and not wall(cell) and getattr(grid.get(x, y), "type", None) != "lava"

    found: list[Cell] = []
    for along, across in (((0, 1), (1, 0)), ((1, 0), (0, 1))):
        for sign in (-1, 1):
            cell = (door[0] + sign * along[0], door[1] + sign * along[1])
            while wall(cell):
                before = (cell[0] - along[0], cell[1] - along[1])
                after = (cell[0] + along[0], cell[1] + along[1])
                sides = ((cell[0] - across[0], cell[1] - across[1]),
                         (cell[0] + across[0], cell[1] + across[1]))
                if any(wall(s) for s in sides):  # a junction or the outer wall: the line ends
                    break
                if wall(before) and wall(after) and all(open_side(s) for s in sides):
                    found.append(cell)
                cell = (cell[0] + sign * along[0], cell[1] + sign * along[1])
    return sorted(set(found), key=lambda c: (c[1], c[0]))


class MovedObjectEnv(gym.Wrapper):
    """A MiniGrid env whose every reset ends with one object moved (``grid.set``), so that
    :class:`MiniGridDynamics` scans the moved grid and steps MiniGrid's own ``step`` on it.

    The same instance is moved (a mission may compare objects by identity); a door's old cell
    becomes a wall. ``reset`` returns MiniGrid's raw observation of the moved grid. Raises
    :class:`LayoutError` if the reset has no such object or the cell cannot take it.
    """

    def __init__(self, env: gym.Env, moved: MovedObject):
        super().__init__(env)
        self.moved = moved

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        _, info = self.env.reset(seed=seed, options=options)
        move_object(self.env, self.moved)
        return self.env.unwrapped.gen_obs(), info


def move_object(env: gym.Env, moved: MovedObject) -> None:
    """Move ``moved.name`` to ``moved.cell`` in ``env``'s grid, right after a reset."""
    base = env.unwrapped
    grid = base.grid
    # names as tracked_objects gives them, found on a copy: asking the env itself would fix
    # its inventory (state order, cells) before the move
    where = {o.name: o.cell for o in tracked_objects(copy.deepcopy(env)) if o.container is None}
    where.update(named_goals(grid))
    if moved.name not in where:
        raise LayoutError(f"moved object {moved.name!r} is not in this room; allowed: "
                          f"{', '.join(sorted(where))}")
    source, (x, y) = where[moved.name], moved.cell
    obj = grid.get(*source)
    inside = 0 <= x < grid.width and 0 <= y < grid.height
    target = grid.get(x, y) if inside else None
    fits = inside and (isinstance(target, Wall) if obj.type == "door" else
                       target is None and (x, y) != tuple(int(v) for v in base.agent_pos))
    if not fits or (x, y) == source:
        what = "off the grid" if not inside else f"holds {getattr(target, 'type', 'nothing')}"
        raise LayoutError(f"{moved.describe()}: ({x},{y}) {what}; allowed: another "
                          + ("wall cell of the door's wall" if obj.type == "door"
                             else "free floor cell, not the agent's"))
    grid.set(*source, Wall() if obj.type == "door" else None)
    grid.set(x, y, obj)
    obj.init_pos = obj.cur_pos = (x, y)


def candidate_dynamics(name: str, kwargs: Mapping[str, Any] | None, env_seed: int,
                       agent: Sequence[int] | None, candidate: MovedObject | None
                       ) -> MiniGridDynamics:
    """The dynamics of one candidate room (``None``: the room itself), MiniGrid's own step
    on the moved grid; the same determinism checks as any :class:`MiniGridDynamics`."""
    kwargs = dict(kwargs or {})
    if candidate is None:
        return MiniGridDynamics(name, env_seed, agent=agent, **kwargs)
    return MiniGridDynamics(MovedObjectEnv(make_env(name, **kwargs), candidate), env_seed,
                            agent=agent)


# -- queries ------------------------------------------------------------------------------------

_QUERY = re.compile(
    r"^\s*(?:why\s+not\s+)?(?P<action>\w+)\s+at\s+\(\s*(?P<x>-?[0-9]+)\s*,\s*(?P<y>-?[0-9]+)\s*\)"
    r"\s*,?\s*facing\s+(?P<dir>\w+)(?P<rest>.*?)\s*\??\s*$", re.IGNORECASE | re.DOTALL)
_CLAUSE = re.compile(
    r"\s*,?\s*(?:and\s+)?(?:carrying\s+the\s+(?P<color>\w+)\s+(?P<type>\w+)"
    r"|with\s+the\s+(?P<door>\w+)\s+door\s+open)", re.IGNORECASE)
_EXAMPLE = ("'why not toggle at (1,1) facing east carrying the yellow key?' (optional parts: "
            "'carrying the <colour> <type>', 'with the <colour> door open')")


def parse_minigrid_query(text: str, room: MiniGridDynamics) -> Query:
    """Read ``"why not <action> at (x,y) facing <direction>"``, optionally followed by
    ``carrying the <colour> <type>`` and ``with the <colour> door open`` (any number of
    doors): the room's start state with that pose, carried object and doors.

    The agent may stand where the room has a movable object or the goal (the user may believe
    it elsewhere), not in a wall, lava or a door the query leaves closed. Any text is safe to
    pass: a wrong one raises :class:`QueryError`, one line naming what is allowed.
    """
    short_text(text, "query", MAX_QUERY_LENGTH, f"a text such as {_EXAMPLE}", QueryError)
    match = _QUERY.match(text)
    if not match:
        raise QueryError(f"query {shown(text)}: expected e.g. {_EXAMPLE}; actions: "
                         f"{', '.join(room.action_names)}; directions: "
                         f"{', '.join(DIRECTION_NAMES)}")
    action, direction = match["action"].lower(), match["dir"].lower()
    if action not in room.action_names:
        raise QueryError(f"query action {shown(action)} does not exist; allowed: "
                         f"{', '.join(room.action_names)}")
    if direction not in DIRECTION_NAMES:
        raise QueryError(f"query direction {shown(direction)} does not exist; allowed: "
                         f"{', '.join(DIRECTION_NAMES)}")
    x, y = (_coordinate(match[axis], axis, room) for axis in "xy")
    state = list(room.start_states()[0])
    state[:3] = [x, y, DIRECTION_NAMES.index(direction)]
    for clause in _clauses(match["rest"]):
        if clause["door"] is not None:
            _open_door(state, clause["door"].lower(), room)
        else:
            _carry(state, clause["color"].lower(), clause["type"].lower(), room)
    _check_cell(tuple(state), room)
    return Query(tuple(state), action)


def _coordinate(digits: str, axis: str, room: MiniGridDynamics) -> int:
    base = room.env.unwrapped
    size = base.width if axis == "x" else base.height
    allowed = f"allowed: {axis} in 0..{size - 1} ({base.width}x{base.height} grid)"
    if len(digits.lstrip("-")) > MAX_COORDINATE_DIGITS:
        raise QueryError(f"query {axis} = {shown(digits)} has {len(digits.lstrip('-'))} "
                         f"digits; {allowed}")
    value = int(digits)
    if not 0 <= value < size:
        raise QueryError(f"query {axis} = {value} is off the grid; {allowed}")
    return value


def _clauses(rest: str) -> list[re.Match]:
    clauses, position = [], 0
    while position < len(rest):
        clause = _CLAUSE.match(rest, position)
        if clause is None or clause.end() == position:
            raise QueryError(f"query words {shown(rest[position:].strip())} are not understood; "
                             "allowed after the direction: 'carrying the <colour> <type>', "
                             "'with the <colour> door open'")
        clauses.append(clause)
        position = clause.end()
    return clauses


def _open_door(state: list[int], color: str, room: MiniGridDynamics) -> None:
    doors = [o for o in tracked_objects(room.env) if o.type == "door"]
    chosen = [i for i, o in enumerate(doors) if o.color == color]
    if not chosen:
        raise QueryError(f"query door {shown(color)} does not exist; allowed: "
                         f"{', '.join(sorted({o.color for o in doors})) or 'none (no doors)'}")
    for i in chosen:
        state[_N_AGENT_FIELDS + i] = STATE_TO_IDX["open"]


def _carry(state: list[int], color: str, kind: str, room: MiniGridDynamics) -> None:
    """Mark the first object of that colour and type (in state order) carried."""
    tracked = tracked_objects(room.env)
    n_doors = sum(o.type == "door" for o in tracked)
    movables = list(tracked[n_doors:])
    carriable = [(i, o) for i, o in enumerate(movables) if o.container is None]
    chosen = [i for i, o in carriable if (o.color, o.type) == (color, kind)]
    if not chosen:
        names = sorted({f"{o.color} {o.type}" for _, o in carriable})
        raise QueryError(f"query object to carry {shown(f'{color} {kind}')} does not exist; "
                         f"allowed: {', '.join(names) or 'none (nothing to carry)'}")
    slots = _N_AGENT_FIELDS + n_doors
    if any(tuple(state[slots + 2 * i:slots + 2 * i + 2]) == CARRIED for i in range(len(movables))):
        raise QueryError("query carries two objects; allowed: at most one 'carrying the ...'")
    state[3:5] = [OBJECT_TO_IDX[kind], COLOR_TO_IDX[color]]
    state[slots + 2 * chosen[0]:slots + 2 * chosen[0] + 2] = CARRIED


def _check_cell(state: State, room: MiniGridDynamics) -> None:
    """Refuse a cell no candidate lets the agent stand on: wall, lava, a closed door."""
    x, y = state[:2]
    tracked = tracked_objects(room.env)
    doors = [(o, state[_N_AGENT_FIELDS + i]) for i, o in enumerate(tracked) if o.type == "door"]
    restore(room.env, room.start_states()[0])  # the grid as the room starts
    under = room.env.unwrapped.grid.get(x, y)
    what = getattr(under, "type", None)
    closed = [o for o, s in doors if o.cell == (x, y) and s != STATE_TO_IDX["open"]]
    if what in ("wall", "lava") or closed:
        where = f"the {closed[0].color} door, closed" if closed else f"a {what} cell"
        raise QueryError(f"query cell ({x},{y}) is {where}; allowed: a cell the agent can "
                         "stand on (floor, an object the user may think elsewhere, an open door)")


# -- one candidate's world model, read in the agent's room's states -----------------------------

@dataclass(frozen=True)
class StateMap:
    """States of the agent's room to states of one candidate and back.

    The agent's pose, carried object and door states are kept (doors and movable objects
    reordered where the move changed MiniGrid's grid order); a movable object where the room
    starts it goes where the candidate starts it, one elsewhere (carried, say) stays.
    """

    door_source: tuple[int, ...]  # the room's index of the candidate's door j
    movable_source: tuple[int, ...]  # the room's index of the candidate's movable object j
    room_start: tuple[Cell, ...]  # each of the room's movable objects at the start
    candidate_start: tuple[Cell, ...]  # each of the candidate's at its start

    def to_candidate(self, state: State) -> State:
        doors, movables = self._split(state, len(self.room_start))
        places = [self.candidate_start[j] if movables[i] == self.room_start[i] else movables[i]
                  for j, i in enumerate(self.movable_source)]
        return (*state[:_N_AGENT_FIELDS], *(doors[i] for i in self.door_source),
                *(v for place in places for v in place))

    def to_room(self, state: State) -> list[State]:
        """Every room state that :meth:`to_candidate` maps to ``state`` (none, one or two)."""
        doors, movables = self._split(state, len(self.candidate_start))
        room_doors = [0] * len(doors)
        options: list[list[Cell]] = [[] for _ in movables]
        for j, i in enumerate(self.door_source):
            room_doors[i] = doors[j]
        for j, i in enumerate(self.movable_source):
            place, own, theirs = movables[j], self.room_start[i], self.candidate_start[j]
            if place == theirs:
                options[i] = [own] if own == theirs else [own, place]
            elif place != own:
                options[i] = [place]
        return [(*state[:_N_AGENT_FIELDS], *room_doors, *(v for p in places for v in p))
                for places in itertools.product(*options)]

    def _split(self, state: State, n_movables: int) -> tuple[list[int], list[Cell]]:
        n_doors = len(self.door_source)
        if len(state) != _N_AGENT_FIELDS + n_doors + 2 * n_movables:
            raise QueryError(f"query state {shown(list(state))} has {len(state)} ints; this "
                             f"room's states have {_N_AGENT_FIELDS + n_doors + 2 * n_movables}")
        rest = state[_N_AGENT_FIELDS + n_doors:]
        return (list(state[_N_AGENT_FIELDS:_N_AGENT_FIELDS + n_doors]),
                [(rest[k], rest[k + 1]) for k in range(0, len(rest), 2)])


def state_map(room: MiniGridDynamics, candidate: MiniGridDynamics,
              moved: MovedObject | None) -> StateMap:
    """Match each of ``candidate``'s doors and movable objects to the room's: same type,
    colour and cell, the moved one (and what its box holds) at ``moved.cell``."""
    own, theirs = tracked_objects(room.env), tracked_objects(candidate.env)

    def expected(obj: TrackedObject) -> tuple:
        is_moved = moved is not None and moved.name in (obj.name, obj.container)
        return (obj.type, obj.color, moved.cell if is_moved else obj.cell, obj.container is None)

    index = {expected(o): i for i, o in enumerate(own)}
    sources = [index.get((o.type, o.color, o.cell, o.container is None)) for o in theirs]
    if None in sources or sorted(sources) != list(range(len(own))):
        raise LayoutError(f"candidate {moved}: its objects do not match the room's")
    n_doors = sum(o.type == "door" for o in own)
    return StateMap(tuple(sources[:n_doors]), tuple(s - n_doors for s in sources[n_doors:]),
                    _start_places(room, n_doors), _start_places(candidate, n_doors))


def _start_places(dynamics: MiniGridDynamics, n_doors: int) -> tuple[Cell, ...]:
    rest = dynamics.start_states()[0][_N_AGENT_FIELDS + n_doors:]
    return tuple((rest[k], rest[k + 1]) for k in range(0, len(rest), 2))


def optimal_minigrid_actions(world_model: WorldModel) -> dict[State, frozenset[str]]:
    """The actions that start a shortest way to a rewarded end, for every state from which
    one is reached: steps by breadth-first search backwards from the rewarded terminal edges
    (stepping into lava ends an episode too, unrewarded)."""
    distance = steps_to_end(world_model, lambda data: data["terminated"] and data["reward"] > 0)
    table = {}
    for state in distance:
        steps: dict[str, float] = {}
        for _, nxt, action, data in world_model.out_edges(state, keys=True, data=True):
            if data["terminated"]:
                n = 1 if data["reward"] > 0 else np.inf
            else:
                n = 1 + distance.get(nxt, np.inf)
            steps[action] = min(steps.get(action, np.inf), n)
        shortest = min(steps.values())
        table[state] = frozenset(a for a, n in steps.items() if n == shortest)
    return table


@dataclass
class CandidateRoom:
    """One candidate with everything the estimate asks of it, computed once."""

    moved: MovedObject | None
    dynamics: MiniGridDynamics
    world_model: WorldModel
    states: StateMap
    optimal: dict[State, frozenset[str]]

    @classmethod
    def build(cls, room: MiniGridDynamics, name: str, kwargs: Mapping[str, Any] | None,
              moved: MovedObject | None) -> "CandidateRoom":
        """``moved``'s room; ``None`` is ``room`` itself, used as it is."""
        agent = room.start_states()[0][:3]
        dynamics = room if moved is None else candidate_dynamics(name, kwargs, room.seed, agent,
                                                                 moved)
        world_model = enumerate_world_model(dynamics)  # no readable labels: not needed here
        return cls(moved, dynamics, world_model, state_map(room, dynamics, moved),
                   optimal_minigrid_actions(world_model))

    def optimal_first_actions(self, room_state: State) -> frozenset[str]:
        """Optimal actions here at a state of the agent's room; none if the state is not one
        of this candidate (the agent where it has an object) or no rewarded end is reached."""
        return self.optimal.get(self.states.to_candidate(room_state), frozenset())

    def discriminating_count(self, room: "CandidateRoom") -> int:
        """How many queries (a room state, an action) hold here but not in ``room``."""
        return sum(len(actions - room.optimal_first_actions(own))
                   for state, actions in self.optimal.items()
                   for own in self.states.to_room(state))


def build_candidates(room: MiniGridDynamics, name: str,
                     kwargs: Mapping[str, Any] | None) -> list[CandidateRoom]:
    """Every candidate of :func:`candidate_rooms` for ``room``, built (the slow part)."""
    agent = room.start_states()[0][:3]
    return [CandidateRoom.build(room, name, kwargs, moved)
            for moved in candidate_rooms(name, kwargs, room.seed, agent)]


def minigrid_query_labels(candidates: Sequence[CandidateRoom], query: Query) -> np.ndarray:
    """For each candidate, whether the query's action is optimal at its state there."""
    return np.array([query.action in c.optimal_first_actions(query.state) for c in candidates])


def minigrid_state_label(dynamics: MiniGridDynamics) -> Callable[[State], str]:
    """``"carry:yellow-key doors:yellow-open ahead:goal"``: what a state means to the agent,
    alike in every candidate (Graph2Vec's node labels; a state's own string would be unique)."""
    env, base = dynamics.env, dynamics.env.unwrapped
    colors = [o.color for o in tracked_objects(env) if o.type == "door"]

    def label(state: State) -> str:
        restore(env, state)
        held = base.carrying
        doors = sorted(f"{c}-{DOOR_STATE_NAMES[s]}"
                       for c, s in zip(colors, state[_N_AGENT_FIELDS:]))
        x, y = (int(v) for v in base.front_pos)
        inside = 0 <= x < base.width and 0 <= y < base.height
        ahead = base.grid.get(x, y) if inside else Wall()
        what = "floor" if ahead is None else ahead.type
        if what == "door":
            what += "-" + ("open" if ahead.is_open else "locked" if ahead.is_locked else "closed")
        carried = f"{held.color}-{held.type}" if held else "nothing"
        return f"carry:{carried} doors:{','.join(doors)} ahead:{what}"
    return label


# -- the estimate -------------------------------------------------------------------------------

class MiniGridCandidateMaps:
    """The candidate rooms of one MiniGrid room ("one object elsewhere"), built and embedded
    once (Graph2Vec does not depend on the queries), and the estimate for any queries about
    them, as :class:`~xar_pipeline.user_model.CandidateMaps` is for the key/door room.

    ``room`` is ``MiniGridDynamics(name, seed, agent=..., **kwargs)``. ``own_world_model`` is
    the agent's learned model of it, needed when ``config.own_model`` is "learned".
    ``candidates``: :func:`build_candidates`'s, to reuse them.
    """

    def __init__(self, room: MiniGridDynamics, name: str, kwargs: Mapping[str, Any] | None,
                 config: UserModelConfig, seed: int, own_world_model: WorldModel | None = None,
                 candidates: Sequence[CandidateRoom] | None = None):
        if config.own_model == "learned" and own_world_model is None:
            raise ValueError("config.own_model is 'learned': pass the agent's own_world_model")
        self.room, self.config, self.seed = room, config, seed
        self.candidates = (list(candidates) if candidates is not None
                           else build_candidates(room, name, kwargs))
        self._own = own_world_model
        self._embedded: tuple[np.ndarray, np.ndarray] | None = None
        self._sizes: np.ndarray | None = None

    def estimate(self, queries: Sequence[Query]) -> UserModelEstimate:
        built = self.candidates
        if self._embedded is None:
            graphs = [labelled_graph(c.world_model, minigrid_state_label(c.dynamics))
                      for c in built]
            own = (labelled_graph(self._own, minigrid_state_label(self.room))
                   if self.config.own_model == "learned" else None)
            self._embedded = embed_candidates(graphs, own, self.config, self.seed)
            self._sizes = np.array([c.discriminating_count(built[0]) for c in built])
        labels = [minigrid_query_labels(built, _checked(q, self.room)) for q in queries]
        # the likelihoods are judged against the agent's room, which the user asks about
        surprising = [q.action not in built[0].optimal_first_actions(q.state) for q in queries]
        return estimate_embedded([c.moved for c in built], *self._embedded, labels, surprising,
                                 self._sizes, self.config, self.seed)


def estimate_minigrid_user_model(
    room: MiniGridDynamics,
    name: str,
    kwargs: Mapping[str, Any] | None,
    queries: Sequence[Query],
    config: UserModelConfig,
    seed: int,
    own_world_model: WorldModel | None = None,
    *,
    candidates: Sequence[CandidateRoom] | None = None,
) -> UserModelEstimate:
    """Which room with one object elsewhere the user holds, from ``queries`` (states of
    ``room``, e.g. :func:`parse_minigrid_query`'s), as :func:`~xar_pipeline.user_model.
    estimate_from_queries` estimates it for the key/door room (see
    :class:`MiniGridCandidateMaps`)."""
    return MiniGridCandidateMaps(room, name, kwargs, config, seed, own_world_model,
                                 candidates).estimate(queries)


def _checked(query: Query, room: MiniGridDynamics) -> Query:
    if query.action not in room.action_names:
        raise QueryError(f"query action {shown(query.action)} does not exist; allowed: "
                         f"{', '.join(room.action_names)}")
    return query


__all__ = ["MAX_CANDIDATES", "CandidateRoom", "MiniGridCandidateMaps", "MovedObject", "MovedObjectEnv", "RoomAsIs",
           "StateMap",
           "build_candidates", "candidate_dynamics", "candidate_rooms", "door_cells",
           "estimate_minigrid_user_model", "minigrid_query_labels", "minigrid_state_label",
           "move_object", "named_goals", "optimal_minigrid_actions", "parse_minigrid_query",
           "state_map"]
