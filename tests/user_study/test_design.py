"""The study's schedule (xar_pipeline/user_study/design.py): both designs balance the
conditions in every scenario, every participant sees every scenario once, the Williams rows
balance first positions and carry-over, and the random design is seeded."""

from collections import Counter
from itertools import permutations

import pytest

from xar_pipeline.user_study.design import Visit, schedule, williams_orders

DESIGNS = ["latin-square", "random"]
#: (participants, scenarios, conditions): m == k, m < k, m > k, even and odd
SHAPES = [(6, 1, 6), (12, 2, 6), (4, 4, 4), (6, 3, 3), (6, 4, 3), (10, 3, 5), (4, 5, 2),
          (12, 6, 6), (14, 7, 7)]


def names(m, k):
    return [f"s{j}" for j in range(m)], [f"c{i}" for i in range(k)]


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("n, m, k", SHAPES)
def test_every_condition_equally_often_in_every_scenario(design, n, m, k):
    scenarios, conditions = names(m, k)
    visits = schedule(n, scenarios, conditions, design, seed=7)
    assert len(visits) == n
    for scenario in scenarios:
        seen = Counter(v.condition for participant in visits for v in participant
                       if v.scenario == scenario)
        assert seen == {c: n // k for c in conditions}, (scenario, seen)


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("n, m, k", SHAPES)
def test_each_participant_sees_each_scenario_once(design, n, m, k):
    scenarios, conditions = names(m, k)
    for participant in schedule(n, scenarios, conditions, design, seed=7):
        assert sorted(v.scenario for v in participant) == sorted(scenarios)
        assert all(isinstance(v, Visit) and v.condition in conditions for v in participant)


@pytest.mark.parametrize("m", range(1, 10))
def test_williams_rows_balance_first_place_and_carry_over(m):
    rows = williams_orders(m)
    assert len(rows) == (m if m % 2 == 0 else 2 * m)
    for row in rows:
        assert sorted(row) == list(range(m))
    firsts = Counter(row[0] for row in rows)
    assert firsts == {t: len(rows) // m for t in range(m)}
    pairs = Counter((row[i], row[i + 1]) for row in rows for i in range(m - 1))
    every_pair = set(permutations(range(m), 2))
    assert set(pairs) == every_pair  # a followed directly by b, for every a != b
    assert len(set(pairs.values())) <= 1  # ... equally often
    if m > 1:
        assert set(pairs.values()) == {1 if m % 2 == 0 else 2}


def test_williams_known_rows():
    assert williams_orders(4) == [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    assert williams_orders(3) == [[0, 1, 2], [1, 2, 0], [2, 0, 1],
                                  [2, 1, 0], [0, 2, 1], [1, 0, 2]]
    assert williams_orders(2) == [[0, 1], [1, 0]]
    assert williams_orders(1) == [[0], [0]]


def test_latin_square_known_schedule():
    assert schedule(4, ["a", "b"], ["x", "y"], "latin-square", seed=0) == [
        [Visit("a", "x"), Visit("b", "y")],
        [Visit("a", "y"), Visit("b", "x")],
        [Visit("b", "y"), Visit("a", "x")],
        [Visit("b", "x"), Visit("a", "y")],
    ]


@pytest.mark.parametrize("n, m, k", [(6, 6, 6), (12, 6, 6), (24, 7, 6), (8, 4, 4), (12, 3, 6),
                                     (36, 6, 6)])
def test_latin_square_sees_every_condition_equally_often_at_every_position(n, m, k):
    """A condition tied to a position (the first scenario always under even conditions)
    would confound the condition with the order; every (position, condition) is n / k."""
    scenarios, conditions = names(m, k)
    visits = schedule(n, scenarios, conditions, "latin-square", seed=0)
    at = Counter((t, v.condition) for participant in visits for t, v in enumerate(participant))
    assert len(at) == m * k and set(at.values()) == {n // k}


@pytest.mark.parametrize("n, m, k", [(16, 4, 4), (18, 3, 3), (36, 6, 6), (98, 7, 7), (6, 6, 3),
                                     (12, 3, 6)])
def test_latin_square_orders_are_the_williams_rows(n, m, k):
    """Participant p's order is Williams row p // k (mod the rows), condition (p + j) mod k;
    over a full set of rows each scenario comes first, and follows each other, equally often."""
    scenarios, conditions = names(m, k)
    visits = schedule(n, scenarios, conditions, "latin-square", seed=0)
    rows = williams_orders(m)
    for p, participant in enumerate(visits):
        assert [scenarios.index(v.scenario) for v in participant] == rows[(p // k) % len(rows)]
        for v in participant:
            assert v.condition == conditions[(p + scenarios.index(v.scenario)) % k]
    if n % (k * len(rows)) == 0:
        firsts = Counter(participant[0].scenario for participant in visits)
        assert set(firsts.values()) == {n // m}
        pairs = Counter((a.scenario, b.scenario) for participant in visits
                        for a, b in zip(participant, participant[1:]))
        assert len(pairs) == m * (m - 1) and len(set(pairs.values())) == 1


@pytest.mark.parametrize("n, m", [(4, 4), (6, 6), (10, 5), (3, 3)])
def test_latin_square_with_as_many_scenarios_as_conditions_gives_every_condition(n, m):
    scenarios, conditions = names(m, m)
    for participant in schedule(n, scenarios, conditions, "latin-square", seed=0):
        assert sorted(v.condition for v in participant) == sorted(conditions)


def test_latin_square_does_not_depend_on_the_seed():
    scenarios, conditions = names(3, 3)
    assert (schedule(6, scenarios, conditions, "latin-square", 0)
            == schedule(6, scenarios, conditions, "latin-square", 12345))


def test_random_design_is_seeded():
    scenarios, conditions = names(4, 6)
    first = schedule(24, scenarios, conditions, "random", seed=3)
    assert schedule(24, scenarios, conditions, "random", seed=3) == first
    others = [schedule(24, scenarios, conditions, "random", seed=s) for s in (4, 5, 6)]
    assert all(other != first for other in others)
    # it is shuffled: neither the orders nor the conditions follow the latin square's
    assert first != schedule(24, scenarios, conditions, "latin-square", seed=3)
    orders = {tuple(v.scenario for v in participant) for participant in first}
    assert len(orders) > 1


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("n", [0, -6, 5, 7, 9, 13])
def test_a_participant_count_not_a_multiple_of_the_conditions_is_refused(design, n):
    scenarios, conditions = names(2, 6)
    with pytest.raises(ValueError) as raised:
        schedule(n, scenarios, conditions, design, seed=0)
    message = str(raised.value)
    assert f"got {n}" in message and "multiple of 6" in message


@pytest.mark.parametrize("design", ["latin_square", "Random", "", "williams"])
def test_an_unknown_design_is_refused(design):
    with pytest.raises(ValueError) as raised:
        schedule(6, ["a"], names(1, 6)[1], design, seed=0)
    assert repr(design) in str(raised.value)
    assert "latin-square, random" in str(raised.value)
