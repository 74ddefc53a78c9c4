"""Process-wide settings a run needs, in one place.

:func:`xar_pipeline.run_experiment` applies them around the run, so the ``xar`` command and a
Python caller get the same results, and a caller's own settings come back when the run ends.

What is deliberately *not* here: Python's hash seed (``PYTHONHASHSEED``). Nothing a run does
depends on it; in particular Graph2Vec's embedding does not (see
:mod:`xar_pipeline.user_model.embed`), and ``tests/test_reproducible.py`` checks it.
Random generators are not seeded here either: every random thing takes its own ``seed``.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any, Iterator

# Studies whose agent is a torch network (PPO); the others never import torch.
TORCH_STUDIES = frozenset({"keydoor", "minigrid"})


@contextmanager
def process_settings(manifest: Any) -> Iterator[None]:
    """Apply the process-wide settings that running ``manifest`` needs; restore them after.

    - torch uses one intra-op thread: with networks this small a second thread costs more
      than it gives; and floating-point sums can come out differently with another thread
      count, so every caller runs with the same one.

    Parameters
    ----------
    manifest
        A loaded manifest; ``manifest.env.id`` says which study it runs.
    """
    if manifest.env.id not in TORCH_STUDIES:
        yield
        return
    import torch  # loads only for the studies that use it

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)
