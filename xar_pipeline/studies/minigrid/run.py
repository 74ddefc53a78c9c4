"""The MiniGrid study (``env.id: minigrid``): the key/door study's stages on any registered
MiniGrid env, seen through the agent's egocentric 7 x 7 view. Top to bottom:

1. the env seeds trained on (0 .. ``train_seeds`` - 1, and the scenarios') and those held out,
   half of them to check training by, half to evaluate it on;
2. train PPO on the training seeds (after the ``env.curriculum``'s easier envs, if any),
   recording every transition it experiences, until it is good on them and on the check
   seeds (skipped when the run folder holds a finished training of the same settings), or
   load the manifest's ``policy`` trained elsewhere;
3. evaluate the policy on the other held-out seeds (sampling, and greedily), on those of
   them whose layout no training seed generates, and on those whose grid none generates;
4. the scenario pipeline (:mod:`xar_pipeline.scenario`) for every scenario: world models
   (the ideal one by breadth-first search through MiniGrid's own ``step``), the room with
   one object elsewhere the user holds, the plan's scenes (kernel SHAP over the view's 49
   cells) with their importance, the six conditions;
5. with an ``evaluation`` section, simulated observers answer question 1 for every condition;
6. write ``results.json`` and ``report.html``.

The env itself (its layouts, view, user maps, panels and words) is
:class:`~xar_pipeline.studies.minigrid.world.MiniGridWorld`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

from xar_pipeline.envs.minigrid_world import MiniGridLayout, layout_signatures
from xar_pipeline.present.report import paragraph
from xar_pipeline.run import RunResult
from xar_pipeline.run.results import write_results
from xar_pipeline.run.seeds import Seeds
from xar_pipeline.run.timer import Timings
from xar_pipeline.run.training import (
    curriculum_stop,
    policy_record,
    run_layouts,
    trained_agent,
)
from xar_pipeline.scenario import explain_scenarios, not_learned, policy_success
from xar_pipeline.scenario.observe import observe
from xar_pipeline.scenario.report import write_scenario_report
from xar_pipeline.studies.minigrid.manifest import MiniGridManifest
from xar_pipeline.studies.minigrid.world import MiniGridWorld

#: the study's seeds, each derived from the manifest's root seed (run/seeds.py), in this order
SEEDS = ("train", "check", "evaluate", "explore", "importance", "present", "user_model",
         "observers", "hold_back")
PANELS_NOTE = ("Panels show the room's walls and lava and, of its objects, only those the "
               "scene is about; tinted cells are where that change is possible in the robot's "
               "learned world model.")


def run_minigrid(manifest: MiniGridManifest, out: Path, log=print) -> RunResult:
    """The MiniGrid study: every stage, into the run folder ``out``."""
    world, seeds, timings = MiniGridWorld(manifest), Seeds(manifest.seed, SEEDS), Timings()
    # 1. Env seeds: trained on, and held out (half to check training by, half to evaluate).
    train_layouts, check_layouts, held_out = run_layouts(world, manifest, seeds)
    # 2. Training, the finished training already in the run folder, or the manifest's policy.
    agent, experience, training_log = trained_agent(world, manifest, train_layouts,
                                                    check_layouts, out, seeds, log)
    timings["train"] = training_log["seconds"]
    # 3. Evaluation on env seeds never trained on.
    with timings.stage("evaluate"):
        policy = evaluate(world, agent, train_layouts, held_out, seeds["evaluate"])
    # 4. World models, user models, importance and the six conditions of every scenario.
    caveat = not_learned(policy)  # every sentence says so, of an agent that did not learn
    scenarios, models = explain_scenarios(world, manifest, agent, experience, out, seeds,
                                          timings, log, caveat)
    # 5. Simulated observers: which map is the robot's, after each condition's explanation?
    evaluation = observe(world, manifest.evaluation, scenarios, models, seeds, timings)
    # 6. results.json and report.html.
    trained_here = manifest.policy is None  # of a policy from elsewhere, not known
    body = {"policy": {**policy, "train_seeds": len(train_layouts) if trained_here else None,
                       "check_seeds": len(check_layouts) if trained_here else None,
                       "held_out_seeds": len(held_out),
                       **policy_record(training_log)},
            "world_models": models.entries, "scenarios": [s.to_dict() for s in scenarios],
            **({"evaluation": evaluation.to_dict()} if evaluation is not None else {})}
    results = write_results(out, manifest, timings, body)
    write_scenario_report(out, manifest.name, overview(manifest.env.name, body["policy"]),
                          timings, scenarios, evaluation, PANELS_NOTE, caveat)
    summary = (f"success rate on {policy['n_layouts']} held-out env seeds: "
               f"{policy['success_rate']:.1%} (mean return {policy['mean_return']:.3f}); "
               f"greedy: {policy['greedy']['success_rate']:.1%}",
               *new_layouts_summary(policy["new_layouts"]))
    return RunResult(out, results, summary, tuple(scenarios), caveat)


def evaluate(world: MiniGridWorld, agent, train_layouts: list[MiniGridLayout],
             held_out: list[MiniGridLayout], seed: int) -> dict:
    """The policy on env seeds never trained on, sampling (as the agent acts) and greedily;
    on those of them whose layout (grid and start pose) no training seed generates
    (``new_layouts``): a small env has few layouts (DoorKey-5x5 48), so a held-out seed often
    repeats a trained one; and on those whose grid alone is new (``new_layouts.new_grids``:
    a room the agent has never been in, wherever it starts). Of a policy trained elsewhere xar
    cannot know the layouts it saw: ``new_layouts`` is None."""
    manifest = world.manifest
    episodes = manifest.training.eval_episodes
    record = policy_success(world, agent, held_out, episodes, seed)
    if manifest.policy is not None:
        return {**record, "new_layouts": None}
    trained = sorted({l.env_seed for l in train_layouts})
    held_seeds = [l.env_seed for l in held_out]
    new = {}
    for pose in (True, False):
        seen = set(layout_signatures(manifest.env.name, trained, manifest.env.kwargs,
                                     pose).values())
        held = layout_signatures(manifest.env.name, held_seeds, manifest.env.kwargs, pose)
        layouts = [l for l in held_out if held[l.env_seed] not in seen]
        new[pose] = (record if len(layouts) == len(held_out) else  # the same episodes again
                     policy_success(world, agent, layouts, episodes, seed) if layouts else
                     {"n_layouts": 0})
    return {**record, "new_layouts": {**new[True], "new_grids": new[False]}}


def new_layouts_summary(new: Mapping | None) -> tuple[str, ...]:
    """The terminal's lines on held-out seeds whose layout, or grid, was never trained on."""
    if new is None:
        return ("layouts never trained on: not known (trained elsewhere)",)
    return (f"on the {new['n_layouts']} of them whose layout was never trained on: "
            f"{success_words(new)}",
            f"on the {new['new_grids']['n_layouts']} whose grid was never trained on: "
            f"{success_words(new['new_grids'])}")


def success_words(record: Mapping) -> str:
    """A success record (:func:`~xar_pipeline.scenario.policy_success`) in a few words:
    ``"100.0%, greedy 94.7%"``, or ``"none"`` for one of no layouts."""
    return (f"{record['success_rate']:.1%}, greedy {record['greedy']['success_rate']:.1%}"
            if record["n_layouts"] else "none")


def overview(env_name: str, policy: Mapping) -> list[str]:
    """The report's first paragraphs: the env, where the policy came from, how it does."""
    stages = "; ".join(f"{s['env']} until {s['timesteps']:,} steps"
                       for s in policy.get("curriculum", []))
    stopped = None if "source" in policy else curriculum_stop(policy)
    where = ("trained elsewhere, " + policy["source"]["path"] if "source" in policy
             else f"trained here for {policy['timesteps']:,} steps on {policy['train_seeds']:,} "
                  "env seeds" + (f", first in a curriculum of {stages}" if stages else "")
                  + (f"; {stopped}" if stopped else ""))
    return [paragraph(f"{env_name}, seen through the agent's egocentric 7 x 7 view; the "
                      f"policy was {where}."),
            paragraph(success_line(f"On {policy['n_layouts']} held-out env seeds", policy)),
            paragraph(new_layouts_line(policy["new_layouts"]), "note")]


def success_line(what: str, record: Mapping) -> str:
    return (f"{what} ({record['n_episodes']} episodes): success {record['success_rate']:.1%} "
            f"sampling its actions, {record['greedy']['success_rate']:.1%} greedy; mean "
            f"return {record['mean_return']:.3f}.")


def new_layouts_line(new: Mapping | None) -> str:
    """What the policy does on held-out seeds whose layout no training seed generates."""
    if new is None:
        return ("The policy was trained elsewhere: which layouts it saw is not known, so the "
                "held-out seeds are only those xar did not train on.")
    if not new["n_layouts"]:
        return ("Every held-out env seed generates a layout some training seed also generates "
                "(a small env has few layouts).")
    grids = new["new_grids"]
    return success_line(f"On the {new['n_layouts']} of them whose layout (grid and start "
                        "pose) no training seed generates", new) + " " + (
        success_line(f"On the {grids['n_layouts']} whose grid no training seed generates, "
                     "rooms the agent was never in", grids) if grids["n_layouts"] else
        "Every one of them has a grid some training seed generates, with the agent elsewhere.")
