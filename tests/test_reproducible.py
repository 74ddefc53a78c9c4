"""Same manifest, same results: whatever Python's hash seed, and from Python as from the CLI.

Graph2Vec's embedding must not depend on ``PYTHONHASHSEED``: neither ``xar run`` nor a Python
caller fixes it. run_experiment applies the run's process-wide settings itself.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

import xar_pipeline
from tests.tiny_manifest import write_tiny
from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.run import load_manifest
from xar_pipeline.settings import process_settings
from xar_pipeline.user_model import candidate_graphs, candidate_layouts
from xar_pipeline.user_model.embed import WorldModelEmbedder

ROOM = KeyDoorLayout(7, ((2, 5),), (3, 2))

EMBED = """
import sys
from xar_pipeline.envs.keydoor import KeyDoorLayout
from xar_pipeline.user_model import candidate_graphs, candidate_layouts
from xar_pipeline.user_model.embed import WorldModelEmbedder
graphs = candidate_graphs(candidate_layouts(KeyDoorLayout(7, ((2, 5),), (3, 2)), "key"))
embedding = WorldModelEmbedder(16, epochs=20, seed=5).fit(graphs).get_embedding()
sys.stdout.write(embedding.tobytes().hex())
"""


def with_hash_seed(seed: str | None) -> dict[str, str]:
    """This environment with ``PYTHONHASHSEED`` set to ``seed``, or unset (a random one)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONHASHSEED"}
    return env if seed is None else {**env, "PYTHONHASHSEED": seed}


def start(args: list, hash_seed: str | None) -> subprocess.Popen:
    """This interpreter with ``args``, started under hash seed ``hash_seed``."""
    return subprocess.Popen([sys.executable, *map(str, args)], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=with_hash_seed(hash_seed))


def finish(process: subprocess.Popen, timeout: float = 300) -> str:
    out, err = process.communicate(timeout=timeout)
    assert process.returncode == 0, err
    return out


@pytest.mark.slow
def test_the_embedding_is_the_same_whatever_the_hash_seed():
    graphs = candidate_graphs(candidate_layouts(ROOM, "key"))
    here = WorldModelEmbedder(16, epochs=20, seed=5).fit(graphs).get_embedding()
    # both at once: the two of them take as long as one
    processes = [start(["-c", EMBED], hash_seed=seed) for seed in ("123", None)]
    for process in processes:
        there = np.frombuffer(bytes.fromhex(finish(process)), dtype=here.dtype)
        np.testing.assert_array_equal(there.reshape(here.shape), here)


@pytest.mark.slow
def test_graph2vec_fit_never_seeds_a_vector_by_hashing(monkeypatch):
    # gensim's only uses of its ``hashfxn`` (Python's hash() by default) go through
    # pseudorandom_weak_vector; the embedding must not reach any of them
    import gensim.models.doc2vec
    import gensim.models.keyedvectors
    import gensim.models.word2vec

    def refuse(*args, **kwargs):
        raise AssertionError("Graph2Vec seeded a vector with hash()")

    for module in (gensim.models.doc2vec, gensim.models.keyedvectors, gensim.models.word2vec):
        monkeypatch.setattr(module, "pseudorandom_weak_vector", refuse)
    graphs = candidate_graphs(candidate_layouts(ROOM, "door"))
    assert WorldModelEmbedder(8, epochs=2).fit(graphs).get_embedding().shape == (len(graphs), 8)


def results_of(out) -> dict:
    results = json.loads((out / "results.json").read_text())
    return {k: v for k, v in results.items() if k not in ("timings", "versions")}


@pytest.mark.slow
def test_run_experiment_in_process_gives_the_clis_results_under_another_hash_seed(tmp_path):
    # small budgets: what matters is that every stage runs, the user model's among them
    manifest = write_tiny(tmp_path / "tiny.yaml",
                          importance={"background": 2, "monte_carlo_rollouts": 0})
    # `xar run` with the hash seed it used to force on itself (0), unless this process has
    # that one (pytest's is random unless PYTHONHASHSEED is set), and at the same time
    # the Python API in this process
    cli_seed = "123" if os.environ.get("PYTHONHASHSEED") == "0" else "0"
    cli = start(["-m", "xar_pipeline.cli", "run", manifest, "--out", tmp_path / "cli"],
                hash_seed=cli_seed)
    threads = torch.get_num_threads()
    xar_pipeline.run_experiment(load_manifest(manifest), tmp_path / "here", log=lambda m: None)
    assert torch.get_num_threads() == threads  # the run's settings are undone after it
    finish(cli)
    expected, results = results_of(tmp_path / "cli"), results_of(tmp_path / "here")
    assert results["scenarios"][0]["user_model"] == expected["scenarios"][0]["user_model"]
    assert results == expected


def test_a_keydoor_run_has_one_torch_thread_and_the_callers_come_back(tmp_path):
    manifest = load_manifest(write_tiny(tmp_path / "tiny.yaml"))
    callers = torch.get_num_threads()
    torch.set_num_threads(3)
    try:
        with process_settings(manifest):
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(callers)
