"""How well learning- and introspection-based P_s agree with memory-based, over seeds.

NCA 2021's comparison (Pearson r and mean squared error against memory-based), for the
deterministic and stochastic tasks of a grid-world manifest, over several root seeds; and each
method against the exact probability of success of the final policy. Pairs: those the agent
tried at least once. No figures are drawn: only the study's training and estimates
(``train`` and ``success``, the grid-world study's public stages: with its seeds, so each
seed's row is what ``xar run`` reports for it).

Run: ``.venv/bin/python benchmarks/success_agreement.py [experiments/gridworld.yaml]
[--seeds 10]`` (a few seconds per seed).
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from xar_pipeline.run import load_manifest
from xar_pipeline.studies.gridworld.run import success, train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("manifest", nargs="?", default="experiments/gridworld.yaml")
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    base = load_manifest(args.manifest)
    rows: dict[tuple[str, str, str], list[tuple[float, float]]] = {}
    for seed in range(args.seeds):
        manifest = dataclasses.replace(base, seed=seed)
        for task in manifest.tasks:
            found = success(manifest, train(manifest, task))
            for reference, compared in (("memory", found.comparison),
                                        ("exact", found.against_exact)):
                for method, result in compared.items():
                    rows.setdefault((task, reference, method), []).append(
                        (np.nan if result["pearson"] is None else result["pearson"],
                         result["mse"]))
    print(f"{args.manifest}: {args.seeds} seeds, temperature {base.agent.temperature}, "
          f"{base.agent.episodes} episodes; mean ± sd over seeds")
    print(f"{'task':>13} {'against':>8} {'method':>13} {'Pearson r':>15} {'MSE':>17}")
    for (task, reference, method), values in rows.items():
        r, mse = np.array(values).T
        print(f"{task:>13} {reference:>8} {method:>13} {np.nanmean(r):>8.3f} ± {np.nanstd(r):.3f}"
              f" {mse.mean():>9.4f} ± {mse.std():.4f}")


if __name__ == "__main__":
    main()
