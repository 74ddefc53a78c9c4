"""The statistics of a user study like the paper's (§IV-C): means with confidence intervals,
Steel's many-to-one rank test against the best condition, and Cronbach's alpha of a scale.

- :func:`mean_interval` — a mean with its confidence interval: Student's t for ratings,
  Wilson's score interval for shares of 0/1 answers.
- :func:`steel_test` — Steel's (1959) many-to-one rank test, the test the paper used; scipy has
  none, so it is implemented here from its definition (see the function).
- :func:`compare_with_best` — the paper's reading of its tables: each condition against the
  one with the highest mean.
- :func:`cronbach_alpha` — the reliability of a multi-item scale (the paper's Godspeed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np


@dataclass(frozen=True)
class MeanInterval:
    """A sample mean and its two-sided confidence interval (None where ``n < 2``)."""

    mean: float
    low: float | None
    high: float | None
    n: int
    confidence: float

    def to_dict(self) -> dict[str, Any]:
        return {"mean": self.mean, "low": self.low, "high": self.high, "n": self.n,
                "confidence": self.confidence}


INTERVALS = ("t", "wilson")


def mean_interval(values: Sequence[float], confidence: float = 0.95, method: str = "t"
                  ) -> MeanInterval:
    """The mean of ``values`` with its two-sided confidence interval.

    ``method="t"`` (ratings): Student's t interval ``mean +- t * s / sqrt(n)``, ``t`` the
    ``(1 + confidence) / 2`` quantile with ``n - 1`` degrees of freedom, ``s`` the sample
    standard deviation (``ddof=1``); None where ``n < 2``.
    ``method="wilson"`` (0/1 answers, the mean a share): the Wilson score interval, which
    stays inside [0, 1] and keeps a width when every answer is the same, unlike the t (or
    Wald) interval of a share.

    Raises
    ------
    ValueError
        If ``values`` is empty, ``confidence`` is not strictly between 0 and 1, ``method`` is
        unknown, or ``method="wilson"`` is given values other than 0 and 1.
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence: got {confidence}; allowed: strictly between 0 and 1")
    if method not in INTERVALS:
        raise ValueError(f"method: got {method!r}; allowed: {', '.join(INTERVALS)}")
    data = np.asarray(values, dtype=float)
    if data.size == 0:
        raise ValueError("values: got none; a mean needs at least one value")
    mean, n = float(data.mean()), int(data.size)
    if method == "wilson":
        if not np.isin(data, (0.0, 1.0)).all():
            raise ValueError("values: the Wilson interval is for 0/1 answers only")
        from scipy import stats  # imported where used: `xar validate` stays light

        z = stats.norm.ppf((1 + confidence) / 2)
        centre = (mean + z**2 / (2 * n)) / (1 + z**2 / n)
        half = z / (1 + z**2 / n) * np.sqrt(mean * (1 - mean) / n + z**2 / (4 * n**2))
        return MeanInterval(mean, float(centre - half), float(centre + half), n, confidence)
    if n < 2:
        return MeanInterval(mean, None, None, n, confidence)
    from scipy import stats

    half = stats.t.ppf((1 + confidence) / 2, n - 1) * data.std(ddof=1) / np.sqrt(n)
    return MeanInterval(mean, mean - float(half), mean + float(half), n, confidence)


@dataclass(frozen=True)
class SteelComparison:
    """One treatment against the control: Steel's statistic and its adjusted p-value."""

    group: str
    control: str
    statistic: float  # standardized rank sum of the group, ranked with the control only
    p_value: float    # two-sided, adjusted for the comparisons with the same control

    def to_dict(self) -> dict[str, Any]:
        return {"group": self.group, "control": self.control, "statistic": self.statistic,
                "p_value": self.p_value}


def steel_test(groups: Mapping[str, Sequence[float]], control: str
               ) -> dict[str, SteelComparison]:
    """Steel's many-to-one rank test of every group in ``groups`` against ``control``.

    Steel, R. G. D. (1959), "A multiple comparison rank sum test: treatments versus control",
    *Biometrics* 15(4), 560-572. For each treatment ``i`` (``n_i`` values) its values and the
    control's (``n_0``) are ranked together, mid-ranks for ties, and ``R_i`` is the sum of
    the treatment's ranks. With ``N = n_0 + n_i`` and ``r`` every rank of that pair,

    - ``E[R_i] = n_i (N + 1) / 2``
    - ``Var[R_i] = n_0 n_i / (N (N - 1)) * (sum(r**2) - N (N + 1)**2 / 4)`` (the exact
      variance given the ties; ``n_0 n_i (N + 1) / 12`` without ties)
    - ``t_i = (R_i - E[R_i]) / sqrt(Var[R_i])``.

    The ``t_i`` share the control, so they are correlated; asymptotically they are jointly
    normal with ``corr(t_i, t_j) = l_i l_j``, ``l_i = sqrt(n_i / (n_0 + n_i))``. That is the
    large-sample correlation, not the exact one: without ties the exact correlation of the
    rank sums is ``sqrt(n_i n_j / ((n_0 + n_i + 1) (n_0 + n_j + 1)))``, and with ties the
    ties' factors of the two variances and of the covariance agree only asymptotically.
    The family-wise error rate still holds: in a null simulation with unequal groups
    (``n_0 = 20``, ``n_i`` from 30 to 80, continuous values; in
    ``tests/evaluation/test_statistics.py``) 4.7% of 10,000 families have an adjusted p-value
    below 0.05. The single-step adjusted p-value of treatment
    ``i`` is ``P(max_j |Z_j| >= |t_i|)`` under that joint normal, which the product form of the
    correlation turns into one integral (Dunnett 1955), computed by quadrature:
    ``1 - integral phi(z) prod_j [Phi((t - l_j z) / s_j) - Phi((-t - l_j z) / s_j)] dz``,
    ``s_j = sqrt(1 - l_j**2)``. With one treatment this is the two-sided normal-approximation
    Mann-Whitney test with tie correction and no continuity correction. A pair whose values
    are all equal has ``t_i = 0`` and p-value 1.

    Parameters
    ----------
    groups
        Values by group name; ``control`` must be one of them, and every group needs at
        least one value.
    control
        The group the others are compared with.

    Returns
    -------
    dict
        A :class:`SteelComparison` per group other than ``control``, in ``groups``' order.
        A positive statistic means the group ranks above the control.
    """
    if control not in groups:
        raise ValueError(f"control: got {control!r}; allowed: one of {', '.join(groups)}")
    data = {name: np.asarray(values, dtype=float) for name, values in groups.items()}
    empty = [name for name, values in data.items() if values.size == 0]
    if empty:
        raise ValueError(f"groups: {empty[0]!r} has no values; every group needs at least one")
    base = data[control]
    treatments = [name for name in data if name != control]
    statistics = {name: _steel_statistic(base, data[name]) for name in treatments}
    weights = np.array([np.sqrt(data[name].size / (base.size + data[name].size))
                        for name in treatments])
    return {name: SteelComparison(name, control, statistics[name],
                                  _max_abs_normal_tail(abs(statistics[name]), weights))
            for name in treatments}


def _steel_statistic(control: np.ndarray, treatment: np.ndarray) -> float:
    from scipy import stats

    ranks = stats.rankdata(np.concatenate([control, treatment]))
    n0, n, total = control.size, treatment.size, control.size + treatment.size
    expected = n * (total + 1) / 2
    variance = (n0 * n / (total * (total - 1)) * (np.sum(ranks**2) - total * (total + 1)**2 / 4)
                if total > 1 else 0.0)
    if variance <= 1e-12:  # every value of the pair is equal: no evidence either way
        return 0.0
    return float((ranks[n0:].sum() - expected) / np.sqrt(variance))


def _max_abs_normal_tail(t: float, weights: np.ndarray) -> float:
    """``P(max_j |Z_j| >= t)`` for standard normals with ``corr(Z_i, Z_j) = w_i w_j``."""
    from scipy import integrate, special

    spread = np.sqrt(1 - weights**2)

    def inside(z: float) -> float:
        # Given the shared part z, the Z_j are independent: Z_j = w_j z + s_j E_j. (ndtr is
        # the normal CDF; scipy.stats' wrappers cost ten times as much per call here.)
        return float(np.exp(-z * z / 2) / np.sqrt(2 * np.pi)
                     * np.prod(special.ndtr((t - weights * z) / spread)
                               - special.ndtr((-t - weights * z) / spread)))

    covered, _ = integrate.quad(inside, -np.inf, np.inf, epsabs=1e-10, epsrel=1e-10, limit=200)
    return float(min(1.0, max(0.0, 1.0 - covered)))


@dataclass(frozen=True)
class BestComparison:
    """Every group's mean, the best group, and Steel's test of each other group against it."""

    means: dict[str, MeanInterval]
    best: str
    comparisons: dict[str, SteelComparison]

    def stars(self, group: str) -> str:
        """The paper's marks: "**" p < 0.01 against the best, "*" p < 0.05, else ""."""
        if group == self.best:
            return ""
        p = self.comparisons[group].p_value
        return "**" if p < 0.01 else "*" if p < 0.05 else ""

    def to_dict(self) -> dict[str, Any]:
        return {"best": self.best,
                "by_group": {g: {**m.to_dict(), "stars": self.stars(g),
                                 "steel": (self.comparisons[g].to_dict()
                                           if g in self.comparisons else None)}
                             for g, m in self.means.items()}}


def compare_with_best(groups: Mapping[str, Sequence[float]], confidence: float = 0.95,
                      interval: str = "t") -> BestComparison:
    """Each group's mean and interval (``interval``: "t" or "wilson", see
    :func:`mean_interval`), and Steel's test of every group against the best.

    The best group is the one with the highest mean (the first in ``groups``' order on a
    tie), as the paper bolds and compares with in its Tables 1 and 2. Choosing the control
    after seeing the data makes the test somewhat liberal; it is what the paper did.
    """
    means = {name: mean_interval(values, confidence, interval) for name, values in groups.items()}
    best = max(means, key=lambda name: means[name].mean)
    return BestComparison(means, best, steel_test(groups, best))


def cronbach_alpha(items: np.ndarray | Sequence[Sequence[float]]) -> float:
    """Cronbach's alpha of a scale: ``k / (k - 1) * (1 - sum(var(item)) / var(total))``.

    Parameters
    ----------
    items
        ``(n_respondents, k_items)`` ratings; every respondent answered every item.

    Raises
    ------
    ValueError
        With fewer than 2 items or 2 respondents, or when every respondent's total is the same
        (alpha is undefined).
    """
    matrix = np.asarray(items, dtype=float)
    if matrix.ndim != 2 or matrix.shape[1] < 2 or matrix.shape[0] < 2:
        raise ValueError(f"items: got shape {matrix.shape}; alpha needs (respondents, items) "
                         "with at least 2 of each")
    k = matrix.shape[1]
    total_variance = matrix.sum(axis=1).var(ddof=1)
    if total_variance == 0:
        raise ValueError("items: every respondent has the same total; alpha is undefined")
    return float(k / (k - 1) * (1 - matrix.var(axis=0, ddof=1).sum() / total_variance))
