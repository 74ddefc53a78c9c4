"""The pet robot's two MDPs: known outcomes, the envs against them, the simulated users."""

from collections import Counter

import gymnasium
import numpy as np
import pytest

from xar_pipeline.envs.petrobot import (
    BEHAVIOURS,
    CHARGE,
    CHARGING,
    DEAD,
    NOT_ACTING,
    PLAY,
    PLAYING,
    PreferenceEnv,
    Preferences,
    SimulatedUser,
    Survival,
    SurvivalEnv,
    allowed_actions,
    survival_state_label,
    survival_state_of_label,
)
from xar_pipeline.errors import LayoutError
from xar_pipeline.world_model import enumerate_world_model

FOLLOW, SHAKE, TURN = range(3)
FOLLOWING, SHAKING, TURNING = (1,), (2,), (3,)
USER_A = SimulatedUser("A", ("shake", "turn", "follow"))
USER_C = SimulatedUser("C", ("follow", "shake"), dislikes=("turn",))


def p(battery: int) -> tuple[int, int]:
    return (PLAYING, battery)


C9 = (CHARGING, 9)


# -- survival ----------------------------------------------------------------------------------

@pytest.mark.parametrize("state, action, expected", [
    (p(9), PLAY, [(p(9), 0.1, 100.0, False), (p(8), 0.1, 100.0, False),
                  (p(7), 0.8, 100.0, False)]),
    # Every drop past 0 is death; the last game still pays.
    (p(1), PLAY, [(p(1), 0.1, 100.0, False), (p(0), 0.1, 100.0, False),
                  (DEAD, 0.8, 100.0, True)]),
    (p(0), PLAY, [(p(0), 0.1, 100.0, False), (DEAD, 0.9, 100.0, True)]),
    # The walk to the charger: arrive and charge to 9, or die on the way.
    (p(5), CHARGE, [(C9, 1.0, 0.0, False)]),
    (p(1), CHARGE, [(C9, 0.5, 0.0, False), (DEAD, 0.5, 0.0, True)]),
    (p(0), CHARGE, [(DEAD, 1.0, 0.0, True)]),
    (C9, CHARGE, [(C9, 1.0, 0.0, False)]),  # already plugged in
    (C9, PLAY, [(p(9), 0.1, 100.0, False), (p(8), 0.1, 100.0, False),
                (p(7), 0.8, 100.0, False)]),
    (DEAD, PLAY, []),
])
def test_survival_outcomes(state, action, expected):
    outcomes = Survival().outcomes(state, action)
    assert [(s, pytest.approx(q), r, t) for s, q, r, t in outcomes] == expected


def test_survival_states_names_and_indices():
    mdp = Survival()
    states = mdp.states()
    assert len(states) == mdp.n_states == 21
    assert [survival_state_label(s) for s in states[:3]] == ["P9", "P8", "P7"]
    assert survival_state_label(states[10]) == "C9" and survival_state_label(DEAD) == "dead"
    assert sorted(mdp.index_of(s) for s in states) == list(range(21))
    for s in states:
        assert mdp.state_of(mdp.index_of(s)) == s
        assert survival_state_of_label(survival_state_label(s)) == s


def test_survival_ideal_world_model_is_fig_1():
    graph = enumerate_world_model(Survival())
    # Playing 9..0, C9 (charging always fills the battery) and dead.
    assert set(graph.nodes) == {p(b) for b in range(10)} | {C9, DEAD}
    assert graph.out_degree(DEAD) == 0
    for state in graph.nodes:
        for action in ("play", "charge"):
            total = sum(d["prob"] for _, _, k, d in graph.out_edges(state, keys=True, data=True)
                        if k == action)
            assert total == pytest.approx(1.0 if state != DEAD else 0.0)
    # Play never raises the battery; charge always ends at C9 or dead.
    for s, t, k in graph.edges(keys=True):
        if k == "play" and t != DEAD:
            assert t[0] == PLAYING and t[1] <= (s[1] if s != C9 else 9)
        if k == "charge":
            assert t in (C9, DEAD)


def test_survival_problems_name_the_field():
    assert Survival().problems() == []
    bad = Survival(play_drain=(0.5, 0.6), charger_drain=(0.0, -0.1, 1.1))
    assert [name for name, _ in bad.problems()] == ["play_drain", "charger_drain"]
    with pytest.raises(LayoutError, match="play_drain"):
        SurvivalEnv(bad)


def test_survival_env_follows_the_dynamics():
    env = SurvivalEnv(Survival(), max_steps=1000)
    obs, info = env.reset(seed=0)
    assert env.state_of(obs) == p(9) and info == {}
    drops = Counter()
    for _ in range(3000):
        env.reset()
        obs, reward, terminated, truncated, info = env.step(PLAY)
        drops[9 - env.state_of(obs)[1]] += 1
        assert reward == 100.0 and not terminated and not info["is_success"]
    assert abs(drops[2] / 3000 - 0.8) < 0.03 and abs(drops[0] / 3000 - 0.1) < 0.02
    obs, reward, terminated, _, info = env.step(CHARGE)  # from P7 or higher: arrives
    assert env.state_of(obs) == C9 and reward == 0.0 and info["is_success"]
    obs, *_, info = env.step(CHARGE)  # staying at the charger is being there alive too
    assert env.state_of(obs) == C9 and info["is_success"]
    obs, *_, info = env.step(PLAY)
    assert env.state_of(obs)[0] == PLAYING and not info["is_success"]


def test_survival_env_ends_at_death_and_truncates():
    env = SurvivalEnv(Survival(play_drain=(0.0, 0.0, 1.0)), max_steps=3)
    env.reset(seed=0)
    results = [env.step(PLAY)[2:4] for _ in range(3)]  # 9 -> 7 -> 5 -> 3
    assert results == [(False, False), (False, False), (False, True)]
    env.reset()
    for _ in range(4):
        env.step(PLAY)  # 9 -> 7 -> 5 -> 3 -> 1
    _, reward, terminated, truncated, _ = env.step(PLAY)  # 1 - 2 < 0
    assert env.state == DEAD and terminated and not truncated and reward == 100.0


def test_two_survival_envs_with_one_seed_agree_step_by_step():
    first, second = SurvivalEnv(), SurvivalEnv()
    first.reset(seed=7)
    second.reset(seed=7)
    actions = np.random.default_rng(0).integers(2, size=300)
    for action in actions:
        a, b = first.step(action), second.step(action)
        assert a[:4] == b[:4]
        if a[2]:
            first.reset()
            second.reset()


# -- preferences -------------------------------------------------------------------------------

def test_favourite_next_behaviour_loops_through_the_sequence():
    assert [USER_A.favourite_after(s) for s in (NOT_ACTING, SHAKING, TURNING, FOLLOWING)] == [
        SHAKE, TURN, FOLLOW, SHAKE]
    # After a behaviour outside the sequence the user likes best its first one.
    assert USER_C.favourite_after(TURNING) == FOLLOW
    assert USER_C.favourite_after(FOLLOWING) == SHAKE and USER_C.favourite_after(SHAKING) == FOLLOW


def test_like_probabilities_and_seconds():
    assert USER_A.like_probability(NOT_ACTING, SHAKE) == 0.9
    assert USER_A.like_probability(NOT_ACTING, FOLLOW) == 0.3
    assert USER_A.mean_seconds(SHAKING, TURN) == 240.0 and USER_A.mean_seconds(SHAKING, FOLLOW) == 60.0
    assert USER_C.like_probability(FOLLOWING, TURN) == 0.0  # disliked: never stroked


def test_preference_outcomes_never_repeat_the_running_behaviour():
    mdp = Preferences(USER_A)
    assert mdp.outcomes(SHAKING, SHAKE) == []
    assert mdp.outcomes(SHAKING, TURN) == [(TURNING, 0.9, 240.0, False),
                                           (NOT_ACTING, pytest.approx(0.1), 0.0, True)]
    assert Preferences(USER_C).outcomes(NOT_ACTING, TURN) == [(NOT_ACTING, 1.0, 0.0, True)]
    assert list(allowed_actions(FOLLOWING)) == [False, True, True]
    assert list(allowed_actions(NOT_ACTING)) == [True, True, True]


def test_preference_world_model_is_fig_3():
    graph = enumerate_world_model(Preferences(USER_A))
    assert set(graph.nodes) == {NOT_ACTING, FOLLOWING, SHAKING, TURNING}
    for s, t, action, data in graph.edges(keys=True, data=True):
        behaviour = BEHAVIOURS.index(action)
        assert s[0] != behaviour + 1          # no arrow from a behaviour's state for itself
        assert t in (NOT_ACTING, (behaviour + 1,))
        assert data["terminated"] == (t == NOT_ACTING)
    # A user who never likes turning never reaches "turning to sound".
    assert TURNING not in enumerate_world_model(Preferences(USER_C)).nodes


def test_user_problems_name_the_field():
    assert USER_A.problems() == [] and USER_C.problems() == []
    cases = {("follow",): "favourite", ("shake", "shake"): "favourite",
             ("shake", "jump"): "favourite"}
    for favourite, name in cases.items():
        assert name in [n for n, _ in SimulatedUser("x", favourite).problems()]
    assert [n for n, _ in SimulatedUser("x", ("follow", "turn"), ("turn",)).problems()] == [
        "dislikes"]


def spec_session(seed, session_seconds, ignored_seconds):
    """The session the test below plays (shake, or turn while shaking), drawn from the module
    docstring's spec with the generator ``reset(seed=seed)`` makes: per step one uniform draw
    for liked (below the user's like probability), and if liked one more for the stroking
    time, ``mean * (0.5 + u)``. Returns the ``0.5 + u`` of every stroke and the ignored count."""
    rng, _ = gymnasium.utils.seeding.np_random(seed)
    state, elapsed, stroked, ignored = NOT_ACTING, 0.0, [], 0
    while elapsed < session_seconds:
        action = SHAKE if state != SHAKING else TURN
        if rng.random() < USER_A.like_probability(state, action):
            stroked.append(0.5 + rng.random())
            elapsed += USER_A.mean_seconds(state, action) * stroked[-1]
            state = (action + 1,)
        else:
            ignored, elapsed, state = ignored + 1, elapsed + ignored_seconds, NOT_ACTING
    return stroked, ignored


def test_preference_env_sessions_and_strokes():
    env = PreferenceEnv(Preferences(USER_A), session_seconds=3000.0, ignored_seconds=270.0)
    obs, info = env.reset(seed=0)
    assert obs == 0 and list(info["action_mask"]) == [True, True, True]
    env.start_session()
    stroked, ignored = [], 0
    while not env.session_over:
        state, before = env.state, env.elapsed
        action = SHAKE if state != SHAKING else TURN
        obs, reward, terminated, truncated, info = env.step(action)
        if info["is_success"]:
            stroked.append(reward / USER_A.mean_seconds(state, action))
            assert obs == action + 1 and not terminated
            assert env.elapsed == pytest.approx(before + reward)
        else:
            ignored += 1
            assert terminated and reward == 0.0 and obs == 0
            assert env.elapsed == pytest.approx(before + 270.0)
            obs, info = env.reset()
        assert list(info["action_mask"]) == list(allowed_actions(env.state))
        assert truncated == (not terminated and env.session_over)
    assert all(0.5 <= x <= 1.5 for x in stroked)
    expected_stroked, expected_ignored = spec_session(0, 3000.0, 270.0)
    assert stroked == pytest.approx(expected_stroked) and ignored == expected_ignored == 4
    assert len(stroked) == 9
    env.start_session()
    assert not env.session_over and env.elapsed == 0.0
    env.state = SHAKING
    with pytest.raises(ValueError, match="already running"):
        env.step(SHAKE)


def test_two_preference_envs_with_one_seed_agree_step_by_step():
    first, second = (PreferenceEnv(Preferences(USER_A)) for _ in range(2))
    first.reset(seed=3)
    second.reset(seed=3)
    for _ in range(200):
        action = int(np.flatnonzero(allowed_actions(first.state))[0])
        a, b = first.step(action), second.step(action)
        assert a[:4] == b[:4]
        if a[2]:
            first.reset()
            second.reset()


def test_registered_with_gymnasium():
    from xar_pipeline.envs import AIBO_PREFERENCES_ID, AIBO_SURVIVAL_ID

    survival = gymnasium.make(AIBO_SURVIVAL_ID, max_steps=10)
    obs, _ = survival.reset(seed=0)
    assert survival.unwrapped.state_of(obs) == p(9)
    preferences = gymnasium.make(AIBO_PREFERENCES_ID, mdp=Preferences(USER_A))
    obs, info = preferences.reset(seed=0)
    assert obs == 0 and info["action_mask"].all()
