"""The grid-world runner's own steps: why / why-not answers, task seeds, a looping policy."""

import re
from collections import Counter

import numpy as np
import pytest

from xar_pipeline.agents.tabular import TabularAgent, TabularConfig
from xar_pipeline.envs.gridworld import ACTION_NAMES, GridWorld, state_label
from xar_pipeline.importance.success import LearningBased, MemoryBased
from xar_pipeline.studies.gridworld.manifest import (
    GRID_TASKS,
    GridAgentConfig,
    GridEnvConfig,
    GridManifest,
)
from xar_pipeline.studies.gridworld.run import (
    METHODS,
    Trained,
    explain,
    run_gridworld,
    success_tables,
    task_seeds,
    train,
)

DOWN, UP, RIGHT, LEFT = range(4)
CELL = (0, 0)


def hand_made(q, p_memory, taken=(10, 10, 10, 10), p_learning=None, p_introspection=None):
    """A Trained and its tables at CELL from given Q-values, P_s and tries per action."""
    world = GridWorld()
    s = world.index_of(CELL)
    agent = TabularAgent(world.n_states, 4, TabularConfig(), 0)
    agent.q[s] = q
    memory = MemoryBased(world.n_states, 4)
    memory.taken[s] = taken
    memory.succeeded[s] = np.round(np.asarray(p_memory) * np.asarray(taken)).astype(int)
    trained = Trained(world, agent, memory, LearningBased(world.n_states, 4, 0.1), Counter())
    tables = {"q_values": agent.q.copy(), "memory": memory.p_success}
    for name, p in (("learning", p_learning), ("introspection", p_introspection)):
        tables[name] = np.zeros((world.n_states, 4))
        tables[name][s] = p_memory if p is None else p
    return trained, tables


# East has the higher Q, south the higher memory-based P_s: the agent chose by Q, so an
# answer about south must not call it the less likely one.
TALK = dict(q=[0.409, -0.794, 0.425, -0.850], p_memory=[0.952, 0.0, 0.939, 0.0],
            taken=(1000, 500, 1000, 500))


def test_the_default_alternative_is_the_runner_up_by_q_and_no_answer_argues_against_itself():
    trained, tables = hand_made(**TALK, p_learning=[0.5, 0.0, 0.9, 0.95])
    got = explain(trained, tables, CELL, None)
    assert (got["action"], got["why_not_action"]) == ("right", "down")
    memory = got["why_not"]["counterfactual"]["memory"]
    # The talk's form ("because it has 95.2% ..., instead moving east has 93.9%") would give
    # the higher probability as the reason against south.
    assert "because it has 95.2%" not in memory
    assert memory == ("I did not move south although it has 95.2% probability of reaching the "
                      "goal, against 93.9% for moving east: I chose by Q-value, 0.425 for "
                      "moving east and 0.409 for moving south.")
    assert got["why"]["human_like"]["memory"].startswith(
        "I moved east because it has the highest Q-value (0.425)")
    # Learning-based: south (0.5) is below east (0.9), so the talk's form; but west (0.95),
    # not the one asked about, beats east, so the "why" gives Q as the reason.
    assert got["why_not"]["counterfactual"]["learning"].startswith(
        "I did not move south because it has 50% probability")
    assert "although moving west has 95%" in got["why"]["human_like"]["learning"]
    assert got["why"]["technical"] == "I moved east because it has a Q-value of 0.425."


def test_the_default_alternative_follows_q_not_memory():
    # Q's runner-up (south), not the likeliest by memory (west), which Q ranks last.
    trained, tables = hand_made(q=[0.3, 0.1, 0.5, -0.2], p_memory=[0.4, 0.2, 0.9, 0.6])
    got = explain(trained, tables, CELL, None)
    assert got["why_not_action"] == "down"
    for method in METHODS:
        assert got["why_not"]["counterfactual"][method].startswith(
            "I did not move south because it has 40% probability")
    # Asking about the chosen action itself falls back to the default too.
    assert explain(trained, tables, CELL, "right")["why_not_action"] == "down"


def test_an_alternative_never_tried_still_gets_a_why():
    trained, tables = hand_made(**{**TALK, "taken": (1000, 500, 1000, 0)})
    got = explain(trained, tables, CELL, "left")
    assert got["why"]["technical"] == "I moved east because it has a Q-value of 0.425."
    assert set(got["why"]["human_like"]) == set(METHODS)
    assert got["why_not"] == {"technical": "I never tried to move west at (0,0) while learning, "
                                           "so I cannot say how likely it is to succeed."}
    # The default alternative prefers the actions tried.
    assert explain(trained, tables, CELL, None)["why_not_action"] == "down"


def test_a_chosen_action_never_tried_cannot_be_explained_either_way():
    trained, tables = hand_made(**{**TALK, "taken": (1000, 500, 0, 500)})
    got = explain(trained, tables, CELL, None)
    assert got["action"] == "right"
    assert got["why"] == got["why_not"] == {"technical": (
        "I never tried to move east at (0,0) while learning, so I cannot say how likely it "
        "is to succeed.")}


def success_within(world, softmax, horizon):
    """P(goal within ``horizon`` steps | a in s, then the softmax policy), by stepping the
    deterministic ``world.move`` backwards in time: no world model, no matrices."""
    cells = [c for c in world.cells() if not world.is_terminal(c)]
    v = dict.fromkeys(cells, 0.0)
    for _ in range(horizon):
        p = {c: {a: 1.0 if world.move(c, i) == world.goal
                 else 0.0 if world.is_terminal(world.move(c, i)) else v[world.move(c, i)]
                 for i, a in enumerate(ACTION_NAMES)} for c in cells}
        v = {c: sum(softmax[state_label(c)][a] * p[c][a] for a in ACTION_NAMES) for c in cells}
    return {state_label(c): p[c] for c in cells}


def shown_percent(text, pattern):
    return float(re.search(pattern, text).group(1))


@pytest.mark.parametrize("task", GRID_TASKS)
def test_no_answer_of_a_trained_agent_argues_against_itself(task):
    manifest = GridManifest("t", agent=GridAgentConfig(episodes=150))
    trained = train(manifest, manifest.env.world(task), *task_seeds(5, task)[:2])
    tables = success_tables(manifest, trained)
    world = trained.world
    for cell in world.cells():
        if world.is_terminal(cell):
            continue
        for why_not in (None, *ACTION_NAMES):
            got = explain(trained, tables, cell, why_not)
            for text in got["why_not"].get("counterfactual", {}).values():
                if " because " in text:  # the talk's form: the alternative is less likely
                    assert (shown_percent(text, r"because it has ([\d.]+)%")
                            < shown_percent(text, r"has ([\d.]+)% probability\.$")), text
                else:
                    assert "I chose by Q-value" in text
            for method, text in got["why"].get("human_like", {}).items():
                if "highest Q-value" not in text:  # the talk's form: no tried action is likelier
                    s = world.index_of(cell)
                    tried = trained.memory.taken[s] > 0
                    assert round(tables[method][s, tried].max(), 3) <= shown_percent(
                        text, r"an? ([\d.]+)% probability") / 100 + 5e-4, text


def test_task_seeds_are_per_task_and_from_the_root_seed():
    assert task_seeds(0, "stochastic") == task_seeds(0, "stochastic")
    assert task_seeds(0, "stochastic") != task_seeds(1, "stochastic")
    assert task_seeds(0, "deterministic") != task_seeds(0, "stochastic")
    assert len(set(task_seeds(0, "deterministic"))) == 3


def test_a_policy_that_loops_runs_and_each_task_logs_a_line(tmp_path):
    # Bumping at the edges and no aversive state: a near-greedy agent after 3 episodes loops,
    # where I - M of an unbounded exact solve is singular.
    manifest = GridManifest(
        "loop", env=GridEnvConfig(off_grid="stay", aversive=()), tasks=("deterministic",),
        agent=GridAgentConfig(temperature=1e-6, episodes=3, eval_episodes=5))
    lines = []
    result = run_gridworld(manifest, tmp_path, log=lines.append)
    exact = result.results["success"]["deterministic"]["exact"]
    softmax = result.results["success"]["deterministic"]["softmax"]
    expected = success_within(manifest.env.world("deterministic"), softmax,
                              manifest.env.max_steps)
    compared = [(cell, action) for cell, row in exact.items() for action, v in row.items()
                if v is not None]
    assert len(compared) == 42  # 11 cells to act in, 4 actions; 2 pairs never tried
    for cell, action in compared:
        assert exact[cell][action] == pytest.approx(expected[cell][action], abs=1e-12)
    assert expected["(0,0)"] == {a: 0.0 for a in ACTION_NAMES}  # the loop at the start
    assert len(lines) == 1 and lines[0].startswith("deterministic task: 3 training episodes")
    assert result.results["policy"]["tasks"]["deterministic"]["n_episodes"] == 5
