"""Panels show the scene's objects, and only those: checked on pixels, cell by cell."""

import numpy as np
from PIL import Image

from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.present.panels import CAPTION_HEIGHT, TILE, keydoor_grid, render_scene
from xar_pipeline.types import ActionConcept, Scene, Transition

ROOM = KeyDoorLayout(7, ((1, 5),), (3, 2), (1, 2, 1))


def scene(state, action, next_state, name, features):
    return Scene(1, Transition(state, action, next_state, 0.0, False),
                 ActionConcept(tuple((f, 0, 1) for f in features), name), 0.9, True, 0.0,
                 importance_policy=0.9, importance_replan=0.9, measure="replan", best_reward=0.9)


def cell(image, x, y):
    return image[y * TILE + 2:(y + 1) * TILE - 2, x * TILE + 2:(x + 1) * TILE - 2]


def has(pixels, rgb, tolerance=30):
    return bool((np.abs(pixels.astype(int) - rgb).max(axis=-1) <= tolerance).any())


YELLOW, GREEN, RED, GREY = (255, 255, 0), (0, 255, 0), (255, 0, 0), (100, 100, 100)


def test_a_key_scene_shows_the_key_and_the_agent_only(tmp_path):
    take = scene((1, 4, 1, 0, 0), "pickup", (1, 4, 1, 1, 0), "take the key",
                 ["key_ahead", "holding_key"])
    pickup_edge = ((1, 4, 1, 0, 0), "pickup", (1, 4, 1, 1, 0))
    path = render_scene(ROOM, take, 1, [pickup_edge], [(1, 3)], tmp_path / "p.png",
                        keydoor_grid)
    image = np.asarray(Image.open(path).convert("RGB"))
    assert image.shape == (7 * TILE + CAPTION_HEIGHT, 7 * TILE, 3)
    assert has(cell(image, 1, 5), YELLOW)              # the key, tinted where it can be taken
    assert has(cell(image, 1, 4), RED)                 # the agent
    assert not has(cell(image, 3, 2), YELLOW)          # no door ...
    assert not has(cell(image, 3, 1), GREY, 5)         # ... and no dividing wall
    assert not has(cell(image, 5, 5), GREEN)           # no goal
    assert has(cell(image, 1, 3), (255, 40, 40), 5)    # the user's key, crossed
    assert not has(cell(image, 2, 3), (255, 40, 40), 5)
    tinted = cell(image, 1, 5)[0, 0]                   # a floor pixel of the key's cell
    assert tuple(tinted) == (0, 70, 70)   # 0.35 of the cyan (0, 200, 200) over black floor


def test_a_door_scene_shows_the_door_in_its_wall_and_not_the_key(tmp_path):
    open_door = scene((2, 2, 0, 1, 0), "open", (2, 2, 0, 1, 1), "open the door", ["door_open"])
    image = np.asarray(Image.open(render_scene(ROOM, open_door, 2, [], [],
                                               tmp_path / "d.png", keydoor_grid)).convert("RGB"))
    assert has(cell(image, 3, 2), YELLOW)
    assert has(cell(image, 3, 1), GREY, 5)
    assert not has(cell(image, 1, 5), YELLOW)          # the key is not what this is about
    assert not has(cell(image, 5, 5), GREEN)


def test_a_caption_wider_than_the_panel_is_wrapped_not_cut():
    from PIL import ImageFont

    from xar_pipeline.present.panels import caption_lines

    font = ImageFont.load_default(size=14)
    lines = caption_lines("(23) open the yellow door", font, 5 * 32 - 8)
    assert len(lines) == 2 and " ".join(lines) == "(23) open the yellow door"
    assert all(font.getlength(line) <= 5 * 32 - 8 for line in lines)
    assert caption_lines("(1) take the key", font, 7 * 32 - 8) == ["(1) take the key"]
