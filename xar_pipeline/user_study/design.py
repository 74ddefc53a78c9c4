"""Who sees which scenario under which condition, and in what order: the study's schedule.

Both designs show every participant every scenario once, each under one condition, and give
every condition to the same number of participants in every scenario (so the number of
participants must be a multiple of the number of conditions):

- ``latin-square``: participant ``p`` sees scenario ``j`` under condition ``(p + j) mod k``
  (a Latin square over participants and scenarios; with as many scenarios as conditions, each
  participant sees each condition once), in the order of row ``p // k`` of a Williams design.
  The ``k`` participants of a block share an order and differ in every scenario's condition,
  so every condition is also seen equally often at every position of the sequence (an order
  that moved with ``p`` itself would tie conditions to positions). Over a full set of rows
  (``k * m`` participants for an even number ``m`` of scenarios, ``2 * k * m`` for an odd
  one) each scenario comes first, and right after each other one, equally often.
- ``random``: per scenario, the conditions repeated ``n / k`` times and shuffled (permuted
  blocks), and each participant's order shuffled; seeded, so the same seed gives the same
  schedule.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

DESIGNS = ("latin-square", "random")


@dataclass(frozen=True)
class Visit:
    """One scenario a participant sees, under one condition."""

    scenario: str
    condition: str


def williams_orders(m: int) -> list[list[int]]:
    """The rows of a Williams design for ``m`` treatments: each a permutation of ``range(m)``;
    over all rows each treatment is first once per row set and follows every other treatment
    equally often. ``m`` rows for even ``m``; ``2m`` (each row and its mirror) for odd ``m``."""
    first = [0]
    for i in range(1, m):  # 0, 1, m-1, 2, m-2, ...: the differences take every value once
        first.append((i + 1) // 2 if i % 2 else m - i // 2)
    rows = [[(value + shift) % m for value in first] for shift in range(m)]
    return rows if m % 2 == 0 else rows + [row[::-1] for row in rows]


def schedule(n_participants: int, scenarios: Sequence[str], conditions: Sequence[str],
             design: str, seed: int) -> list[list[Visit]]:
    """Every participant's visits, in the order they come (see the module docstring).

    Raises ValueError (the caller names the option) for an unknown design or a number of
    participants that is not a positive multiple of the number of conditions.
    """
    k = len(conditions)
    if design not in DESIGNS:
        raise ValueError(f"got {design!r}; allowed: {', '.join(DESIGNS)}")
    if n_participants < 1 or n_participants % k:
        raise ValueError(f"got {n_participants}; allowed: a positive multiple of {k} (the "
                         "conditions), so that every condition is seen equally often in every "
                         "scenario")
    m = len(scenarios)
    if design == "latin-square":
        orders = williams_orders(m)
        return [[Visit(scenarios[j], conditions[(p + j) % k])
                 for j in orders[(p // k) % len(orders)]] for p in range(n_participants)]
    rng = np.random.default_rng(seed)
    blocks = [rng.permutation(np.repeat(np.arange(k), n_participants // k)) for _ in range(m)]
    return [[Visit(scenarios[j], conditions[blocks[j][p]]) for j in rng.permutation(m)]
            for p in range(n_participants)]
