"""The key/door study of seed 001 (``env.id: keydoor``): the stages in order, top to bottom.

1. split the room's layouts into training and held-out ones, and the held-out ones in two:
   half check training, half evaluate it;
2. train PPO on the training layouts, recording every transition it experiences, until it is
   good on them and on the check layouts (skipped when the run folder already holds a
   finished training of the same settings);
3. evaluate the policy on the other held-out layouts (sampling its actions, as the agent
   acts, and greedily);
4. the scenario pipeline (:mod:`xar_pipeline.scenario`) for every scenario: world models,
   the user's map, the plan's scenes with their concepts and importance, the six conditions;
5. with an ``evaluation`` section, simulated observers answer the paper's question 1 for
   every condition (which of the maps is the robot's?);
6. write ``results.json`` and ``report.html``.

The room itself (its rooms, env, view, user maps, panels and words) is
:class:`~xar_pipeline.studies.keydoor.world.KeyDoorWorld`.
"""

from __future__ import annotations

from pathlib import Path

from xar_pipeline.present.report import paragraph
from xar_pipeline.run import RunResult
from xar_pipeline.run.results import write_results
from xar_pipeline.run.seeds import Seeds
from xar_pipeline.run.timer import Timings
from xar_pipeline.run.training import policy_record, run_layouts, trained_agent
from xar_pipeline.scenario import explain_scenarios, not_learned, policy_success
from xar_pipeline.scenario.observe import observe
from xar_pipeline.scenario.report import write_scenario_report
from xar_pipeline.studies.keydoor.manifest import Manifest
from xar_pipeline.studies.keydoor.world import KeyDoorWorld

#: the study's seeds, each derived from the manifest's root seed (run/seeds.py), in this order
SEEDS = ("train", "check", "evaluate", "explore", "importance", "user_model", "present",
         "observers", "hold_back")


def run_keydoor(manifest: Manifest, out: Path, log=print) -> RunResult:
    """The key/door study: every stage of seed 001, into the run folder ``out``."""
    world, seeds, timings = KeyDoorWorld(manifest), Seeds(manifest.seed, SEEDS), Timings()
    # 1. Layouts: scenario rooms are always trained on; a fixed share of the others is held out,
    #    half of them to check training by, half to evaluate it on.
    train_layouts, check_layouts, held_out = run_layouts(world, manifest, seeds)
    # 2. Training, or the finished training already in the run folder.
    agent, experience, training_log = trained_agent(world, manifest, train_layouts,
                                                    check_layouts, out, seeds, log)
    timings["train"] = training_log["seconds"]
    # 3. Evaluation on layouts never trained on.
    with timings.stage("evaluate"):
        policy = policy_success(world, agent, held_out, manifest.training.eval_episodes,
                                seeds["evaluate"])
    # 4. World models, user models, importance and the six conditions of every scenario.
    caveat = not_learned(policy)  # every sentence says so, of an agent that did not learn
    scenarios, models = explain_scenarios(world, manifest, agent, experience, out, seeds,
                                          timings, log, caveat)
    # 5. Simulated observers: which map is the robot's, after each condition's explanation?
    evaluation = observe(world, manifest.evaluation, scenarios, models, seeds, timings)
    # 6. results.json, in the keys of the run-folder contract, and report.html.
    body = {"policy": {**policy, "train_layouts": len(train_layouts),
                       "check_layouts": len(check_layouts) if manifest.policy is None else None,
                       "held_out_layouts": len(held_out),
                       **policy_record(training_log)},
            "world_models": models.entries, "scenarios": [s.to_dict() for s in scenarios],
            **({"evaluation": evaluation.to_dict()} if evaluation is not None else {})}
    results = write_results(out, manifest, timings, body)
    overview = (paragraph(f"Policy on {policy['n_layouts']} held-out rooms ({policy['n_episodes']} "
                          f"episodes): success {policy['success_rate']:.1%} sampling its "
                          f"actions, {policy['greedy']['success_rate']:.1%} greedy; mean return "
                          f"{policy['mean_return']:.3f}."),)
    write_scenario_report(out, manifest.name, overview, timings, scenarios, evaluation,
                          "Panels show only what a scene is about; tinted cells are where "
                          "that change is possible in the robot's learned world model; a red "
                          "cross marks a key or door that the user's map has and the robot's "
                          "model of the room does not.", caveat)
    summary = (f"success rate on {policy['n_layouts']} held-out layouts: "
               f"{policy['success_rate']:.1%} (mean return {policy['mean_return']:.3f}); "
               f"greedy: {policy['greedy']['success_rate']:.1%}",)
    return RunResult(out, results, summary, tuple(scenarios), caveat)
