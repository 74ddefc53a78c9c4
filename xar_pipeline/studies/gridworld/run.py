"""The grid world of Cruz et al. (seed 000): the probability of success, three ways, side by side.

The runner of ``env.id: gridworld``. For each task of the manifest (the deterministic and the
stochastic grid world):

1. train a tabular agent (SARSA by default) with softmax action selection, feeding every step
   to the memory-based (Algorithm 1) and learning-based (Algorithm 2) estimators and counting
   the transitions for the learned world model: one training run, both estimators fed from it;
2. compute the introspection-based estimate (Algorithm 3) from the final Q-table, and the exact
   probability of success of the final policy within ``env.max_steps`` on the ideal world
   model;
3. compare learning- and introspection-based against memory-based (Pearson correlation and
   mean squared error, NCA 2021's comparison) and all three against the exact values;
4. evaluate the final policy, sampling as it acts, on fresh episodes without learning;
5. build, save and compare the learned and ideal world models;
6. answer "why?" and "why not?" for the manifest's states, in the talk's forms;
7. draw the talk's heatmaps (a)-(d), the three estimates and their agreement.

Then write ``results.json`` and ``report.html``. Nothing is reused on a rerun: the whole run
takes seconds.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from xar_pipeline import __version__
from xar_pipeline._files import write_json
from xar_pipeline.agents.tabular import Step, TabularAgent, run_episode
from xar_pipeline.envs.gridworld import (
    ACTION_NAMES,
    DIRECTIONS,
    GridWorld,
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
from xar_pipeline.studies.gridworld.manifest import GRID_TASKS, GridManifest
from xar_pipeline.present import report
from xar_pipeline.present.plots import action_grid_heatmap, agreement_scatter
from xar_pipeline.present.verbal import (
    ActionWords,
    never_tried,
    why_by_p,
    why_not_by_p,
    why_not_technical,
    why_technical,
)
from xar_pipeline.run import RunResult, versions
from xar_pipeline.world_model import (
    build_world_model,
    enumerate_world_model,
    save_world_models,
)

METHODS = ("memory", "learning", "introspection")
WORDS = {name: ActionWords(f"move {d}", f"moved {d}", f"moving {d}")
         for name, d in zip(ACTION_NAMES, DIRECTIONS)}
GOAL = "reaching the goal"


@dataclass(frozen=True)
class Trained:
    """What one task's training left: the agent, both estimators and the experience."""

    world: GridWorld
    agent: TabularAgent
    memory: MemoryBased
    learning: LearningBased
    experience: Counter


def task_seeds(root_seed: int, task: str) -> tuple[int, int, int]:
    """The agent's, the training env's and the evaluation's seeds of one task.

    One seed sequence per task name (spawned from the root in ``GRID_TASKS`` order), so a task
    gives the same result whichever others run.
    """
    sequence = np.random.SeedSequence(root_seed).spawn(len(GRID_TASKS))[GRID_TASKS.index(task)]
    agent_seed, env_seed, eval_seed = (int(s.generate_state(1)[0]) for s in sequence.spawn(3))
    return agent_seed, env_seed, eval_seed


def run_gridworld(manifest: GridManifest, out: Path, log=print) -> RunResult:
    """Cruz et al.'s grid world: every task of the manifest, into the run folder ``out``."""
    timings = {"train": 0.0, "success": 0.0, "evaluate": 0.0, "world_models": 0.0,
               "present": 0.0}
    results = {"xar_version": __version__, "seed": manifest.seed,
               "manifest": manifest.to_dict(), "versions": versions(), "timings": timings,
               "policy": {}, "success": {}, "world_models": {}, "explanations": {},
               "panels": {}}
    sections = [report.Section("The grid world", [report.paragraph(describe(manifest))])]
    for task in manifest.tasks:
        agent_seed, env_seed, eval_seed = task_seeds(manifest.seed, task)
        world = manifest.env.world(task)
        task_started = time.perf_counter()

        # 1. Training, both estimators fed from it.
        started = time.perf_counter()
        trained = train(manifest, world, agent_seed, env_seed)
        timings["train"] += time.perf_counter() - started

        # 2-3. Introspection from Q, the exact values of the final policy, the comparisons.
        started = time.perf_counter()
        tables = success_tables(manifest, trained)
        tried = trained.memory.taken > 0
        comparison = {m: compare(tables["memory"], tables[m], tried) for m in METHODS[1:]}
        against_exact = {m: compare(tables["exact"], tables[m], tried) for m in METHODS}
        timings["success"] += time.perf_counter() - started

        # 4. The final policy, as it acts, on fresh episodes.
        started = time.perf_counter()
        evaluation = evaluate(manifest, trained, eval_seed)
        timings["evaluate"] += time.perf_counter() - started

        # 5. World models.
        started = time.perf_counter()
        world_models = world_model_entry(trained, out, task)
        timings["world_models"] += time.perf_counter() - started

        # 6-7. Explanations and figures.
        started = time.perf_counter()
        explanations = [explain(trained, tables, item.state, item.why_not)
                        for item in manifest.explain]
        panels = draw(trained, tables, out / "panels", task)
        timings["present"] += time.perf_counter() - started

        cells = [c for c in world.cells() if not world.is_terminal(c)]
        results["policy"][task] = {
            **evaluation, "training_episodes": manifest.agent.episodes,
            "greedy_actions": {state_label(c): ACTION_NAMES[trained.agent.greedy_action(
                world.index_of(c))] for c in cells}}
        results["success"][task] = {
            **{name: named_table(tables[name], world, tried) for name in
               ("memory", "learning", "introspection", "exact", "q_values")},
            "softmax": named_table(tables["softmax"], world),
            "n_transitions": named_table(tables["n_transitions"], world, tried),
            "introspection_sigma": world.slip,
            "comparison": comparison, "against_exact": against_exact}
        results["world_models"][task] = world_models
        results["explanations"][task] = explanations
        results["panels"][task] = {name: str(path.relative_to(out))
                                   for name, path in panels.items()}
        sections += task_sections(task, world, results, comparison, against_exact, panels)
        log(f"{task} task: {manifest.agent.episodes} training episodes "
            f"({world_models['learned']['transitions']} steps), {evaluation['n_episodes']} "
            f"evaluation episodes and {len(panels)} figures in "
            f"{time.perf_counter() - task_started:.1f} s")

    # The contract's policy keys: every task's evaluation episodes pooled.
    per_task = [results["policy"][t] for t in manifest.tasks]
    n = sum(p["n_episodes"] for p in per_task)
    results["policy"] = {
        "success_rate": sum(p["success_rate"] * p["n_episodes"] for p in per_task) / n,
        "mean_return": sum(p["mean_return"] * p["n_episodes"] for p in per_task) / n,
        "n_episodes": n, "pooled_over": list(manifest.tasks),
        "greedy_actions": {t: results["policy"][t]["greedy_actions"] for t in manifest.tasks},
        "tasks": {t: {k: v for k, v in results["policy"][t].items() if k != "greedy_actions"}
                  for t in manifest.tasks}}
    write_json(out / "results.json", results)
    report.write_report(out / "report.html", f"{manifest.name}: probability of success",
                        sections)
    summary = tuple(
        f"{task}: success rate {results['policy']['tasks'][task]['success_rate']:.1%}; "
        f"against memory-based, learning-based r = "
        f"{fmt(results['success'][task]['comparison']['learning']['pearson'])}, "
        f"introspection-based r = "
        f"{fmt(results['success'][task]['comparison']['introspection']['pearson'])}"
        for task in manifest.tasks)
    return RunResult(out, results, summary)


# -- the steps, in the order the runner calls them ---------------------------------------------

def train(manifest: GridManifest, world: GridWorld, agent_seed: int, env_seed: int) -> Trained:
    """Train the agent for ``agent.episodes`` episodes; every step goes to both estimators
    and to the experience counts. The env and the agent draw from different seeds (the same
    seed would give them the same stream of numbers, and the slips would follow the actions)."""
    env = GridWorldEnv(world, max_steps=manifest.env.max_steps)
    agent = TabularAgent(world.n_states, len(ACTION_NAMES), manifest.agent, agent_seed)
    memory = MemoryBased(world.n_states, len(ACTION_NAMES))
    learning = LearningBased(world.n_states, len(ACTION_NAMES), manifest.agent.alpha)
    experience: Counter = Counter()

    def on_step(step: Step) -> None:
        memory.observe(step)
        learning.observe(step)
        experience[step.transition] += 1

    for episode in range(manifest.agent.episodes):
        run_episode(env, agent, seed=env_seed if episode == 0 else None, on_step=on_step)
    return Trained(world, agent, memory, learning, experience)


def success_tables(manifest: GridManifest, trained: Trained) -> dict[str, np.ndarray]:
    """Every ``(n_states, n_actions)`` table the results and figures show."""
    world, agent = trained.world, trained.agent
    tried = trained.memory.taken > 0
    probs = agent.action_probs(np.arange(world.n_states))
    ideal = enumerate_world_model(world)
    return {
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
        "exact": exact_success(ideal, probs, world.index_of, lambda s: s == world.goal,
                               ACTION_NAMES, horizon=manifest.env.max_steps),
    }


def evaluate(manifest: GridManifest, trained: Trained, seed: int) -> dict:
    """Success rate and mean return of the final softmax policy, without learning."""
    env = GridWorldEnv(trained.world, max_steps=manifest.env.max_steps)
    returns, successes = [], 0
    for episode in range(manifest.agent.eval_episodes):
        transitions = run_episode(env, trained.agent, learn=False,
                                  seed=seed if episode == 0 else None)
        returns.append(sum(t.reward for t in transitions))
        successes += transitions[-1].next_state == trained.world.goal
    n = manifest.agent.eval_episodes
    return {"success_rate": successes / n, "mean_return": float(np.mean(returns)),
            "n_episodes": n}


def world_model_entry(trained: Trained, out: Path, task: str) -> dict:
    """The learned and ideal world models of one task, saved; their results.json entry."""
    return save_world_models(build_world_model(trained.experience, state_label=state_label),
                             enumerate_world_model(trained.world, state_label=state_label),
                             out, task)


def explain(trained: Trained, tables: dict[str, np.ndarray], cell: tuple[int, int],
            why_not: str | None) -> dict:
    """Why the agent takes its greedy action in ``cell``, and why not another one.

    The choice is made by Q, so the other one is ``why_not``, or else (also when ``why_not`` is
    the greedy action itself) the runner-up by Q among the actions tried there (among all, if
    none was). The technical answers cite Q; the human-like and counterfactual ones each
    method's probability of success. Where a method gives another action at least the chosen
    one's probability (to the 0.1% shown), its sentence does not claim the probability as the
    reason but says that the choice was made by Q-value (:func:`why_by_p`, :func:`why_not_by_p`),
    so no answer argues against itself. If the chosen action was never tried, both answers are
    ``never_tried``; if only the other one was not, the "why" is answered and the "why not"
    is ``never_tried``.
    """
    world = trained.world
    s = world.index_of(cell)
    chosen = trained.agent.greedy_action(s)
    q = tables["q_values"][s]
    taken = trained.memory.taken[s] > 0
    if why_not is None or ACTION_NAMES.index(why_not) == chosen:
        others = [a for a in range(len(ACTION_NAMES)) if a != chosen]
        candidates = [a for a in others if taken[a]] or others
        other = max(candidates, key=lambda a: q[a])  # the first of equals, in action order
    else:
        other = ACTION_NAMES.index(why_not)
    where = f"at {state_label(cell)}"
    action, alternative = WORDS[ACTION_NAMES[chosen]], WORDS[ACTION_NAMES[other]]
    result = {"state": list(cell), "action": ACTION_NAMES[chosen],
              "why_not_action": ACTION_NAMES[other],
              "question": f"Why did you {action.base} {where}?",
              "why_not_question": f"Why did you not {alternative.base} {where}?"}
    if not taken[chosen]:
        result["why"] = result["why_not"] = {"technical": never_tried(action, where)}
        return result
    tried_others = [a for a in range(len(ACTION_NAMES)) if a != chosen and taken[a]]
    result["why"] = {
        "technical": why_technical(action, q[chosen]),
        "human_like": {m: why_by_p(action, tables[m][s, chosen], q[chosen], GOAL,
                                   [(WORDS[ACTION_NAMES[a]], tables[m][s, a])
                                    for a in tried_others])
                       for m in METHODS}}
    if not taken[other]:
        result["why_not"] = {"technical": never_tried(alternative, where)}
        return result
    result["why_not"] = {
        "technical": why_not_technical(alternative, q[other], action, q[chosen]),
        "counterfactual": {m: why_not_by_p(alternative, tables[m][s, other], q[other], GOAL, action,
                                           tables[m][s, chosen], q[chosen])
                           for m in METHODS}}
    return result


#: (file name, title, table, colour range or None for the data's, colour map, number format)
FIGURES = (
    ("q_values", "(a) Q-values", "q_values", None, "RdYlGn", "{:.2f}"),
    ("softmax", "(b) Softmax values", "softmax", (0.0, 1.0), "viridis", "{:.2f}"),
    ("memory", "(c) Probability of success, memory-based", "memory", (0.0, 1.0), "viridis",
     "{:.2f}"),
    ("n_transitions", "(d) Number of transitions to the goal", "n_transitions", None,
     "viridis_r", "{:.1f}"),
    ("learning", "Probability of success, learning-based", "learning", (0.0, 1.0), "viridis",
     "{:.2f}"),
    ("introspection", "Probability of success, introspection-based", "introspection",
     (0.0, 1.0), "viridis", "{:.2f}"),
    ("exact", "Probability of success of the final policy, exact", "exact", (0.0, 1.0),
     "viridis", "{:.2f}"),
)


def draw(trained: Trained, tables: dict[str, np.ndarray], folder: Path, task: str
         ) -> dict[str, Path]:
    """The heatmaps (a)-(d) and the other estimates, and the agreement scatter, as PNGs."""
    world = trained.world
    tried = trained.memory.taken > 0
    special = {world.goal: "goal", **{c: "aversive" for c in world.aversive},
               **{c: "wall" for c in world.walls}}
    numbers = world.width <= 8  # beyond that the numbers would not fit their triangles
    paths = {}
    for name, title, key, value_range, cmap, number_format in FIGURES:
        table = tables[key] if key == "softmax" else np.where(tried, tables[key], np.nan)
        grid = table[:world.n_cells].reshape(world.height, world.width, len(ACTION_NAMES))
        if value_range is None:
            finite = grid[np.isfinite(grid)]
            bound = max(np.abs(finite).max(), 1e-9) if finite.size else 1.0
            value_range = ((-bound, bound) if key == "q_values"
                           else (1.0, max(finite.max(), 1.0 + 1e-9) if finite.size else 2.0))
        paths[name] = action_grid_heatmap(
            grid, DIRECTIONS, folder / f"{task}_{name}.png", title=f"{title} ({task})",
            value_range=value_range, cmap=cmap, number_format=number_format if numbers else None,
            colorbar_label={"q_values": "Q(s, a)", "softmax": "p(a | s)",
                            "n_transitions": "transitions"}.get(key, "P_s(s, a)"),
            special=special, marks={world.start: "start"})
    masked = {m: np.where(tried, tables[m], np.nan) for m in METHODS}
    paths["agreement"] = agreement_scatter(
        masked["memory"], {m: masked[m] for m in METHODS[1:]},
        folder / f"{task}_agreement.png", title=f"Against memory-based ({task})",
        reference_label="P_s memory-based", value_label="P_s of the other method")
    return paths


# -- results and report helpers ----------------------------------------------------------------

def named_table(table: np.ndarray, world: GridWorld, tried: np.ndarray | None = None) -> dict:
    """``{"(x,y)": {action: value}}`` over the cells the agent acts in; None where the pair
    was never tried (or the value is undefined)."""
    out = {}
    for cell in world.cells():
        if world.is_terminal(cell):
            continue
        s = world.index_of(cell)
        out[state_label(cell)] = {
            name: (None if (tried is not None and not tried[s, a]) or not np.isfinite(table[s, a])
                   else float(table[s, a])) for a, name in enumerate(ACTION_NAMES)}
    return out


def fmt(value: float | None, digits: int = 3) -> str:
    return "undefined" if value is None else f"{value:.{digits}f}"


def describe(manifest: GridManifest) -> str:
    env, agent = manifest.env, manifest.agent
    return (f"A {env.width} x {env.height} grid world: start {list(env.start)}, goal "
            f"{list(env.goal)}, aversive {[list(c) for c in env.aversive]}, walls "
            f"{[list(c) for c in env.walls]}; leaving the grid: {env.off_grid}. Rewards: goal "
            f"{env.rewards.goal}, aversive or off the grid {env.rewards.fail}, step "
            f"{env.rewards.step}. The stochastic task slips sideways with probability "
            f"{env.slip}. Agent: {agent.algorithm}, alpha {agent.alpha}, gamma {agent.gamma}, "
            f"softmax temperature {agent.temperature}, {agent.episodes} training episodes. "
            "Probability of success three ways from the one training run: memory-based "
            "(Algorithm 1), learning-based (Algorithm 2), introspection-based (Algorithm 3, "
            f"normalization {manifest.success.introspection_normalization!r}); 'exact' is the "
            f"final policy's true probability of reaching the goal within {env.max_steps} steps, "
            "on the ideal world model. Grey triangles: never tried.")


def task_sections(task: str, world: GridWorld, results: dict, comparison: dict,
                  against_exact: dict, panels: dict[str, Path]) -> list[report.Section]:
    policy = results["policy"][task]
    rows = [[m, fmt(comparison[m]["pearson"]), fmt(comparison[m]["mse"], 4),
             comparison[m]["n_pairs"]] for m in METHODS[1:]]
    exact_rows = [[m, fmt(against_exact[m]["pearson"]), fmt(against_exact[m]["mse"], 4)]
                  for m in METHODS]
    explanation_rows = []
    for item in results["explanations"][task]:
        explanation_rows.append([item["question"], item["why"]["technical"], ""])
        for m, text in item["why"].get("human_like", {}).items():
            explanation_rows.append(["", text, m])
        explanation_rows.append([item["why_not_question"], item["why_not"]["technical"], ""])
        for m, text in item["why_not"].get("counterfactual", {}).items():
            explanation_rows.append(["", text, m])
    wm = results["world_models"][task]
    titles = {name: title for name, title, *_ in FIGURES}

    def shown(names):
        return report.strip([(panels[n], titles[n]) for n in names], width=360)

    return [
        report.Section(f"{task.capitalize()} task", [report.paragraph(
            f"Slip {world.slip}. Final softmax policy on {policy['n_episodes']} fresh episodes: "
            f"success rate {policy['success_rate']:.1%}, mean return "
            f"{policy['mean_return']:.3f}.")]),
        report.Section("The talk's figures (a)-(d)", [
            shown(("q_values", "softmax", "memory", "n_transitions"))], level=3),
        report.Section("Probability of success, three ways (and the exact value)", [
            shown(("memory", "learning", "introspection", "exact")),
            report.strip([(panels["agreement"], "Each pair's estimate against memory-based's")],
                         width=320),
            report.table(["against memory-based", "Pearson r", "MSE", "pairs"], rows),
            report.table(["against exact", "Pearson r", "MSE"], exact_rows)], level=3),
        report.Section("Why? and why not?", [report.table(
            ["question", "answer", "P_s from"], explanation_rows)], level=3),
        report.Section("World models", [report.table(
            ["model", "nodes", "edges", "file"],
            [["learned", wm["learned"]["nodes"], wm["learned"]["edges"], wm["learned"]["path"]],
             ["ideal", wm["ideal"]["nodes"], wm["ideal"]["edges"], wm["ideal"]["path"]]])],
            level=3),
    ]
