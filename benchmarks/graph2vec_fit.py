"""Graph2Vec fit seconds for 100 and 1000 candidate world models.

    .venv/bin/python benchmarks/graph2vec_fit.py

The graphs are ideal world models of key/door layouts of 8 x 8 and 9 x 9 rooms (the first
1000 of them; the script prints their sizes), labelled as the user-model stage labels them;
the first 100 and all 1000 are fitted with the stage's default settings.
"""

import time

from xar_pipeline.envs.keydoor import all_layouts
from xar_pipeline.user_model import UserModelConfig, candidate_graphs
from xar_pipeline.user_model.embed import WorldModelEmbedder


def main() -> None:
    layouts = all_layouts(8) + all_layouts(9)
    started = time.perf_counter()
    graphs = candidate_graphs(layouts[:1000])
    sizes = [g.number_of_nodes() for g in graphs]
    print(f"built {len(graphs)} labelled world models ({min(sizes)}-{max(sizes)} states) in "
          f"{time.perf_counter() - started:.1f} s")
    config = UserModelConfig()
    for n in (100, 1000):
        embedder = WorldModelEmbedder(config.dimensions, config.wl_iterations, config.epochs)
        started = time.perf_counter()
        embedder.fit(graphs[:n])
        print(f"Graph2Vec fit, {n:4d} graphs: {time.perf_counter() - started:6.1f} s "
              f"(dimensions {config.dimensions}, {config.epochs} epochs, 1 worker)")


if __name__ == "__main__":
    main()
