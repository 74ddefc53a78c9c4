"""The manifest's ``evaluation`` section."""

from __future__ import annotations

from dataclasses import dataclass, field

from xar_pipeline.errors import ManifestError

#: simulated observers times scenarios: each pair keeps an answer per condition (six)
MAX_OBSERVED = 2_000_000


@dataclass(frozen=True)
class EvaluationConfig:
    """The manifest's ``evaluation`` section."""

    n_observers: int = field(default=1000, metadata={"min": 1, "max": 100_000})
    #: the attention k of each bounded observer (scenes taken in, from the first)
    attention: tuple[int, ...] = field(default=(3,), metadata={"min": 1, "max": 1000})
    #: show the paper's human figures beside the simulated ones (experiments/paper.yaml)
    compare_with_paper: bool = False


def check_evaluation(evaluation: EvaluationConfig | None, n_scenarios: int, source: str) -> None:
    """A :class:`ManifestError` for more observed scenarios than :data:`MAX_OBSERVED`."""
    if evaluation is None:
        return
    pairs = evaluation.n_observers * n_scenarios
    if pairs > MAX_OBSERVED:
        raise ManifestError(f"{source}: evaluation.n_observers: got {evaluation.n_observers:,}: "
                            f"observers x {n_scenarios} scenarios = {pairs:,} observed "
                            f"scenarios; allowed: at most {MAX_OBSERVED:,} (each keeps an "
                            "answer per condition; fewer observers)")
