"""The MiniGrid study (``env.id: minigrid``): the key/door study's stages on any registered
MiniGrid env, seen through the agent's egocentric 7 x 7 view. Top to bottom:

1. the env seeds trained on (0 .. ``train_seeds`` - 1, and the scenarios') and those held out;
2. train PPO on the training seeds, recording every transition it experiences (skipped when
   the run folder holds a finished training of the same settings), or load the manifest's
   ``policy`` trained elsewhere;
3. evaluate the policy on the held-out seeds (sampling, and greedily), and on those of them
   whose layout no training seed generates;
4. for every scenario's layout, the learned world model (experience, topped up by
   exploration) and the ideal one (breadth-first search through MiniGrid's own ``step``),
   saved as GraphML and compared;
5. for every scenario with user queries, which room with one object elsewhere the user holds
   (Graph2Vec + CAV, the posterior, AND-search);
6. for every scenario, plan from its start to the goal and find each step's action concept
   (kernel SHAP over the view's 49 cells) and importance;
7. for every scenario, the six conditions' explanations: scenes, sentences and panels;
8. write ``results.json`` and ``report.html``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from PIL import Image

from xar_pipeline._files import write_atomic
from xar_pipeline.agents import evaluate_policy
from xar_pipeline.agents.evaluate import plan
from xar_pipeline.envs.egocentric import EgocentricView
from xar_pipeline.envs.keydoor import goal_reward
from xar_pipeline.envs.minigrid_world import (
    MiniGridDynamics,
    MiniGridLayout,
    layout_signatures,
    restore,
    tracked_objects,
)
from xar_pipeline.errors import ManifestError
from xar_pipeline.importance import RewardModel, explain_plan
from xar_pipeline.present import ModelView, explain_scenario
from xar_pipeline.present.report import write_report
from xar_pipeline.run import RunResult
from xar_pipeline.run.results import write_results
from xar_pipeline.run.seeds import Seeds, derive
from xar_pipeline.run.timer import Timings
from xar_pipeline.run.training import policy_record, trained_agent
from xar_pipeline.studies.keydoor.results import (
    ConditionResult,
    MapEstimate,
    ScenarioResult,
    UserModelResult,
)
from xar_pipeline.studies.minigrid.manifest import MiniGridManifest
from xar_pipeline.studies.minigrid.report import minigrid_sections
from xar_pipeline.types import Scene
from xar_pipeline.user_model.minigrid import (
    CandidateRoom,
    MovedObject,
    RoomAsIs,
    build_candidates,
    estimate_minigrid_user_model,
    named_goals,
    parse_minigrid_query,
)
from xar_pipeline.world_model import (
    ExperienceRecorder,
    build_world_model,
    enumerate_world_model,
    explore,
    save_world_models,
)

#: the user model's one family here (the key/door room's are user_model/candidates.py's)
FAMILY = "one_object_elsewhere"
#: the study's seeds, each derived from the manifest's root seed (run/seeds.py), in this order
SEEDS = ("train", "check", "evaluate", "explore", "importance", "present", "user_model")


def run_minigrid(manifest: MiniGridManifest, out: Path, log=print) -> RunResult:
    """The MiniGrid study: every stage, into the run folder ``out``."""
    seeds, timings = Seeds(manifest.seed, SEEDS), Timings()
    # 1. Env seeds: trained on, and held out.
    train_layouts, held_out = manifest.train_layouts(), manifest.held_out_layouts()
    # 2. Training, the finished training already in the run folder, or the manifest's policy.
    agent, experience, training_log = trained_agent(manifest, train_layouts, out, seeds, log)
    timings["train"] = training_log["seconds"]
    # 3. Evaluation on env seeds never trained on.
    with timings.stage("evaluate"):
        policy = evaluate(manifest, agent, train_layouts, held_out, seeds["evaluate"])
    # 4. World models of each scenario's layout: learned and ideal, saved and compared.
    with timings.stage("world_models"):
        rooms = {s.id: scenario_room(manifest, s) for s in manifest.scenarios}
        # one view a room: importance and present see the same states (cached images)
        views = {sid: egocentric_view(room) for sid, room in rooms.items()}
        models = {sid: world_models(manifest, agent, experience, room, out, seeds["explore"])
                  for sid, room in rooms.items()}
    # 5. The user's world model, for scenarios with queries: which room with one object
    #    elsewhere they hold.
    with timings.stage("user_model"):
        users = {s.id: user_model(manifest, s, rooms[s.id], models[s.id]["learned"],
                                  seeds["user_model"])
                 for s in manifest.scenarios if s.user_model is not None}
    # 6. Importance: the scenes of the agent's plan from each scenario's start to the goal.
    with timings.stage("importance"):
        scenes = {sid: scenario_scenes(manifest, agent, room, views[sid], models[sid]["ideal"],
                                       seeds["importance"], log)
                  for sid, room in rooms.items()} if manifest.importance else {}
    start_images = {sid: render_start(room, out / "panels" / f"{sid}_start.png")
                    for sid, room in rooms.items()}
    # 7. The six conditions' explanations of each scenario, in words and panels.
    with timings.stage("present"):
        conditions = {s.id: explain(s, rooms[s.id], views[s.id], scenes[s.id], models[s.id],
                                    users.get(s.id), out, derive(seeds["present"], i))
                      for i, s in enumerate(manifest.scenarios) if scenes.get(s.id)}
    scenarios = [ScenarioResult(s.id, manifest.layout(s),
                                s.user_model.queries if s.user_model else (), dict(s.locations),
                                str(start_images[s.id].relative_to(out)),
                                users[s.id].result if s.id in users else None,
                                tuple(scenes[s.id]) if s.id in scenes else None,
                                conditions.get(s.id))
                 for s in manifest.scenarios]
    # 8. results.json and report.html.
    trained_here = manifest.policy is None  # of a policy from elsewhere, not known
    body = {"policy": {**policy, "train_seeds": len(train_layouts) if trained_here else None,
                       "held_out_seeds": len(held_out), **policy_record(training_log)},
            "world_models": {sid: m["entry"] for sid, m in models.items()},
            "scenarios": [s.to_dict() for s in scenarios]}
    results = write_results(out, manifest, timings, body)
    write_report(out / "report.html", f"xar: {manifest.name}",
                 minigrid_sections(manifest.env.name, body["policy"], timings, scenarios, out))
    new = policy["new_layouts"]
    summary = (f"success rate on {policy['n_layouts']} held-out env seeds: "
               f"{policy['success_rate']:.1%} (mean return {policy['mean_return']:.3f}); "
               f"greedy: {policy['greedy']['success_rate']:.1%}",
               "layouts never trained on: not known (trained elsewhere)" if new is None else
               f"on the {new['n_layouts']} of them whose layout was never trained on: "
               + (f"{new['success_rate']:.1%}, greedy {new['greedy']['success_rate']:.1%}"
                  if new["n_layouts"] else "none"))
    return RunResult(out, results, summary, tuple(scenarios))


# -- the steps, in the order the runner calls them ---------------------------------------------

def evaluate(manifest: MiniGridManifest, agent, train_layouts: list[MiniGridLayout],
             held_out: list[MiniGridLayout], seed: int) -> dict:
    """The policy on env seeds never trained on, sampling (as the agent acts) and greedily;
    and on those of them whose layout no training seed generates (``new_layouts``): a small
    env has few layouts (DoorKey-5x5 48), so a held-out seed often repeats a trained one. Of
    a policy trained elsewhere xar cannot know the layouts it saw: ``new_layouts`` is None.
    ``new_layouts.new_grids`` counts those whose grid alone is new (not only the start pose)."""
    record = success(manifest, agent, held_out, seed)
    if manifest.policy is not None:
        return {**record, "new_layouts": None}
    trained = sorted({l.env_seed for l in train_layouts})
    held_seeds = [l.env_seed for l in held_out]
    new_seeds = {}
    for pose in (True, False):
        seen = set(layout_signatures(manifest.env.name, trained, manifest.env.kwargs,
                                     pose).values())
        held = layout_signatures(manifest.env.name, held_seeds, manifest.env.kwargs, pose)
        new_seeds[pose] = {s for s in held_seeds if held[s] not in seen}
    new = [layout for layout in held_out if layout.env_seed in new_seeds[True]]
    record["new_layouts"] = {**(success(manifest, agent, new, seed) if new else
                                {"n_layouts": 0}), "new_grids": len(new_seeds[False])}
    return record


def success(manifest: MiniGridManifest, agent, layouts: list[MiniGridLayout], seed: int
            ) -> dict:
    """Success and mean return on ``layouts``, sampling (as the agent acts) and greedily."""
    sampled, greedy = (
        evaluate_policy(agent, lambda n: manifest.make_rollouts(layouts, n), layouts,
                        manifest.training.eval_episodes, seed, deterministic=deterministic)
        for deterministic in (False, True))
    return {"success_rate": sampled.success_rate, "mean_return": sampled.mean_return,
            "n_episodes": sampled.n_episodes, "n_layouts": sampled.n_layouts,
            "greedy": {"success_rate": greedy.success_rate, "mean_return": greedy.mean_return}}


def scenario_room(manifest: MiniGridManifest, scenario) -> MiniGridDynamics:
    """The scenario's layout as MiniGrid's dynamics: its env, restored and stepped."""
    return MiniGridDynamics(manifest.env.name, scenario.env_seed, agent=scenario.agent,
                            **manifest.env.kwargs)


def world_models(manifest: MiniGridManifest, agent, experience, room: MiniGridDynamics,
                 out: Path, seed: int) -> dict:
    """The layout's learned model (its training experience, topped up by exploration) and
    ideal one (breadth-first search through MiniGrid's ``step``), saved and compared."""
    layout = room_layout(room)
    recorder = ExperienceRecorder(manifest.make_env([layout]), experience)
    episodes = explore(recorder, agent, layout, manifest.world_model.min_transitions,
                       manifest.world_model.max_exploration_episodes, seed)
    learned = build_world_model(experience.get(layout.layout_id, {}),
                                state_label=room.state_label)
    try:
        ideal = enumerate_world_model(room, max_states=manifest.world_model.max_states,
                                      state_label=room.state_label)
    except ValueError:
        raise ManifestError(f"world_model.max_states: more than "
                            f"{manifest.world_model.max_states:,} states are reachable in "
                            f"{room.name} with env seed {room.seed}; raise it (a search takes "
                            "about 1 s per 10,000 states) or use a smaller env") from None
    entry = save_world_models(learned, ideal, out, layout.layout_id)
    entry["learned"]["exploration_episodes"] = episodes
    return {"learned": learned, "ideal": ideal, "entry": entry}


@dataclass(frozen=True)
class UserModel:
    """Stage 2 for one scenario: the typed result, and the room the estimate picked."""

    result: UserModelResult
    room: CandidateRoom


def user_model(manifest: MiniGridManifest, scenario, room: MiniGridDynamics, learned,
               seed: int) -> UserModel:
    """Which room with one object elsewhere the user holds (the manifest's method), and each
    method's guess beside it: CAV, posterior and AND-search."""
    spec, env = scenario.user_model, manifest.env
    queries = [parse_minigrid_query(text, room) for text in spec.queries]
    candidates = build_candidates(room, env.name, env.kwargs)
    estimate = estimate_minigrid_user_model(room, env.name, env.kwargs, queries,
                                            manifest.user_model, seed, learned,
                                            candidates=candidates)
    true = MovedObject(spec.true_room.object, spec.true_room.cell)

    def guess(index: int | None) -> MapEstimate:
        if index is None:
            return MapEstimate(None, False)
        found = estimate.candidates[index]
        return MapEstimate(found or RoomAsIs(), found == true)

    result = UserModelResult(true, estimate.method, FAMILY, len(candidates), tuple(queries),
                             {"cav": guess(estimate.cav), "posterior": guess(estimate.posterior),
                              "and_search": guess(estimate.and_search)})
    return UserModel(result, candidates[estimate.estimated])


def room_layout(room: MiniGridDynamics) -> MiniGridLayout:
    return MiniGridLayout(room.seed, room.agent)


def egocentric_view(room: MiniGridDynamics) -> EgocentricView:
    """The room as the policy sees it: MiniGrid's own 7 x 7 image of each state."""
    return EgocentricView(lambda state: room.observation(state)["image"])


def scenario_scenes(manifest: MiniGridManifest, agent, room: MiniGridDynamics,
                    view: EgocentricView, ideal, seed: int, log) -> list[Scene]:
    """Plan from the scenario's start and explain each step: importance exact on the ideal
    world model (and by Monte Carlo rollouts in the env when asked), SHAP over the view."""
    layout = room_layout(room)

    def make_room_env():
        return manifest.make_env([layout])

    start = room.start_states()[0]
    steps = plan(make_room_env, agent, start, seed)
    if steps is None:
        log(f"warning: the policy found no way to the goal from {list(start)} with env seed "
            f"{room.seed}; no scenes (train longer)")
        return []
    horizon = room.env.unwrapped.max_steps
    rewards = RewardModel(edge_reward=lambda data: float(data["reward"] > 0),
                          time_weight=lambda t: goal_reward(t, horizon), horizon=horizon)
    return explain_plan(steps, agent, view, ideal, room.action_names, rewards,
                        manifest.importance, seed,
                        monte_carlo=(lambda n: manifest.make_rollouts([layout], n), room))


def explain(scenario, room: MiniGridDynamics, view: EgocentricView, scenes: list[Scene],
            models: dict, user: UserModel | None, out: Path, seed: int
            ) -> dict[str, ConditionResult]:
    """Each condition's explanation of one scenario, in words and panels; the user's map is
    the room the estimate picked, seen as the agent would see it."""
    learned, ideal = (ModelView(models[kind], view.features, view.feature_names)
                      for kind in ("learned", "ideal"))
    user_view, moved = None, None
    if user is not None:
        seen = egocentric_view(user.room.dynamics)
        user_view = ModelView(user.room.world_model, seen.features, seen.feature_names)
        moved = moved_cells(room, user.room.moved)
    explanations = explain_scenario(scenes, room, learned, ideal, user_view, scenario.locations,
                                    out / "panels" / scenario.id, seed, moved)
    return {name: ConditionResult(choice, explanation.text,
                                  tuple(str(p.relative_to(out)) for p in explanation.panel_paths),
                                  explanation.crossed)
            for name, (explanation, choice) in explanations.items()}


def moved_cells(room: MiniGridDynamics, moved: MovedObject | None) -> list[tuple[str, tuple]]:
    """Where the user's map and the room differ, ``[believed, actual]``: the moved object's
    kind at the cell the user believes and at the cell it is at; nothing for the room as
    it is."""
    if moved is None:
        return []
    at_reset = {o.name: (o.type, o.cell) for o in tracked_objects(room.env)}
    at_reset |= {name: ("goal", cell) for name, cell in named_goals(room.env.unwrapped.grid)}
    kind, cell = at_reset[moved.name]
    return [(kind, tuple(moved.cell)), (kind, tuple(cell))]


def render_start(room: MiniGridDynamics, path: Path) -> Path:
    """A PNG of the scenario's first state, from MiniGrid's own renderer."""
    restore(room.env, room.start_states()[0])
    frame = Image.fromarray(room.env.unwrapped.get_frame(highlight=False))
    return write_atomic(path, lambda tmp: frame.save(tmp, format="PNG"))
