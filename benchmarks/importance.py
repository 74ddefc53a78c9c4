"""Seconds for the exact importance of every concept of one plan against Monte Carlo
(a ratio), and kernel SHAP seconds per state.

    make demo   # once: trains the policy this uses (runs/default/policy.zip)
    .venv/bin/python benchmarks/importance.py [--run runs/default] [--rollouts 100 1000]

Uses the first scenario of the run's manifest: its plan from the query state, its concepts,
and the room's ideal world model. "Equal accuracy": the exact value has no sampling error, so
the Monte Carlo figures come with the mean half-width of their 95% interval.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from xar_pipeline.agents.evaluate import plan
from xar_pipeline.envs.keydoor import ACTION_NAMES, KeyDoorDynamics
from xar_pipeline.views.keydoor import KeyDoorView
from xar_pipeline.importance import concept_realizer, explain_plan
from xar_pipeline.importance.ate import (
    MarkovChainModel,
    blocked_actions,
    concept_importance,
    exact_expected_reward,
    monte_carlo_expected_reward,
)
from xar_pipeline.importance.concepts import shap_importance
from xar_pipeline.run import parse_manifest
from xar_pipeline.run.registry import world_of
from xar_pipeline.run.training import load_policy
from xar_pipeline.world_model import enumerate_world_model


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--run", default="runs/default")
    parser.add_argument("--rollouts", type=int, nargs="+", default=[100, 1000])
    args = parser.parse_args()
    torch.set_num_threads(1)
    run = Path(args.run)
    manifest = parse_manifest(json.loads((run / "results.json").read_text())["manifest"])
    world = world_of(manifest)
    agent = load_policy(world, run / "policy.zip")
    layout = world.scenario_layout(manifest.scenarios[0])
    room = world.room(layout)
    view, dynamics = KeyDoorView(room), KeyDoorDynamics(room)
    world_model = enumerate_world_model(dynamics)
    rewards = world.rewards(room)
    start = world.start_state(layout)
    steps = plan(lambda: world.make_env([room]), agent, start, seed=0)
    config = manifest.importance
    scenes = explain_plan(steps, agent, view, world_model, ACTION_NAMES, rewards,
                          type(config)(**{**config.__dict__, "monte_carlo_rollouts": 0}), 0)
    concepts = [s.concept for s in scenes if s.concept.changes]

    # What explain_plan does for the exact importance of every concept of the plan.
    started = time.perf_counter()
    model = MarkovChainModel.from_world_model(world_model, ACTION_NAMES, rewards.edge_reward)
    features = view.features(model.states)
    probs = agent.action_probs(view.observations(features))
    allowed = exact_expected_reward(model, probs, start, rewards.horizon, rewards.time_weight)
    exact = [concept_importance(model, probs, start, rewards.horizon, rewards.time_weight,
                                blocked_actions(model, *c.endpoints(features, view.feature_names)),
                                allowed_reward=allowed) for c in concepts]
    exact_seconds = time.perf_counter() - started
    print(f"plan of {len(steps)} steps, {len(concepts)} non-empty concepts, "
          f"{world_model.number_of_nodes()} states in the world model")
    print(f"exact importance of every concept      {exact_seconds:8.3f} s")

    for n in args.rollouts:
        started = time.perf_counter()
        errors, widths = [], []
        make = lambda n: world.make_rollouts([room], n)  # noqa: E731
        allowed = monte_carlo_expected_reward(make, agent, dynamics, start, 1, n, 1)
        for concept, value in zip(concepts, exact):
            blocked = monte_carlo_expected_reward(make, agent, dynamics, start, 1, n, 2,
                                                  concept_realizer(concept, view))
            estimate = allowed.mean - blocked.mean
            errors.append(abs(estimate - value))
            widths.append(np.hypot(allowed.high - allowed.mean, blocked.high - blocked.mean))
        seconds = time.perf_counter() - started
        print(f"Monte Carlo, {n:5d} rollouts per estimate  {seconds:8.3f} s   "
              f"{seconds / exact_seconds:7.1f}x exact   mean |MC - exact| {np.mean(errors):.4f}, "
              f"mean 95% half-width {np.mean(widths):.4f}")

    states = view.features([t.state for t in steps])
    actions = [ACTION_NAMES.index(t.action) for t in steps]
    nodes = sorted(world_model.nodes)
    rng = np.random.default_rng(0)
    background = view.features([nodes[i] for i in rng.choice(len(nodes), config.background,
                                                               replace=False)])
    started = time.perf_counter()
    shap_importance(lambda x: agent.action_probs(view.observations(x)), background, states,
                    actions)
    per_state = (time.perf_counter() - started) / len(states)
    print(f"kernel SHAP, all {2 ** states.shape[1]} coalitions, background {config.background}: "
          f"{per_state:.3f} s per state")


if __name__ == "__main__":
    main()
