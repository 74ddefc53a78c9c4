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

import hashlib
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image
from tqdm import tqdm

from xar_pipeline import __version__
from xar_pipeline._files import write_atomic, write_json
from xar_pipeline.agents import evaluate_policy
from xar_pipeline.agents.evaluate import plan
from xar_pipeline.envs.keydoor import (
    ACTION_NAMES,
    KeyDoorDynamics,
    KeyDoorEnv,
    KeyDoorLayout,
    KeyDoorView,
    all_layouts,
    goal_reward,
    keydoor_spaces,
    state_label,
)
from xar_pipeline.errors import ManifestError, RunFolderError
from xar_pipeline.run import RunResult
from xar_pipeline.run.results import results_header, write_results
from xar_pipeline.run.seeds import Seeds, derive
from xar_pipeline.run.timer import Timings
from xar_pipeline.evaluation import evaluate_explanations
from xar_pipeline.evaluation.keydoor import study_scenario
from xar_pipeline.evaluation.tables import report_sections as evaluation_sections
from xar_pipeline.importance import RewardModel, explain_plan
from xar_pipeline.studies.keydoor.manifest import Manifest
from xar_pipeline.present import ModelView, explain_scenario
from xar_pipeline.studies.keydoor.report import keydoor_sections
from xar_pipeline.studies.keydoor.results import (
    ConditionResult,
    MapEstimate,
    ScenarioResult,
    UserModelResult,
)
from xar_pipeline.present.report import write_report
from xar_pipeline.types import Scene
from xar_pipeline.user_model import estimate_from_queries, parse_query
from xar_pipeline.world_model import (
    ExperienceRecorder,
    build_world_model,
    enumerate_world_model,
    explore,
    load_experience,
    merge_experience,
    save_experience,
    save_world_models,
)

if TYPE_CHECKING:
    from xar_pipeline.agents.ppo import PPOAgent

POLICY_FILE = "policy.zip"
EXPERIENCE_FILE = "experience.npz"
TRAINING_MARKER = "training.json"  # written last: its presence means training finished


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
    start_images = {sid: render_start(manifest, layout, out / "panels" / f"{sid}_start.png")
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
                       "held_out_layouts": len(held_out), "timesteps": training_log["timesteps"],
                       "checks": training_log["checks"], "path": POLICY_FILE},
            "world_models": models.entries, "scenarios": [s.to_dict() for s in scenarios],
            **({"evaluation": evaluation.to_dict()} if evaluation is not None else {})}
    header = results_header(manifest, timings)
    write_results(out, header, body)
    results = {**header, **body}
    write_report(out / "report.html", f"xar: {manifest.name}",
                 keydoor_sections(policy, timings, scenarios, out)
                 + (list(evaluation_sections(evaluation)) if evaluation is not None else []))
    summary = (f"success rate on {policy['n_layouts']} held-out layouts: "
               f"{policy['success_rate']:.1%} (mean return {policy['mean_return']:.3f}); "
               f"greedy: {policy['greedy']['success_rate']:.1%}",)
    return RunResult(out, results, summary)


# -- the steps, in the order the runner calls them ---------------------------------------------

@dataclass(frozen=True)
class RoomWorldModels:
    """Each scenario room's learned and ideal world model, by room id, and their results
    entries (sizes, coverage, differences, files)."""

    learned: dict
    ideal: dict
    entries: dict


def trained_agent(manifest: Manifest, train_layouts: list[KeyDoorLayout], out: Path,
                  seeds: Seeds, log):
    """The agent, its experience and its training log: the finished training in ``out`` when
    it has the same settings, else a new one (saved, its marker written last)."""
    fingerprint = training_fingerprint(manifest, train_layouts)
    reused = load_finished_training(out, fingerprint, manifest)
    if reused is not None:
        log(f"reusing the finished training in {out / TRAINING_MARKER}")
        return reused
    # A marker of another training must not outlive this one, whatever stops it.
    (out / TRAINING_MARKER).unlink(missing_ok=True)
    agent, experience, training_log = train(manifest, train_layouts, seeds["train"],
                                            seeds["check"])
    agent.save(out / POLICY_FILE)
    save_experience(experience, out / EXPERIENCE_FILE)
    write_json(out / TRAINING_MARKER, {"fingerprint": fingerprint, **training_log})
    return agent, experience, training_log


def evaluate(manifest: Manifest, agent: PPOAgent, held_out: list[KeyDoorLayout], seed: int
             ) -> dict:
    """The policy on layouts never trained on: as the agent acts (sampling, the paper's
    probabilistic policy, which every later stage uses) and greedily."""
    sampled, greedy = (
        evaluate_policy(agent, lambda: make_env(manifest, held_out), held_out,
                        manifest.training.eval_episodes, seed, deterministic=deterministic)
        for deterministic in (False, True))
    return {"success_rate": sampled.success_rate, "mean_return": sampled.mean_return,
            "n_episodes": sampled.n_episodes, "n_layouts": sampled.n_layouts,
            "greedy": {"success_rate": greedy.success_rate, "mean_return": greedy.mean_return}}


def room_world_models(manifest: Manifest, agent: PPOAgent, experience, rooms: dict, out: Path,
                      seed: int) -> RoomWorldModels:
    """Each room's learned model (its training experience, topped up by exploration) and
    ideal one (breadth-first search), saved and compared."""
    recorder = ExperienceRecorder(make_env(manifest, list(rooms.values())), experience)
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
        room = manifest.layout(scenario).room
        user = user_models.get(scenario.id)
        user_room = user.estimate.room if user else None
        explanations = explain_scenario(
            scenes[scenario.id], room, model_view(models.learned[room.layout_id], room),
            model_view(models.ideal[room.layout_id], room),
            None if user_room is None else model_view(
                enumerate_world_model(KeyDoorDynamics(user_room)), user_room),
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
    studies = [study_scenario(scenario, model_view(models.learned[scenario.room.layout_id],
                                                   scenario.room))
               for scenario in scenarios]
    return evaluate_explanations([s for s in studies if s is not None], manifest.evaluation,
                                 seed)


def split_layouts(manifest: Manifest, forced_train: dict[str, KeyDoorLayout], seed: int
                  ) -> tuple[list[KeyDoorLayout], list[KeyDoorLayout]]:
    """A seeded random split of the env's rooms into training and held-out ones; scenario
    rooms (``forced_train``) are never held out."""
    others = [l for l in all_layouts(manifest.env.size, manifest.env.n_keys)
              if l.layout_id not in forced_train]
    order = np.random.default_rng(seed).permutation(len(others))
    n_held = max(1, round(manifest.env.holdout_fraction * len(others)))
    held_ids = {others[i].layout_id for i in order[:n_held]}
    held_out = [l for l in others if l.layout_id in held_ids]
    train_layouts = [l for l in others if l.layout_id not in held_ids]
    train_layouts += list(forced_train.values())
    if not held_out or not train_layouts:
        raise ManifestError(f"env: a {manifest.env.size}x{manifest.env.size} room with "
                            f"{manifest.env.n_keys} key(s) has {len(others)} layouts besides the "
                            "scenarios'; at least 2 are needed to train on some and hold one out")
    return train_layouts, held_out


def make_env(manifest: Manifest, layouts: list[KeyDoorLayout]) -> KeyDoorEnv:
    return KeyDoorEnv(size=manifest.env.size, layouts=layouts,
                      observation=manifest.env.observation, max_steps=manifest.env.max_steps)


def training_fingerprint(manifest: Manifest, train_layouts: list[KeyDoorLayout]) -> str:
    """What a finished training depends on; a rerun with the same fingerprint reuses it."""
    training = {k: v for k, v in manifest.to_dict()["training"].items() if k != "eval_episodes"}
    settings = {"xar_version": __version__, "env": manifest.to_dict()["env"],
                "training": training, "seed": manifest.seed,
                "layouts": [l.layout_id for l in train_layouts]}
    return hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()


def load_finished_training(out: Path, fingerprint: str, manifest: Manifest):
    marker = out / TRAINING_MARKER
    if not marker.is_file():
        return None
    try:
        log = json.loads(marker.read_text())
        if log["fingerprint"] != fingerprint:
            return None
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError):
        raise RunFolderError(f"{marker}: not a training marker written by xar; delete it to "
                             "train again") from None
    for name in (POLICY_FILE, EXPERIENCE_FILE):
        if not (out / name).is_file():
            raise RunFolderError(f"{out / name}: missing although {marker} says training "
                                 "finished; delete the marker to train again")
    return load_policy(manifest, out / POLICY_FILE), load_experience(out / EXPERIENCE_FILE), log


def load_policy(manifest: Manifest, path: Path) -> PPOAgent:
    """The saved policy of a training with the manifest's settings (its spaces are the env's)."""
    from xar_pipeline.agents.ppo import PPOAgent  # torch: only key/door runs load it

    return PPOAgent.load(path, *keydoor_spaces(manifest.env.size, manifest.env.observation))


def train(manifest: Manifest, train_layouts: list[KeyDoorLayout], seed: int, check_seed: int):
    """Train PPO on ``train_layouts`` until it succeeds often enough there, or the budget ends.

    Returns the agent, the experience recorded in every env copy, and a log of the checks.
    """
    cfg = manifest.training
    recorders: list[ExperienceRecorder] = []

    def make_recorded_env(_: int) -> ExperienceRecorder:
        recorders.append(ExperienceRecorder(make_env(manifest, train_layouts)))
        return recorders[-1]

    from xar_pipeline.agents.ppo import PPOAgent, make_vec_env  # torch: key/door runs only

    agent = PPOAgent.create(make_vec_env(make_recorded_env, cfg.n_envs, seed), cfg, seed)
    checks, started, seconds_checking = [], time.perf_counter(), 0.0

    def on_step(timesteps: int) -> bool:
        """Advance the bar; every ``check_every`` steps, check and maybe stop."""
        nonlocal seconds_checking
        bar.update(timesteps - bar.n)
        if timesteps < (len(checks) + 1) * cfg.check_every:
            return True
        check_started = time.perf_counter()
        # Greedy: a sampling policy reaches the goal long before it goes there directly.
        check = evaluate_policy(agent, lambda: make_env(manifest, train_layouts),
                                train_layouts, cfg.check_episodes, check_seed)
        seconds_checking += time.perf_counter() - check_started
        checks.append({"timesteps": timesteps, "success_rate": check.success_rate})
        bar.set_postfix(success=f"{check.success_rate:.2f}")
        return check.success_rate < cfg.stop_at_success

    with tqdm(total=cfg.total_timesteps, desc="train PPO", unit="step", file=sys.stderr,
              disable=None, mininterval=1.0) as bar:
        agent.learn(cfg.total_timesteps, on_step)
    log = {"timesteps": agent.timesteps, "checks": checks,
           "seconds": time.perf_counter() - started, "seconds_checking": seconds_checking}
    return agent, merge_experience(r.experience for r in recorders), log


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
    Carlo rollouts in the real env when the manifest asks for them. A policy that finds no
    way to the goal has no scenes (and the log says so).
    """
    room = layout.room

    def make_room_env() -> KeyDoorEnv:
        return make_env(manifest, [room])

    start = layout.start_states()[0]
    steps = plan(make_room_env, agent, start, seed)
    if steps is None:
        log(f"warning: the policy found no way to the goal from {list(start)} in room "
            f"{room.layout_id}; no scenes (train longer)")
        return []
    return explain_plan(steps, agent, KeyDoorView(room), world_model, ACTION_NAMES,
                        scenario_rewards(make_room_env()), manifest.importance, seed,
                        monte_carlo=(make_room_env, KeyDoorDynamics(room)))


def model_view(graph, room: KeyDoorLayout) -> ModelView:
    """A world model of ``room`` with its states seen as the agent sees them in that room."""
    view = KeyDoorView(room)
    return ModelView(graph, view.features, view.feature_names)


def scenario_rewards(env: KeyDoorEnv) -> RewardModel:
    """The key/door reward on world-model edges: 1 - 0.9 t / max_steps on reaching the goal."""
    return RewardModel(edge_reward=lambda data: float(data["terminated"]),
                       time_weight=lambda t: goal_reward(t, env.max_steps),
                       horizon=env.max_steps)


def render_start(manifest: Manifest, layout: KeyDoorLayout, path: Path) -> Path:
    """A PNG of the scenario's first state, from MiniGrid's own renderer."""
    env = KeyDoorEnv(size=manifest.env.size, layouts=[layout], render_mode="rgb_array")
    env.reset(seed=0)
    frame = Image.fromarray(env.get_frame(highlight=False))
    return write_atomic(path, lambda tmp: frame.save(tmp, format="PNG"))
