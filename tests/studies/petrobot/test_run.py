"""The pet robot's runs: the paper's survival finding on a fixed seed with the paper's budget,
each simulated user's favourite sequence, and ``xar run`` end to end (same seed, same results)."""

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from xar_pipeline.envs.petrobot import (
    BEHAVIOURS,
    CHARGING,
    DEAD,
    SURVIVAL_ACTIONS,
    Preferences,
    Survival,
    running,
    survival_state_of_label,
)
from xar_pipeline.errors import ManifestError
from xar_pipeline.run import load_manifest
from xar_pipeline.run import run_experiment
from xar_pipeline.present.tabular import Known, explain
from xar_pipeline.studies.petrobot.preferences import (
    PreferenceVocabulary,
    favourite_sequence,
    user_sessions,
)
from xar_pipeline.studies.petrobot.results import PreferenceResults, SurvivalResults
from xar_pipeline.studies.petrobot.survival import SurvivalVocabulary
from xar_pipeline.world_model import load_world_model

from tests.cli import xar

EXPERIMENTS = Path(__file__).resolve().parents[3] / "experiments"
PAPER_TABLE = {"9": "play", "8": "play", "7": "play", "6": "play", "5": "play", "4": "play",
               "3": "charge", "2": "charge", "1": "charge", "0": "play"}
TINY_SURVIVAL = """name: tiny-survival
seed: 3
env: {id: aibo_survival, max_steps: 200}
agent: {episodes: 100, alpha_schedule: [[50, 0.01]], eval_episodes: 2}
"""


def paper_action(state) -> int:
    """The paper's table: charge at 3, 2 and 1; play otherwise, and from the charger."""
    return SURVIVAL_ACTIONS.index("play" if state[0] == CHARGING
                                  else PAPER_TABLE[str(state[1])])


def discounted_return(state, action_of, gamma=0.9, horizon=132) -> float:
    """sum_t gamma^(t-1) r_t over ``horizon`` steps (gamma^132 < 1e-6: the importance's
    horizon, ``importance.removal.discount_horizon(0.9)``) of the policy ``action_of``, by
    backward induction on the paper's survival dynamics."""
    mdp = Survival()
    v = {s: 0.0 for s in mdp.states()}
    for _ in range(horizon):
        v = {s: sum(p * (r + (0.0 if done else gamma * v[n]))
                    for n, p, r, done in mdp.outcomes(s, action_of(s) if s != DEAD else 0))
             for s in v}
    return v[state]


def without_timings(results: dict) -> dict:
    return json.loads(json.dumps({k: v for k, v in results.items() if k != "timings"}))


@pytest.fixture(scope="module")
def survival(tmp_path_factory):
    """The manifest's seed and the paper's budget (2000 episodes); a short evaluation."""
    manifest = load_manifest(EXPERIMENTS / "petrobot_survival.yaml")
    manifest = dataclasses.replace(manifest, agent=dataclasses.replace(manifest.agent,
                                                                       eval_episodes=3))
    return run_experiment(manifest, tmp_path_factory.mktemp("survival"), log=lambda m: None)


@pytest.fixture(scope="module")
def preferences(tmp_path_factory):
    """experiments/petrobot_preferences.yaml as a user runs it, in a subprocess."""
    out = tmp_path_factory.mktemp("preferences")
    done = xar("run", EXPERIMENTS / "petrobot_preferences.yaml", "--out", out)
    assert done.returncode == 0, done.stderr
    return out, json.loads((out / "results.json").read_text()), done


@pytest.mark.slow
def test_the_learnt_survival_policy_is_the_papers(survival):
    results = survival.results
    # Play at high battery, charge at low battery, and at the lowest level play: the charger
    # cannot be reached in time.
    assert results["survival_table"] == PAPER_TABLE and results["matches_paper"]
    assert results["policy"]["greedy_actions"]["C9"] == "play"
    assert results["policy"]["training"]["episodes"] == 2000
    # Acting on it, the robot charges in time and never dies.
    assert results["policy"]["success_rate"] == 1.0
    q = results["q_values"]
    assert q["P0"]["charge"] == 0.0 < q["P0"]["play"]  # the walk from 0 always kills


@pytest.mark.slow
def test_survival_probability_of_success_and_importance(survival):
    success, importance = survival.results["success"], survival.results["importance"]
    ideal = success["ideal_model"]
    # Known answers of the acting policy on the true dynamics: from 4 or more, a game leaves
    # at least 2, from where the charger is always reached; from 1 the walk dies half the time;
    # from 2 only a game that drops 0 (then charge) or 1 (then charge, half) survives.
    assert ideal["P9"]["play"] == pytest.approx(1.0) and ideal["P1"]["charge"] == pytest.approx(0.5)
    assert ideal["P2"]["play"] == pytest.approx(0.1 + 0.1 * 0.5)
    assert ideal["P0"]["charge"] == 0.0 and ideal["P0"]["play"] == 0.0
    # The robot's own estimate (learned world model) is close to the truth where it acted.
    for state in ("P9", "P4", "P2", "P1"):
        for action in ("play", "charge"):
            assert success["learned_model"][state][action] == pytest.approx(
                ideal[state][action], abs=0.05)
    # Removing the chosen action costs what a backward induction over the true dynamics says
    # (the acting policy is the paper's table, asserted above, in effect greedy: its Q-values
    # lie far apart); removing the other (in effect never taken) costs nothing. From P0 by
    # hand: playing earns 100 and stays at 0 with 0.1, so 100 / (1 - 0.9 * 0.1); charging dies.
    assert importance["P0"]["play"] == pytest.approx(100 / 0.91)
    for label, row in importance.items():
        state = survival_state_of_label(label)
        chosen = paper_action(state)
        without = lambda s: 1 - chosen if s == state else paper_action(s)  # noqa: E731
        assert row[SURVIVAL_ACTIONS[chosen]] == pytest.approx(
            discounted_return(state, paper_action) - discounted_return(state, without))
        assert row[SURVIVAL_ACTIONS[1 - chosen]] == 0.0


@pytest.mark.slow
def test_survival_explanations(survival):
    by_state = {e["state"]: e for e in survival.results["explanations"]}
    p2 = by_state["P2"]
    assert p2["question"] == "Why did you go to the charger with your battery at 2?"
    assert p2["why"].startswith("I went to the charger because, with my battery at 2, "
                                "playing on has only a 1")
    assert "chance of keeping me alive, against 100% for going to the charger." in p2["why"]
    assert p2["why_not"].startswith("I did not play because it has 1")
    p0 = by_state["P0"]
    assert p0["why"] == ("I played because, with my battery at 0, I cannot reach the charger in "
                         "time: going to the charger has a 0% chance of keeping me alive, so I "
                         "play while I can.")
    assert "only playing earns me a reward" in by_state["P9"]["why"]
    assert by_state["P2"]["cost"].startswith("If I could not go to the charger with my battery "
                                             "at 2, I would expect ")


@pytest.mark.slow
def test_survival_run_folder(survival):
    out, results = survival.out_dir, survival.results
    for key in ("xar_version", "seed", "manifest", "versions", "timings", "policy"):
        assert key in results
    assert set(results["policy"]) >= {"success_rate", "mean_return", "n_episodes",
                                      "greedy_actions"}
    assert set(results["policy"]["greedy_actions"]) == {f"P{b}" for b in range(10)} | {"C9"}
    ideal = load_world_model(out / results["world_models"]["ideal"]["path"])
    assert ideal.number_of_nodes() == 12 == results["world_models"]["ideal"]["nodes"]
    for kind in ("ideal", "learned"):
        assert (out / results["world_models"][kind]["png"]).is_file()
    assert (out / results["figures"]["q_values"]).is_file()
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 3 and "keeping me alive" in page


@pytest.mark.slow
def test_each_user_s_favourite_sequence_is_recovered(preferences):
    _, results, done = preferences
    users = results["users"]
    assert {name: u["learnt_sequence"] for name, u in users.items()} == {
        "A": ["shake", "turn", "follow"], "B": ["follow", "shake", "turn"],
        "C": ["follow", "shake"]}
    assert all(u["recovered"] and u["decided"] for u in users.values())
    assert results["policy"]["greedy_actions"]["C"]["following the ball"] == "shake"
    assert "recovered the favourite" in done.stdout


@pytest.mark.slow
def test_exploiting_episodes_are_longer_than_learning_ones(preferences):
    out, results, _ = preferences
    for user in results["users"].values():
        learning, exploiting = user["sessions"][:2], user["sessions"][2]
        assert [s["name"] for s in user["sessions"]] == ["learning 1", "learning 2", "exploiting"]
        assert exploiting["mean_episode_length"] > max(s["mean_episode_length"] for s in learning)
    policy = results["policy"]
    assert policy["exploiting_mean_episode_length"] > 2 * policy["learning_mean_episode_length"]
    assert (out / results["figures"]["episode_lengths"]).is_file()
    page = (out / "report.html").read_text()
    assert "Fig. 5" in page and "being stroked" in page


@pytest.mark.slow
def test_recovery_over_many_seeds():
    """Not one lucky seed: each user's favourite is recovered in most of 40 seeds (about 90%
    with these settings; a learner that did not learn would hit a 3-behaviour sequence about
    one time in 24)."""
    manifest = load_manifest(EXPERIMENTS / "petrobot_preferences.yaml")
    for user in manifest.users:
        hits = 0
        for seed in range(40):
            trained, _ = user_sessions(manifest, Preferences(user), 2 * seed, 2 * seed + 1)
            visited, loop_to, decided = favourite_sequence(trained.agent)
            hits += decided and loop_to == 1 and [
                BEHAVIOURS[running(s)] for s in visited[1:]] == list(user.favourite)
        assert hits >= 30, (user.name, hits)


@pytest.mark.slow
def test_same_manifest_same_results(tmp_path, preferences):
    # Across processes: the subprocess's run and this one.
    out, results, _ = preferences
    again = run_experiment(load_manifest(EXPERIMENTS / "petrobot_preferences.yaml"),
                           tmp_path / "again", log=lambda m: None)
    assert without_timings(again.results) == without_timings(results)
    manifest = tmp_path / "tiny.yaml"
    manifest.write_text(TINY_SURVIVAL)
    first, second = (run_experiment(load_manifest(manifest), tmp_path / name, log=lambda m: None)
                     for name in ("first", "second"))
    assert without_timings(first.results) == without_timings(
        json.loads((tmp_path / "second" / "results.json").read_text()))


@pytest.mark.slow
def test_results_json_reads_back_into_the_types_that_wrote_it(survival, preferences):
    """from_dict(results.json).to_dict() is results.json again, key order included, and the
    typed values carry what the report reads."""
    for cls, results in ((SurvivalResults, without_timings(survival.results)),
                         (PreferenceResults, preferences[1])):
        body = {k: v for k, v in results.items()
                if k not in ("xar_version", "seed", "manifest", "versions", "timings")}
        typed = cls.from_dict(body)
        assert json.dumps(typed.to_dict()) == json.dumps(body)
    survival_typed = SurvivalResults.from_dict(survival.results)
    assert survival_typed.matches_paper and survival_typed.training.episodes == 2000
    assert survival_typed.explanations[0].state == "P9"
    users = PreferenceResults.from_dict(preferences[1]).users
    assert users["A"].sessions[-1].name == "exploiting"


@pytest.mark.slow
def test_bad_manifests_get_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nenv: {id: aibo_preferences}\n"
                   "users: [{name: A, favourite: [shake, fetch]}]\n")
    done = xar("validate", bad)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip() == (f"xar: error: {bad}: users[0].favourite[1]: got 'fetch'; "
                                   "allowed: 'follow', 'shake', 'turn'")
    cases = {
        "env: {id: aibo_survival, charger_drain: [0.5, 0.6]}":
            "env.charger_drain: got [0.5, 0.6] (sum 1.1)",
        "env: {id: aibo_survival}\nagent: {alpha_schedule: [[2500, 0.01]]}":
            "agent.alpha_schedule[0]: got [2500, 0.01]",
        "env: {id: aibo_preferences}\nusers: [{name: A, favourite: [turn, follow]}, "
        "{name: A, favourite: [shake, follow]}]": "users[1].name: got 'A'",
        "env: {id: aibo_preferences}\nusers: [{name: A, favourite: [turn]}]":
            "users[0].favourite: got ['turn']",
        "env: {id: aibo_preferences}\nusers: []": "users: got []",
    }
    for text, message in cases.items():
        bad.write_text(f"name: x\n{text}\n")
        with pytest.raises(ManifestError, match=re.escape(message)):
            load_manifest(bad)
    for name, env_id in (("petrobot_survival", "aibo_survival"),
                         ("petrobot_preferences", "aibo_preferences")):
        assert load_manifest(EXPERIMENTS / f"{name}.yaml").env.id == env_id


def test_the_pet_robot_answers_in_its_own_words_through_the_tabular_explainer():
    nan = float("nan")
    prefs = PreferenceVocabulary(BEHAVIOURS, "being stroked")
    # The likelier behaviour is not the chosen one: "why not" gives the Q-values.
    got = explain(Known(np.array([1.0, 5.0, 3.0]), {"learned_model": np.array([0.2, 0.5, 0.9])},
                        np.ones(3, bool)), prefs, "to start with")
    assert (got.action, got.other) == ("shake", "turn")
    assert got.why["learned_model"] == ("I shook the paw because it has a 50% probability of "
                                        "being stroked.")
    assert got.why_not["learned_model"] == ("I did not turn to the sound because it has a "
                                            "Q-value of 3.000, while shaking the paw has a "
                                            "Q-value of 5.000.")
    # The other behaviour never tried: both answers say so.
    untried = explain(Known(np.array([172.3, 0.0, 0.0]),
                            {"learned_model": np.array([2 / 3, nan, nan])},
                            np.array([True, False, False]), np.array([True, False, True])),
                      prefs, "after shaking the paw")
    never = ("I never tried to turn to the sound after shaking the paw while learning, so I "
             "cannot say how likely it is to succeed.")
    assert untried.other == "turn"
    assert untried.why["learned_model"] == untried.why_not_untried == never
    survival = SurvivalVocabulary(SURVIVAL_ACTIONS, "keeping me alive")
    full = explain(Known(np.array([900.0, 800.0]), {"learned_model": np.array([0.8, 1.0])},
                         np.ones(2, bool)), survival, "with my battery at 9",
                   asked_where="with your battery at 9")
    assert full.question == "Why did you play with your battery at 9?"
    assert full.why["learned_model"] == (
        "I played because, with my battery at 9, playing on still has an 80% chance of keeping "
        "me alive (going to the charger: 100%), and only playing earns me a reward.")
    assert full.why_not["learned_model"] == ("I did not go to the charger because it has a "
                                             "Q-value of 800.000, while playing on has a "
                                             "Q-value of 900.000.")
