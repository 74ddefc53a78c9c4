"""Known answers for the user-study statistics: t intervals, Steel's test, Cronbach's alpha."""

import numpy as np
import pytest
from scipy import stats

from xar_pipeline.evaluation.statistics import (
    compare_with_best,
    cronbach_alpha,
    mean_interval,
    steel_test,
)


def test_t_interval_of_a_known_mean():
    # mean 3, s = sqrt(2.5), t(0.975, 4) = 2.776445: half-width 2.776445 * 1.581139 / sqrt(5)
    interval = mean_interval([1, 2, 3, 4, 5])
    assert interval.mean == 3.0 and interval.n == 5
    assert interval.low == pytest.approx(1.036757, abs=1e-6)
    assert interval.high == pytest.approx(4.963243, abs=1e-6)
    assert mean_interval([1, 2, 3, 4, 5], confidence=0.99).low < interval.low


def test_t_interval_of_identical_values_and_of_one_value():
    same = mean_interval([1, 1, 1, 1])
    assert (same.mean, same.low, same.high) == (1.0, 1.0, 1.0)
    one = mean_interval([4])
    assert (one.mean, one.low, one.high, one.n) == (4.0, None, None, 1)
    with pytest.raises(ValueError, match="at least one"):
        mean_interval([])


def test_cronbach_alpha_of_a_hand_computed_scale():
    # Items (columns) of 4 respondents. Item variances 5/3, 19/12, 11/12 sum to 25/6; the
    # totals 5, 8, 10, 13 have variance 34/3: alpha = 3/2 * (1 - (25/6) / (34/3)) = 129/136.
    items = [[1, 2, 2], [2, 3, 3], [3, 3, 4], [4, 5, 4]]
    assert cronbach_alpha(items) == pytest.approx(129 / 136, abs=1e-12)


def test_cronbach_alpha_of_identical_and_of_opposed_items():
    assert cronbach_alpha([[1, 1], [3, 3], [5, 5]]) == pytest.approx(1.0)
    # Two items that disagree: item variances 17/4 each, totals 6, 6, 7, 7 of variance 1/3,
    # so alpha = 2 * (1 - 8.5 * 3) = -49.
    assert cronbach_alpha([[1, 5], [5, 1], [2, 5], [5, 2]]) == pytest.approx(-49.0)
    with pytest.raises(ValueError, match="at least 2"):
        cronbach_alpha([[1], [2], [3]])
    with pytest.raises(ValueError, match="undefined"):
        cronbach_alpha([[1, 5], [5, 1], [3, 3]])


def test_steel_with_one_treatment_is_the_hand_computed_rank_sum_test():
    # Ranks 4, 5, 6 sum to 15 against E = 3 * 7 / 2 = 10.5, Var = 3 * 3 * 7 / 12 = 5.25.
    (result,) = steel_test({"control": [1, 2, 3], "treated": [4, 5, 6]}, "control").values()
    assert result.statistic == pytest.approx(4.5 / np.sqrt(5.25))
    assert result.p_value == pytest.approx(2 * stats.norm.sf(4.5 / np.sqrt(5.25)), abs=1e-9)


def test_steel_with_one_treatment_and_ties_is_scipys_mann_whitney():
    control, treated = [1, 2, 2, 3, 3, 3, 7], [2, 3, 4, 4, 5, 5, 6, 7, 7]
    (result,) = steel_test({"c": control, "t": treated}, "c").values()
    expected = stats.mannwhitneyu(treated, control, method="asymptotic", use_continuity=False)
    assert result.p_value == pytest.approx(expected.pvalue, abs=1e-9)
    # The standardized rank sum of the treatment, by hand: its ranks 3, 6.5, 9.5, 9.5, 11.5,
    # 11.5, 13, 15, 15 sum to 94.5 against 9 * 17 / 2 = 76.5; tie groups of 3, 4, 2, 2, 3 give
    # sum(t^3 - t) = 120, so the variance is 7 * 9 / 12 * (17 - 120 / (16 * 15)) = 86.625.
    assert result.statistic == pytest.approx(18 / np.sqrt(86.625), abs=1e-12)


def test_steel_adjusts_for_several_treatments_as_the_joint_normal_says():
    rng = np.random.default_rng(0)
    groups = {"c": rng.normal(0, 1, 12), "a": rng.normal(0.8, 1, 10),
              "b": rng.normal(0.3, 1, 15), "d": rng.normal(-0.5, 1, 8)}
    results = steel_test(groups, "c")
    weights = np.array([np.sqrt(len(groups[g]) / (12 + len(groups[g]))) for g in "abd"])
    correlation = np.outer(weights, weights)
    np.fill_diagonal(correlation, 1.0)
    joint = stats.multivariate_normal(np.zeros(3), correlation, seed=0)
    for name, result in results.items():
        t = abs(result.statistic)
        assert result.p_value == pytest.approx(
            1 - joint.cdf(np.full(3, t), lower_limit=np.full(3, -t)), abs=2e-4)
        single = 2 * stats.norm.sf(t)  # Steel lies between no adjustment and Bonferroni
        assert single <= result.p_value <= min(1.0, 3 * single)


@pytest.mark.slow
def test_steel_holds_the_family_wise_error_rate_under_the_null_with_unequal_groups():
    # An independent check of the correlation l_i l_j: every group from one distribution, so
    # a family is wrongly rejected when any adjusted p-value is below 0.05, which must happen
    # in about 5% of families. Ignoring the correlation (Sidak) gives about 3.6% with these
    # sizes, no adjustment about 13%.
    sims, sizes = 10_000, {"c": 20, "a": 30, "b": 45, "d": 60, "e": 80}
    rng = np.random.default_rng(2024)
    data = {g: rng.normal(size=(sims, n)) for g, n in sizes.items()}
    # |t_i| of every family from scipy (the tie-free rank-sum z), independently of the module
    largest = np.max([np.abs(stats.norm.isf(stats.mannwhitneyu(
        data[g], data["c"], axis=1, method="asymptotic", use_continuity=False).pvalue / 2))
        for g in "abde"], axis=0)
    # The single-step p-value P(max_j |Z_j| >= |t_i|) falls as |t_i| grows, so a family is
    # rejected exactly when its largest |t| is at least the smallest rejected one: find that
    # family by bisection, asking steel_test itself (the families in order of largest |t|).
    order = np.argsort(largest)

    def rejected(k):
        family = {g: data[g][order[k]] for g in sizes}
        results = steel_test(family, "c")
        assert max(abs(r.statistic) for r in results.values()) == pytest.approx(
            largest[order[k]], rel=1e-6)
        return min(r.p_value for r in results.values()) < 0.05

    low, high = 0, sims  # the first rejected family lies in [low, high]
    while low < high:
        middle = (low + high) // 2
        low, high = (low, middle) if rejected(middle) else (middle + 1, high)
    rate = (sims - low) / sims
    # Binomial sd of the rate at 5%: sqrt(0.05 * 0.95 / 10000) = 0.0022; 0.0075 is 3.4 sd
    # (the normal approximation itself is off by about 0.001 at these sizes).
    assert rate == pytest.approx(0.05, abs=0.0075)


def test_steel_flags_an_obviously_different_group_and_not_an_identical_one():
    best = [6, 7, 7, 6, 7, 5, 6, 7, 7, 6, 7, 6]
    groups = {"best": best, "same": list(best), "low": [1, 2, 1, 3, 2, 1, 2, 2, 1, 3, 2, 1]}
    results = steel_test(groups, "best")
    assert results["same"].statistic == 0.0 and results["same"].p_value == pytest.approx(1.0)
    assert results["low"].statistic < 0 and results["low"].p_value < 0.001
    all_tied = steel_test({"a": [1, 1, 1], "b": [1, 1]}, "a")["b"]
    assert (all_tied.statistic, all_tied.p_value) == (0.0, 1.0)


def test_compare_with_best_picks_the_highest_mean_and_marks_the_others():
    answers = {"imp": [1] * 18 + [0] * 2, "all": [1] * 17 + [0] * 3, "random": [1] * 4 + [0] * 16}
    comparison = compare_with_best(answers)
    assert comparison.best == "imp"
    assert comparison.means["random"].mean == 0.2
    assert comparison.stars("imp") == "" and comparison.stars("all") == ""
    assert comparison.stars("random") == "**"
    data = comparison.to_dict()
    assert data["by_group"]["imp"]["steel"] is None
    assert data["by_group"]["random"]["steel"]["p_value"] < 0.01


def test_wilson_interval_of_a_known_share():
    # 7 of 10: the Wilson score interval is [0.3968, 0.8922] (z = 1.96).
    interval = mean_interval([1] * 7 + [0] * 3, method="wilson")
    assert interval.mean == 0.7
    assert (interval.low, interval.high) == (pytest.approx(0.39678, abs=1e-5),
                                             pytest.approx(0.89221, abs=1e-5))
    every = mean_interval([1, 1, 1, 1], method="wilson")
    # 4 of 4: the centre and the half-width meet at 1 and 1 - 2 z^2/8 / (1 + z^2/4), so
    # low = 1 / (1 + z^2 / 4) = 4 / (4 + z^2) = 0.5101 at z = 1.96.
    z = stats.norm.ppf(0.975)
    assert every.high == pytest.approx(1.0) and every.low == pytest.approx(4 / (4 + z ** 2))
    with pytest.raises(ValueError, match="0/1"):
        mean_interval([1, 2], method="wilson")
