"""The key/door study of seed 001 (``env.id: keydoor``): the stages in order, top to bottom.

1. split the room's layouts into training and held-out ones;
2. train PPO on the training layouts, recording every transition it experiences
   (skipped when the run folder already holds a finished training of the same settings);
3. evaluate the policy on the held-out layouts (sampling its actions, as the agent acts,
   and greedily);
4. for every scenario layout, build the learned world model (training experience, topped up
   by exploration) and the ideal one (breadth-first search), save both, and compare them;
5. for every scenario with user queries, estimate the user's world model (Graph2Vec + CAV)
   and the AND-search baseline's guess;
6. for every scenario, plan from its query state to the goal and find each step's action
   concept and importance (and the 2021 baseline's);
7. for every scenario, the explanation of each of the paper's six conditions: its scenes,
   its sentence and its panels;
8. with an ``evaluation`` section, simulated observers answer the paper's question 1 for
   every condition (which of the maps is the robot's?);
9. write ``results.json`` and ``report.html``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from xar_pipeline.agents import evaluate_policy
from xar_pipeline.agents.evaluate import plan
from xar_pipeline.envs.keydoor import (
    ACTION_NAMES,
    KeyDoorDynamics,
    KeyDoorEnv,
    KeyDoorLayout,
    state_label,
)
from xar_pipeline.evaluation import evaluate_explanations
from xar_pipeline.evaluation.keydoor import study_scenario
from xar_pipeline.evaluation.tables import report_sections as evaluation_sections
from xar_pipeline.importance import explain_plan
from xar_pipeline.present import explain_scenario
from xar_pipeline.present.panels import render_room
from xar_pipeline.present.report import write_report
from xar_pipeline.run import RunResult
from xar_pipeline.run.results import write_results
from xar_pipeline.run.seeds import Seeds, derive
from xar_pipeline.run.timer import Timings
from xar_pipeline.studies.keydoor.manifest import Manifest
from xar_pipeline.studies.keydoor.report import keydoor_sections
from xar_pipeline.studies.keydoor.results import (
    ConditionResult,
    MapEstimate,
    ScenarioResult,
    UserModelResult,
)
from xar_pipeline.run.training import policy_record, trained_agent
from xar_pipeline.studies.keydoor.training import split_layouts
from xar_pipeline.studies.keydoor.views import model_view, scenario_rewards, subjective_view
from xar_pipeline.types import Scene
from xar_pipeline.user_model import estimate_from_queries, parse_query
from xar_pipeline.world_model import (
    ExperienceRecorder,
    build_world_model,
    enumerate_world_model,
    explore,
    save_world_models,
)

if TYPE_CHECKING:
    from xar_pipeline.agents.ppo import PPOAgent

#: the study's seeds, each derived from the manifest's root seed (run/seeds.py), in this order
SEEDS = ("train", "check", "evaluate", "explore", "importance", "user_model", "present",
         "observers")


def run_keydoor(manifest: Manifest, out: Path, log=print) -> RunResult:
    """The key/door study: every stage of seed 001, into the run folder ``out``."""
    seeds, timings = Seeds(manifest.seed, SEEDS), Timings()
    # 1. Layouts: scenario rooms are always trained on (their learned world models come from
    #    that experience); a fixed share of the others is held out for evaluation.
    layouts = {s.id: manifest.layout(s) for s in manifest.scenarios}
    rooms = {layout.room.layout_id: layout.room for layout in layouts.values()}
    train_layouts, held_out = split_layouts(manifest, rooms, manifest.seed)
    # 2. Training, or the finished training already in the run folder.
    agent, experience, training_log = trained_agent(manifest, train_layouts, out, seeds, log)
    timings["train"] = training_log["seconds"]
    # 3. Evaluation on layouts never trained on.
    with timings.stage("evaluate"):
        policy = evaluate(manifest, agent, held_out, seeds["evaluate"])
    # 4. World models of each scenario room: learned and ideal, saved and compared.
    with timings.stage("world_models"):
        models = room_world_models(manifest, agent, experience, rooms, out, seeds["explore"])
    # 5. The user's world model, for scenarios with queries.
    with timings.stage("user_model"):
        user_models = {s.id: user_model_result(manifest, s, models.learned, seeds["user_model"])
                       for s in manifest.scenarios if s.user_model is not None}
    # 6. Importance: the scenes of the agent's plan from each scenario's query state to the
    #    goal, with their action concepts, importance and the 2021 baseline.
    with timings.stage("importance"):
        scenes = {sid: scenario_scenes(manifest, agent, layout,
                                       models.ideal[layout.room.layout_id],
                                       seeds["importance"], log)
                  for sid, layout in layouts.items()} if manifest.importance else {}
    start_images = {sid: render_room(layout, out / "panels" / f"{sid}_start.png")
                    for sid, layout in layouts.items()}
    # 7. The six conditions' explanations of each scenario, in words and panels.
    with timings.stage("present"):
        conditions = explain_scenarios(manifest, scenes, models, user_models, out,
                                       seeds["present"])
    scenarios = [scenario_result(manifest, scenario, out, start_images, user_models, scenes,
                                 conditions) for scenario in manifest.scenarios]
    # 8. Simulated observers: which map is the robot's, after each condition's explanation?
    evaluation = None
    if manifest.evaluation is not None:
        with timings.stage("evaluation"):
            evaluation = observe(manifest, scenarios, models, seeds["observers"])
    # 9. results.json, in the keys of the run-folder contract, and report.html.
    body = {"policy": {**policy, "train_layouts": len(train_layouts),
                       "held_out_layouts": len(held_out), **policy_record(training_log)},
            "world_models": models.entries, "scenarios": [s.to_dict() for s in scenarios],
            **({"evaluation": evaluation.to_dict()} if evaluation is not None else {})}
    results = write_results(out, manifest, timings, body)
    write_report(out / "report.html", f"xar: {manifest.name}",
                 keydoor_sections(policy, timings, scenarios, out)
                 + (list(evaluation_sections(evaluation)) if evaluation is not None else []))
    summary = (f"success rate on {policy['n_layouts']} held-out layouts: "
               f"{policy['success_rate']:.1%} (mean return {policy['mean_return']:.3f}); "
               f"greedy: {policy['greedy']['success_rate']:.1%}",)
    return RunResult(out, results, summary, tuple(scenarios))


# -- the steps, in the order the runner calls them ---------------------------------------------

@dataclass(frozen=True)
class RoomWorldModels:
    """Each scenario room's learned and ideal world model, by room id, and their results
    entries (sizes, coverage, differences, files)."""

    learned: dict
    ideal: dict
    entries: dict


def evaluate(manifest: Manifest, agent: PPOAgent, held_out: list[KeyDoorLayout], seed: int
             ) -> dict:
    """The policy on layouts never trained on: as the agent acts (sampling, the paper's
    probabilistic policy, which every later stage uses) and greedily."""
    sampled, greedy = (
        evaluate_policy(agent, lambda n: manifest.make_rollouts(held_out, n), held_out,
                        manifest.training.eval_episodes, seed, deterministic=deterministic)
        for deterministic in (False, True))
    return {"success_rate": sampled.success_rate, "mean_return": sampled.mean_return,
            "n_episodes": sampled.n_episodes, "n_layouts": sampled.n_layouts,
            "greedy": {"success_rate": greedy.success_rate, "mean_return": greedy.mean_return}}


def room_world_models(manifest: Manifest, agent: PPOAgent, experience, rooms: dict, out: Path,
                      seed: int) -> RoomWorldModels:
    """Each room's learned model (its training experience, topped up by exploration) and
    ideal one (breadth-first search), saved and compared."""
    recorder = ExperienceRecorder(manifest.make_env(list(rooms.values())), experience)
    learned, ideal, entries = {}, {}, {}
    for room_id, room in sorted(rooms.items()):
        episodes = explore(recorder, agent, room, manifest.world_model.min_transitions,
                           manifest.world_model.max_exploration_episodes, seed)
        learned[room_id] = build_world_model(experience.get(room_id, {}), state_label=state_label)
        ideal[room_id] = enumerate_world_model(KeyDoorDynamics(room), state_label=state_label)
        entries[room_id] = save_world_models(learned[room_id], ideal[room_id], out, room_id)
        entries[room_id]["learned"]["exploration_episodes"] = episodes
    return RoomWorldModels(learned, ideal, entries)


def explain_scenarios(manifest: Manifest, scenes: dict, models: RoomWorldModels,
                      user_models: dict, out: Path, seed: int) -> dict:
    """Per scenario with scenes, each condition's :class:`ConditionResult`."""
    conditions = {}
    for i, scenario in enumerate(manifest.scenarios):
        if not scenes.get(scenario.id):
            continue
        room, seen = manifest.layout(scenario).room, manifest.env.observation
        user = user_models.get(scenario.id)
        user_room = user.estimate.room if user else None
        explanations = explain_scenario(
            scenes[scenario.id], room, model_view(models.learned[room.layout_id], room, seen),
            model_view(models.ideal[room.layout_id], room, seen),
            None if user_room is None else model_view(
                enumerate_world_model(KeyDoorDynamics(user_room)), user_room, seen),
            scenario.locations, out / "panels" / scenario.id, derive(seed, i))
        conditions[scenario.id] = {
            name: ConditionResult(choice, explanation.text,
                                  tuple(str(p.relative_to(out)) for p in explanation.panel_paths),
                                  explanation.crossed)
            for name, (explanation, choice) in explanations.items()}
    return conditions


def scenario_result(manifest: Manifest, scenario, out: Path, start_images: dict,
                    user_models: dict, scenes: dict, conditions: dict) -> ScenarioResult:
    """Everything found for one scenario, typed (``to_dict`` is its results.json entry)."""
    sid = scenario.id
    return ScenarioResult(
        sid, manifest.layout(scenario),
        tuple(scenario.user_model.queries if scenario.user_model else ()),
        dict(scenario.locations), str(start_images[sid].relative_to(out)),
        user_models.get(sid), tuple(scenes[sid]) if sid in scenes else None,
        conditions.get(sid))


def observe(manifest: Manifest, scenarios: list[ScenarioResult], models: RoomWorldModels,
            seed: int):
    """The simulated observers' answers to question 1 after each condition's explanation."""
    observation = manifest.env.observation
    studies = [study_scenario(scenario, model_view(models.learned[scenario.room.layout_id],
                                                   scenario.room, observation),
                              view_of=lambda room: subjective_view(room, observation))
               for scenario in scenarios]
    return evaluate_explanations([s for s in studies if s is not None], manifest.evaluation,
                                 seed)


def user_model_result(manifest: Manifest, scenario, learned_models: dict, seed: int
                      ) -> UserModelResult:
    """Stage 2 for one scenario: which candidate room the user holds, by the manifest's method
    (``estimated``), and by each method beside it: CAV, posterior and AND-search."""
    layout, spec = manifest.layout(scenario), scenario.user_model
    room = layout.room
    queries = [parse_query(text, room) for text in spec.queries]
    estimate = estimate_from_queries(room, learned_models[room.layout_id], spec.family, queries,
                                     manifest.user_model, seed)
    true = KeyDoorLayout(room.size, spec.true_layout.keys, spec.true_layout.door)

    def guess(index: int | None) -> MapEstimate:
        found = None if index is None else estimate.candidates[index].room
        return MapEstimate(found, found == true)

    return UserModelResult(true, estimate.method, spec.family, len(estimate.candidates),
                           tuple(queries), {"cav": guess(estimate.cav),
                                            "posterior": guess(estimate.posterior),
                                            "and_search": guess(estimate.and_search)})


def scenario_scenes(manifest: Manifest, agent: PPOAgent, layout: KeyDoorLayout,
                    world_model, seed: int, log) -> list[Scene]:
    """Stage 3 for one scenario: plan from its start (the query state) and explain each step.

    Importance is computed exactly on the room's ideal world model, and checked by Monte
    Carlo rollouts in the real env when the manifest asks for them; SHAP sees the room
    through the observation the policy was trained on. A policy that finds no way to the
    goal has no scenes (and the log says so).
    """
    room = layout.room

    def make_room_env() -> KeyDoorEnv:
        return manifest.make_env([room])

    start = layout.start_states()[0]
    steps = plan(make_room_env, agent, start, seed)
    if steps is None:
        log(f"warning: the policy found no way to the goal from {list(start)} in room "
            f"{room.layout_id}; no scenes (train longer)")
        return []
    view = subjective_view(room, manifest.env.observation)
    return explain_plan(steps, agent, view, world_model, ACTION_NAMES,
                        scenario_rewards(make_room_env()), manifest.importance, seed,
                        monte_carlo=(lambda n: manifest.make_rollouts([room], n),
                                     KeyDoorDynamics(room)))
