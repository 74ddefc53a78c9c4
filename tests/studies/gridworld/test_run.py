"""The grid-world study's own stages: its seeds, the answers of a trained agent, a looping
policy. (The explainer itself: tests/present/test_tabular.py.)"""

import re

import numpy as np
import pytest

from xar_pipeline.envs.gridworld import ACTION_NAMES, state_label
from xar_pipeline.studies.gridworld.manifest import (
    GRID_TASKS,
    ExplainConfig,
    GridAgentConfig,
    GridEnvConfig,
    GridManifest,
)
from xar_pipeline.studies.gridworld.run import SEEDS, explain, run_gridworld, seeds, success, train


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
    manifest = GridManifest("t", seed=5, agent=GridAgentConfig(episodes=150))
    trained = train(manifest, task)
    found = success(manifest, trained)
    world = trained.world
    for cell in world.cells():
        if world.is_terminal(cell):
            continue
        for why_not in (None, *ACTION_NAMES):
            got = explain(trained, found, ExplainConfig(cell, why_not))
            for text in got.why_not.values():
                if " because " in text:  # the talk's form: the alternative is less likely
                    assert (shown_percent(text, r"because it has ([\d.]+)%")
                            < shown_percent(text, r"has ([\d.]+)% probability\.$")), text
                else:
                    assert "I chose by Q-value" in text
            for method, text in got.why.items():
                if "highest Q-value" not in text:  # the talk's form: no tried action is likelier
                    s = world.index_of(cell)
                    tried = found.tried[s]
                    assert round(found.tables[method][s, tried].max(), 3) <= shown_percent(
                        text, r"an? ([\d.]+)% probability") / 100 + 5e-4, text


def test_each_task_seeds_from_its_own_branch_of_the_root_seed():
    # The root spawns one sequence per task in GRID_TASKS order, whichever tasks the manifest
    # runs; each spawns the agent's, the env's and the evaluation's seed.
    for root in (0, 7):
        manifest = GridManifest("t", seed=root, tasks=("stochastic",))
        for i, task in enumerate(GRID_TASKS):
            spawned = np.random.SeedSequence(root).spawn(len(GRID_TASKS))[i].spawn(len(SEEDS))
            assert [seeds(manifest, task)[name] for name in SEEDS] == [
                int(s.generate_state(1)[0]) for s in spawned]
    assert seeds(GridManifest("t"), "deterministic")["agent"] == 4088532484


@pytest.mark.slow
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
