"""Explanation panels: one PNG per scene, rendered headless by MiniGrid's own tile renderer.

As in the paper's Fig. 5, a panel shows only what its scene is about: the agent, plus the
key in a scene about the key, the door (in its wall) in a scene about the door, the goal in
a scene about the goal; nothing else but the room's outer wall. In a MiniGrid env's room
(:class:`~xar_pipeline.envs.minigrid_world.MiniGridDynamics`) the walls and lava stay, the
room's structure, and of its objects (keys, doors, balls, boxes, goals) only those of the
scene's concept are drawn, by type and colour; a closed door left out is drawn as the wall
it is in, an open one as the gap it leaves. Cells from which the scene's change is possible
in the agent's world model are tinted; cells where the user expects it and the agent's model
says it is impossible are crossed in red. A caption under the grid numbers the panel, "(1)
take the key", so a strip reads in order.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from minigrid.core.grid import Grid
from minigrid.core.world_object import Door, Goal, Key, Wall, WorldObj
from PIL import Image, ImageDraw, ImageFont

from xar_pipeline._files import write_atomic
from xar_pipeline.envs.grid import ahead_of
from xar_pipeline.envs.keydoor import KeyDoorEnv, KeyDoorLayout
from xar_pipeline.envs.minigrid_world import restore
from xar_pipeline.present.conditions import ACTED_ON, Edge
from xar_pipeline.types import Scene

TILE = 32
CAPTION_HEIGHT = 22
POSSIBLE_TINT = np.array([0, 200, 200])  # cyan: readable on black floor, unlike MiniGrid's grey
POSSIBLE_ALPHA = 0.35
IMPOSSIBLE = (255, 40, 40)


#: a room's grid in a state, with only the shown ``(kind, colour)`` objects
GridOf = Callable[[Any, tuple, set[tuple[str, str]]], Grid]
#: what a MiniGrid room always shows: its structure, not the things a scene is about
STRUCTURE = frozenset({"wall", "lava", "floor"})


def shown_objects(scene: Scene) -> set[tuple[str, str]]:
    """The objects the scene is about, ``(kind, colour)`` ("key", "yellow"; colour "" where
    the view that found the concept shows none): its concept's objects; for a concept
    without them (built by hand, or read back from results.json), what its action acts on."""
    objects = scene.concept.objects
    if objects is None:
        acted_on = ACTED_ON.get(scene.transition.action)
        return {(acted_on, "")} if acted_on and scene.concept.changes else set()
    return {(obj.kind, obj.colour) for obj in objects}


def marked_cells(edges: Iterable[Edge]) -> set[tuple[int, int]]:
    """Where a change happens: the cell ahead for taking a key or opening a door (the agent
    acts on it), else the cell the agent is in."""
    return {ahead_of(state) if action in ACTED_ON else (state[0], state[1])
            for state, action, _ in edges}


def keydoor_grid(room: KeyDoorLayout, state, shown: set[tuple[str, str]]) -> Grid:
    """The key/door room in ``state`` with only the ``shown`` kinds of object."""
    kinds = {kind for kind, _ in shown}
    size = room.size
    grid = Grid(size, size)
    grid.wall_rect(0, 0, size, size)
    if "door" in kinds:
        grid.vert_wall(room.wall_x, 1, size - 2)
        door_open = bool(state[4])
        grid.set(*room.door, Door("yellow", is_open=door_open, is_locked=not door_open))
    if "key" in kinds:
        for i, key in enumerate(room.keys):
            if state[3] != i + 1:
                grid.set(*key, Key("yellow"))
    if "goal" in kinds:
        grid.set(*room.goal, Goal())
    return grid


def minigrid_grid(room, state, shown: set[tuple[str, str]]) -> Grid:
    """A MiniGrid env's room in ``state``: its walls and lava, and of its objects those
    ``shown`` (a colour "" matches any), a closed door left out drawn as wall."""
    restore(room.env, state)
    grid = room.env.unwrapped.grid.copy()
    for index, obj in enumerate(grid.grid):
        if obj is None or obj.type in STRUCTURE or _is_shown(obj, shown):
            continue
        # a closed door left out is the wall it is in; an open one the gap it leaves
        grid.grid[index] = Wall() if obj.type == "door" and not obj.is_open else None
    return grid


def _is_shown(obj: WorldObj, shown: set[tuple[str, str]]) -> bool:
    return (obj.type, obj.color) in shown or (obj.type, "") in shown


def render_scene(room, scene: Scene, number: int, possible: Iterable[Edge],
                 crossed: Iterable[tuple[int, int]], path: str | Path, grid_of: GridOf,
                 tile: int = TILE) -> Path:
    """Write the panel of ``scene`` to ``path``: ``grid_of(room, state, shown)`` is the room's
    grid (:func:`keydoor_grid` of a :class:`KeyDoorLayout`, :func:`minigrid_grid` of a
    MiniGrid env's :class:`~xar_pipeline.envs.minigrid_world.MiniGridDynamics`); ``crossed``
    are cells where the user expects an object the room does not have."""
    state = scene.transition.state
    grid = grid_of(room, state, shown_objects(scene))
    width, height = grid.width * tile, grid.height * tile
    image = grid.render(tile, (state[0], state[1]), state[2]).astype(float)
    for x, y in marked_cells(possible):
        if isinstance(grid.get(x, y), Wall):
            continue
        cell = image[y * tile:(y + 1) * tile, x * tile:(x + 1) * tile]
        floor = cell.max(axis=-1) < 40  # tint the floor only: objects keep their colours
        cell[floor] = (1 - POSSIBLE_ALPHA) * cell[floor] + POSSIBLE_ALPHA * POSSIBLE_TINT
    font = ImageFont.load_default(size=14)
    caption = caption_lines(f"({number}) {scene.concept.name}", font, width - 8)
    panel = Image.new("RGB", (width, height + CAPTION_HEIGHT * len(caption)), "white")
    panel.paste(Image.fromarray(image.astype(np.uint8)), (0, 0))
    draw = ImageDraw.Draw(panel)
    for x, y in crossed:
        inset = tile // 6
        box = (x * tile + inset, y * tile + inset, (x + 1) * tile - inset, (y + 1) * tile - inset)
        draw.line(box, fill=IMPOSSIBLE, width=3)
        draw.line((box[0], box[3], box[2], box[1]), fill=IMPOSSIBLE, width=3)
    for i, line in enumerate(caption):
        draw.text((4, height + 3 + i * CAPTION_HEIGHT), line, fill="black", font=font)
    return write_atomic(Path(path), lambda tmp: panel.save(tmp, format="PNG"))


def caption_lines(text: str, font, width: float) -> list[str]:
    """``text`` broken at spaces into lines no wider than ``width`` pixels (a word wider than
    that stands alone): a 5 x 5 room's panel is 160 pixels, too narrow for "(23) open the
    yellow door" on one line."""
    lines = [""]
    for word in text.split():
        joined = f"{lines[-1]} {word}".strip()
        if lines[-1] and font.getlength(joined) > width:
            lines.append(word)
        else:
            lines[-1] = joined
    return lines


def render_strip(room, scenes: Sequence[Scene], possible: Sequence[Sequence[Edge]],
                 crossed: Sequence[tuple[int, int]], folder: Path, prefix: str,
                 grid_of: GridOf) -> list[Path]:
    """The panels (1)..(n) of one explanation, ``folder/prefix_1.png``...; the user's
    wrong expectations are crossed on the first panel, the scene they are about."""
    return [render_scene(room, scene, n, marks, crossed if n == 1 else (),
                         folder / f"{prefix}_{n}.png", grid_of)
            for n, (scene, marks) in enumerate(zip(scenes, possible), start=1)]


def render_room(layout: KeyDoorLayout, path: Path, coordinates: bool = False) -> Path:
    """A PNG of the whole room, with the agent at its start (the layout's ``agent``), from
    MiniGrid's own renderer: a scenario's first state, or a map a user study shows. With
    ``coordinates``, the outer wall is numbered (x along the top, y down the left side), so
    that a person can find "(2,3)" without counting cells."""
    env = KeyDoorEnv(size=layout.size, layouts=[layout], render_mode="rgb_array")
    env.reset(seed=0)
    frame = Image.fromarray(env.get_frame(highlight=False))
    if coordinates:
        draw, tile = ImageDraw.Draw(frame), frame.width // layout.size
        font = ImageFont.load_default(size=tile // 2)
        for i in range(1, layout.size - 1):
            middle = i * tile + tile // 2
            draw.text((middle, tile // 2), str(i), fill="white", font=font, anchor="mm")
            draw.text((tile // 2, middle), str(i), fill="white", font=font, anchor="mm")
    return write_atomic(path, lambda tmp: frame.save(tmp, format="PNG"))
