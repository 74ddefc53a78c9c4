"""The runner of ``env.id: aibo_preferences``: the pet robot learns each simulated user's
favourite sequence of behaviours (Castro-González et al., §IV-B, §V), and explains it.

For each user (:func:`learn_user`):

1. the learning sessions, semi-random (uniform over the behaviours not running: softmax at an
   infinite temperature) with Q-learning, then one exploiting session, softmax at
   ``exploit_temperature`` without learning; the length of every episode (seconds of
   stroking); the learning sessions feed the estimators (every behaviour is a trial: liked or
   not) and the experience counts;
2. the favourite sequence: from *not acting*, the behaviour of highest Q until a state repeats;
3. world models (the paper's Fig. 3), saved as GraphML and drawn;
4. for every state the robot acts in, each behaviour's probability of being stroked and
   importance; 5. explanations of every such state: why the chosen behaviour, why not another;
6. the paper's Fig. 6 (Q-values and the sequence).

Then, for all users, the paper's Fig. 5 (episode length per session), ``results.json`` and
``report.html``. Stages 3-5 are the survival runner's too
(:mod:`~xar_pipeline.studies.petrobot.explain`). Nothing is reused on a rerun.
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path

import numpy as np

from xar_pipeline.agents.tabular import TabularAgent, run_episode
from xar_pipeline.envs.petrobot import (
    BEHAVIOURS,
    NOT_ACTING,
    PreferenceEnv,
    Preferences,
    SimulatedUser,
    allowed_actions,
    preference_state_label,
    running,
)
from xar_pipeline.present.report import Section, write_report
from xar_pipeline.present.tabular import Option
from xar_pipeline.present.verbal import STROKED, behaviour_situation, why_human_like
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
from xar_pipeline.studies.petrobot.manifest import PreferenceManifest
from xar_pipeline.studies.petrobot.results import PreferenceResults, Session, UserResult
from xar_pipeline.types import State

#: Each user's seeds, in the order they derive from the root seed and the user's name.
SEEDS = ("agent", "env")
#: Where the world models' states are drawn: not acting on the left, the three behaviours
#: around, the episode's end on the right; and how
#: (:func:`~xar_pipeline.present.plots.state_graph`).
POSITIONS = {NOT_ACTING: (0.0, 0.0), (1,): (1.0, 1.0), (2,): (2.6, 1.0), (3,): (1.8, -1.0)}
DRAWING = {"end": ("not acting\n(end)", (3.6, 0.0)), "figsize": (8.0, 5.5), "node_size": 2200}


def run_preferences(manifest: PreferenceManifest, out: Path, log=print) -> RunResult:
    """The preferences MDP: learn each simulated user's favourite sequence, and explain it."""
    timings, users, sections = Timings(), {}, []
    for user in manifest.users:
        users[user.name], user_sections = learn_user(manifest, user, out, timings)
        sections += user_sections
    results = pooled_results(users, out)
    sections = report.preference_overview(
        manifest, results, out / results.episode_length_figure) + sections
    written = write_results(out, manifest, timings, results.to_dict())
    write_report(out / "report.html", f"{manifest.name}: what each user likes", sections)
    return RunResult(out, written, summary(results))


def learn_user(manifest: PreferenceManifest, user: SimulatedUser, out: Path, timings: Timings
               ) -> tuple[UserResult, list[Section]]:
    """Stages 1-6 for one user: their result and their report sections."""
    # One set of seeds per user name, so that a user's result does not depend on the others.
    seeds = Seeds(manifest.seed, SEEDS, prefix=(zlib.crc32(user.name.encode()),))
    task = preference_task(user, manifest.agent.gamma)
    with timings.stage("train"):
        trained, sessions = user_sessions(manifest, task.mdp, seeds["agent"], seeds["env"])
    visited, loop_to, decided = favourite_sequence(trained.agent)
    learnt_sequence = tuple(BEHAVIOURS[running(s)] for s in visited[1:])
    with timings.stage("world_models"):
        models = world_models(task, trained.experience, out, f"preferences_{user.name}",
                              POSITIONS, **DRAWING)
    with timings.stage("success"):
        success = success_estimates(task, trained, models)
    with timings.stage("importance"):
        importance = action_importance(task, trained.agent, models.ideal)
    with timings.stage("present"):
        explanations = explain_states(task, trained, success, importance)
        q = visited_q(trained)
        figure = report.user_q_figure(user, q, visited, loop_to, out)
        result = UserResult(
            tuple(user.favourite), tuple(user.dislikes), learnt_sequence, decided,
            decided and learnt_sequence == tuple(user.favourite) and loop_to == 1,
            greedy_actions(task, trained.agent), tuple(map(Session.from_dict, sessions)),
            state_action_tables(task, q, success, importance), models.entry, explanations,
            str(figure.relative_to(out)))
        sections = report.user_sections(user, result, figure, out)
    return result, sections


def preference_task(user: SimulatedUser, gamma: float) -> Task:
    """One user's MDP as the explaining stages see it: success is a behaviour liked."""
    mdp = Preferences(user)
    return Task(mdp, preference_state_label, acting_states(mdp), lambda s: s != NOT_ACTING,
                allowed_actions, gamma, PreferenceVocabulary(BEHAVIOURS, STROKED),
                situation=preference_situation, unit="seconds of stroking")


class PreferenceVocabulary(PetVocabulary):
    """The preferences MDP's "why?": how likely the behaviour is to be stroked."""

    def because(self, chosen: Option, other: Option, where: str) -> str:
        return why_human_like(chosen.words, chosen.p, self.goal)


def preference_situation(state: State, whose: str) -> str:
    """ "after turning to sound", "to start with" (the same for "you" and "me")."""
    return behaviour_situation(None if running(state) is None else preference_state_label(state))


# -- 1-2. sessions and the favourite sequence --------------------------------------------------

def user_sessions(manifest: PreferenceManifest, mdp: Preferences, agent_seed: int,
                  env_seed: int) -> tuple[Trained, list[dict]]:
    """The learning sessions (semi-random, learning) and the exploiting one (softmax at the
    exploit temperature, not learning), each until the user's time is up. Returns what
    training left and every session's ``sessions`` entry (dicts, as
    benchmarks/petrobot_preferences.py reads them; :meth:`Session.from_dict` types them)."""
    cfg = manifest.agent
    env = PreferenceEnv(mdp, session_seconds=60.0 * manifest.env.session_minutes,
                        ignored_seconds=manifest.env.ignored_seconds)
    trained = Trained.start(TabularAgent(mdp.n_states, len(BEHAVIOURS), cfg.tabular(),
                                         agent_seed), cfg.alpha)
    sessions, first = [], True
    for k in range(cfg.learning_sessions + 1):
        exploiting = k == cfg.learning_sessions
        # Semi-random: every allowed behaviour alike, i.e. softmax at an infinite temperature.
        trained.agent.temperature = cfg.exploit_temperature if exploiting else math.inf
        env.start_session()
        lengths, liked, shown = [], 0, 0
        while not env.session_over:
            transitions = run_episode(
                env, trained.agent, learn=not exploiting, seed=env_seed if first else None,
                on_step=None if exploiting else lambda step: observe(trained, step, True))
            first = False
            lengths.append(sum(t.reward for t in transitions))
            liked += sum(t.next_state != NOT_ACTING for t in transitions)
            shown += len(transitions)
        sessions.append({"name": "exploiting" if exploiting else f"learning {k + 1}",
                         "episodes": len(lengths), "episode_lengths": lengths,
                         "mean_episode_length": float(np.mean(lengths)),
                         "behaviours": shown, "liked": liked})
    return trained, sessions


def favourite_sequence(agent: TabularAgent) -> tuple[list[State], int, bool]:
    """From not acting, the allowed behaviour of highest Q, state after state, until a state
    repeats (§V: "by selecting the action with the highest Q-value from each state, the best
    sequence is obtained").

    Returns the states visited, the index of the one the last leads back to, and whether every
    choice was strict (no other allowed behaviour had the same Q: a tie, e.g. between two
    behaviours the user never liked, is broken by the action's index and decides nothing).
    """
    visited, decided = [NOT_ACTING], True
    while True:
        state = visited[-1]
        allowed = allowed_actions(state)
        best = agent.greedy_action(state[0], allowed)
        decided &= int(np.sum(allowed & (agent.q[state[0]] == agent.q[state[0], best]))) == 1
        nxt = (best + 1,)
        if nxt in visited:
            return visited, visited.index(nxt), decided
        visited.append(nxt)


# -- all users: Fig. 5 and the pooled policy ---------------------------------------------------

def pooled_results(users: dict[str, UserResult], out: Path) -> PreferenceResults:
    """Every user's result, with Fig. 5 drawn."""
    lengths = {name: [list(s.episode_lengths) for s in u.sessions] for name, u in users.items()}
    session_names = [s.name for s in next(iter(users.values())).sessions]
    figure = report.episode_length_figure(lengths, session_names, out)
    return PreferenceResults(users, str(figure.relative_to(out)))


def summary(results: PreferenceResults) -> tuple[str, ...]:
    """The lines for the terminal: each user's learnt sequence, the mean episode lengths."""
    return tuple(f"user {name}: learnt {' -> '.join(u.learnt_sequence)} "
                 f"({'recovered' if u.recovered else 'not'} the favourite "
                 f"{' -> '.join(u.favourite)})" for name, u in results.users.items()) + (
        f"mean episode length: learning {results.learning_mean_episode_length:.0f} s, "
        f"exploiting {results.exploiting_mean_episode_length:.0f} s",)
