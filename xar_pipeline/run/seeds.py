"""Every seed of a run derives from the manifest's one root seed, one way.

``derive(root, *path)`` is the seed at ``path`` in the tree of numpy's ``SeedSequence``:
the same value as spawning children along ``path`` (``SeedSequence(root).spawn(n)[i]``
is ``path == (i,)``, whatever ``n``), so adding a stage never moves another stage's seed.
A study names its seeds once, in order (:class:`Seeds`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def derive(root: int, *path: int) -> int:
    """The 32-bit seed at ``path`` below ``root``."""
    return int(np.random.SeedSequence(root, spawn_key=tuple(path)).generate_state(1)[0])


@dataclass(frozen=True)
class Seeds:
    """A study's seeds by name: the ``i``-th of ``names`` is ``derive(root, *prefix, i)``."""

    root: int
    names: tuple[str, ...]
    prefix: tuple[int, ...] = ()

    def __getitem__(self, name: str) -> int:
        return derive(self.root, *self.prefix, self.names.index(name))
