"""The manifest's ``evaluation`` section."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class EvaluationConfig:
    """The manifest's ``evaluation`` section."""

    n_observers: int = field(default=1000, metadata={"min": 1, "max": 100_000})
    #: the attention k of each bounded observer (scenes taken in, from the first)
    attention: tuple[int, ...] = field(default=(3,), metadata={"min": 1, "max": 1000})
    #: show the paper's human figures beside the simulated ones (experiments/paper.yaml)
    compare_with_paper: bool = False
