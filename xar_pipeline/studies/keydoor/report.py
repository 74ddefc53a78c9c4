"""The sections of ``report.html`` for a key/door run, built from its ``results.json`` data."""

from __future__ import annotations

from pathlib import Path

from xar_pipeline.present.conditions import CONDITIONS
from xar_pipeline.present.report import Section, cards, figure, paragraph, strip, table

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


def keydoor_sections(results: dict, out: Path) -> list[Section]:
    """Overview, then per scenario: the room, the user model, the scenes, the six conditions."""
    policy = results["policy"]
    sections = [Section("Overview", [
        paragraph(f"Policy on {policy['n_layouts']} held-out rooms ({policy['n_episodes']} "
                  f"episodes): success {policy['success_rate']:.1%} sampling its actions, "
                  f"{policy['greedy']['success_rate']:.1%} greedy; mean return "
                  f"{policy['mean_return']:.3f}."),
        table(["stage", "seconds"], [(k, float(v)) for k, v in results["timings"].items()], 2),
        paragraph("Panels show only what a scene is about; tinted cells are where that change "
                  "is possible in the robot's learned world model; a red cross marks a key or "
                  "door that the user's map has and the robot's model of the room does not.",
                  "note"),
    ])]
    for scenario in results["scenarios"]:
        sections.extend(scenario_sections(scenario, out))
    return sections


#: the importance measures of results.json's scenes, as the scene table heads them
MEASURES = {"policy": "own policy (Eq. C.3)", "replan": "re-planned"}


def scene_table(scenes: list[dict]) -> list[str]:
    """The plan's scenes with both importance measures, and a note on which one marks a
    scene important (and against what)."""
    def number(value):
        return None if value is None else float(value)

    measure = scenes[0].get("measure", "policy")
    headers = ["step", "action", "concept"] + [
        f"importance: {label}" + (" *" if name == measure else "")
        for name, label in MEASURES.items()] + ["Monte Carlo 95% (own policy)",
                                                "2021 baseline", "important"]
    rows = [(s["step"], s["action"], s["concept"]["name"],
             number(s.get("importance_policy", s["importance"])),
             number(s.get("importance_replan")),
             "" if not s["monte_carlo"] else
             f"{s['monte_carlo']['low']:.3f} .. {s['monte_carlo']['high']:.3f}",
             float(s["baseline_importance"]), "yes" if s["important"] else "")
            for s in scenes]
    best = scenes[0].get("best_reward")
    note = ("* marks the measure that decides “important”: blocking the scene's concept costs "
            "more than the threshold's share of the best reward reachable from the query state"
            + ("" if best is None else f" ({float(best):.3f})") + ". "
            "Own policy: what the agent's policy loses with the concept blocked; re-planned: "
            "what an optimal plan around the block loses.")
    return [table(headers, rows), paragraph(note, "note")]


def scenario_sections(scenario: dict, out: Path) -> list[Section]:
    blocks = [figure(out / scenario["start_image"], "the room at the query state", 224)]
    if scenario["query"]:
        blocks.append(paragraph("User's query: " + " / ".join(f"“{q}”" for q in scenario["query"])))
    user = scenario.get("user_model")
    if user:
        def room(layout):
            return "none" if layout is None else f"keys {layout['keys']}, door {layout['door']}"
        estimates = [(label + (" (the one used)" if key == user.get("method") else ""),
                      room(user[key]["estimated"]), "yes" if user[key]["correct"] else "no")
                     for key, label in USER_MODEL_METHODS if key in user]
        blocks.append(table(["", "map the user holds", "correct"],
                            [("true", room(user["true"]), "")] + estimates))
    scenes = scenario.get("scenes", [])
    if scenes:
        blocks.extend(scene_table(scenes))
    boxes = []
    for name in CONDITIONS:
        condition = scenario.get("conditions", {}).get(name)
        if condition is None:
            continue
        body = [paragraph(condition["text"] or f"(nothing to show: {condition['reason']})")]
        if condition["fallback"]:
            body.append(paragraph(condition["reason"] + "; shows what imp shows", "note"))
        if condition["panels"]:
            body.append(strip([(out / p, "") for p in condition["panels"]], PANEL_WIDTH))
        elif condition["reason"] and not condition["fallback"]:
            body.append(paragraph(f"no scene shown: {condition['reason']}", "note"))
        boxes.append((CONDITION_TITLES[name], body, name == "all"))  # all: a row of its own
    if boxes:
        blocks.append(cards(boxes))
    return [Section(f"Scenario {scenario['id']}", blocks)]
