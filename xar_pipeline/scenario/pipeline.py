"""The scenario pipeline: the paper's stages for the scenarios of any world, in order.

Given a :class:`~xar_pipeline.world.World`, a trained agent and its experience,
:func:`explain_scenarios` runs, for every scenario of the manifest:

1. the world models of its room: the learned one (the agent's training experience, topped up
   by exploration) and the ideal one (the world's own enumeration), saved and compared;
2. with user queries, the estimate of the user's map (Graph2Vec + CAV, the posterior and
   AND-search among the world's candidate maps);
3. the agent's plan from the scenario's start to the goal, and each step's action concept
   and importance (:func:`~xar_pipeline.importance.explain_plan`);
4. the six conditions' explanations: their scenes, sentences and panels.

Each step is a function of its own, so ``xar ask`` (one question at a time) and the studies
share them: :func:`plan_or_warn`, :func:`estimate_user_map`, :func:`explain_conditions`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

from xar_pipeline.agents.evaluate import LEARNED_AT, evaluate_policy, plan
from xar_pipeline.agents.explore import explore
from xar_pipeline.importance import explain_plan
from xar_pipeline.present import ModelView, explain_scenario
from xar_pipeline.run.seeds import Seeds, derive
from xar_pipeline.run.timer import Timings
from xar_pipeline.scenario.results import (
    ConditionResult,
    MapEstimate,
    ScenarioResult,
    UserModelResult,
)
from xar_pipeline.types import Scene, WorldModel
from xar_pipeline.world_model import ExperienceRecorder, build_world_model, save_world_models

if TYPE_CHECKING:
    from xar_pipeline.world import Layout, UserMaps, World


def policy_success(world: World, agent, layouts: Sequence, episodes: int, seed: int) -> dict:
    """Success and mean return on ``layouts``: sampling its actions (as the agent acts, the
    paper's probabilistic policy, which every later stage uses) and greedily; ``learned``:
    whether the sampling success reaches :data:`LEARNED_AT`."""
    sampled, greedy = (
        evaluate_policy(agent, lambda n: world.make_rollouts(layouts, n), layouts, episodes,
                        seed, deterministic=deterministic)
        for deterministic in (False, True))
    return {"success_rate": sampled.success_rate, "mean_return": sampled.mean_return,
            "n_episodes": sampled.n_episodes, "n_layouts": sampled.n_layouts,
            "greedy": {"success_rate": greedy.success_rate, "mean_return": greedy.mean_return},
            "learned": sampled.success_rate >= LEARNED_AT, "learned_at": LEARNED_AT}


def not_learned(policy: dict) -> str | None:
    """What a run whose agent did not learn its task says first, in the robot's voice, before
    each sentence and atop the report (None for an agent that learned): ``policy`` is
    :func:`policy_success`'s record, as results.json keeps it."""
    if policy.get("learned", True):
        return None
    return (f"I have not learned this task: I reach the goal in "
            f"{policy['success_rate']:.0%} of the rooms I was not trained in (a robot that has "
            f"learned it: at least {policy['learned_at']:.0%}), so what follows explains a "
            "robot that usually fails.")


@dataclass(frozen=True)
class RoomWorldModels:
    """Each scenario room's learned and ideal world model, by room id, and their results
    entries (sizes, coverage, differences, files)."""

    learned: dict[str, WorldModel]
    ideal: dict[str, WorldModel]
    entries: dict[str, dict]


@dataclass(frozen=True)
class UserEstimate:
    """Stage 2 for one scenario: the typed result, the candidate maps and the estimate's
    index among them (the map the present stage compares with)."""

    result: UserModelResult | None  # None: an estimate for one question (xar ask)
    maps: UserMaps
    index: int


def explain_scenarios(world: World, manifest, agent, experience, out: Path, seeds: Seeds,
                      timings: Timings, log: Callable[[str], Any] = print,
                      caveat: str | None = None
                      ) -> tuple[list[ScenarioResult], RoomWorldModels]:
    """Stages 1-4 above for every scenario of ``manifest``, timed into ``timings``.

    ``seeds`` are the study's, with at least ``explore``, ``user_model``, ``importance`` and
    ``present``; ``caveat`` (:func:`not_learned`) opens every condition's sentence."""
    layouts = {s.id: world.scenario_layout(s) for s in manifest.scenarios}
    rooms = {sid: world.room(layout) for sid, layout in layouts.items()}
    with timings.stage("world_models"):
        models = room_world_models(world, manifest, agent, experience,
                                   {room.layout_id: room for room in rooms.values()}, out,
                                   seeds["explore"])
    with timings.stage("user_model"):
        users = {s.id: estimate_user_map(world, s, rooms[s.id],
                                         models.learned[rooms[s.id].layout_id],
                                         seeds["user_model"])
                 for s in manifest.scenarios if s.user_model is not None}
    with timings.stage("importance"):
        scenes = {sid: scenario_scenes(world, manifest.importance, agent, layouts[sid],
                                       models.ideal[room.layout_id], seeds["importance"], log)
                  for sid, room in rooms.items()} if manifest.importance else {}
    start_images = {sid: world.render_room(layout, out / "panels" / f"{sid}_start.png")
                    for sid, layout in layouts.items()}
    with timings.stage("present"):
        conditions = {
            s.id: explain_conditions(world, rooms[s.id], scenes[s.id], models, users.get(s.id),
                                     s.locations, out, out / "panels" / s.id,
                                     derive(seeds["present"], i), caveat)
            for i, s in enumerate(manifest.scenarios) if scenes.get(s.id)}
    results = [ScenarioResult(
        s.id, layouts[s.id], rooms[s.id].layout_id,
        tuple(s.user_model.queries if s.user_model else ()), dict(s.locations),
        str(start_images[s.id].relative_to(out)),
        users[s.id].result if s.id in users else None,
        tuple(scenes[s.id]) if s.id in scenes else None, conditions.get(s.id))
        for s in manifest.scenarios]
    return results, models


def marked(sentence: str, caveat: str | None) -> str:
    """``sentence``, opened by ``caveat`` where there is one."""
    return sentence if caveat is None else f"{caveat} {sentence}"


def room_world_models(world: World, manifest, agent, experience, rooms: dict, out: Path,
                      seed: int) -> RoomWorldModels:
    """Each room's learned model (its training experience, topped up by exploration) and
    ideal one (the world's enumeration), saved and compared."""
    recorder = ExperienceRecorder(world.make_env(list(rooms.values())), experience)
    learned, ideal, entries = {}, {}, {}
    for room_id, room in sorted(rooms.items()):
        episodes = explore(recorder, agent, world.layout_of(room),
                           manifest.world_model.min_transitions,
                           manifest.world_model.max_exploration_episodes, seed)
        learned[room_id] = build_world_model(experience.get(room_id, {}),
                                             state_label=world.state_label(room))
        ideal[room_id] = world.ideal_world_model(room)
        entries[room_id] = save_world_models(learned[room_id], ideal[room_id], out, room_id)
        entries[room_id]["learned"]["exploration_episodes"] = episodes
    return RoomWorldModels(learned, ideal, entries)


def estimate_user_map(world: World, scenario, room, learned: WorldModel, seed: int
                      ) -> UserEstimate:
    """Which candidate map the scenario's user holds, by the manifest's method
    (``estimated``), and by each method beside it: CAV, posterior and AND-search."""
    queries = [world.parse_query(text, room) for text in scenario.user_model.queries]
    maps = world.user_maps(scenario, room, learned, seed)
    estimate = maps.estimate(queries)
    true = world.true_map(scenario)

    def guess(index: int | None) -> MapEstimate:
        found = None if index is None else maps.candidates[index]
        return MapEstimate(found, found == true)

    result = UserModelResult(true, estimate.method, maps.family, len(maps.candidates),
                             tuple(queries), {"cav": guess(estimate.cav),
                                              "posterior": guess(estimate.posterior),
                                              "and_search": guess(estimate.and_search)})
    return UserEstimate(result, maps, estimate.estimated)


def plan_or_warn(world: World, agent, room, start, seed: int, log: Callable[[str], Any]
                 ) -> list | None:
    """The agent's plan from ``start`` in ``room`` (:func:`~xar_pipeline.agents.evaluate.plan`),
    or None, said in the log, when its policy finds no way to the goal."""
    steps = plan(lambda: world.make_env([world.layout_of(room)]), agent, start, seed)
    if steps is None:
        log(f"warning: the policy found no way to the goal from {list(start)} in room "
            f"{room.layout_id}; no scenes (train longer)")
    return steps


def scenario_scenes(world: World, importance, agent, layout: Layout, ideal: WorldModel,
                    seed: int, log: Callable[[str], Any]) -> list[Scene]:
    """Plan from the scenario's start (the query state) and explain each step.

    Importance is computed exactly on the room's ideal world model, and checked by Monte
    Carlo rollouts in the real env when the manifest asks for them; SHAP sees the room
    through the view the policy was trained on. A policy that finds no way to the goal has
    no scenes (and the log says so)."""
    room = world.room(layout)
    steps = plan_or_warn(world, agent, room, world.start_state(layout), seed, log)
    if steps is None:
        return []
    env_layout = world.layout_of(room)
    return explain_plan(steps, agent, world.view(room), ideal, world.action_names,
                        world.rewards(room), importance, seed,
                        monte_carlo=(lambda n: world.make_rollouts([env_layout], n),
                                     world.dynamics(room)))


def explain_conditions(world: World, room, scenes: Sequence[Scene], models: RoomWorldModels,
                       user: UserEstimate | None, locations, out: Path, folder: Path, seed: int,
                       caveat: str | None = None) -> dict[str, ConditionResult]:
    """Each condition's explanation of one scenario, in words and panels (under ``folder``,
    named relative to the run folder ``out``); the user's map is the candidate the estimate
    picked, seen as the agent would see it. ``caveat`` opens every sentence."""
    user_view = None if user is None else user.maps.view(user.index)
    moved = None if user is None else user.maps.moved(user.index)
    explanations = explain_scenario(
        scenes, room, ModelView.seen(models.learned[room.layout_id], world.view(room)),
        ModelView.seen(models.ideal[room.layout_id], world.view(room)), user_view, locations,
        folder,
        seed, moved, depiction=world)
    return {name: ConditionResult(choice, marked(explanation.text, caveat),
                                  tuple(str(p.relative_to(out)) for p in explanation.panel_paths),
                                  explanation.crossed)
            for name, (explanation, choice) in explanations.items()}
