"""The pet robot of Castro-González et al. (seed 002): battery survival and user preferences.

The runners of ``env.id: aibo_survival`` (:func:`run_survival`) and ``aibo_preferences``
(:func:`run_preferences`). Both explain with the same steps, which live once, below them.

Survival (§IV-A):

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

Preferences (§IV-B, §V), for each simulated user:

1. the learning sessions, semi-random (uniform over the behaviours not running: softmax at an
   infinite temperature) with Q-learning, then one exploiting session, softmax at
   ``exploit_temperature`` without learning; the length of every episode (seconds of
   stroking); the learning sessions feed the estimators (every behaviour is a trial: liked or
   not) and the experience counts;
2. the favourite sequence: from *not acting*, the behaviour of highest Q until a state repeats;
3. world models (the paper's Fig. 3), as above;
4. probability of success and importance, 5. explanations, as above;
6. the paper's Fig. 6 (Q-values and the sequence) per user and Fig. 5 (episode length per
   session) for all users; ``results.json`` and ``report.html``.

The probability of success of an action has four columns: memory-based (Algorithm 1) and
learning-based (Algorithm 2), which estimate it for the policy that explored (near random
here); and, for the policy the robot now acts with, the exact value on its *learned* world
model (its own experience; the sentences use this one) and on the ideal one (the truth). The
introspection-based estimate (Algorithm 3) is left out: it reads Q as a discounted goal reward,
and neither MDP has a goal reward (survival pays every game, preferences every stroke).

Importance is Eq. C.3 with the concept "take action a in state s": the discounted return
from s of the acting policy, minus the same with a removed in s (the softmax over the other
actions instead), computed exactly on the ideal world model.

Nothing is reused on a rerun: each run takes seconds.
"""

from __future__ import annotations

import dataclasses
import math
import time
import zlib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from xar_pipeline import __version__
from xar_pipeline._files import write_json
from xar_pipeline.agents.tabular import Step, TabularAgent, run_episode
from xar_pipeline.envs.aibo import (
    BEHAVIOURS,
    CHARGING,
    DEAD,
    FULL,
    NOT_ACTING,
    PLAY,
    PLAYING,
    PREFERENCE_STATE_NAMES,
    SURVIVAL_ACTIONS,
    PreferenceEnv,
    Preferences,
    SimulatedUser,
    Survival,
    SurvivalEnv,
    allowed_actions,
    preference_state_label,
    running,
    survival_state_label,
)
from xar_pipeline.importance.ate import MarkovChainModel, exact_expected_reward
from xar_pipeline.importance.success import LearningBased, MemoryBased, exact_success
from xar_pipeline.studies.petrobot.manifest import PreferenceManifest, SurvivalManifest
from xar_pipeline.present import report
from xar_pipeline.present.plots import (
    episode_length_bars,
    q_value_bars,
    q_value_lines,
    state_graph,
)
from xar_pipeline.present.verbal import (
    PET_WORDS,
    STROKED,
    battery_situation,
    behaviour_situation,
    blocking_cost,
    never_tried,
    pet_question,
    survival_why,
    why_human_like,
    why_not_counterfactual,
    why_not_technical,
    why_technical,
)
from xar_pipeline.run import RunResult, versions
from xar_pipeline.types import State
from xar_pipeline.world_model import build_world_model, enumerate_world_model, save_world_models

SUCCESS_METHODS = ("memory", "learning", "learned_model", "ideal_model")
#: The paper's finding (§IV-A, Fig. 2a): play from 9 to 4, charge from 3 to 1, play at 0.
PAPER_SURVIVAL_TABLE = {b: "play" if b >= 4 or b == 0 else "charge" for b in range(FULL, -1, -1)}


@dataclass(frozen=True)
class Learnt:
    """What training left: the agent (at its acting temperature), both estimators of the
    probability of success, and the experience counted per transition."""

    agent: TabularAgent
    memory: MemoryBased
    learning: LearningBased
    experience: Counter


@dataclass(frozen=True)
class Task:
    """One MDP as the shared explaining steps need it.

    ``acted`` are the states the robot chooses in, in the order tables show them;
    ``succeeded`` says which states count as success for the exact probability (the charger;
    any behaviour the user liked); ``allowed`` the actions allowed in a state. The words:
    ``situation(state, whose)`` ("with my battery at 2"), ``goal`` (what success is, "keeping
    me alive"), ``unit`` (of the reward) and ``why(chosen, words, other_words, situation,
    p_chosen, p_other)``, the answer to "why?".
    """

    mdp: Survival | Preferences
    label: Callable[[State], str]
    acted: tuple[State, ...]
    succeeded: Callable[[State], bool]
    allowed: Callable[[State], np.ndarray]
    gamma: float
    situation: Callable[[State, str], str]
    goal: str
    unit: str
    why: Callable[..., str]


def run_survival(manifest: SurvivalManifest, out: Path, log=print) -> RunResult:
    """The survival MDP: learn when to charge, and explain it, into the run folder ``out``."""
    agent_seed, env_seed, eval_seed = (int(s.generate_state(1)[0])
                                       for s in np.random.SeedSequence(manifest.seed).spawn(3))
    mdp, cfg = manifest.env.mdp(), manifest.agent
    task = Task(mdp, survival_state_label, acting_states(mdp), lambda s: s[0] == CHARGING,
                lambda s: np.ones(len(SURVIVAL_ACTIONS), bool), cfg.gamma,
                situation=lambda s, whose: battery_situation(s[1], s[0] == CHARGING, whose),
                goal="keeping me alive", unit="points of reward",
                why=lambda chosen, *said: survival_why(*said, rewarded=chosen == PLAY))
    timings: dict[str, float] = {}

    # 1. Training, both estimators and the experience fed from it.
    started = time.perf_counter()
    learnt, training = train_survival(manifest, agent_seed, env_seed)
    timings["train"] = time.perf_counter() - started

    # 2. The acting policy, without learning.
    started = time.perf_counter()
    evaluation = evaluate_survival(manifest, learnt.agent, eval_seed)
    timings["evaluate"] = time.perf_counter() - started

    # 3. World models.
    started = time.perf_counter()
    learned, ideal = world_models(task, learnt.experience)
    wm_results = save_and_draw_world_models(
        task, learned, ideal, out, "survival", survival_positions(), SURVIVAL_ACTIONS,
        edge_labels=False, figsize=(8.0, 7.0), node_size=900)
    timings["world_models"] = time.perf_counter() - started

    # 4. Probability of success and importance of every action where the robot acts.
    started = time.perf_counter()
    tables = success_tables(task, learnt, learned, ideal)
    timings["success"] = time.perf_counter() - started
    started = time.perf_counter()
    importance = importance_table(task, learnt.agent, ideal)
    timings["importance"] = time.perf_counter() - started

    # 5-6. Explanations, Fig. 2, results and report.
    started = time.perf_counter()
    explanations = [explain_state(task, learnt, tables, importance, s) for s in task.acted]
    greedy = greedy_actions(task, learnt.agent)
    table = {str(b): greedy[survival_state_label((PLAYING, b))] for b in range(FULL, -1, -1)}
    q = visited_q(task, learnt)
    playing, charging = ([(activity, b) for b in range(FULL, -1, -1)]
                         for activity in (PLAYING, CHARGING))
    figures = {"q_values": q_value_lines(
        [(title, [survival_state_label(s) for s in states],
          q[[mdp.index_of(s) for s in states]])
         for title, states in (("(a) playing", playing), ("(b) charging", charging))],
        SURVIVAL_ACTIONS, out / "panels" / "survival_q_values.png",
        title=f"Learnt Q-values after {cfg.episodes} episodes (the paper's Fig. 2)")}
    results = {
        "xar_version": __version__, "seed": manifest.seed, "manifest": manifest.to_dict(),
        "versions": versions(), "timings": timings,
        "policy": {**evaluation, "greedy_actions": greedy, "training": training},
        "survival_table": table,
        "paper_survival_table": {str(b): a for b, a in PAPER_SURVIVAL_TABLE.items()},
        "matches_paper": table == {str(b): a for b, a in PAPER_SURVIVAL_TABLE.items()},
        "q_values": named_table(task, q),
        "success": {m: named_table(task, tables[m]) for m in SUCCESS_METHODS},
        "importance": named_table(task, importance),
        "world_models": wm_results,
        "explanations": explanations,
        "figures": {name: str(path.relative_to(out)) for name, path in figures.items()},
    }
    sections = survival_sections(manifest, results, figures, wm_results, out)
    timings["present"] = time.perf_counter() - started
    write_json(out / "results.json", results)
    report.write_report(out / "report.html", f"{manifest.name}: when to charge", sections)
    summary = (f"survival table (battery 9..0): {' '.join(table.values())}; "
               f"{'matches' if results['matches_paper'] else 'differs from'} the paper's",
               f"alive after {manifest.env.max_steps} steps in "
               f"{evaluation['success_rate']:.0%} of {evaluation['n_episodes']} episodes")
    return RunResult(out, results, summary)


def run_preferences(manifest: PreferenceManifest, out: Path, log=print) -> RunResult:
    """The preferences MDP: learn each simulated user's favourite sequence, and explain it."""
    timings = dict.fromkeys(("train", "world_models", "success", "importance", "present"), 0.0)
    users, lengths, sections = {}, {}, []
    for user in manifest.users:
        # One seed per user name, so that a user's result does not depend on the others.
        agent_seed, env_seed = (int(s.generate_state(1)[0]) for s in np.random.SeedSequence(
            manifest.seed, spawn_key=(zlib.crc32(user.name.encode()),)).spawn(2))
        mdp = Preferences(user)
        task = Task(mdp, preference_state_label, acting_states(mdp), lambda s: s != NOT_ACTING,
                    allowed_actions, manifest.agent.gamma, situation=preference_situation,
                    goal=STROKED, unit="seconds of stroking",
                    why=lambda chosen, words, other, situation, p_chosen, p_other:
                        why_human_like(words, p_chosen, STROKED))

        # 1. Learning sessions, then the exploiting one.
        started = time.perf_counter()
        learnt, sessions = user_sessions(manifest, mdp, agent_seed, env_seed)
        timings["train"] += time.perf_counter() - started

        # 2. The favourite sequence, from the learnt Q-values.
        visited, loop_to, decided = favourite_sequence(learnt.agent)
        learnt_sequence = [BEHAVIOURS[running(s)] for s in visited[1:]]

        # 3. World models.
        started = time.perf_counter()
        learned, ideal = world_models(task, learnt.experience)
        wm_results = save_and_draw_world_models(
            task, learned, ideal, out, f"preferences_{user.name}", preference_positions(),
            BEHAVIOURS, end=("not acting\n(end)", (3.6, 0.0)), figsize=(8.0, 5.5),
            node_size=2200)
        timings["world_models"] += time.perf_counter() - started

        # 4-5. Probability of success, importance, explanations.
        started = time.perf_counter()
        tables = success_tables(task, learnt, learned, ideal)
        timings["success"] += time.perf_counter() - started
        started = time.perf_counter()
        importance = importance_table(task, learnt.agent, ideal)
        timings["importance"] += time.perf_counter() - started
        started = time.perf_counter()
        explanations = [explain_state(task, learnt, tables, importance, s)
                        for s in task.acted]

        # 6. Fig. 6 for this user.
        q = visited_q(task, learnt)
        figure = q_value_bars(q, PREFERENCE_STATE_NAMES, BEHAVIOURS,
                              out / "panels" / f"preferences_{user.name}_q_values.png",
                              title=f"Learnt Q-values, user {user.name}",
                              sequence=[preference_state_label(s) for s in visited],
                              loop_to=loop_to)
        lengths[user.name] = [s["episode_lengths"] for s in sessions]
        users[user.name] = {
            "favourite": list(user.favourite), "dislikes": list(user.dislikes),
            "learnt_sequence": learnt_sequence,
            "decided": decided,
            "recovered": decided and learnt_sequence == list(user.favourite) and loop_to == 1,
            "greedy_actions": greedy_actions(task, learnt.agent),
            "sessions": sessions,
            "q_values": named_table(task, q),
            "success": {m: named_table(task, tables[m]) for m in SUCCESS_METHODS},
            "importance": named_table(task, importance),
            "world_models": wm_results, "explanations": explanations,
            "figures": {"q_values": str(figure.relative_to(out))}}
        sections += user_sections(user, users[user.name], figure, wm_results, out)
        timings["present"] += time.perf_counter() - started

    # Fig. 5: the mean episode length of each session, every user.
    session_names = [s["name"] for s in next(iter(users.values()))["sessions"]]
    fig5 = episode_length_bars(lengths, session_names, out / "panels" / "episode_lengths.png",
                               title="Average episode length per session (the paper's Fig. 5)",
                               value_label="episode length (seconds of stroking)")
    learning = [x for per_user in lengths.values() for s in per_user[:-1] for x in s]
    exploiting = [x for per_user in lengths.values() for x in per_user[-1]]
    exploit_sessions = [u["sessions"][-1] for u in users.values()]
    results = {
        "xar_version": __version__, "seed": manifest.seed, "manifest": manifest.to_dict(),
        "versions": versions(), "timings": timings,
        # The contract's keys: the exploiting sessions, pooled over users.
        "policy": {
            "success_rate": (sum(s["liked"] for s in exploit_sessions)
                             / sum(s["behaviours"] for s in exploit_sessions)),
            "mean_return": float(np.mean(exploiting)), "n_episodes": len(exploiting),
            "greedy_actions": {name: u["greedy_actions"] for name, u in users.items()},
            "learning_mean_episode_length": float(np.mean(learning)),
            "exploiting_mean_episode_length": float(np.mean(exploiting)),
            "all_recovered": all(u["recovered"] for u in users.values())},
        "users": users,
        "figures": {"episode_lengths": str(fig5.relative_to(out))},
    }
    sections = preference_overview(manifest, results, fig5) + sections
    write_json(out / "results.json", results)
    report.write_report(out / "report.html", f"{manifest.name}: what each user likes", sections)
    summary = tuple(f"user {name}: learnt {' -> '.join(u['learnt_sequence'])} "
                    f"({'recovered' if u['recovered'] else 'not'} the favourite "
                    f"{' -> '.join(u['favourite'])})" for name, u in users.items()) + (
        f"mean episode length: learning {results['policy']['learning_mean_episode_length']:.0f} s, "
        f"exploiting {results['policy']['exploiting_mean_episode_length']:.0f} s",)
    return RunResult(out, results, summary)


# -- survival: training and evaluation ---------------------------------------------------------

def train_survival(manifest: SurvivalManifest, agent_seed: int, env_seed: int
                   ) -> tuple[Learnt, dict]:
    """``agent.episodes`` episodes from P9, alpha lowered on the schedule; the estimators see
    a battery cycle end when the robot reaches the charger alive (success) or dies."""
    mdp, cfg = manifest.env.mdp(), manifest.agent
    env = SurvivalEnv(mdp, max_steps=manifest.env.max_steps)
    agent = TabularAgent(mdp.n_states, len(SURVIVAL_ACTIONS), cfg, agent_seed)
    learnt = Learnt(agent, MemoryBased(mdp.n_states, len(SURVIVAL_ACTIONS)),
                    LearningBased(mdp.n_states, len(SURVIVAL_ACTIONS), cfg.alpha), Counter())
    schedule = dict(cfg.alpha_schedule)
    steps, truncated = 0, 0
    for episode in range(cfg.episodes):
        agent.alpha = schedule.get(episode, agent.alpha)
        transitions = run_episode(env, agent, seed=env_seed if episode == 0 else None,
                                  on_step=lambda step: observe(learnt, step,
                                                               step.info["is_success"]))
        steps += len(transitions)
        truncated += not transitions[-1].terminated
    agent.temperature = cfg.exploit_temperature  # from now on the robot acts on what it learnt
    return learnt, {"episodes": cfg.episodes, "steps": steps, "truncated_episodes": truncated,
                    "mean_episode_length": steps / cfg.episodes}


def evaluate_survival(manifest: SurvivalManifest, agent: TabularAgent, seed: int) -> dict:
    """The acting policy without learning: the share of episodes alive at ``max_steps``."""
    env = SurvivalEnv(manifest.env.mdp(), max_steps=manifest.env.max_steps)
    lengths, returns = [], []
    for episode in range(manifest.agent.eval_episodes):
        transitions = run_episode(env, agent, learn=False, seed=seed if episode == 0 else None)
        lengths.append(len(transitions))
        returns.append(sum(t.reward for t in transitions))
    alive = sum(n >= manifest.env.max_steps for n in lengths)
    return {"success_rate": alive / len(lengths), "mean_return": float(np.mean(returns)),
            "n_episodes": len(lengths), "mean_steps_alive": float(np.mean(lengths)),
            "max_steps": manifest.env.max_steps}


# -- preferences: sessions and the favourite sequence ------------------------------------------

def user_sessions(manifest: PreferenceManifest, mdp: Preferences, agent_seed: int,
                  env_seed: int) -> tuple[Learnt, list[dict]]:
    """The learning sessions (semi-random, learning) and the exploiting one (softmax at the
    exploit temperature, not learning), each until the user's time is up."""
    cfg = manifest.agent
    env = PreferenceEnv(mdp, session_seconds=60.0 * manifest.env.session_minutes,
                        ignored_seconds=manifest.env.ignored_seconds)
    agent = TabularAgent(mdp.n_states, len(BEHAVIOURS), cfg.tabular(), agent_seed)
    learnt = Learnt(agent, MemoryBased(mdp.n_states, len(BEHAVIOURS)),
                    LearningBased(mdp.n_states, len(BEHAVIOURS), cfg.alpha), Counter())
    sessions, first = [], True
    for k in range(cfg.learning_sessions + 1):
        exploiting = k == cfg.learning_sessions
        # Semi-random: every allowed behaviour alike, i.e. softmax at an infinite temperature.
        agent.temperature = cfg.exploit_temperature if exploiting else math.inf
        env.start_session()
        lengths, liked, shown = [], 0, 0
        while not env.session_over:
            transitions = run_episode(
                env, agent, learn=not exploiting, seed=env_seed if first else None,
                on_step=None if exploiting else lambda step: observe(learnt, step, True))
            first = False
            lengths.append(sum(t.reward for t in transitions))
            liked += sum(t.next_state != NOT_ACTING for t in transitions)
            shown += len(transitions)
        sessions.append({"name": "exploiting" if exploiting else f"learning {k + 1}",
                         "episodes": len(lengths), "episode_lengths": lengths,
                         "mean_episode_length": float(np.mean(lengths)),
                         "behaviours": shown, "liked": liked})
    return learnt, sessions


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


def preference_situation(state: State, whose: str) -> str:
    """ "after turning to sound", "to start with" (the same for "you" and "me")."""
    return behaviour_situation(None if running(state) is None else preference_state_label(state))


# -- shared: estimators, world models, success, importance, explanations ------------------------

def observe(learnt: Learnt, step: Step, trial_over: bool) -> None:
    """Feed one training step to both estimators and to the experience counts.

    A trial of the probability of success may end before the episode does (at the charger;
    after every behaviour): the estimators then see the step as terminal, so that memory closes
    its list there and the learnt P does not bootstrap into the next trial.
    """
    trial = dataclasses.replace(step, terminated=step.terminated or trial_over)
    learnt.memory.observe(trial)
    learnt.learning.observe(trial)
    learnt.experience[step.transition] += 1


def acting_states(mdp) -> tuple[State, ...]:
    """The states the robot can reach and act in (not dead; for a user who never likes
    turning, not turning to sound), in the MDP's own order."""
    ideal = enumerate_world_model(mdp)
    return tuple(s for s in mdp.states() if s in ideal and ideal.out_degree(s) > 0)


def world_models(task: Task, experience: Counter):
    return (build_world_model(experience, state_label=task.label),
            enumerate_world_model(task.mdp, state_label=task.label))


def acting_probs(task: Task, agent: TabularAgent) -> np.ndarray:
    """``(n_states, n_actions)``: the policy the robot acts with now, allowed actions only."""
    allowed = np.stack([task.allowed(task.mdp.state_of(i)) for i in range(task.mdp.n_states)])
    return agent.action_probs(np.arange(task.mdp.n_states), allowed)


def success_tables(task: Task, learnt: Learnt, learned, ideal) -> dict[str, np.ndarray]:
    """P_s four ways (see the module docstring); NaN where the pair was never tried (and in
    the exact columns where the action is not allowed)."""
    tried = learnt.memory.taken > 0
    probs = acting_probs(task, learnt.agent)
    names = task.mdp.action_names

    def exact(model) -> np.ndarray:
        return exact_success(model, probs, task.mdp.index_of, task.succeeded, names)

    allowed = allowed_mask(task)
    return {"memory": learnt.memory.p_success,
            "learning": np.where(tried, learnt.learning.p, np.nan),
            "learned_model": np.where(tried, exact(learned), np.nan),
            "ideal_model": np.where(allowed, exact(ideal), np.nan)}


def importance_table(task: Task, agent: TabularAgent, ideal) -> np.ndarray:
    """Eq. C.3 for "take a in s": the acting policy's discounted return from s, minus the same
    with a removed in s (every visit), exactly on the ideal world model."""
    names = task.mdp.action_names
    model = MarkovChainModel.from_world_model(ideal, names, lambda data: data["reward"])
    rows = [task.mdp.index_of(s) for s in model.states]
    probs = acting_probs(task, agent)[rows]
    # gamma^H below 1e-6 of the first step's weight, at most 1000 steps (gamma = 1 and a robot
    # that never dies would otherwise run forever).
    horizon = 1000 if task.gamma >= 1 else min(1000, max(1, math.ceil(
        math.log(1e-6) / math.log(max(task.gamma, 1e-12)))))

    def weight(t: int) -> float:
        return task.gamma ** (t - 1)

    table = np.full((task.mdp.n_states, len(names)), np.nan)
    for s in task.acted:
        value = exact_expected_reward(model, probs, s, horizon, weight)
        allowed = task.allowed(s)
        for a in np.flatnonzero(allowed):
            if allowed.sum() == 1:
                continue  # nothing else to do there: the robot cannot be kept from it
            without = allowed.copy()
            without[a] = False
            blocked = probs.copy()
            # The policy with a removed: the softmax over the rest, recomputed from Q so that
            # a near-greedy row does not become 0 / 0.
            blocked[model.index[s]] = agent.action_probs([task.mdp.index_of(s)], [without])[0]
            table[task.mdp.index_of(s), a] = value - exact_expected_reward(
                model, blocked, s, horizon, weight)
    # An action the robot (in effect) never takes costs nothing to remove; its -1e-13 is
    # rounding, not a gain.
    return np.where(np.abs(table) < 1e-9, 0.0, table)


def greedy_actions(task: Task, agent: TabularAgent) -> dict[str, str]:
    """State name -> the allowed action of highest Q, for every state the robot acts in."""
    return {task.label(s): task.mdp.action_names[agent.greedy_action(
        task.mdp.index_of(s), task.allowed(s))] for s in task.acted}


def visited_q(task: Task, learnt: Learnt) -> np.ndarray:
    """The Q-table with NaN for pairs never tried (their values are the initial 0)."""
    return np.where(learnt.memory.taken > 0, learnt.agent.q, np.nan)


def allowed_mask(task: Task) -> np.ndarray:
    rows = []
    for i in range(task.mdp.n_states):
        state = task.mdp.state_of(i)
        rows.append(task.allowed(state) if state in task.acted
                    else np.zeros(len(task.mdp.action_names), bool))
    return np.stack(rows)


def chosen_and_other(task: Task, agent: TabularAgent, state: State) -> tuple[int, int]:
    """The robot's action in ``state`` and its best allowed alternative, by Q."""
    s, allowed = task.mdp.index_of(state), task.allowed(state)
    chosen = agent.greedy_action(s, allowed)
    others = allowed.copy()
    others[chosen] = False
    return chosen, agent.greedy_action(s, others)


def explain_state(task: Task, learnt: Learnt, tables: dict, importance: np.ndarray,
                  state: State) -> dict:
    """Why the robot chose its action in ``state``, and why not its best alternative.

    The answers use the probability of success on the learned world model: the task's own
    "why", and the talk's counterfactual "why not" where the chosen action is the likelier to
    succeed; where it is not (the choice was made by reward: playing on a full battery), the
    technical answer with the Q-values instead. A pair never tried gets ``never_tried``.
    """
    s, names = task.mdp.index_of(state), task.mdp.action_names
    chosen, other = chosen_and_other(task, learnt.agent, state)
    words, alternative = PET_WORDS[names[chosen]], PET_WORDS[names[other]]
    asked, situation = task.situation(state, "your"), task.situation(state, "my")
    q, p = learnt.agent.q[s], tables["learned_model"][s]
    result = {"state": task.label(state), "action": names[chosen], "other": names[other],
              "question": pet_question(words, asked),
              "why_not_question": pet_question(alternative, asked, negated=True),
              "p_success": {names[chosen]: _number(p[chosen]), names[other]: _number(p[other])},
              "q_values": {names[chosen]: float(q[chosen]), names[other]: float(q[other])},
              "importance": _number(importance[s, chosen]),
              "technical": why_technical(words, q[chosen]),
              "why_not_technical": why_not_technical(alternative, q[other], words, q[chosen])}
    missing = [a for a in (chosen, other) if not np.isfinite(p[a])]
    if missing:
        result["why"] = result["why_not"] = never_tried(PET_WORDS[names[missing[0]]], situation)
    else:
        result["why"] = task.why(chosen, words, alternative, situation, p[chosen], p[other])
        result["why_not"] = (
            why_not_counterfactual(alternative, p[other], words, p[chosen], task.goal)
            if round(p[chosen], 3) > round(p[other], 3) else result["why_not_technical"])
    result["cost"] = (blocking_cost(words, situation, importance[s, chosen], task.unit)
                      if np.isfinite(importance[s, chosen]) else None)
    return result


def named_table(task: Task, table: np.ndarray) -> dict:
    """``{state name: {action: value}}`` over the states the robot acts in; None where the
    value is undefined (never tried, not allowed)."""
    return {task.label(s): {name: _number(table[task.mdp.index_of(s), a])
                            for a, name in enumerate(task.mdp.action_names)}
            for s in task.acted}


def _number(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


# -- world models: saved and drawn -------------------------------------------------------------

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


def preference_positions() -> dict[State, tuple[float, float]]:
    """Not acting on the left, the three behaviours around, the episode's end on the right."""
    return {NOT_ACTING: (0.0, 0.0), (1,): (1.0, 1.0), (2,): (2.6, 1.0), (3,): (1.8, -1.0)}


def save_and_draw_world_models(task: Task, learned, ideal, out: Path, prefix: str,
                               positions: dict, action_names: Sequence[str], **drawing) -> dict:
    """Both world models as GraphML (:func:`save_world_models`) and as PNG; their
    results.json entry with the drawings' paths."""
    found = save_world_models(learned, ideal, out, prefix)
    for kind, graph in (("learned", learned), ("ideal", ideal)):
        png = state_graph(graph, positions, out / "panels" / f"{prefix}_{kind}_world_model.png",
                          title=f"{kind.capitalize()} world model ({prefix.replace('_', ' ')})",
                          action_names=action_names, label=_node_label(task), **drawing)
        found[kind]["png"] = str(png.relative_to(out))
    return found


def _node_label(task: Task) -> Callable[[State], str]:
    return lambda s: task.label(s).replace(" ", "\n", 1)


# -- report ------------------------------------------------------------------------------------

def survival_sections(manifest: SurvivalManifest, results: dict, figures: dict,
                      wm: dict, out: Path) -> list[report.Section]:
    env, cfg, policy = manifest.env, manifest.agent, results["policy"]
    rows = []
    for level in map(str, range(FULL, -1, -1)):
        state = f"P{level}"
        q = results["q_values"][state]
        rows.append([state, results["survival_table"][level],
                     results["paper_survival_table"][level], q["play"], q["charge"]])
    state_rows = []
    for item in results["explanations"]:
        s = item["state"]
        for action in SURVIVAL_ACTIONS:
            state_rows.append([s, action, *(results["success"][m][s][action]
                                            for m in SUCCESS_METHODS),
                               results["importance"][s][action]])
    return [
        report.Section("The survival MDP", [report.paragraph(
            f"States: playing or charging, battery 9..0, and dead. A game drops the battery by "
            f"0, 1, 2, ... levels with probabilities {list(env.play_drain)} and earns "
            f"{env.play_reward:g}; the walk to the charger drops it by "
            f"{list(env.charger_drain)} and, if the robot survives it, charges it to 9. "
            f"Q-learning, Boltzmann T = {cfg.temperature:g}, alpha {cfg.alpha:g}"
            + "".join(f", then {a:g} from episode {e}" for e, a in cfg.alpha_schedule)
            + f", gamma {cfg.gamma:g}, {cfg.episodes} episodes from P9 until death "
            f"({policy['training']['steps']} steps; {policy['training']['truncated_episodes']} "
            f"truncated at {env.max_steps}). Acting on what it learnt (softmax at "
            f"T = {cfg.exploit_temperature:g}), the robot was alive after {env.max_steps} steps "
            f"in {policy['success_rate']:.0%} of {policy['n_episodes']} episodes.")]),
        report.Section("Learnt Q-values (Fig. 2)", [
            report.strip([(figures["q_values"], "Q(s, a) while playing and while charging; "
                           "grey: states never visited (charging always fills the battery)")],
                         width=900),
            report.paragraph("The paper's finding: play from 9 to 4, charge from 3 to 1, and "
                             "play at 0, where the charger cannot be reached in time. "
                             + ("Reproduced." if results["matches_paper"] else "Not reproduced "
                                "by this run.")),
            report.table(["state", "learnt", "paper", "Q(play)", "Q(charge)"], rows, digits=1)]),
        explanation_section(results["explanations"]),
        report.Section("Probability of success and importance", [
            report.paragraph("P_s: the chance of making it back to the charger alive. Memory- "
                             "and learning-based: of the policy that explored (T = "
                             f"{cfg.temperature:g}); learned / ideal model: of the acting "
                             "policy, exact on the learned / ideal world model. Importance: "
                             "discounted reward lost when the action is removed in that state."),
            report.table(["state", "action", "P_s memory", "P_s learning", "P_s learned model",
                          "P_s ideal model", "importance"], state_rows)]),
        world_model_section("World models (Fig. 1)", wm, out, width=520),
    ]


def preference_overview(manifest: PreferenceManifest, results: dict, fig5: Path
                        ) -> list[report.Section]:
    env, cfg, policy = manifest.env, manifest.agent, results["policy"]
    rows = [[name, " -> ".join(u["favourite"]), " -> ".join(u["learnt_sequence"]),
             "yes" if u["recovered"] else "no",
             *(s["mean_episode_length"] for s in u["sessions"])]
            for name, u in results["users"].items()]
    session_names = [s["name"] for s in next(iter(results["users"].values()))["sessions"]]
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
            report.strip([(fig5, "mean and standard error; dots: episodes")], width=640),
            report.paragraph(
                f"Mean episode length: learning {policy['learning_mean_episode_length']:.0f} s, "
                f"exploiting {policy['exploiting_mean_episode_length']:.0f} s."),
            report.table(["user", "favourite", "learnt", "recovered",
                          *(f"mean length, {n} (s)" for n in session_names)], rows, digits=0)]),
    ]


def user_sections(user: SimulatedUser, result: dict, figure: Path, wm: dict, out: Path
                  ) -> list[report.Section]:
    state_rows = []
    for item in result["explanations"]:
        s = item["state"]
        for action in BEHAVIOURS:
            if result["success"]["ideal_model"][s][action] is None:
                continue  # not allowed there
            state_rows.append([s, action, *(result["success"][m][s][action]
                                            for m in SUCCESS_METHODS),
                               result["importance"][s][action]])
    return [
        report.Section(f"User {user.name}", [
            report.strip([(figure, "learnt Q-values and the favourite sequence (Fig. 6)")],
                         width=760),
            report.paragraph(f"Favourite {' -> '.join(user.favourite)}"
                             + (f", dislikes {', '.join(user.dislikes)}" if user.dislikes else "")
                             + f"; learnt {' -> '.join(result['learnt_sequence'])}.")]),
        explanation_section(result["explanations"], level=3),
        report.Section("Probability of being stroked and importance", [report.table(
            ["state", "behaviour", "P_s memory", "P_s learning", "P_s learned model",
             "P_s ideal model", "importance (s)"], state_rows)], level=3),
        world_model_section("World models (Fig. 3)", wm, out, width=520, level=3),
    ]


def explanation_section(explanations: list[dict], level: int = 2) -> report.Section:
    rows = []
    for item in explanations:
        rows.append([item["question"], item["why"]])
        rows.append(["", item["technical"]])
        if item["cost"]:
            rows.append(["", item["cost"]])
        rows.append([item["why_not_question"], item["why_not"]])
    return report.Section("Why? and why not?", [report.table(["question", "answer"], rows)],
                          level=level)


def world_model_section(title: str, wm: dict, out: Path, width: int, level: int = 2
                        ) -> report.Section:
    return report.Section(title, [
        report.strip([(out / wm[kind]["png"], f"{kind}: {wm[kind]['nodes']} states, "
                       f"{wm[kind]['edges']} edges ({wm[kind]['path']})")
                      for kind in ("ideal", "learned")], width=width)], level=level)
