"""The grid world of Cruz et al. (seed 000): the probability of success, three ways, side by side.

The runner of ``env.id: gridworld``. For each task of the manifest (the deterministic and the
stochastic grid world):

1. train a tabular agent (SARSA by default) with softmax action selection, feeding every step
   to the memory-based (Algorithm 1) and learning-based (Algorithm 2) estimators and counting
   the transitions for the learned world model: one training run, both estimators fed from it;
2. compute the introspection-based estimate (Algorithm 3) from the final Q-table and the exact
   probability of success of the final policy within ``env.max_steps`` on the ideal world
   model; compare learning- and introspection-based against memory-based (Pearson correlation
   and mean squared error, NCA 2021's comparison) and all three against the exact values;
3. evaluate the final policy, sampling as it acts, on fresh episodes without learning;
4. build, save and compare the learned and ideal world models;
5. answer "why?" and "why not?" for the manifest's states, in the talk's forms
   (:mod:`xar_pipeline.present.tabular`), and draw the talk's heatmaps (a)-(d), the three
   estimates and their agreement (:mod:`.report`).

Then write ``results.json`` and ``report.html``. Nothing is reused on a rerun: the whole run
takes seconds. :func:`train` and :func:`success` are public: a benchmark that wants the
study's own estimates over seeds calls them with a manifest. What the stages hand on, and the
typed results, are in :mod:`.results`.
"""

from __future__ import annotations

import dataclasses
import time
from collections import Counter
from pathlib import Path
from typing import Mapping

import numpy as np

from xar_pipeline.agents.tabular import Step, TabularAgent, run_episode
from xar_pipeline.envs.gridworld import (
    ACTION_NAMES,
    DIRECTIONS,
    GridWorldEnv,
    state_label,
)
from xar_pipeline.importance.success import (
    LearningBased,
    MemoryBased,
    compare,
    exact_success,
    introspection_success,
)
from xar_pipeline.present import tabular
from xar_pipeline.present.report import write_report
from xar_pipeline.present.verbal import ActionWords
from xar_pipeline.run import RunResult
from xar_pipeline.run.results import write_results
from xar_pipeline.run.seeds import Seeds
from xar_pipeline.run.timer import Timings
from xar_pipeline.studies.gridworld import report
from xar_pipeline.studies.gridworld.manifest import GRID_TASKS, ExplainConfig, GridManifest
from xar_pipeline.studies.gridworld.results import (
    METHODS,
    Evaluation,
    Success,
    TaskResult,
    Trained,
    acting_rows,
)
from xar_pipeline.world_model import build_world_model, enumerate_world_model, save_world_models

#: each task's seeds, in this order below its branch of the root seed (:func:`seeds`)
SEEDS = ("agent", "env", "evaluate")
VOCABULARY = tabular.Vocabulary(
    ACTION_NAMES, {name: ActionWords(f"move {d}", f"moved {d}", f"moving {d}")
                   for name, d in zip(ACTION_NAMES, DIRECTIONS)}, "reaching the goal")

# -- the runner ---------------------------------------------------------------------------------

def run_gridworld(manifest: GridManifest, out: Path, log=print) -> RunResult:
    """Cruz et al.'s grid world: every task of the manifest, into the run folder ``out``."""
    timings = Timings()
    tasks = {task: run_task(manifest, task, out, timings, log) for task in manifest.tasks}
    results = write_results(out, manifest, timings, results_body(tasks, out))
    write_report(out / "report.html", f"{manifest.name}: probability of success",
                 report.sections(manifest, tasks.values()))
    return RunResult(out, results, summary(tasks.values()))


def run_task(manifest: GridManifest, task: str, out: Path, timings: Timings, log
             ) -> TaskResult:
    """The stages of one task, in order."""
    started = time.perf_counter()
    with timings.stage("train"):
        trained = train(manifest, task)
    with timings.stage("success"):
        found = success(manifest, trained)
    with timings.stage("evaluate"):
        evaluation = evaluate(manifest, trained)
    with timings.stage("world_models"):
        models = world_models(trained, out)
    with timings.stage("present"):
        explanations = tuple((item.state, explain(trained, found, item))
                             for item in manifest.explain)
        panels = report.draw(trained.world, found, out / "panels", task)
    log(f"{task} task: {manifest.agent.episodes} training episodes "
        f"({models['learned']['transitions']} steps), {evaluation.n_episodes} evaluation "
        f"episodes and {len(panels)} figures in {time.perf_counter() - started:.1f} s")
    return TaskResult(task, trained.world, manifest.agent.episodes, evaluation,
                      greedy_actions(trained), found, models, explanations, panels)


# -- the stages, in the order the runner calls them ----------------------------------------------

def seeds(manifest: GridManifest, task: str) -> Seeds:
    """The task's seeds: one branch of the root seed per task, in ``GRID_TASKS`` order, so a
    task gives the same result whichever others run."""
    return Seeds(manifest.seed, SEEDS, prefix=(GRID_TASKS.index(task),))


def train(manifest: GridManifest, task: str) -> Trained:
    """Train the agent of one task for ``agent.episodes`` episodes; every step goes to both
    estimators and to the experience counts. The env and the agent draw from different seeds
    (the same seed would give them the same stream of numbers, and the slips would follow the
    actions)."""
    world, task_seeds = manifest.env.world(task), seeds(manifest, task)
    env = GridWorldEnv(world, max_steps=manifest.env.max_steps)
    agent = TabularAgent(world.n_states, len(ACTION_NAMES), manifest.agent, task_seeds["agent"])
    memory = MemoryBased(world.n_states, len(ACTION_NAMES))
    learning = LearningBased(world.n_states, len(ACTION_NAMES), manifest.agent.alpha)
    experience: Counter = Counter()

    def on_step(step: Step) -> None:
        memory.observe(step)
        learning.observe(step)
        experience[step.transition] += 1

    for episode in range(manifest.agent.episodes):
        run_episode(env, agent, seed=task_seeds["env"] if episode == 0 else None,
                    on_step=on_step)
    return Trained(task, world, agent, memory, learning, experience)


def success(manifest: GridManifest, trained: Trained) -> Success:
    """The probability of success three ways and exactly, and how they agree."""
    world, agent, tried = trained.world, trained.agent, trained.tried
    probs = agent.action_probs(np.arange(world.n_states))
    tables = {
        "q_values": agent.q.copy(),
        "softmax": probs,
        "memory": trained.memory.p_success,
        "n_transitions": trained.memory.n_transitions,
        "learning": trained.learning.p.copy(),
        # sigma: the chance that an action does not do what was intended, i.e. the slip.
        "introspection": introspection_success(
            agent.q, world.goal_reward, world.slip,
            manifest.success.introspection_normalization, mask=tried),
        # Within max_steps, as the env truncates and memory-based counts truncation a failure.
        "exact": exact_success(enumerate_world_model(world), probs, world.index_of,
                               lambda s: s == world.goal, ACTION_NAMES,
                               horizon=manifest.env.max_steps),
    }
    return Success(tables, tried,
                   {m: compare(tables["memory"], tables[m], tried) for m in METHODS[1:]},
                   {m: compare(tables["exact"], tables[m], tried) for m in METHODS})


def evaluate(manifest: GridManifest, trained: Trained) -> Evaluation:
    """Success rate and mean return of the final softmax policy, without learning."""
    env = GridWorldEnv(trained.world, max_steps=manifest.env.max_steps)
    seed, n = seeds(manifest, trained.task)["evaluate"], manifest.agent.eval_episodes
    returns, successes = [], 0
    for episode in range(n):
        transitions = run_episode(env, trained.agent, learn=False,
                                  seed=seed if episode == 0 else None)
        returns.append(sum(t.reward for t in transitions))
        successes += transitions[-1].next_state == trained.world.goal
    return Evaluation(successes / n, float(np.mean(returns)), n)


def world_models(trained: Trained, out: Path) -> dict:
    """The learned and ideal world models of one task, saved; their results.json entry."""
    return save_world_models(build_world_model(trained.experience, state_label=state_label),
                             enumerate_world_model(trained.world, state_label=state_label),
                             out, trained.task)


def explain(trained: Trained, found: Success, item: ExplainConfig) -> tabular.WhyWhyNot:
    """Why the agent takes its greedy action in ``item.state``, and why not ``item.why_not``
    (by default its runner-up by Q), by Q and by each method's probability of success."""
    s = trained.world.index_of(item.state)
    known = tabular.Known(found.tables["q_values"][s], {m: found.tables[m][s] for m in METHODS},
                          found.tried[s])
    asked = None if item.why_not is None else ACTION_NAMES.index(item.why_not)
    return tabular.explain(known, VOCABULARY, f"at {state_label(item.state)}", asked)


def greedy_actions(trained: Trained) -> dict[str, str]:
    """Cell name -> the action of highest Q, in every cell the agent acts in."""
    return {label: ACTION_NAMES[trained.agent.greedy_action(s)]
            for label, s in acting_rows(trained.world).items()}


# -- results.json -------------------------------------------------------------------------------

def results_body(tasks: Mapping[str, TaskResult], out: Path) -> dict:
    """The study's keys of ``results.json``, each by task; ``policy`` pools the tasks."""
    return {"policy": pooled_policy(tasks),
            "success": {t: r.success.to_dict(r.world) for t, r in tasks.items()},
            "world_models": {t: r.world_models for t, r in tasks.items()},
            "explanations": {t: [{"state": list(cell), **answers.to_dict()}
                                 for cell, answers in r.explanations] for t, r in tasks.items()},
            "panels": {t: {name: str(path.relative_to(out)) for name, path in r.panels.items()}
                       for t, r in tasks.items()}}


def pooled_policy(tasks: Mapping[str, TaskResult]) -> dict:
    """The contract's policy keys, every task's evaluation episodes pooled; each task's own."""
    evaluations = [r.evaluation for r in tasks.values()]
    n = sum(e.n_episodes for e in evaluations)
    return {"success_rate": sum(e.success_rate * e.n_episodes for e in evaluations) / n,
            "mean_return": sum(e.mean_return * e.n_episodes for e in evaluations) / n,
            "n_episodes": n, "pooled_over": list(tasks),
            "greedy_actions": {t: dict(r.greedy_actions) for t, r in tasks.items()},
            "tasks": {t: {**dataclasses.asdict(r.evaluation),
                          "training_episodes": r.training_episodes} for t, r in tasks.items()}}


def summary(tasks) -> tuple[str, ...]:
    """One line per task for the terminal."""
    return tuple(f"{r.task}: success rate {r.evaluation.success_rate:.1%}; against memory-based, "
                 f"learning-based r = {report.fmt(r.success.comparison['learning']['pearson'])}, "
                 f"introspection-based r = "
                 f"{report.fmt(r.success.comparison['introspection']['pearson'])}"
                 for r in tasks)
