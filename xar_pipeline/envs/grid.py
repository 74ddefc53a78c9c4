"""The grid geometry every world on MiniGrid's grid shares (the key/door room, any MiniGrid
env): directions, the cells around the agent, and the reward of reaching the goal.

A state's first three ints are the agent's ``x``, ``y`` (x grows to the east, y to the south,
MiniGrid's coordinates) and direction (0 east, 1 south, 2 west, 3 north).
"""

from __future__ import annotations

from xar_pipeline.types import State

DIRECTION_VECTORS = ((1, 0), (0, 1), (-1, 0), (0, -1))
DIRECTION_NAMES = ("east", "south", "west", "north")

Cell = tuple[int, int]


def ahead_of(state: State) -> Cell:
    """The cell the agent faces in ``state``."""
    return cell_at_offset(state, 1, 0)


def cell_at_offset(state: State, ahead: int, right: int) -> Cell:
    """The cell ``ahead`` cells in front of the agent and ``right`` cells to its right."""
    dx, dy = DIRECTION_VECTORS[state[2] % 4]
    return state[0] + ahead * dx - right * dy, state[1] + ahead * dy + right * dx


def goal_reward(step: int, max_steps: int) -> float:
    """The reward of reaching the goal at episode step ``step``: ``1 - 0.9 step / max_steps``
    (MiniGrid's, so that a shorter way pays more)."""
    return 1.0 - 0.9 * step / max_steps
