"""The pet robot's figures (the paper's Fig. 2, 5 and 6) and the sections of its report.html,
from the runners' typed results (:mod:`~xar_pipeline.studies.petrobot.results`)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from xar_pipeline.envs.petrobot import (
    BEHAVIOURS,
    CHARGING,
    FULL,
    PLAYING,
    PREFERENCE_STATE_NAMES,
    SURVIVAL_ACTIONS,
    SimulatedUser,
    Survival,
    preference_state_label,
    survival_state_label,
)
from xar_pipeline.present import report
from xar_pipeline.present.plots import episode_length_bars, q_value_bars, q_value_lines
from xar_pipeline.studies.petrobot.explain import SUCCESS_METHODS
from xar_pipeline.studies.petrobot.manifest import PreferenceManifest, SurvivalManifest
from xar_pipeline.studies.petrobot.results import (
    Explanation,
    PreferenceResults,
    SurvivalResults,
    Tables,
    UserResult,
)
from xar_pipeline.types import State

# -- figures -----------------------------------------------------------------------------------

def survival_q_figure(mdp: Survival, q: np.ndarray, episodes: int, out: Path) -> Path:
    """Fig. 2: the learnt Q-values along the battery levels, while playing and charging."""
    playing, charging = ([(activity, b) for b in range(FULL, -1, -1)]
                         for activity in (PLAYING, CHARGING))
    return q_value_lines(
        [(title, [survival_state_label(s) for s in states], q[[mdp.index_of(s) for s in states]])
         for title, states in (("(a) playing", playing), ("(b) charging", charging))],
        SURVIVAL_ACTIONS, out / "panels" / "survival_q_values.png",
        title=f"Learnt Q-values after {episodes} episodes (the paper's Fig. 2)")


def user_q_figure(user: SimulatedUser, q: np.ndarray, visited: Sequence[State], loop_to: int,
                  out: Path) -> Path:
    """Fig. 6 of one user: the learnt Q-values and the favourite sequence read from them."""
    return q_value_bars(q, PREFERENCE_STATE_NAMES, BEHAVIOURS,
                        out / "panels" / f"preferences_{user.name}_q_values.png",
                        title=f"Learnt Q-values, user {user.name}",
                        sequence=[preference_state_label(s) for s in visited], loop_to=loop_to)


def episode_length_figure(lengths: dict[str, list[list[float]]], session_names: list[str],
                          out: Path) -> Path:
    """Fig. 5: the mean episode length of each session, every user."""
    return episode_length_bars(lengths, session_names, out / "panels" / "episode_lengths.png",
                               title="Average episode length per session (the paper's Fig. 5)",
                               value_label="episode length (seconds of stroking)")


# -- survival ----------------------------------------------------------------------------------

def survival_sections(manifest: SurvivalManifest, results: SurvivalResults, figure: Path,
                      out: Path
                      ) -> list[report.Section]:
    """The survival report: the MDP and training, Fig. 2 with the learnt table beside the
    paper's, the answers, P_s and importance, the world models."""
    cfg = manifest.agent
    rows = []
    for level in map(str, range(FULL, -1, -1)):
        q = results.tables.q_values[f"P{level}"]
        rows.append([f"P{level}", results.survival_table[level],
                     results.paper_survival_table[level], q["play"], q["charge"]])
    return [
        report.Section("The survival MDP", [report.paragraph(survival_setting(manifest,
                                                                              results))]),
        report.Section("Learnt Q-values (Fig. 2)", [
            report.strip([(figure, "Q(s, a) while playing and while charging; "
                           "grey: states never visited (charging always fills the battery)")],
                         width=900),
            report.paragraph("The paper's finding: play from 9 to 4, charge from 3 to 1, and "
                             "play at 0, where the charger cannot be reached in time. "
                             + ("Reproduced." if results.matches_paper else "Not reproduced "
                                "by this run.")),
            report.table(["state", "learnt", "paper", "Q(play)", "Q(charge)"], rows, digits=1)]),
        explanation_section(results.explanations),
        report.Section("Probability of success and importance", [
            report.paragraph("P_s: the chance of making it back to the charger alive. Memory- "
                             "and learning-based: of the policy that explored (T = "
                             f"{cfg.temperature:g}); learned / ideal model: of the acting "
                             "policy, exact on the learned / ideal world model. Importance: "
                             "discounted reward lost when the action is removed in that state."),
            report.table(["state", "action", "P_s memory", "P_s learning", "P_s learned model",
                          "P_s ideal model", "importance"],
                         success_rows(results.explanations, results.tables))]),
        world_model_section("World models (Fig. 1)", results.world_models, out, width=520),
    ]


def survival_setting(manifest: SurvivalManifest, results: SurvivalResults) -> str:
    """The survival MDP, its training and the acting policy's survival, in one paragraph."""
    env, cfg = manifest.env, manifest.agent
    training, evaluation = results.training, results.evaluation
    return (
        f"States: playing or charging, battery 9..0, and dead. A game drops the battery by "
        f"0, 1, 2, ... levels with probabilities {list(env.play_drain)} and earns "
        f"{env.play_reward:g}; the walk to the charger drops it by "
        f"{list(env.charger_drain)} and, if the robot survives it, charges it to 9. "
        f"Q-learning, Boltzmann T = {cfg.temperature:g}, alpha {cfg.alpha:g}"
        + "".join(f", then {a:g} from episode {e}" for e, a in cfg.alpha_schedule)
        + f", gamma {cfg.gamma:g}, {cfg.episodes} episodes from P9 until death "
        f"({training.steps} steps; {training.truncated_episodes} "
        f"truncated at {env.max_steps}). Acting on what it learnt (softmax at "
        f"T = {cfg.exploit_temperature:g}), the robot was alive after {env.max_steps} steps "
        f"in {evaluation.success_rate:.0%} of {evaluation.n_episodes} episodes.")


# -- preferences -------------------------------------------------------------------------------

def preference_overview(manifest: PreferenceManifest, results: PreferenceResults, figure: Path
                        ) -> list[report.Section]:
    """The head of the preferences report: the MDP and sessions, Fig. 5 and every user's
    favourite beside the learnt sequence."""
    env, cfg = manifest.env, manifest.agent
    rows = [[name, " -> ".join(u.favourite), " -> ".join(u.learnt_sequence),
             "yes" if u.recovered else "no", *(s.mean_episode_length for s in u.sessions)]
            for name, u in results.users.items()]
    session_names = [s.name for s in next(iter(results.users.values())).sessions]
    return [
        report.Section("The preferences MDP", [report.paragraph(
            f"Three behaviours (follow the ball, shake the paw, turn to sound), never the one "
            f"running; the reward is how long the user strokes. Sessions of "
            f"{env.session_minutes:g} minutes of the user's time; an ignored behaviour takes "
            f"{env.ignored_seconds:g} s and ends the episode. Q-learning, alpha {cfg.alpha:g}, "
            f"gamma {cfg.gamma:g}: {cfg.learning_sessions} semi-random learning sessions, then "
            f"one exploiting session, softmax at T = {cfg.exploit_temperature:g}, without "
            "learning.")]),
        report.Section("Episode length per session (Fig. 5)", [
            report.strip([(figure, "mean and standard error; dots: episodes")], width=640),
            report.paragraph(
                f"Mean episode length: learning {results.learning_mean_episode_length:.0f} s, "
                f"exploiting {results.exploiting_mean_episode_length:.0f} s."),
            report.table(["user", "favourite", "learnt", "recovered",
                          *(f"mean length, {n} (s)" for n in session_names)], rows, digits=0)]),
    ]


def user_sections(user: SimulatedUser, result: UserResult, figure: Path, out: Path
                  ) -> list[report.Section]:
    """One user's part of the preferences report: Fig. 6, the answers, P_s and importance
    (allowed behaviours only), the world models."""
    return [
        report.Section(f"User {user.name}", [
            report.strip([(figure, "learnt Q-values and the favourite sequence (Fig. 6)")],
                         width=760),
            report.paragraph(f"Favourite {' -> '.join(user.favourite)}"
                             + (f", dislikes {', '.join(user.dislikes)}" if user.dislikes else "")
                             + f"; learnt {' -> '.join(result.learnt_sequence)}.")]),
        explanation_section(result.explanations, level=3),
        report.Section("Probability of being stroked and importance", [report.table(
            ["state", "behaviour", "P_s memory", "P_s learning", "P_s learned model",
             "P_s ideal model", "importance (s)"],
            success_rows(result.explanations, result.tables, allowed_only=True))], level=3),
        world_model_section("World models (Fig. 3)", result.world_models, out, width=520,
                            level=3),
    ]


# -- shared ------------------------------------------------------------------------------------

def success_rows(explanations: Sequence[Explanation], tables: Tables,
                 allowed_only: bool = False) -> list[list]:
    """A row per state explained and action: the state, the action, P_s by every method and
    the importance; with ``allowed_only``, not the actions not allowed in the state."""
    rows = []
    for item in explanations:
        s = item.state
        for action, ideal in tables.success["ideal_model"][s].items():
            if allowed_only and ideal is None:
                continue
            rows.append([s, action, *(tables.success[m][s][action] for m in SUCCESS_METHODS),
                         tables.importance[s][action]])
    return rows


def explanation_section(explanations: Sequence[Explanation], level: int = 2
                        ) -> report.Section:
    """The questions and their answers: why (with the technical answer and the cost of
    losing the action), then why not."""
    rows = []
    for item in explanations:
        rows.append([item.question, item.why])
        rows.append(["", item.technical])
        if item.cost:
            rows.append(["", item.cost])
        rows.append([item.why_not_question, item.why_not])
    return report.Section("Why? and why not?", [report.table(["question", "answer"], rows)],
                          level=level)


def world_model_section(title: str, wm: dict, out: Path, width: int, level: int = 2
                        ) -> report.Section:
    """The ideal and the learned world model's drawings, with their sizes and files."""
    return report.Section(title, [
        report.strip([(out / wm[kind]["png"], f"{kind}: {wm[kind]['nodes']} states, "
                       f"{wm[kind]['edges']} edges ({wm[kind]['path']})")
                      for kind in ("ideal", "learned")], width=width)], level=level)
