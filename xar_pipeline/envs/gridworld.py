"""The grid world of Cruz et al.'s memory-, learning- and introspection-based explanations.

Grid
    ``width`` x ``height`` cells; ``x`` grows to the east, ``y`` to the south (as in the key/door
    world). The default is the talk's 3 x 4 world: 4 columns, 3 rows, the agent starting in the
    top-left corner ``(0, 0)`` (the talk's state 0), the goal ("the green position") in the
    bottom-right corner ``(3, 2)`` and the aversive state just above it, ``(3, 1)``. ``walls``
    are optional blocked cells.

Actions (four, in the talk's order)
    0 ``down`` (south, y + 1), 1 ``up`` (north), 2 ``right`` (east, x + 1), 3 ``left`` (west).

Dynamics
    Deterministic when ``slip`` is 0. With ``slip`` > 0 (the stochastic task) the move goes,
    with probability ``slip``, to one of the two perpendicular directions instead (half each),
    as in Russell and Norvig's grid world. Moving into a wall leaves the agent where it is.
    Moving off the grid ends the episode as a failure when ``off_grid`` is ``"fail"`` (the
    default: the talk's ``P_s = 0`` and ``Q ≈ -1`` for going up or left from state 0 say that
    leaving the grid fails), or leaves the agent where it is when ``"stay"``.

Reward and termination
    ``goal_reward`` (1) on reaching the goal; ``fail_reward`` (-1) on the aversive state or off
    the grid; ``step_reward`` (-0.01) otherwise. The goal, the aversive state and leaving the
    grid terminate the episode; it is truncated after ``max_steps`` steps. ``info["is_success"]``
    is True on the step that reaches the goal.

States and observations
    The abstract state is the cell ``(x, y)``; off the grid it is ``OFF_GRID`` ``(-1, -1)``.
    Observations are integer indices ``y * width + x``, and ``width * height`` for off the grid.
:meth:`GridWorld.outcomes` is the one place the dynamics live; the env samples from it and the
ideal world model enumerates it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from xar_pipeline.envs.finite import FiniteMDPEnv
from xar_pipeline.errors import LayoutError
from xar_pipeline.types import State

ACTION_NAMES: tuple[str, ...] = ("down", "up", "right", "left")
#: The compass direction of each action (y grows to the south).
DIRECTIONS: tuple[str, ...] = ("south", "north", "east", "west")
MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0))
#: The two directions perpendicular to each action (a slip goes to one of them).
PERPENDICULAR = ((2, 3), (2, 3), (0, 1), (0, 1))
OFF_GRID: State = (-1, -1)
OFF_GRID_MODES = ("fail", "stay")
Cell = tuple[int, int]


@dataclass(frozen=True)
class GridWorld:
    """One grid world: its layout, rewards and stochasticity. Satisfies
    :class:`~xar_pipeline.world_model.Dynamics`."""

    width: int = 4
    height: int = 3
    start: Cell = (0, 0)
    goal: Cell = (3, 2)
    aversive: tuple[Cell, ...] = ((3, 1),)
    walls: tuple[Cell, ...] = ()
    slip: float = 0.0
    off_grid: str = "fail"
    goal_reward: float = 1.0
    fail_reward: float = -1.0
    step_reward: float = -0.01

    action_names = ACTION_NAMES

    def __post_init__(self) -> None:
        for name in ("start", "goal"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        for name in ("aversive", "walls"):
            object.__setattr__(self, name, tuple(tuple(c) for c in getattr(self, name)))

    @property
    def n_cells(self) -> int:
        return self.width * self.height

    @property
    def n_states(self) -> int:
        """Observation indices: every cell, and one for off the grid."""
        return self.n_cells + 1

    def inside(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.width and 0 <= cell[1] < self.height

    def index_of(self, state: State) -> int:
        return self.n_cells if tuple(state) == OFF_GRID else state[1] * self.width + state[0]

    def state_of(self, index: int) -> State:
        index = int(index)
        return OFF_GRID if index == self.n_cells else (index % self.width, index // self.width)

    def cells(self) -> list[Cell]:
        """Every cell the agent can be in (walls excluded), row by row."""
        return [(x, y) for y in range(self.height) for x in range(self.width)
                if (x, y) not in self.walls]

    def is_terminal(self, state: State) -> bool:
        return tuple(state) == OFF_GRID or state == self.goal or state in self.aversive

    def problems(self) -> list[tuple[str, str]]:
        """Every reason this world is impossible, as ``(field, message)`` pairs."""
        found: list[tuple[str, str]] = []
        size = f"x from 0 to {self.width - 1}, y from 0 to {self.height - 1}"
        named = [("start", self.start), ("goal", self.goal)]
        named += [(f"aversive[{i}]", c) for i, c in enumerate(self.aversive)]
        named += [(f"walls[{i}]", c) for i, c in enumerate(self.walls)]
        seen: dict[Cell, str] = {}
        for name, cell in named:
            if not self.inside(cell):
                found.append((name, f"got {list(cell)}; a cell of the grid is {size}"))
            elif cell in seen:
                found.append((name, f"got {list(cell)}, which {seen[cell]} already takes"))
            else:
                seen[cell] = name
        if not found and not self.goal_reachable():
            found += self._blocking()
        return found

    def _blocking(self) -> list[tuple[str, str]]:
        """What cuts the goal off from the start: the walls (which the agent cannot pass),
        the aversive cells (which end the episode), or only the two together."""
        walls, aversive = [list(c) for c in self.walls], [list(c) for c in self.aversive]
        by_walls = not replace(self, aversive=()).goal_reachable()
        by_aversive = not replace(self, walls=()).goal_reachable()
        cannot = "the goal cannot be reached from the start"
        found = []
        if by_walls:
            found.append(("walls", f"got {walls}; {cannot} past the walls"))
        if by_aversive:
            found.append(("aversive", f"got {aversive}; {cannot} without entering an aversive "
                          "cell, which ends the episode"))
        if not found:
            found.append(("aversive", f"got {aversive}; together with the walls {walls}, "
                          f"{cannot} without entering an aversive cell, which ends the "
                          "episode"))
        return found

    def check(self) -> "GridWorld":
        """Return self, or raise :class:`LayoutError` listing every problem."""
        problems = self.problems()
        if problems:
            raise LayoutError("; ".join(f"{name}: {message}" for name, message in problems))
        return self

    def goal_reachable(self) -> bool:
        frontier, seen = [self.start], {self.start}
        while frontier:
            state = frontier.pop()
            if state == self.goal:
                return True
            if self.is_terminal(state):
                continue
            for action in range(len(ACTION_NAMES)):
                nxt = self.move(state, action)
                if nxt not in seen:
                    seen.add(nxt)
                    frontier.append(nxt)
        return False

    def move(self, state: State, direction: int) -> State:
        """Where moving in ``direction`` from ``state`` leads, without slipping."""
        dx, dy = MOVES[direction]
        cell = (state[0] + dx, state[1] + dy)
        if not self.inside(cell):
            return OFF_GRID if self.off_grid == "fail" else tuple(state)
        return tuple(state) if cell in self.walls else cell

    def reward(self, next_state: State) -> float:
        if next_state == self.goal:
            return self.goal_reward
        return self.fail_reward if self.is_terminal(next_state) else self.step_reward

    # -- Dynamics, for the ideal world model -------------------------------------------------

    def start_states(self) -> list[State]:
        return [self.start]

    def outcomes(self, state: State, action: int) -> list[tuple[State, float, float, bool]]:
        """``(next_state, probability, reward, terminated)`` of each outcome, merged where two
        directions lead to the same state, in a fixed order."""
        weights = {MOVES[action]: 1.0 - self.slip}
        for side in PERPENDICULAR[action]:
            weights[MOVES[side]] = weights.get(MOVES[side], 0.0) + self.slip / 2
        merged: dict[State, float] = {}
        for direction, move in enumerate(MOVES):
            p = weights.get(move, 0.0)
            if p > 0:
                nxt = self.move(state, direction)
                merged[nxt] = merged.get(nxt, 0.0) + p
        return [(nxt, p, self.reward(nxt), self.is_terminal(nxt)) for nxt, p in merged.items()]

    def to_dict(self) -> dict[str, Any]:
        return {"width": self.width, "height": self.height, "start": list(self.start),
                "goal": list(self.goal), "aversive": [list(c) for c in self.aversive],
                "walls": [list(c) for c in self.walls], "slip": self.slip,
                "off_grid": self.off_grid}


def state_label(state: State) -> str:
    """A readable name of a grid-world state: ``"(1,2)"``, or ``"off the grid"``."""
    return "off the grid" if tuple(state) == OFF_GRID else f"({state[0]},{state[1]})"


class GridWorldEnv(FiniteMDPEnv):
    """A gymnasium env of one :class:`GridWorld`; see the module docstring for its spec.

    The default is the talk's deterministic task (``xar/GridWorld-v0``);
    ``GridWorldEnv(GridWorld(slip=0.2))`` is its stochastic one (``xar/GridWorldStochastic-v0``,
    the slip of experiments/gridworld.yaml). Episodes are truncated after 100 steps.
    """

    action_names = ACTION_NAMES

    def __init__(self, world: GridWorld = GridWorld(), max_steps: int = 100):
        super().__init__(world, max_steps)

    @property
    def world(self) -> GridWorld:
        return self.mdp

    def is_success(self, state: State) -> bool:
        return state == self.world.goal
