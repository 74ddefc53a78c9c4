"""The grid world's figures (the talk's heatmaps, the agreement scatter) and its sections of
``report.html``, from the typed results (:mod:`.results`)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from xar_pipeline.envs.gridworld import ACTION_NAMES, DIRECTIONS, GridWorld
from xar_pipeline.present.plots import action_grid_heatmap, agreement_scatter
from xar_pipeline.present.report import Section, paragraph, strip, table
from xar_pipeline.present.tabular import WhyWhyNot
from xar_pipeline.studies.gridworld.manifest import GridManifest
from xar_pipeline.studies.gridworld.results import Success, TaskResult

#: (file name, title, colour range or None for the data's, colour map, number format); the
#: file name is the table's
FIGURES = (
    ("q_values", "(a) Q-values", None, "RdYlGn", "{:.2f}"),
    ("softmax", "(b) Softmax values", (0.0, 1.0), "viridis", "{:.2f}"),
    ("memory", "(c) Probability of success, memory-based", (0.0, 1.0), "viridis", "{:.2f}"),
    ("n_transitions", "(d) Number of transitions to the goal", None, "viridis_r", "{:.1f}"),
    ("learning", "Probability of success, learning-based", (0.0, 1.0), "viridis", "{:.2f}"),
    ("introspection", "Probability of success, introspection-based", (0.0, 1.0), "viridis",
     "{:.2f}"),
    ("exact", "Probability of success of the final policy, exact", (0.0, 1.0), "viridis",
     "{:.2f}"),
)
TITLES = {name: title for name, title, *_ in FIGURES}
COLORBAR_LABELS = {"q_values": "Q(s, a)", "softmax": "p(a | s)", "n_transitions": "transitions"}


def draw(world: GridWorld, found: Success, folder: Path, task: str) -> dict[str, Path]:
    """The heatmaps (a)-(d) and the other estimates, and the agreement scatter, as PNGs."""
    special = {world.goal: "goal", **{c: "aversive" for c in world.aversive},
               **{c: "wall" for c in world.walls}}
    numbers = world.width <= 8  # beyond that the numbers would not fit their triangles
    paths = {}
    for name, title, value_range, cmap, number_format in FIGURES:
        values = found.tables[name]
        shown = values if name == "softmax" else np.where(found.tried, values, np.nan)
        grid = shown[:world.n_cells].reshape(world.height, world.width, len(ACTION_NAMES))
        paths[name] = action_grid_heatmap(
            grid, DIRECTIONS, folder / f"{task}_{name}.png", title=f"{title} ({task})",
            value_range=value_range or data_range(grid, name), cmap=cmap,
            number_format=number_format if numbers else None,
            colorbar_label=COLORBAR_LABELS.get(name, "P_s(s, a)"),
            special=special, marks={world.start: "start"})
    masked = {m: np.where(found.tried, found.tables[m], np.nan)
              for m in ("memory", *found.comparison)}
    paths["agreement"] = agreement_scatter(
        masked["memory"], {m: masked[m] for m in found.comparison},
        folder / f"{task}_agreement.png", title=f"Against memory-based ({task})",
        reference_label="P_s memory-based", value_label="P_s of the other method")
    return paths


def data_range(grid: np.ndarray, name: str) -> tuple[float, float]:
    """The colour range of a table without a fixed one: symmetric about 0 for Q-values, from 1
    up for transition counts."""
    finite = grid[np.isfinite(grid)]
    if name == "q_values":
        bound = max(np.abs(finite).max(), 1e-9) if finite.size else 1.0
        return (-bound, bound)
    return (1.0, max(finite.max(), 1.0 + 1e-9) if finite.size else 2.0)


def fmt(value: float | None, digits: int = 3) -> str:
    return "undefined" if value is None else f"{value:.{digits}f}"


def sections(manifest: GridManifest, tasks: Iterable[TaskResult]) -> list[Section]:
    """The world and the agent, then each task's sections."""
    return [Section("The grid world", [paragraph(describe(manifest))]),
            *(section for result in tasks for section in task_sections(result))]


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


def task_sections(result: TaskResult) -> list[Section]:
    """One task: its policy, the talk's figures, the estimates compared, the answers and the
    world models."""
    evaluation, found, wm = result.evaluation, result.success, result.world_models
    rows = [[m, fmt(found.comparison[m]["pearson"]), fmt(found.comparison[m]["mse"], 4),
             found.comparison[m]["n_pairs"]] for m in found.comparison]
    exact_rows = [[m, fmt(found.against_exact[m]["pearson"]),
                   fmt(found.against_exact[m]["mse"], 4)] for m in found.against_exact]

    def shown(names):
        return strip([(result.panels[n], TITLES[n]) for n in names], width=360)

    return [
        Section(f"{result.task.capitalize()} task", [paragraph(
            f"Slip {result.world.slip}. Final softmax policy on {evaluation.n_episodes} fresh "
            f"episodes: success rate {evaluation.success_rate:.1%}, mean return "
            f"{evaluation.mean_return:.3f}.")]),
        Section("The talk's figures (a)-(d)", [
            shown(("q_values", "softmax", "memory", "n_transitions"))], level=3),
        Section("Probability of success, three ways (and the exact value)", [
            shown(("memory", "learning", "introspection", "exact")),
            strip([(result.panels["agreement"], "Each pair's estimate against memory-based's")],
                  width=320),
            table(["against memory-based", "Pearson r", "MSE", "pairs"], rows),
            table(["against exact", "Pearson r", "MSE"], exact_rows)], level=3),
        Section("Why? and why not?", [table(
            ["question", "answer", "P_s from"],
            [row for _, answers in result.explanations for row in answer_rows(answers)])],
            level=3),
        Section("World models", [table(
            ["model", "nodes", "edges", "file"],
            [[kind, wm[kind]["nodes"], wm[kind]["edges"], wm[kind]["path"]]
             for kind in ("learned", "ideal")])], level=3),
    ]


def answer_rows(answers: WhyWhyNot) -> list[list[str]]:
    """Each question, its technical answer, then each method's human-like one."""
    return [[answers.question, answers.why_untried or answers.technical, ""],
            *(["", text, m] for m, text in answers.why.items()),
            [answers.why_not_question, answers.why_not_untried or answers.why_not_technical, ""],
            *(["", text, m] for m, text in answers.why_not.items())]
