"""The key/door world of Sakai, Nagai & Abe (IEEE Access 2023, §IV-A), built on MiniGrid.

Room
    A ``size`` x ``size`` grid whose outer cells are walls. A vertical wall runs down column
    ``door[0]`` with one locked door in it at ``door``. Left of the wall lie the agent's start
    and one or more keys; right of it, the goal, always in the lower-right corner
    ``(size - 2, size - 2)``. Coordinates are MiniGrid's: ``x`` grows to the east, ``y`` to the
    south. Directions: 0 east, 1 south, 2 west, 3 north.

Actions (five, as in the paper)
    0 ``forward``  move one cell ahead if it is empty, the goal, or the open door.
    1 ``left``     turn 90 degrees counter-clockwise.
    2 ``right``    turn 90 degrees clockwise.
    3 ``pickup``   take the key in the cell ahead, if there is one and nothing is carried.
    4 ``open``     open the door ahead, if it is locked and a key is carried (it stays open;
                   there is no action that closes it).
    Any action whose condition does not hold leaves the state unchanged.

Reward and termination
    Reaching the goal gives ``1 - 0.9 * step_count / max_steps`` and terminates the episode;
    every other step gives 0. The episode is truncated after ``max_steps`` steps (default
    ``4 * size**2``).

Observations (``observation=``)
    ``"symbolic"``   the paper's 9 numbers (float32): key x, y; door x, y; agent x, y and
                     direction; holding the key (0/1); door open (0/1). While the key is held
                     its position is the agent's. With several keys, the key shown is the
                     nearest one left on the floor (Manhattan distance, first listed on ties).
    ``"egocentric"`` MiniGrid's encoding of the 7 x 7 view in front of the agent
                     (uint8, shape (7, 7, 3)); a carried key appears in the agent's own cell,
                     as in the paper's Fig. 10.

Layouts
    By default every episode draws a new layout (door, keys) and a new agent start from
    ``np_random``. ``keys``, ``door`` and ``agent_start`` fix those parts; ``layouts`` gives an
    explicit pool to draw from (used to hold layouts out of training). ``reset(options=
    {"layout": layout})`` forces one layout for an episode.

The abstract state is ``(x, y, direction, key_taken, door_open)`` where ``key_taken`` is 0
before any key is taken and ``i + 1`` once key ``i`` is. :func:`transition` is the one place the
dynamics live; the environment, the ideal world model and every later stage use it.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from gymnasium import spaces
from minigrid.core.grid import Grid
from minigrid.core.mission import MissionSpace
from minigrid.core.world_object import Door, Goal, Key
from minigrid.minigrid_env import MiniGridEnv

from xar_pipeline.envs.grid import DIRECTION_NAMES, DIRECTION_VECTORS, Cell, goal_reward
from xar_pipeline.errors import LayoutError
from xar_pipeline.types import State


class Action(IntEnum):
    forward = 0
    left = 1
    right = 2
    pickup = 3
    open = 4


ACTION_NAMES: tuple[str, ...] = tuple(a.name for a in Action)
OBSERVATION_MODES = ("symbolic", "egocentric")
MIN_SIZE, MAX_SIZE = 5, 32
VIEW_SIZE = 7
IMAGE_CACHE = 100_000  # egocentric views an env keeps (147 bytes each)

@dataclass(frozen=True)
class KeyDoorLayout:
    """Where the objects of one room are. ``agent`` is ``(x, y, direction)`` or None (random)."""

    size: int
    keys: tuple[Cell, ...]
    door: Cell
    agent: tuple[int, int, int] | None = None

    def __post_init__(self) -> None:
        # One room, one order: key ``i`` (``key_taken = i + 1``) is the i-th in sorted order.
        object.__setattr__(self, "keys", tuple(sorted(tuple(k) for k in self.keys)))

    @property
    def goal(self) -> Cell:
        return (self.size - 2, self.size - 2)

    @property
    def wall_x(self) -> int:
        return self.door[0]

    @property
    def room(self) -> "KeyDoorLayout":
        """This layout with any agent start: the same keys, door and goal."""
        return KeyDoorLayout(self.size, self.keys, self.door)

    @property
    def layout_id(self) -> str:
        """A stable, file-name-safe name, e.g. ``s7_k1-3_d3-2`` (start not included)."""
        keys = "_".join(f"k{x}-{y}" for x, y in self.keys)
        return f"s{self.size}_{keys}_d{self.door[0]}-{self.door[1]}"

    def describe(self) -> str:
        """``"keys [[1, 4]], door [3, 2]"``: the room in a few words (the report's)."""
        return f"keys {[list(k) for k in self.keys]}, door {list(self.door)}"

    def problems(self) -> list[tuple[str, str]]:
        """Every reason this layout is impossible, as ``(field, message)`` pairs."""
        found: list[tuple[str, str]] = []
        s = self.size
        if not (MIN_SIZE <= s <= MAX_SIZE):
            return [("size", f"got {s}; allowed: an integer from {MIN_SIZE} to {MAX_SIZE}")]
        dx, dy = self.door
        if not (2 <= dx <= s - 3 and 1 <= dy <= s - 2):
            found.append(("door", f"got {list(self.door)}; the door must be in the dividing "
                          f"wall: x from 2 to {s - 3}, y from 1 to {s - 2}"))
            return found
        if not self.keys:
            found.append(("keys", "got no key; allowed: one or more [x, y] cells left of the wall"))
        for i, (kx, ky) in enumerate(self.keys):
            if not (1 <= kx < dx and 1 <= ky <= s - 2):
                found.append((f"keys[{i}]", f"got {[kx, ky]}; a key must be on a free cell left of "
                              f"the wall at x={dx}: x from 1 to {dx - 1}, y from 1 to {s - 2}"))
        if len(set(self.keys)) != len(self.keys):
            found.append(("keys", f"got {[list(k) for k in self.keys]}; two keys share a cell"))
        if self.agent is not None:
            ax, ay, ad = self.agent
            if not (1 <= ax < dx and 1 <= ay <= s - 2):
                found.append(("agent", f"got {list(self.agent)}; the agent must start on a free "
                              f"cell left of the wall: x from 1 to {dx - 1}, y from 1 to {s - 2}"))
            elif (ax, ay) in self.keys:
                found.append(("agent", f"got {list(self.agent)}; the agent cannot start on a key"))
            if ad not in range(4):
                found.append(("agent", f"got direction {ad}; allowed: 0 east, 1 south, 2 west, "
                              "3 north"))
        if not found and not self.left_cells():
            found.append(("keys", f"got {[list(k) for k in self.keys]}; the keys fill every cell "
                          "left of the wall, leaving none for the agent"))
        elif not found and not self.solvable():
            found.append(("keys", f"got {[list(k) for k in self.keys]}; they block every way "
                          "from the start to the door"))
        return found

    # Cached: every env checks its layouts when built and at each reset, and a search of the
    # room per check made a pool of two-key rooms take a second per env (2 ms per reset).
    @functools.cache
    def solvable(self) -> bool:
        """Whether the goal can be reached from every start. One key never blocks the way (it
        can be taken from any side); with several, the ones left on the floor can."""
        if len(self.keys) < 2:
            return True
        starts = self.start_states()
        successors: dict[State, list[State]] = {}
        frontier, reaches_goal = list(starts), set()
        while frontier:  # every state reachable from a start, and which reach the goal at once
            state = frontier.pop()
            if state in successors:
                continue
            outcomes = [transition(self, state, a) for a in range(len(Action))]
            successors[state] = [nxt for nxt, _ in outcomes]
            if any(reached for _, reached in outcomes):
                reaches_goal.add(state)
            frontier.extend(nxt for nxt, _ in outcomes if nxt not in successors)
        predecessors: dict[State, list[State]] = {}
        for state, nexts in successors.items():
            for nxt in nexts:
                predecessors.setdefault(nxt, []).append(state)
        frontier = list(reaches_goal)
        while frontier:  # back from the goal
            for previous in predecessors.get(frontier.pop(), []):
                if previous not in reaches_goal:
                    reaches_goal.add(previous)
                    frontier.append(previous)
        return all(start in reaches_goal for start in starts)

    def check(self) -> "KeyDoorLayout":
        """Return self, or raise :class:`LayoutError` listing every problem."""
        problems = self.problems()
        if problems:
            raise LayoutError("; ".join(f"{field}: {msg}" for field, msg in problems))
        return self

    def left_cells(self) -> list[Cell]:
        """The free cells left of the wall where the agent may start."""
        return [(x, y) for x in range(1, self.wall_x) for y in range(1, self.size - 1)
                if (x, y) not in self.keys]

    def start_states(self) -> list[State]:
        """Every state an episode of this layout can start in."""
        if self.agent is not None:
            return [(*self.agent, 0, 0)]
        return [(x, y, d, 0, 0) for x, y in self.left_cells() for d in range(4)]

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"size": self.size, "keys": [list(k) for k in self.keys],
                               "door": list(self.door)}
        if self.agent is not None:
            out["agent"] = list(self.agent)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "KeyDoorLayout":
        """The layout :meth:`to_dict` wrote (as results.json holds it)."""
        agent = data.get("agent")
        return cls(data["size"], tuple(map(tuple, data["keys"])), tuple(data["door"]),
                   tuple(agent) if agent else None)


def count_placements(size: int, n_keys: int = 1) -> int:
    """How many (door, keys) placements :func:`all_layouts` tries: an upper bound on the rooms,
    cheap to compute, so that a manifest can be refused before the enumeration starts."""
    inner = size - 2
    return sum(inner * math.comb((dx - 1) * inner, n_keys) for dx in range(2, size - 2))


def all_layouts(size: int, n_keys: int = 1) -> list[KeyDoorLayout]:
    """Every valid (door, keys) layout of a room, in a fixed order; agent start left random."""
    layouts = []
    for dx in range(2, size - 2):
        cells = [(x, y) for x in range(1, dx) for y in range(1, size - 1)]
        for dy in range(1, size - 1):
            for keys in itertools.combinations(cells, n_keys):
                layout = KeyDoorLayout(size, keys, (dx, dy))
                if not layout.problems():  # several keys can block the way or fill the room
                    layouts.append(layout)
    return layouts


def cell_at(layout: KeyDoorLayout, state: State, x: int, y: int) -> str:
    """What occupies cell (x, y) in ``state``: wall, door, open_door, key, goal or empty."""
    s = layout.size
    if x <= 0 or y <= 0 or x >= s - 1 or y >= s - 1:
        return "wall"
    if x == layout.wall_x:
        if y != layout.door[1]:
            return "wall"
        return "open_door" if state[4] else "door"
    if (x, y) == layout.goal:
        return "goal"
    key_taken = state[3]
    for i, key in enumerate(layout.keys):
        if key == (x, y) and key_taken != i + 1:
            return "key"
    return "empty"


def transition(layout: KeyDoorLayout, state: State, action: int) -> tuple[State, bool]:
    """The true dynamics: ``(next_state, reached_goal)`` for one action in ``state``."""
    x, y, d, key_taken, door_open = state
    vx, vy = DIRECTION_VECTORS[d]
    fx, fy = x + vx, y + vy
    if action == Action.forward:
        ahead = cell_at(layout, state, fx, fy)
        if ahead in ("empty", "goal", "open_door"):
            return (fx, fy, d, key_taken, door_open), ahead == "goal"
    elif action == Action.left:
        return (x, y, (d - 1) % 4, key_taken, door_open), False
    elif action == Action.right:
        return (x, y, (d + 1) % 4, key_taken, door_open), False
    elif action == Action.pickup:
        if key_taken == 0 and (fx, fy) in layout.keys:
            return (x, y, d, layout.keys.index((fx, fy)) + 1, door_open), False
    elif action == Action.open:
        if key_taken and not door_open and (fx, fy) == layout.door:
            return (x, y, d, key_taken, 1), False
    elif action not in range(len(Action)):
        raise ValueError(f"action {action!r} is not one of 0..{len(Action) - 1} ({ACTION_NAMES})")
    return state, False


def symbolic_observation(layout: KeyDoorLayout, state: State) -> np.ndarray:
    """The paper's 9-number observation of ``state`` (see the module docstring)."""
    x, y, d, key_taken, door_open = state
    if key_taken:
        kx, ky = x, y
    else:
        kx, ky = min(layout.keys, key=lambda k: abs(k[0] - x) + abs(k[1] - y))
    return np.array([kx, ky, layout.door[0], layout.door[1], x, y, d,
                     1 if key_taken else 0, door_open], dtype=np.float32)


def egocentric_images(layout: KeyDoorLayout) -> Callable[[State], np.ndarray]:
    """``image(state)``: the ``"egocentric"`` observation of each state of ``layout``'s room
    (MiniGrid's 7 x 7 x 3 view, a carried key in the agent's cell), from one env of its own."""
    room = layout.room
    env = KeyDoorEnv(size=room.size, layouts=[room], observation="egocentric")
    return env.observe  # the env's one room: no layout to switch to (and check) per view


def state_label(state: State) -> str:
    """A short human-readable name of a state, e.g. ``(1,2) east, key 1, door closed``."""
    x, y, d, key_taken, door_open = state
    key = f"key {key_taken}" if key_taken else "no key"
    return f"({x},{y}) {DIRECTION_NAMES[d]}, {key}, door {'open' if door_open else 'closed'}"


@dataclass(frozen=True)
class KeyDoorDynamics:
    """The true dynamics of one layout, for :func:`~xar_pipeline.world_model.enumerate_world_model`.

    The goal edge's ``reward`` is 1, the reward before the time penalty of the episode.
    """

    layout: KeyDoorLayout
    action_names: tuple[str, ...] = ACTION_NAMES

    def start_states(self) -> list[State]:
        return self.layout.start_states()

    def outcomes(self, state: State, action: int) -> list[tuple[State, float, float, bool]]:
        next_state, reached_goal = transition(self.layout, state, action)
        return [(next_state, 1.0, 1.0 if reached_goal else 0.0, reached_goal)]


def keydoor_spaces(size: int, observation: str) -> tuple[spaces.Box, spaces.Discrete]:
    """The observation and action spaces of a ``size`` room in an observation mode."""
    if observation == "symbolic":
        seen = spaces.Box(0, size - 1, shape=(9,), dtype=np.float32)
    else:
        seen = spaces.Box(0, 255, shape=(VIEW_SIZE, VIEW_SIZE, 3), dtype=np.uint8)
    return seen, spaces.Discrete(len(Action))


class KeyDoorEnv(MiniGridEnv):
    """The key/door world; see the module docstring for the full spec."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    action_names = ACTION_NAMES

    def __init__(
        self,
        size: int = 7,
        keys: Sequence[Cell] | None = None,
        door: Cell | None = None,
        agent_start: tuple[int, int, int] | None = None,
        n_keys: int = 1,
        layouts: Sequence[KeyDoorLayout] | None = None,
        observation: str = "symbolic",
        max_steps: int | None = None,
        render_mode: str | None = None,
    ):
        if observation not in OBSERVATION_MODES:
            raise ValueError(f"observation={observation!r}; allowed: {OBSERVATION_MODES}")
        if layouts is None:
            layouts = [
                layout for layout in all_layouts(size, len(keys) if keys else n_keys)
                if (keys is None or set(layout.keys) == {tuple(k) for k in keys})
                and (door is None or layout.door == tuple(door))
            ]
            if agent_start is not None:
                layouts = [KeyDoorLayout(size, l.keys, l.door, tuple(agent_start))
                           for l in layouts]
            if not layouts:
                # Say exactly why by checking the fixed parts as one layout.
                KeyDoorLayout(size, tuple(map(tuple, keys or ())), tuple(door or (0, 0)),
                              tuple(agent_start) if agent_start else None).check()
                raise LayoutError(f"no valid layout of size {size} has keys={keys}, door={door}")
        if not layouts:
            raise LayoutError("layouts: got none; give at least one room")
        for layout in layouts:
            layout.check()
        self.layouts: tuple[KeyDoorLayout, ...] = tuple(layouts)
        self.observation_mode = observation
        super().__init__(
            mission_space=MissionSpace(mission_func=lambda: "take the key, open the door, "
                                       "reach the goal"),
            grid_size=size,
            max_steps=max_steps if max_steps is not None else 4 * size * size,
            see_through_walls=False,
            agent_view_size=VIEW_SIZE,
            render_mode=render_mode,
        )
        self.observation_space, self.action_space = keydoor_spaces(size, observation)
        self.layout: KeyDoorLayout = self.layouts[0]
        self.state: State = self.layout.start_states()[0]
        self._built_for: tuple | None = None  # (layout, key_taken, door_open) of self.grid
        # MiniGrid's gen_obs is most of an egocentric step (0.5 ms); a view depends on the
        # layout and the state only, and rollouts and training revisit the same ones
        self._images: dict[tuple[KeyDoorLayout, State], np.ndarray] = {}

    # -- gymnasium API -------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        # gymnasium.Env.reset seeds np_random; MiniGridEnv.reset would build its own grid.
        super(MiniGridEnv, self).reset(seed=seed)
        layout = (options or {}).get("layout")
        if layout is None:
            layout = self.layouts[int(self.np_random.integers(len(self.layouts)))]
        starts = layout.check().start_states()
        self.layout = layout
        self.set_state(starts[int(self.np_random.integers(len(starts)))])
        self.step_count = 0
        return self._observe(), {}

    def step(self, action):
        self.step_count += 1
        next_state, reached_goal = transition(self.layout, self.state, int(action))
        if next_state != self.state:
            self.set_state(next_state)
        reward = goal_reward(self.step_count, self.max_steps) if reached_goal else 0.0
        truncated = not reached_goal and self.step_count >= self.max_steps
        return self._observe(), reward, reached_goal, truncated, {}

    # -- state, observations and rendering ----------------------------------------------------

    @property
    def layout_id(self) -> str:
        return self.layout.layout_id

    def set_state(self, state: State, layout: KeyDoorLayout | None = None) -> None:
        """Put the room in ``state`` (of ``layout``, default the current one).

        The MiniGrid grid is kept in step only for rendering and egocentric views.
        """
        if layout is not None:
            self.layout = layout.check()
        if self._built_for != (self.layout, state[3], state[4]):
            self._build_grid(state)
        self.state = state
        self.agent_pos = (state[0], state[1])
        self.agent_dir = state[2]

    def observe(self, state: State, layout: KeyDoorLayout | None = None) -> np.ndarray:
        """The observation of ``state`` in this env's observation mode (moves the env there)."""
        if self.observation_mode == "symbolic":
            return symbolic_observation(layout or self.layout, state)
        self.set_state(state, layout)
        return self._observe()

    def _observe(self) -> np.ndarray:
        if self.observation_mode == "symbolic":
            return symbolic_observation(self.layout, self.state)
        key = (self.layout, self.state)
        if key not in self._images:
            if len(self._images) >= IMAGE_CACHE:
                self._images.clear()
            self._images[key] = self.gen_obs()["image"]
        return self._images[key].copy()

    def _build_grid(self, state: State) -> None:
        layout, size = self.layout, self.layout.size
        grid = Grid(size, size)
        grid.wall_rect(0, 0, size, size)
        grid.vert_wall(layout.wall_x, 1, size - 2)
        door_open = bool(state[4])
        grid.set(*layout.door, Door("yellow", is_open=door_open, is_locked=not door_open))
        grid.set(*layout.goal, Goal())
        self.carrying = None
        for i, key in enumerate(layout.keys):
            if state[3] == i + 1:
                self.carrying = Key("yellow")
            else:
                grid.set(*key, Key("yellow"))
        self.grid = grid
        self._built_for = (layout, state[3], state[4])

    def _gen_grid(self, width: int, height: int) -> None:  # MiniGridEnv's abstract hook
        self._build_grid(self.state)
