"""``report.html`` for a run of the scenario pipeline, any world: an overview the study writes,
then per scenario its room, the user model, the scenes and the six conditions, then the
simulated observers' tables."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

from xar_pipeline.evaluation import Evaluation
from xar_pipeline.evaluation.tables import report_sections as evaluation_sections
from xar_pipeline.present.conditions import CONDITIONS
from xar_pipeline.present.report import (
    Section,
    cards,
    figure,
    paragraph,
    strip,
    table,
    write_report,
)
from xar_pipeline.scenario.results import ScenarioResult
from xar_pipeline.types import Scene

CONDITION_TITLES = {
    "wmimp": "wmimp: important scene that differs from the user's (estimated) map",
    "imp": "imp: the next important scene",
    "compwm": "compwm: first scene that differs (ideal world model)",
    "incompwm": "incompwm: first scene that differs (learned world model)",
    "random": "random: one scene at random",
    "all": "all: every scene",
}
PANEL_WIDTH = 112
#: the user-model estimates of results.json, in the order the report lists them
USER_MODEL_METHODS = (("cav", "Graph2Vec + CAV (the paper's)"),
                      ("posterior", "most probable map given the queries (CAV breaks ties)"),
                      ("and_search", "AND-search baseline"))


def write_scenario_report(out: Path, name: str, overview: Sequence[str],
                          timings: Mapping[str, float], scenarios: Sequence[ScenarioResult],
                          evaluation: Evaluation | None, note: str,
                          caveat: str | None = None) -> Path:
    """``out/report.html``: ``caveat`` first, as a banner (an agent that did not learn its
    task), the ``overview`` blocks (the study's paragraphs on its world and policy), the
    stage timings, ``note`` (what the panels show), then every scenario and the simulated
    observers' tables."""
    banner = () if caveat is None else (paragraph(caveat, "banner"),)
    sections = [Section("Overview", [
        *banner, *overview, table(["stage", "seconds"], [(k, float(v)) for k, v in timings.items()], 2),
        paragraph(note, "note")])]
    for scenario in scenarios:
        sections.extend(scenario_sections(scenario, out))
    if evaluation is not None:
        sections.extend(evaluation_sections(evaluation))
    return write_report(out / "report.html", f"xar: {name}", sections)


#: the importance measures of the scenes, as the scene table heads them
MEASURES = {"policy": "own policy (Eq. C.3)", "replan": "re-planned"}


def scene_table(scenes: Sequence[Scene]) -> list[str]:
    """The plan's scenes with both importance measures, and a note on which one marks a
    scene important (and against what)."""
    measure, best = scenes[0].measure, scenes[0].best_reward
    headers = ["step", "action", "concept"] + [
        f"importance: {label}" + (" *" if name == measure else "")
        for name, label in MEASURES.items()] + ["Monte Carlo 95% (own policy)",
                                                "2021 baseline", "important"]
    rows = [(s.step, s.transition.action, s.concept.name, float(s.importance_policy),
             float(s.importance_replan),
             "" if not s.monte_carlo else
             f"{s.monte_carlo.low:.3f} .. {s.monte_carlo.high:.3f}",
             float(s.baseline_importance), "yes" if s.important else "")
            for s in scenes]
    note = ("* marks the measure that decides “important”: blocking the scene's concept costs "
            "more than the threshold's share of the best reward reachable from the query state"
            f" ({float(best):.3f}). "
            "Own policy: what the agent's policy loses with the concept blocked; re-planned: "
            "what an optimal plan around the block loses.")
    return [table(headers, rows), paragraph(note, "note")]


def user_model_table(scenario: ScenarioResult) -> str:
    """The user's true map and each method's estimate, the one the study uses marked."""
    user = scenario.user_model

    def room(layout) -> str:
        return "none" if layout is None else layout.describe()

    estimates = [(label + (" (the one used)" if key == user.method else ""),
                  room(user.by_method[key].room), "yes" if user.by_method[key].correct else "no")
                 for key, label in USER_MODEL_METHODS]
    return table(["", "map the user holds", "correct"], [("true", room(user.true), "")] + estimates)


def condition_cards(scenario: ScenarioResult, out: Path) -> str | None:
    """Each condition's sentence and panels, three to a row; ``all`` on a row of its own."""
    boxes = []
    for name in CONDITIONS:
        condition = (scenario.conditions or {}).get(name)
        if condition is None:
            continue
        choice = condition.choice
        body = [paragraph(condition.text or f"(nothing to show: {choice.reason})")]
        if choice.fallback:
            body.append(paragraph(choice.reason + "; shows what imp shows", "note"))
        if condition.panels:
            body.append(strip([(out / p, "") for p in condition.panels], PANEL_WIDTH))
        elif choice.reason and not choice.fallback:
            body.append(paragraph(f"no scene shown: {choice.reason}", "note"))
        boxes.append((CONDITION_TITLES[name], body, name == "all"))
    return cards(boxes) if boxes else None


def scenario_sections(scenario: ScenarioResult, out: Path) -> list[Section]:
    blocks = [figure(out / scenario.start_image, "the room at the query state", 224)]
    if scenario.queries:
        blocks.append(paragraph("User's query: " + " / ".join(f"“{q}”" for q in scenario.queries)))
    if scenario.user_model:
        blocks.append(user_model_table(scenario))
    if scenario.scenes:
        blocks.extend(scene_table(scenario.scenes))
    cards_block = condition_cards(scenario, out)
    if cards_block is not None:
        blocks.append(cards_block)
    return [Section(f"Scenario {scenario.id}", blocks)]
