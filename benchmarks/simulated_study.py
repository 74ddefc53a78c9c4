"""The simulated Tables 1 and 4 of a finished key/door run, beside the paper's human figures.

    .venv/bin/python benchmarks/simulated_study.py runs/paper [--observers 1000]
        [--attention 1,3] [--seed 0]

Reads the run folder (``results.json`` and each scenario room's learned world model), turns
every condition's explanation into the facts its panels show, and lets simulated observers
answer question 1 (an exact one, and one bounded observer per ``--attention`` k). Prints
Table 1 (per condition), Table 4 (per condition and scenario, exact observer), and per cell
the number of candidate maps left and whether the true one is among them.
"""

import argparse
import json
from pathlib import Path

from xar_pipeline.evaluation import EvaluationConfig, evaluate_explanations
from xar_pipeline.evaluation.analyze import text_table
from xar_pipeline.evaluation.tables import table_1_rows, table_4_rows
from xar_pipeline.run.registry import parse_manifest, world_of
from xar_pipeline.scenario.results import ScenarioResult
from xar_pipeline.world_model import load_world_model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--observers", type=int, default=1000)
    parser.add_argument("--attention", default="1,3", help="k of each bounded observer")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    results = json.loads((args.run / "results.json").read_text())
    # the run's world, from the manifest it ran (the policy it explained is its policy.zip)
    manifest = {k: v for k, v in results["manifest"].items() if k != "policy"}
    world = world_of(parse_manifest(manifest, source=str(args.run / "results.json")))
    scenarios = []
    for entry in (ScenarioResult.from_dict(s, world) for s in results["scenarios"]):
        if not entry.conditions or len(scenarios) == 6:  # the paper's six scenarios
            continue
        learned = load_world_model(args.run / results["world_models"][entry.room_id]
                                   ["learned"]["path"])
        scenario = world.observer_scenario(entry, learned)
        if scenario is not None:
            scenarios.append(scenario)
    config = EvaluationConfig(n_observers=args.observers,
                              attention=tuple(int(k) for k in args.attention.split(",")),
                              compare_with_paper=True)
    evaluation = evaluate_explanations(scenarios, config, args.seed)
    print(f"{args.run}: {len(scenarios)} scenarios, {args.observers} observers per cell\n")
    print("\n".join(text_table(*table_1_rows(evaluation))), end="\n\n")
    print("\n".join(text_table(*table_4_rows(evaluation))), end="\n\n")
    truth = {s.id: s.true_map for s in scenarios}
    rows = [[c.scenario, c.condition, c.scenes_shown, len(c.consistent),
             "yes" if truth[c.scenario] in c.consistent else "no", c.expected_accuracy]
            for c in evaluation.exact.cells]
    print("\n".join(text_table(["scenario", "condition", "scenes", "maps left", "true map left",
                                "expected accuracy"], rows)))


if __name__ == "__main__":
    main()
