"""The runner of ``env.id: aibo_survival``: the pet robot learns when to charge (Castro-González
et al., §IV-A), and explains it.

1. train Q-learning with Boltzmann selection (the paper's T = 200, alpha 0.1 then 0.01,
   gamma 0.9, 2000 episodes from P9 until death); every step feeds the memory-based and
   learning-based estimators of the probability of success (a battery cycle succeeds when the
   robot reaches the charger alive) and the experience counts;
2. evaluate the acting policy (softmax at ``exploit_temperature``: in effect greedy) without
   learning: how often the robot is still alive after ``max_steps`` steps;
3. world models: the learned one (experience) and the ideal one (the paper's Fig. 1), saved
   as GraphML and drawn;
4. for every state the robot acts in, each action's probability of success and importance;
5. explanations of every such state: why the chosen action, why not the other;
6. the paper's Fig. 2 (the learnt Q-values); ``results.json`` and ``report.html``.

Stages 3-5 are the preferences runner's too (:mod:`~xar_pipeline.studies.petrobot.explain`).
Nothing is reused on a rerun: a run takes seconds.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from xar_pipeline.agents.tabular import TabularAgent, run_episode
from xar_pipeline.envs.petrobot import (
    CHARGING,
    DEAD,
    FULL,
    PLAY,
    PLAYING,
    SURVIVAL_ACTIONS,
    SurvivalEnv,
    survival_state_label,
)
from xar_pipeline.present.report import write_report
from xar_pipeline.present.tabular import Option
from xar_pipeline.present.verbal import battery_situation, survival_why
from xar_pipeline.run import RunResult
from xar_pipeline.run.results import write_results
from xar_pipeline.run.seeds import Seeds
from xar_pipeline.run.timer import Timings
from xar_pipeline.studies.petrobot import report
from xar_pipeline.studies.petrobot.explain import (
    PetVocabulary,
    Task,
    Trained,
    acting_states,
    action_importance,
    explain_states,
    greedy_actions,
    observe,
    state_action_tables,
    success_estimates,
    visited_q,
    world_models,
)
from xar_pipeline.studies.petrobot.manifest import SurvivalManifest
from xar_pipeline.studies.petrobot.results import (
    Explanation,
    SurvivalEvaluation,
    SurvivalResults,
    Tables,
    Training,
)
from xar_pipeline.types import State

#: The run's seeds, in the order they derive from the root seed.
SEEDS = ("agent", "env", "evaluate")
#: The paper's finding (§IV-A, Fig. 2a): play from 9 to 4, charge from 3 to 1, play at 0.
PAPER_SURVIVAL_TABLE = {b: "play" if b >= 4 or b == 0 else "charge" for b in range(FULL, -1, -1)}
#: How the world models are drawn (:func:`~xar_pipeline.present.plots.state_graph`).
DRAWING = {"edge_labels": False, "figsize": (8.0, 7.0), "node_size": 900}


def run_survival(manifest: SurvivalManifest, out: Path, log=print) -> RunResult:
    """The survival MDP: learn when to charge, and explain it, into the run folder ``out``."""
    seeds, task, timings = Seeds(manifest.seed, SEEDS), survival_task(manifest), Timings()
    with timings.stage("train"):
        trained, training = train(manifest, seeds["agent"], seeds["env"])
    with timings.stage("evaluate"):
        evaluation = evaluate(manifest, trained.agent, seeds["evaluate"])
    with timings.stage("world_models"):
        models = world_models(task, trained.experience, out, "survival", survival_positions(),
                              **DRAWING)
    with timings.stage("success"):
        success = success_estimates(task, trained, models)
    with timings.stage("importance"):
        importance = action_importance(task, trained.agent, models.ideal)
    with timings.stage("present"):
        explanations = explain_states(task, trained, success, importance)
        q = visited_q(trained)
        figure = report.survival_q_figure(task.mdp, q, manifest.agent.episodes, out)
        results = survival_results(task, trained, Training.from_dict(training), evaluation,
                                   state_action_tables(task, q, success, importance),
                                   models.entry, explanations, str(figure.relative_to(out)))
        sections = report.survival_sections(manifest, results, figure, out)
    written = write_results(out, manifest, timings, results.to_dict())
    write_report(out / "report.html", f"{manifest.name}: when to charge", sections)
    return RunResult(out, written, summary(manifest, results))


def survival_task(manifest: SurvivalManifest) -> Task:
    """The survival MDP as the explaining stages see it: success is reaching the charger."""
    mdp = manifest.env.mdp()
    return Task(mdp, survival_state_label, acting_states(mdp), lambda s: s[0] == CHARGING,
                lambda s: np.ones(len(SURVIVAL_ACTIONS), bool), manifest.agent.gamma,
                SurvivalVocabulary(SURVIVAL_ACTIONS, "keeping me alive"),
                situation=lambda s, whose: battery_situation(s[1], s[0] == CHARGING, whose),
                unit="points of reward")


class SurvivalVocabulary(PetVocabulary):
    """The survival MDP's "why?": by the chances of keeping alive, else by the reward
    (:func:`~xar_pipeline.present.verbal.survival_why`; only playing earns one)."""

    def because(self, chosen: Option, other: Option, where: str) -> str:
        return survival_why(chosen.words, other.words, where, chosen.p, other.p,
                            rewarded=chosen.name == SURVIVAL_ACTIONS[PLAY])


# -- 1-2. training and evaluation --------------------------------------------------------------

def train(manifest: SurvivalManifest, agent_seed: int, env_seed: int) -> tuple[Trained, dict]:
    """``agent.episodes`` episodes from P9, alpha lowered on the schedule; the estimators see
    a battery cycle end when the robot reaches the charger alive (success) or dies. Returns
    what training left, at the acting temperature, and its ``policy.training`` entry (a dict,
    as benchmarks/petrobot_survival.py reads it; :meth:`Training.from_dict` types it)."""
    mdp, cfg = manifest.env.mdp(), manifest.agent
    env = SurvivalEnv(mdp, max_steps=manifest.env.max_steps)
    trained = Trained.start(TabularAgent(mdp.n_states, len(SURVIVAL_ACTIONS), cfg, agent_seed),
                            cfg.alpha)
    agent, schedule = trained.agent, dict(cfg.alpha_schedule)
    steps, truncated = 0, 0
    for episode in range(cfg.episodes):
        agent.alpha = schedule.get(episode, agent.alpha)
        transitions = run_episode(env, agent, seed=env_seed if episode == 0 else None,
                                  on_step=lambda step: observe(trained, step,
                                                               step.info["is_success"]))
        steps += len(transitions)
        truncated += not transitions[-1].terminated
    agent.temperature = cfg.exploit_temperature  # from now on the robot acts on what it learnt
    return trained, {"episodes": cfg.episodes, "steps": steps, "truncated_episodes": truncated,
                     "mean_episode_length": steps / cfg.episodes}


def evaluate(manifest: SurvivalManifest, agent: TabularAgent, seed: int
             ) -> SurvivalEvaluation:
    """The acting policy without learning: the share of episodes alive at ``max_steps``."""
    env = SurvivalEnv(manifest.env.mdp(), max_steps=manifest.env.max_steps)
    lengths, returns = [], []
    for episode in range(manifest.agent.eval_episodes):
        transitions = run_episode(env, agent, learn=False, seed=seed if episode == 0 else None)
        lengths.append(len(transitions))
        returns.append(sum(t.reward for t in transitions))
    alive = sum(n >= manifest.env.max_steps for n in lengths)
    return SurvivalEvaluation(alive / len(lengths), float(np.mean(returns)), len(lengths),
                              float(np.mean(lengths)), manifest.env.max_steps)


# -- 3. world models: where the states are drawn -----------------------------------------------

def survival_positions() -> dict[State, tuple[float, float]]:
    """Battery levels on a circle (P9 on top, clockwise), the charger in the middle, death
    outside near the lowest levels."""
    places = {}
    for b in range(FULL + 1):
        angle = math.pi / 2 - 2 * math.pi * (FULL - b) / (FULL + 1)
        places[(PLAYING, b)] = (math.cos(angle), math.sin(angle))
    places[(CHARGING, FULL)] = (0.0, 0.0)  # the only charging state reachable
    places[DEAD] = (-1.6, 0.9)
    return places


# -- 6. results --------------------------------------------------------------------------------

def survival_results(task: Task, trained: Trained, training: Training,
                     evaluation: SurvivalEvaluation, tables: Tables, world_model_entry: dict,
                     explanations: tuple[Explanation, ...], q_figure: str) -> SurvivalResults:
    """The run's results: with the greedy actions and the learnt survival table (battery
    level -> action while playing) beside the paper's."""
    greedy = greedy_actions(task, trained.agent)
    table = {str(b): greedy[survival_state_label((PLAYING, b))] for b in range(FULL, -1, -1)}
    paper = {str(b): a for b, a in PAPER_SURVIVAL_TABLE.items()}
    return SurvivalResults(evaluation, greedy, training, table, paper, tables,
                           world_model_entry, explanations, q_figure)


def summary(manifest: SurvivalManifest, results: SurvivalResults) -> tuple[str, ...]:
    """The lines for the terminal: the learnt table, and how often the robot stayed alive."""
    evaluation = results.evaluation
    return (f"survival table (battery 9..0): {' '.join(results.survival_table.values())}; "
            f"{'matches' if results.matches_paper else 'differs from'} the paper's",
            f"alive after {manifest.env.max_steps} steps in "
            f"{evaluation.success_rate:.0%} of {evaluation.n_episodes} episodes")
