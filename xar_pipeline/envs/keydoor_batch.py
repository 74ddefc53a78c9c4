"""Many copies of the key/door room stepped at once, in numpy arrays.

:func:`~xar_pipeline.envs.keydoor.transition` is the room's dynamics for one state; training,
evaluation and Monte Carlo rollouts step hundreds of copies, and one Python call per copy and
step was most of their time. :class:`KeyDoorBatch` holds every copy's state as a row of an
array and steps the rows with a few array operations, exactly as ``transition`` would (a test
runs both side by side). :class:`~xar_pipeline.envs.keydoor_vec.KeyDoorVecEnv` is the same
batch as a stable-baselines3 ``VecEnv`` for PPO's training (in a module of its own: only a
training needs SB3 and torch).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
from gymnasium.utils import seeding

from xar_pipeline.envs.grid import DIRECTION_VECTORS, goal_reward
from xar_pipeline.envs.keydoor import ACTION_NAMES, KeyDoorLayout, egocentric_images
from xar_pipeline.types import State

#: what a cell of :attr:`KeyDoorBatch.cells` holds; key ``i`` of a room is ``KEY + i``
EMPTY, WALL, DOOR, GOAL, KEY = 0, 1, 2, 3, 4
_DIRECTIONS = np.array(DIRECTION_VECTORS, dtype=np.int64)
#: a missing key's coordinates (a room with fewer keys than the pool's most): never nearest
_NO_KEY = 10_000


class KeyDoorBatch:
    """``n`` copies of the key/door room, each in one of ``layouts``, as arrays.

    Row ``i`` is in room ``layouts[room[i]]``, in state ``states[i]`` (``x, y, direction,
    key_taken, door_open``), ``step_count[i]`` steps into its episode. Rows are put somewhere
    with :meth:`put` and moved with :meth:`step`; the reward and the episode's end are the
    env's.
    """

    def __init__(self, layouts: Sequence[KeyDoorLayout], n: int, observation: str = "symbolic",
                 max_steps: int | None = None):
        sizes = {layout.size for layout in layouts}
        if len(sizes) != 1:
            raise ValueError(f"layouts of one size only; got sizes {sorted(sizes)}")
        self.layouts = tuple(layout.check() for layout in layouts)
        self.size = size = sizes.pop()
        self.max_steps = max_steps if max_steps is not None else 4 * size * size
        self.observation = observation
        most_keys = max(len(layout.keys) for layout in self.layouts)
        self.cells = np.full((len(self.layouts), size, size), EMPTY, dtype=np.int64)
        self.keys = np.full((len(self.layouts), most_keys, 2), _NO_KEY, dtype=np.int64)
        self.doors = np.array([layout.door for layout in self.layouts], dtype=np.int64)
        for i, layout in enumerate(self.layouts):
            grid = self.cells[i]
            grid[[0, -1], :] = grid[:, [0, -1]] = WALL
            grid[layout.wall_x, :] = WALL
            grid[layout.door] = DOOR
            grid[layout.goal] = GOAL
            for k, key in enumerate(layout.keys):
                grid[key] = KEY + k
                self.keys[i, k] = key
        self._room_of = {layout: i for i, layout in enumerate(self.layouts)}
        self._starts = [np.array(layout.start_states(), dtype=np.int64)
                        for layout in self.layouts]
        self.room = np.zeros(n, dtype=np.int64)
        self.states = np.tile(np.array(self.layouts[0].start_states()[0], dtype=np.int64), (n, 1))
        self.step_count = np.zeros(n, dtype=np.int64)
        # egocentric views come from MiniGrid's renderer, one env per room (each caches its views)
        self._view_envs: dict[int, Callable[[State], np.ndarray]] = {}

    def __len__(self) -> int:
        return len(self.states)

    def put(self, rows: np.ndarray, states: np.ndarray, room: np.ndarray | int,
            step_count: np.ndarray | int = 0) -> None:
        """Put ``rows`` in ``states`` of ``room`` (indices into ``layouts``) at ``step_count``."""
        self.states[rows] = states
        self.room[rows] = room
        self.step_count[rows] = step_count

    def state(self, row: int) -> State:
        return tuple(int(v) for v in self.states[row])

    def states_of(self, rows: np.ndarray) -> list[State]:
        return [tuple(state) for state in self.states[rows].tolist()]

    def new_episode(self, row: int, rng: np.random.Generator,
                    layout: KeyDoorLayout | None = None) -> None:
        """Row ``row``'s next episode, its room (``layout``, or one drawn) and start drawn from
        ``rng`` as :meth:`KeyDoorEnv.reset` draws them from its ``np_random``."""
        if layout is None:
            room = int(rng.integers(len(self.layouts)))
        elif layout in self._room_of:
            room = self._room_of[layout]
        else:
            raise ValueError(f"layout {layout.layout_id} is not one of this batch's rooms")
        starts = self._starts[room]
        self.put(row, starts[int(rng.integers(len(starts)))], room, 0)

    # -- the Rollouts protocol of agents/evaluate.py -----------------------------------------

    def begin(self, rows: np.ndarray, seeds: Sequence[int], layouts: Sequence) -> None:
        """Each of ``rows`` starts an episode in its layout, the start drawn as an env reset
        with its seed draws it."""
        for row, seed, layout in zip(rows, seeds, layouts):
            self.new_episode(int(row), seeding.np_random(int(seed))[0], layout)

    def place(self, rows: np.ndarray, seeds: Sequence[int], state: State, step_count: int
              ) -> None:
        """Put ``rows`` in ``state`` of the batch's one room, ``step_count`` steps into an
        episode (the dynamics are deterministic: the seeds change nothing)."""
        if len(self.layouts) != 1:
            raise ValueError("place() needs a batch of one room")
        self.put(rows, np.array(state, dtype=np.int64), 0, step_count)

    def step(self, rows: np.ndarray, actions: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step of each of ``rows`` with its action: ``(reward, terminated, truncated)``,
        each an array over ``rows``, as :meth:`KeyDoorEnv.step` gives them."""
        actions = np.asarray(actions, dtype=np.int64)
        if actions.size and (actions.min() < 0 or actions.max() >= len(ACTION_NAMES)):
            raise ValueError(f"actions must be 0..{len(ACTION_NAMES) - 1} {ACTION_NAMES}; got "
                             f"{sorted(set(actions.tolist()) - set(range(len(ACTION_NAMES))))}")
        room = self.room[rows]
        x, y, d, key_taken, door_open = self.states[rows].T
        ahead_x, ahead_y = x + _DIRECTIONS[d, 0], y + _DIRECTIONS[d, 1]
        ahead = self.cells[room, ahead_x, ahead_y]
        # a key's cell is empty once that key is taken
        key_there = (ahead >= KEY) & (key_taken != ahead - KEY + 1)
        passable = ((ahead == EMPTY) | (ahead == GOAL) | ((ahead == DOOR) & (door_open == 1))
                    | ((ahead >= KEY) & ~key_there))
        moves = (actions == 0) & passable
        reached = moves & (ahead == GOAL)
        turn = np.where(actions == 1, -1, np.where(actions == 2, 1, 0))
        picks = (actions == 3) & (key_taken == 0) & key_there
        opens = (actions == 4) & (key_taken > 0) & (door_open == 0) & (ahead == DOOR)
        self.states[rows] = np.stack([
            np.where(moves, ahead_x, x), np.where(moves, ahead_y, y), (d + turn) % 4,
            np.where(picks, ahead - KEY + 1, key_taken), np.where(opens, 1, door_open)], axis=1)
        self.step_count[rows] += 1
        steps = self.step_count[rows]
        reward = np.where(reached, goal_reward(steps, self.max_steps), 0.0)
        return reward, reached, ~reached & (steps >= self.max_steps)

    def wait(self, rows: np.ndarray) -> np.ndarray:
        """Spend a step of each of ``rows`` in place (every action blocked); whether its
        episode ends there (truncated)."""
        self.step_count[rows] += 1
        return self.step_count[rows] >= self.max_steps

    def observe(self, rows: np.ndarray) -> np.ndarray:
        """The observations of ``rows``, as :meth:`KeyDoorEnv.observe` gives them."""
        if self.observation == "egocentric":
            rows = np.atleast_1d(rows)
            return np.stack([self._images(int(room))(state) for room, state in
                             zip(self.room[rows], self.states_of(rows))])
        states, room = self.states[rows], self.room[rows]
        x, y, key_taken = states[:, 0], states[:, 1], states[:, 3]
        keys = self.keys[room]
        distance = np.abs(keys[..., 0] - x[:, None]) + np.abs(keys[..., 1] - y[:, None])
        nearest = keys[np.arange(len(rows)), distance.argmin(axis=1)]  # first on ties
        held = key_taken > 0
        key_x, key_y = np.where(held, x, nearest[:, 0]), np.where(held, y, nearest[:, 1])
        door = self.doors[room]
        return np.stack([key_x, key_y, door[:, 0], door[:, 1], x, y, states[:, 2],
                         held, states[:, 4]], axis=1).astype(np.float32)

    def _images(self, room: int) -> Callable[[State], np.ndarray]:
        if room not in self._view_envs:
            self._view_envs[room] = egocentric_images(self.layouts[room])
        return self._view_envs[room]
