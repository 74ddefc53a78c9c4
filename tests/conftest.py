import pytest

from xar_pipeline.envs.keydoor import KeyDoorLayout


@pytest.fixture
def tiny_layout() -> KeyDoorLayout:
    """5 x 5 room: key at (1,1), door at (2,2), goal at (3,3); agent at (1,2) facing north.

    ``#####``
    ``#K#.#``   K key, D door, G goal, ^ agent
    ``#^D.#``
    ``#.#G#``
    ``#####``
    """
    return KeyDoorLayout(size=5, keys=((1, 1),), door=(2, 2), agent=(1, 2, 3))
