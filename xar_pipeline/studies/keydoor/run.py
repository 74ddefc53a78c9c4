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
    keydoor_spaces,
    state_label,
)
from xar_pipeline.errors import ManifestError, RunFolderError
from xar_pipeline.run import RunResult, versions
from xar_pipeline.evaluation import evaluate_explanations
from xar_pipeline.evaluation.keydoor import study_scenario
from xar_pipeline.evaluation.tables import report_sections as evaluation_sections
from xar_pipeline.importance import RewardModel, explain_plan
from xar_pipeline.studies.keydoor.manifest import Manifest
from xar_pipeline.present import ModelView, explain_scenario
from xar_pipeline.studies.keydoor.report import keydoor_sections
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


def run_keydoor(manifest: Manifest, out: Path, log=print) -> RunResult:
    """The key/door study: every stage of seed 001, into the run folder ``out``."""
    (train_seed, check_seed, eval_seed, explore_seed, importance_seed, user_model_seed,
     present_seed, observer_seed) = (int(s.generate_state(1)[0])
                                     for s in np.random.SeedSequence(manifest.seed).spawn(8))
    timings: dict[str, float] = {}

    # 1. Layouts: scenario rooms are always trained on (their learned world models come from
    #    that experience); a fixed share of the others is held out for evaluation.
    scenario_layouts = {s.id: manifest.layout(s) for s in manifest.scenarios}
    locations = {s.id: s.locations for s in manifest.scenarios}
    query_texts = {s.id: s.user_model.queries if s.user_model else () for s in manifest.scenarios}
    scenario_rooms = {l.room.layout_id: l.room for l in scenario_layouts.values()}
    train_layouts, held_out = split_layouts(manifest, scenario_rooms, manifest.seed)

    # 2. Training, or the finished training already in the run folder.
    fingerprint = training_fingerprint(manifest, train_layouts)
    reused = load_finished_training(out, fingerprint, manifest)
    if reused is not None:
        agent, experience, training_log = reused
        log(f"reusing the finished training in {out / TRAINING_MARKER}")
    else:
        # A marker of another training must not outlive this one, whatever stops it.
        (out / TRAINING_MARKER).unlink(missing_ok=True)
        agent, experience, training_log = train(manifest, train_layouts, train_seed, check_seed)
        agent.save(out / POLICY_FILE)
        save_experience(experience, out / EXPERIENCE_FILE)
        write_json(out / TRAINING_MARKER, {"fingerprint": fingerprint, **training_log})
    timings["train"] = training_log["seconds"]

    # 3. Evaluation on layouts never trained on: the policy as the agent acts (sampling, the
    #    paper's probabilistic policy, which every later stage uses) and its greedy version.
    started = time.perf_counter()
    policy_eval, greedy = (
        evaluate_policy(agent, lambda: make_env(manifest, held_out), held_out,
                        manifest.training.eval_episodes, eval_seed, deterministic=deterministic)
        for deterministic in (False, True))
    timings["evaluate"] = time.perf_counter() - started

    # 4. World models of each scenario room: learned and ideal, saved and compared.
    started = time.perf_counter()
    recorder = ExperienceRecorder(make_env(manifest, list(scenario_rooms.values())), experience)
    world_models, learned_models, ideal_models = {}, {}, {}
    for room_id, room in sorted(scenario_rooms.items()):
        episodes = explore(recorder, agent, room, manifest.world_model.min_transitions,
                           manifest.world_model.max_exploration_episodes, explore_seed)
        learned = learned_models[room_id] = build_world_model(experience.get(room_id, {}),
                                                              state_label=state_label)
        ideal = ideal_models[room_id] = enumerate_world_model(KeyDoorDynamics(room),
                                                              state_label=state_label)
        world_models[room_id] = save_world_models(learned, ideal, out, room_id)
        world_models[room_id]["learned"]["exploration_episodes"] = episodes
    timings["world_models"] = time.perf_counter() - started

    # 5. The user's world model, for scenarios with queries: Graph2Vec + CAV, and AND-search.
    started = time.perf_counter()
    user_models = {s.id: user_model_result(manifest, s, learned_models, user_model_seed)
                   for s in manifest.scenarios if s.user_model is not None}
    timings["user_model"] = time.perf_counter() - started

    # 6. Importance: the scenes of the agent's plan from each scenario's query state to the
    #    goal, with their action concepts, importance and the 2021 baseline.
    started = time.perf_counter()
    scenes = {sid: scenario_scenes(manifest, agent, layout,
                                   ideal_models[layout.room.layout_id], importance_seed, log)
              for sid, layout in scenario_layouts.items()} if manifest.importance else {}
    timings["importance"] = time.perf_counter() - started

    # The start of every scenario, rendered headless: what the room looks like.
    start_images = {sid: render_start(manifest, layout, out / "panels" / f"{sid}_start.png")
                    for sid, layout in scenario_layouts.items()}

    # 7. The six conditions' explanations of each scenario, in words and panels.
    started = time.perf_counter()
    conditions = {}
    present_seeds = {s.id: int(child.generate_state(1)[0]) for s, child in zip(
        manifest.scenarios, np.random.SeedSequence(present_seed).spawn(len(manifest.scenarios)))}
    for scenario in manifest.scenarios:
        if not scenes.get(scenario.id):
            continue
        room = scenario_layouts[scenario.id].room
        user_room = (KeyDoorLayout.from_dict(user_models[scenario.id]["estimated"])
                     if scenario.id in user_models else None)
        explanations = explain_scenario(
            scenes[scenario.id], room, model_view(learned_models[room.layout_id], room),
            model_view(ideal_models[room.layout_id], room),
            None if user_room is None else model_view(
                enumerate_world_model(KeyDoorDynamics(user_room)), user_room),
            scenario.locations, out / "panels" / scenario.id, present_seeds[scenario.id])
        conditions[scenario.id] = {
            name: {**choice.to_dict(), "text": explanation.text,
                   "panels": [str(p.relative_to(out)) for p in explanation.panel_paths],
                   "crossed": [list(cell) for cell in explanation.crossed]}
            for name, (explanation, choice) in explanations.items()}
    timings["present"] = time.perf_counter() - started

    scenario_results = [
        {"id": sid, "layout_id": layout.room.layout_id, "layout": layout.to_dict(),
         "query": list(query_texts[sid]), "target": "the goal",
         "locations": {k: list(v) for k, v in locations[sid].items()},
         "start_image": str(start_images[sid].relative_to(out)),
         **({"user_model": user_models[sid]} if sid in user_models else {}),
         **({"scenes": [scene.to_dict() for scene in scenes[sid]]} if sid in scenes else {}),
         **({"conditions": conditions[sid]} if sid in conditions else {})}
        for sid, layout in scenario_layouts.items()]

    # 8. Simulated observers: which map is the robot's, after each condition's explanation?
    evaluation = None
    if manifest.evaluation is not None:
        started = time.perf_counter()
        studies = [study_scenario(entry, model_view(learned_models[entry["layout_id"]],
                                                    scenario_layouts[entry["id"]].room))
                   for entry in scenario_results]
        evaluation = evaluate_explanations([s for s in studies if s is not None],
                                           manifest.evaluation, observer_seed)
        timings["evaluation"] = time.perf_counter() - started

    # 9. results.json, in the keys of the run-folder contract, and report.html.
    results = {
        "xar_version": __version__,
        "seed": manifest.seed,
        "manifest": manifest.to_dict(),
        "versions": versions(),
        "timings": timings,
        "policy": {
            "success_rate": policy_eval.success_rate,
            "mean_return": policy_eval.mean_return,
            "n_episodes": policy_eval.n_episodes,
            "n_layouts": policy_eval.n_layouts,
            "greedy": {"success_rate": greedy.success_rate, "mean_return": greedy.mean_return},
            "train_layouts": len(train_layouts),
            "held_out_layouts": len(held_out),
            "timesteps": training_log["timesteps"],
            "checks": training_log["checks"],
            "path": POLICY_FILE,
        },
        "world_models": world_models,
        "scenarios": scenario_results,
        **({"evaluation": evaluation.to_dict()} if evaluation is not None else {}),
    }
    write_json(out / "results.json", results)
    sections = keydoor_sections(results, out)
    if evaluation is not None:
        sections += list(evaluation_sections(evaluation))
    write_report(out / "report.html", f"xar: {manifest.name}", sections)
    summary = (f"success rate on {policy_eval.n_layouts} held-out layouts: "
               f"{policy_eval.success_rate:.1%} (mean return {policy_eval.mean_return:.3f}); "
               f"greedy: {greedy.success_rate:.1%}",)
    return RunResult(out, results, summary)


# -- the steps, in the order the runner calls them ---------------------------------------------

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


def user_model_result(manifest: Manifest, scenario, learned_models: dict, seed: int) -> dict:
    """Stage 2 for one scenario: which candidate room the user holds, by the manifest's method
    (``estimated``), and by each method beside it: CAV, posterior and AND-search."""
    layout, spec = manifest.layout(scenario), scenario.user_model
    room = layout.room
    queries = [parse_query(text, room) for text in spec.queries]
    estimate = estimate_from_queries(room, learned_models[room.layout_id], spec.family, queries,
                                     manifest.user_model, seed)
    true = KeyDoorLayout(room.size, spec.true_layout.keys, spec.true_layout.door)

    def describe(index):
        return None if index is None else estimate.candidates[index].room.to_dict()

    def is_true(index):
        return index is not None and estimate.candidates[index].room == true

    def result(index):
        return {"estimated": describe(index), "correct": is_true(index)}

    return {"estimated": describe(estimate.estimated), "true": true.to_dict(),
            "correct": is_true(estimate.estimated), "method": estimate.method,
            "family": spec.family, "n_candidates": len(estimate.candidates),
            "queries": [q.to_dict() for q in queries],
            "cav": result(estimate.cav), "posterior": result(estimate.posterior),
            "and_search": result(estimate.and_search)}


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
                       time_weight=lambda t: 1.0 - 0.9 * t / env.max_steps,
                       horizon=env.max_steps)


def render_start(manifest: Manifest, layout: KeyDoorLayout, path: Path) -> Path:
    """A PNG of the scenario's first state, from MiniGrid's own renderer."""
    env = KeyDoorEnv(size=manifest.env.size, layouts=[layout], render_mode="rgb_array")
    env.reset(seed=0)
    frame = Image.fromarray(env.get_frame(highlight=False))
    return write_atomic(path, lambda tmp: frame.save(tmp, format="PNG"))
