"""Seconds per stage, for ``results.json["timings"]``."""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Iterator


class Timings(dict):
    """``{stage: seconds}`` in the order the stages ran; ``with timings.stage(name):`` adds
    the time the block took to ``name``."""

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        started = time.perf_counter()
        try:
            yield
        finally:
            self[name] = self.get(name, 0.0) + time.perf_counter() - started
