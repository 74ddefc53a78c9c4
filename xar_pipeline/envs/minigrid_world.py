"""A world model for any MiniGrid state: the state as a tuple of ints, put into and read out of
MiniGrid's own objects, and the dynamics as MiniGrid's own ``step``.

No transition rule is written here: :class:`MiniGridDynamics` restores a state into a reset
env, calls the env's ``step`` and captures what came out, so the ideal world model
(:func:`~xar_pipeline.world_model.enumerate_world_model`) is exactly what MiniGrid does.

State layout
    ``(agent_x, agent_y, agent_dir, carrying_type, carrying_color, *doors, *movables)``

    ======== =================================================================================
    0, 1     the agent's cell (MiniGrid's coordinates: x grows to the east, y to the south)
    2        its direction, MiniGrid's ``agent_dir``: 0 east, 1 south, 2 west, 3 north
    3, 4     what it carries: ``OBJECT_TO_IDX`` type and ``COLOR_TO_IDX`` colour; ``(0, 0)``
             for nothing (type 0 is "unseen", which is never carried)
    doors    one int per door, in grid order (row by row) at reset: ``STATE_TO_IDX``,
             0 open, 1 closed, 2 locked (a door never moves)
    movables two ints per object the agent can pick up (keys, balls, boxes) and per object
             inside a box, in grid order at reset, a box's content right after the box: its
             cell ``(x, y)``, or :data:`CARRIED` ``(-1, -1)``, :data:`IN_BOX` ``(-2, -2)``, or
             :data:`GONE` ``(-3, -3)`` for a box that was opened (MiniGrid replaces an opened
             box by its content)
    ======== =================================================================================

    Walls, floor, goals and lava never change and are not in the state; nor is the step
    count: :func:`restore` sets a fixed one, so rewards and truncation do not depend on how a
    state was reached. :func:`state_fields` names every int, :func:`tracked_objects` says
    which object each slot is about.

The objects of a state are the env's own instances, found by :func:`capture` or
:func:`restore` at their first call after a reset, which must come before any step (a
``ValueError`` says so otherwise; :class:`MiniGridDynamics` captures at once). They are kept
on the env, so a ``copy.deepcopy`` of it mid-episode is captured and restored too. MiniGrid's
missions compare objects by identity (KeyCorridor succeeds when ``carrying == self.obj``), so
a restore moves those very objects instead of building new ones.
"""

from __future__ import annotations

import copy
import difflib
from dataclasses import dataclass
from typing import Any, Sequence

import gymnasium as gym
import minigrid  # noqa: F401  (registers MiniGrid's envs with gymnasium)
import numpy as np
from minigrid.core.constants import COLOR_TO_IDX, OBJECT_TO_IDX, STATE_TO_IDX
from minigrid.core.grid import Grid
from minigrid.core.world_object import Door, WorldObj
from minigrid.envs.babyai.core.roomgrid_level import RoomGridLevel
from minigrid.minigrid_env import MiniGridEnv

from xar_pipeline.envs.grid import DIRECTION_NAMES
from xar_pipeline.errors import LayoutError, ManifestError, XarError, shown
from xar_pipeline.types import State

Cell = tuple[int, int]

#: where a movable object is when it is not on a cell of the grid
CARRIED: Cell = (-1, -1)
IN_BOX: Cell = (-2, -2)
GONE: Cell = (-3, -3)
PLACE_NAMES = {CARRIED: "carried", IN_BOX: "in its box", GONE: "gone"}

AGENT_FIELDS = ("agent_x", "agent_y", "agent_dir", "carrying_type", "carrying_color")
DOOR_STATE_NAMES = {index: name for name, index in STATE_TO_IDX.items()}
NOTHING = (0, 0)


@dataclass(frozen=True)
class TrackedObject:
    """One object of the state, as found at reset.

    ``name`` is ``"<colour>_<type>"`` (numbered ``_1``, ``_2`` ... when several share it);
    ``cell`` where it was at reset (a box's content: the box's cell); ``container`` the name of
    the box it starts in, if any.
    """

    name: str
    type: str
    color: str
    cell: Cell
    container: str | None = None


@dataclass
class _Inventory:
    """The env's own objects that a state is about, in state order."""

    grid: Grid  # the grid they were found in: a reset builds a new one
    doors: list[Door]
    movables: list[WorldObj]
    containers: list[int | None]  # index into ``movables`` of the box each starts in
    tracked: tuple[TrackedObject, ...]

    @property
    def size(self) -> int:
        return len(AGENT_FIELDS) + len(self.doors) + 2 * len(self.movables)


#: the attribute of a MiniGrid env that holds its inventory: kept on the env itself so that a
#: ``copy.deepcopy`` of it carries an inventory of the copy's own objects
_INVENTORY = "_xar_inventory"


def _inventory(env: gym.Env) -> _Inventory:
    """The inventory of ``env``'s current episode, found the first time it is asked for."""
    base = _minigrid(env)
    found = getattr(base, _INVENTORY, None)
    if found is None or found.grid is not base.grid:  # a reset builds a new grid
        if base.step_count != 0:  # an object moved or a box opened since would be missed
            raise ValueError("capture or restore must first see an env right after its reset, "
                             f"not {base.step_count} steps into the episode")
        found = _scan(base)
        setattr(base, _INVENTORY, found)
    return found


def _scan(base: MiniGridEnv) -> _Inventory:
    grid = base.grid
    doors: list[Door] = []
    door_cells: list[Cell] = []
    movables: list[WorldObj] = []
    containers: list[int | None] = []
    cells: list[Cell] = []

    def add(obj: WorldObj, container: int | None, cell: Cell) -> None:
        movables.append(obj)
        containers.append(container)
        cells.append(cell)
        if obj.contains is not None:  # a box's content comes right after it
            add(obj.contains, len(movables) - 1, cell)

    for index, obj in enumerate(grid.grid):  # row by row, MiniGrid's own order
        cell = (index % grid.width, index // grid.width)
        if isinstance(obj, Door):
            doors.append(obj)
            door_cells.append(cell)
        elif obj is not None and obj.can_pickup():
            add(obj, None, cell)
    names = _names(doors + movables)
    movable_names = names[len(doors):]
    tracked = [TrackedObject(n, o.type, o.color, c) for n, o, c in zip(names, doors, door_cells)]
    tracked += [TrackedObject(n, o.type, o.color, c, None if box is None else movable_names[box])
                for n, o, c, box in zip(movable_names, movables, cells, containers)]
    return _Inventory(grid, doors, movables, containers, tuple(tracked))


def _names(objects: Sequence[WorldObj]) -> list[str]:
    bases = [f"{o.color}_{o.type}" for o in objects]
    seen: dict[str, int] = {}
    names = []
    for base in bases:
        seen[base] = seen.get(base, 0) + 1
        names.append(f"{base}_{seen[base]}" if bases.count(base) > 1 else base)
    return names


def action_names(env: gym.Env) -> tuple[str, ...]:
    """The names of ``env``'s actions, in its action space's order (MiniGrid's ``Actions``)."""
    return tuple(a.name for a in _minigrid(env).actions)[:env.action_space.n]


def _minigrid(env: gym.Env) -> MiniGridEnv:
    base = env.unwrapped
    if not isinstance(base, MiniGridEnv):
        raise TypeError(f"{type(base).__name__} is not a MiniGrid env")
    return base


def tracked_objects(env: gym.Env) -> tuple[TrackedObject, ...]:
    """The doors, then the movable objects, of the state of ``env``, in state order."""
    return _inventory(env).tracked


def state_fields(env: gym.Env) -> tuple[str, ...]:
    """A name for each int of a state of ``env``, e.g. ``yellow_door_state``, ``yellow_key_x``."""
    inventory = _inventory(env)
    doors = inventory.tracked[:len(inventory.doors)]
    movables = inventory.tracked[len(inventory.doors):]
    return (AGENT_FIELDS + tuple(f"{o.name}_state" for o in doors)
            + tuple(f"{o.name}_{axis}" for o in movables for axis in "xy"))


def capture(env: gym.Env) -> State:
    """The state ``env`` is in now (see the module docstring for the layout)."""
    base = _minigrid(env)
    inventory = _inventory(env)
    where = _cells_of(base, inventory.movables)
    places: list[Cell] = []
    for obj, box in zip(inventory.movables, inventory.containers):
        if obj is base.carrying:
            places.append(CARRIED)
        elif id(obj) in where:
            places.append(where[id(obj)])
        elif box is not None and places[box] != GONE and inventory.movables[box].contains is obj:
            places.append(IN_BOX)
        else:
            places.append(GONE)
    carried = base.carrying
    carry = (OBJECT_TO_IDX[carried.type], COLOR_TO_IDX[carried.color]) if carried else NOTHING
    x, y = base.agent_pos
    return (int(x), int(y), int(base.agent_dir), *carry,
            *(int(door.encode()[2]) for door in inventory.doors),
            *(int(v) for place in places for v in place))


def _cells_of(base: MiniGridEnv, objects: Sequence[WorldObj]) -> dict[int, Cell]:
    """The cell of each of ``objects`` that lies on the grid, by ``id``. Each object's own
    ``cur_pos`` is tried first (MiniGrid keeps it on placing and dropping); where it does not
    name the object's cell (an object a box let out, one in a box, one gone) the whole grid
    is scanned."""
    grid, where = base.grid, {}
    for obj in objects:
        if obj is base.carrying:
            continue
        pos = obj.cur_pos
        if pos is not None and len(pos) == 2:
            x, y = int(pos[0]), int(pos[1])
            if 0 <= x < grid.width and 0 <= y < grid.height and grid.get(x, y) is obj:
                where[id(obj)] = (x, y)
                continue
        ids = {id(o) for o in objects}  # not where it says: look everywhere
        return {id(o): (i % grid.width, i // grid.width)
                for i, o in enumerate(grid.grid) if o is not None and id(o) in ids}
    return where


def _split(inventory: _Inventory, state: State) -> tuple[Sequence[int], Sequence[int], list[Cell]]:
    if len(state) != inventory.size:
        raise ValueError(f"state {state} has {len(state)} ints; this env's states have "
                         f"{inventory.size}: agent x, y, direction, carried type, colour, "
                         f"{len(inventory.doors)} doors, {len(inventory.movables)} objects x 2")
    n_doors = len(inventory.doors)
    doors = state[5:5 + n_doors]
    rest = state[5 + n_doors:]
    return state[:5], doors, [(rest[i], rest[i + 1]) for i in range(0, len(rest), 2)]


def restore(env: gym.Env, state: State, *, step_count: int = 0) -> None:
    """Put ``env`` into ``state``: agent pose, what it carries, doors, movable objects, and
    ``step_count`` (fixed, so that the next reward and truncation do not depend on history).

    ``env`` is in the episode the state is from: reset with the same seed (or stepped on since).

    Raises
    ------
    ValueError
        If ``state`` is not a state of this env (wrong length, an object in a wall ...).
    """
    base = _minigrid(env)
    inventory = _inventory(env)
    (x, y, direction, *carry), doors, places = _split(inventory, state)
    grid = base.grid
    for cx, cy in _cells_of(base, inventory.movables).values():
        grid.grid[cy * grid.width + cx] = None  # lift every movable object off the grid first
    for door, door_state in zip(inventory.doors, doors):
        if door_state not in DOOR_STATE_NAMES:
            raise ValueError(f"state {state}: door state {door_state} is not one of "
                             f"{DOOR_STATE_NAMES}")
        door.is_open = door_state == STATE_TO_IDX["open"]
        door.is_locked = door_state == STATE_TO_IDX["locked"]
    base.carrying = None
    for obj, box, place in zip(inventory.movables, inventory.containers, places):
        _place(base, obj, place, state)
        if box is not None:  # MiniGrid's opened box keeps ``contains``; a restored one needs it
            inventory.movables[box].contains = obj
    held = base.carrying
    if tuple(carry) != ((OBJECT_TO_IDX[held.type], COLOR_TO_IDX[held.color]) if held else NOTHING):
        raise ValueError(f"state {state}: carried type and colour {tuple(carry)} do not match "
                         "the object marked carried")
    inside = 0 <= x < grid.width and 0 <= y < grid.height
    under = grid.get(x, y) if inside else None
    if not inside or not (under is None or under.can_overlap()) or direction not in range(4):
        raise ValueError(f"state {state}: the agent cannot stand at ({x}, {y}) facing {direction}")
    base.agent_pos, base.agent_dir, base.step_count = (x, y), direction, step_count


def _place(base: MiniGridEnv, obj: WorldObj, place: Cell, state: State) -> None:
    if place == CARRIED:
        if base.carrying is not None:
            raise ValueError(f"state {state}: two objects are carried")
        base.carrying, obj.cur_pos = obj, np.array(CARRIED)
    elif place in (IN_BOX, GONE):
        obj.cur_pos = None
    else:
        x, y = place
        if not (0 <= x < base.grid.width and 0 <= y < base.grid.height) or base.grid.get(x, y):
            raise ValueError(f"state {state}: no {obj.color} {obj.type} can lie at {place}")
        base.grid.set(x, y, obj)
        obj.cur_pos = (x, y)


def observation(env: gym.Env, state: State) -> dict[str, Any]:
    """MiniGrid's own egocentric observation in ``state`` (``gen_obs()``: ``image`` 7 x 7 x 3,
    ``direction``, ``mission``). Leaves ``env`` in ``state``."""
    restore(env, state)
    return _minigrid(env).gen_obs()


def state_label(env: gym.Env, state: State) -> str:
    """A readable label: ``"(1,2) east; yellow_door locked, yellow_key (1,1)"``, ``"(3,2)
    south, carrying yellow key; yellow_door open, yellow_key carried"``."""
    inventory = _inventory(env)
    (x, y, direction, *_), doors, places = _split(inventory, state)
    held = [o for o, place in zip(inventory.tracked[len(doors):], places) if place == CARRIED]
    agent = f"({x},{y}) {DIRECTION_NAMES[direction % 4]}"
    if held:
        agent += f", carrying {held[0].color} {held[0].type}"
    parts = [f"{o.name} {DOOR_STATE_NAMES.get(s, s)}" for o, s in zip(inventory.tracked, doors)]
    parts += [f"{o.name} {PLACE_NAMES.get(p, f'({p[0]},{p[1]})')}"
              for o, p in zip(inventory.tracked[len(doors):], places)]
    return "; ".join([agent, ", ".join(parts)]) if parts else agent


def minigrid_ids() -> list[str]:
    """The ids of MiniGrid's own envs in gymnasium's registry (``import minigrid`` above
    registered them), BabyAI's levels included."""
    return [env_id for env_id, spec in gym.registry.items()
            if isinstance(spec.entry_point, str) and spec.entry_point.startswith("minigrid.")]


def check_env_name(name: Any) -> str:
    """``name`` if it is the id of a MiniGrid env in gymnasium's registry, checked as text
    before gymnasium sees it: ``gymnasium.make`` and ``gymnasium.spec`` import the module of
    a ``module:EnvId`` name, so a manifest could otherwise import any installed module
    (``antigravity:...`` opens a browser). A :class:`ManifestError` naming the close ids."""
    if isinstance(name, str) and ":" not in name and name in minigrid_ids():
        return name
    if isinstance(name, str) and ":" not in name and name in gym.registry:
        raise ManifestError(f"env.name: got {shown(name)}, which is not a MiniGrid env; "
                            "allowed: a registered MiniGrid env id, e.g. "
                            "MiniGrid-DoorKey-8x8-v0")
    text = str(name)
    close = difflib.get_close_matches(text.rpartition(":")[2], minigrid_ids(), n=3)
    like = f"; close: {', '.join(close)}" if close else ", e.g. MiniGrid-DoorKey-8x8-v0"
    module = (" (no module: part, which gymnasium would import)" if ":" in text else "")
    raise ManifestError(f"env.name: got {shown(name, 80)}; allowed: a registered MiniGrid env "
                        f"id{module}{like}")


def make_env(name: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make(name, **kwargs)`` for a registered MiniGrid env, with the errors a
    manifest's ``env.name`` and ``env.kwargs`` need; ``name`` goes through
    :func:`check_env_name` first."""
    check_env_name(name)
    try:
        env = gym.make(name, **kwargs)
    except gym.error.Error as error:
        raise ManifestError(f"env.name: got {name!r}; allowed: a registered MiniGrid env id, "
                            f"e.g. MiniGrid-DoorKey-8x8-v0 ({error})") from None
    # Anything else is the env's own constructor refusing its arguments (an unknown keyword,
    # a size its assertions reject): MiniGrid raises TypeError, ValueError, AssertionError.
    except Exception as error:  # noqa: BLE001
        raise ManifestError(f"env.kwargs: {name} rejected {kwargs}: "
                            f"{type(error).__name__}: {error or 'an assertion of its own'}"
                            ) from None
    if not isinstance(env.unwrapped, MiniGridEnv):
        env.close()
        raise ManifestError(f"env.name: got {name!r}, which is not a MiniGrid env; allowed: a "
                            "registered MiniGrid env id, e.g. MiniGrid-DoorKey-8x8-v0")
    return env


class MiniGridDynamics:
    """The true dynamics of one MiniGrid layout (one env seed), for
    :func:`~xar_pipeline.world_model.enumerate_world_model`.

    ``outcomes(state, action)`` restores ``state`` (step count 0), calls the env's own
    ``step`` and captures the next state. It is the unwrapped env's ``step``: wrappers change
    observations (``ImgObsWrapper``) or add rewards with a memory of their own
    (``ActionBonus``), neither of which a state of the grid holds. Its ``reward`` is 1.0 on a
    step that ends the episode successfully (MiniGrid's reward > 0) and 0 otherwise: the
    reward before MiniGrid's time penalty, which the importance stage applies as a time
    weight. Stepping into lava ends the episode with reward 0.

    Parameters
    ----------
    env
        A registered MiniGrid env id (made with ``kwargs``) or a MiniGrid env, which this
        object then owns: it is reset with ``seed`` and stepped from restored states.
    seed
        The env seed: MiniGrid's seeded generation of the layout.
    agent
        ``(x, y, direction)`` to start from instead of the pose of the reset.
    check_steps
        How many steps of a random episode the checks below take.

    Raises
    ------
    ManifestError
        If the env is not deterministic, or its ``step`` depends on more than the state holds.
        Both are found by stepping: along a seeded random episode of ``check_steps`` steps,
        each state and action is restored and stepped twice, under two different
        ``np_random`` generators (MiniGrid draws all its randomness from ``np_random``, e.g.
        the moving obstacles of ``MiniGrid-Dynamic-Obstacles-*``), and the outcomes are
        compared with each other and with the real episode's step. MiniGrid exposes no flag
        for either. BabyAI levels are refused outright: their instruction verifier keeps the
        mission's progress outside the grid.
    LayoutError
        If ``agent`` is off the grid, on an occupied cell or has no valid direction.
    """

    def __init__(self, env: str | gym.Env, seed: int, *, agent: Sequence[int] | None = None,
                 check_steps: int = 64, **kwargs: Any):
        self.env = make_env(env, **kwargs) if isinstance(env, str) else env
        spec = getattr(self.env, "spec", None)
        self.name: str = spec.id if spec is not None else type(self.env.unwrapped).__name__
        if not isinstance(self.env.unwrapped, MiniGridEnv):
            raise ManifestError(f"env.name: {self.name} is not a MiniGrid env")
        if isinstance(self.env.unwrapped, RoomGridLevel):
            raise ManifestError(f"env.name: {self.name} is a BabyAI level, whose instruction "
                                "verifier keeps the mission's progress outside the grid, so a "
                                "state cannot be restored; use a MiniGrid-* env")
        self.seed = seed
        self.agent = None if agent is None else tuple(int(v) for v in agent)
        try:
            self.env.reset(seed=seed)
        except gym.error.DependencyNotInstalled as error:
            raise ManifestError(f"env.name: {self.name} needs a package: {error}") from None
        except XarError:  # a wrapper's own (a candidate room's object that cannot move there)
            raise
        except Exception as error:  # noqa: BLE001  (the env's generation refusing its settings)
            raise ManifestError(f"env.kwargs: {self.name} cannot generate a layout with env "
                                f"seed {seed}: {type(error).__name__}: {error}") from None
        self.action_names = action_names(self.env)
        # first, while the grid is as the reset left it: the checks restore other states
        self._start = capture(self.env)
        if agent is not None:
            self._start = _with_agent(self.env, self._start, agent)
        _check_steps(self.env, self.name, self.seed, check_steps)

    @property
    def layout(self) -> "MiniGridLayout":
        """The layout this room is: its env seed and the agent's pose, if given."""
        return MiniGridLayout(self.seed, self.agent)

    @property
    def layout_id(self) -> str:
        return self.layout.layout_id

    def start_states(self) -> list[State]:
        return [self._start]

    def outcomes(self, state: State, action: int) -> list[tuple[State, float, float, bool]]:
        restore(self.env, state)
        base = _minigrid(self.env)
        # MiniGrid's step ends by rendering the egocentric view (gen_obs, four fifths of its
        # time); no env's step reads it, so the enumeration skips it for this one call.
        base.gen_obs = _no_observation
        try:
            _, reward, terminated, _, _ = base.step(action)
        finally:
            del base.gen_obs
        return [(capture(self.env), 1.0, 1.0 if reward > 0 else 0.0, bool(terminated))]

    def state_label(self, state: State) -> str:
        return state_label(self.env, state)

    def observation(self, state: State) -> dict[str, Any]:
        return observation(self.env, state)

    @property
    def fields(self) -> tuple[str, ...]:
        return state_fields(self.env)


def _no_observation() -> None:
    return None


def _with_agent(env: gym.Env, start: State, agent: Sequence[int]) -> State:
    """``start`` with the agent at ``agent`` = ``(x, y, direction)``."""
    base = _minigrid(env)
    if len(agent) != 3:
        raise LayoutError(f"agent: got {list(agent)}; allowed: [x, y, direction]")
    x, y, direction = (int(v) for v in agent)
    inside = 0 <= x < base.width and 0 <= y < base.height
    cell = base.grid.get(x, y) if inside else None
    if not inside or direction not in range(4) or not (
            cell is None or (cell.can_overlap() and cell.type not in ("goal", "lava"))):
        what = "off the grid" if not inside else (
            f"direction {direction} is not 0 east, 1 south, 2 west, 3 north"
            if direction not in range(4) else f"({x}, {y}) holds a {cell.type}")
        raise LayoutError(f"agent: got {[x, y, direction]}; {what}; allowed: a free cell of "
                          f"the {base.width} x {base.height} grid and a direction 0-3")
    return (x, y, direction, *start[3:])


def _check_steps(env: gym.Env, name: str, seed: int, steps: int) -> None:
    """Refuse ``env`` if a restored step is random or differs from the real episode's."""
    start = copy.deepcopy(env)  # the real episode runs in copies, never restored
    walker = copy.deepcopy(start)
    rng = np.random.default_rng(seed)
    for t in range(steps):
        state, action = capture(walker), int(rng.integers(env.action_space.n))
        first, second = (_restored_step(env, state, action, walker.unwrapped.step_count, s)
                         for s in (1, 2))
        if first != second:
            raise ManifestError(
                f"env.name: {name} is not deterministic (a state and action stepped twice under "
                "two random seeds gave different outcomes), so its ideal world model cannot be "
                "enumerated; use a deterministic MiniGrid env, e.g. MiniGrid-DoorKey-8x8-v0")
        _, reward, terminated, truncated, _ = _minigrid(walker).step(action)
        if first != _outcome(walker, reward, terminated, truncated):
            raise ManifestError(
                f"env.name: {name}'s step depends on more than its state (agent, carried "
                "object, doors, movable objects): a restored state stepped differently from the "
                f"real episode at step {t}; its ideal world model cannot be enumerated")
        if terminated or truncated:
            walker = copy.deepcopy(start)


def _restored_step(env: gym.Env, state: State, action: int, step_count: int,
                   rng_seed: int) -> tuple:
    restore(env, state, step_count=step_count)
    base = _minigrid(env)
    base.np_random = np.random.default_rng(rng_seed)
    _, reward, terminated, truncated, _ = base.step(action)  # the step outcomes() takes
    return _outcome(env, reward, terminated, truncated)


def _outcome(env: gym.Env, reward: float, terminated: bool, truncated: bool) -> tuple:
    """What a step did, MiniGrid's own observation included."""
    obs = _minigrid(env).gen_obs()
    return (capture(env), float(reward), bool(terminated), bool(truncated),
            obs["image"].tobytes(), int(obs["direction"]))


# -- one MiniGrid env as the study's env: layouts by env seed, states, egocentric images -------

@dataclass(frozen=True)
class MiniGridLayout:
    """One layout of a MiniGrid env: MiniGrid's own seeded generation (``env_seed``), and
    optionally the agent's pose ``(x, y, direction)`` instead of the one the reset drew."""

    env_seed: int
    agent: tuple[int, int, int] | None = None

    @property
    def layout_id(self) -> str:
        pose = "" if self.agent is None else "-agent-" + "-".join(map(str, self.agent))
        return f"seed-{self.env_seed}{pose}"

    def to_dict(self) -> dict:
        return {"env_seed": self.env_seed,
                "agent": None if self.agent is None else list(self.agent)}


class MiniGridTask(gym.Wrapper):
    """A registered MiniGrid env seen as the key/door env is by the stages: episodes on given
    layouts (env seeds), the egocentric image as the observation (what MiniGrid's own
    ``ImgObsWrapper`` gives), and ``state``, ``set_state``, ``observe``, ``layout_id`` and
    ``action_names`` for recording experience, planning and evaluating.

    ``reset(seed=s)`` draws one of ``layouts`` with ``s`` (the same ``s``, the same layout);
    ``reset(options={"layout": layout})`` takes that one. The reward is MiniGrid's own.
    """

    def __init__(self, name: str, layouts: Sequence[MiniGridLayout], kwargs: dict | None = None):
        env = make_env(name, **(kwargs or {}))
        super().__init__(env)
        self.layouts = list(layouts)
        self.observation_space = env.observation_space["image"]
        self.action_names = action_names(env)
        self.layout: MiniGridLayout | None = None
        self._draw = np.random.default_rng()

    @property
    def layout_id(self) -> str:
        return self.layout.layout_id

    @property
    def max_steps(self) -> int:
        return int(_minigrid(self.env).max_steps)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._draw = np.random.default_rng(seed)
        layout = (options or {}).get("layout")
        if layout is None:
            layout = self.layouts[int(self._draw.integers(len(self.layouts)))]
        self.layout = layout
        obs, info = self.env.reset(seed=layout.env_seed)
        if layout.agent is not None:
            restore(self.env, _with_agent(self.env, capture(self.env), layout.agent))
            obs = _minigrid(self.env).gen_obs()
        return obs["image"], info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs["image"], reward, terminated, truncated, info

    @property
    def state(self) -> State:
        return capture(self.env)

    @property
    def step_count(self) -> int:
        return int(_minigrid(self.env).step_count)

    @step_count.setter
    def step_count(self, steps: int) -> None:  # rollouts from a plan's later step
        _minigrid(self.env).step_count = steps

    def set_state(self, state: State) -> None:
        """Put the current episode's layout into ``state``, at episode step 0."""
        restore(self.env, state)

    def observe(self, state: State) -> np.ndarray:
        """The image in ``state``, which the env is then in (the step count kept)."""
        restore(self.env, state, step_count=self.step_count)
        return _minigrid(self.env).gen_obs()["image"]


def layout_signatures(name: str, seeds: Sequence[int], kwargs: dict | None = None,
                      pose: bool = True) -> dict[int, bytes]:
    """What each env seed's reset generates, as bytes (the grid's encoding and, with
    ``pose``, the agent's start pose): two seeds with equal signatures make the same layout,
    so held-out seeds whose layout some training seed also makes can be told from truly new
    ones."""
    env = make_env(name, **(kwargs or {}))
    base = _minigrid(env)
    found = {}
    for seed in seeds:
        env.reset(seed=int(seed))
        found[int(seed)] = base.grid.encode().tobytes() + (
            bytes([*map(int, base.agent_pos), int(base.agent_dir)]) if pose else b"")
    env.close()
    return found
