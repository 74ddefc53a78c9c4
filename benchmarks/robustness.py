"""Explanation quality on rooms and seeds nobody tuned for: importance and user-model accuracy
on held-out rooms of several training seeds.

    .venv/bin/python benchmarks/robustness.py [--seeds 0 1 2 3 4] [--rooms 20]
        [--queries 2] [--truths 4] [--cache runs/robustness-cache]
    .venv/bin/python benchmarks/robustness.py --quick   # 2 seeds, 5 rooms, 1 query
    .venv/bin/python benchmarks/robustness.py --ray [--cpus 2] [--address HOST:PORT]

``--ray`` runs each seed as a Ray task (``xar sweep``'s engine), on a local Ray or, with
``--address``, on a cluster: the same numbers, the seeds side by side.

Per seed the key/door agent is trained with exactly the training settings of
``experiments/paper.yaml`` but that root seed, on that seed's own split of the layouts (as
``xar run`` splits them). Each training is kept in ``CACHE/seed-<n>/`` (``policy.zip``,
``experience.npz``, ``training.json``: written and reused exactly as ``xar run`` does it, by
the study's ``trained_agent``) and reused by later runs with the same training settings.
The first run trains what is missing: 1.5 to 5 minutes a seed on 2 cores. With the trainings
cached, ``--quick`` takes about 30 s and the full run about 4 minutes (2 cores).

Per seed, ``--rooms`` rooms are drawn from its held-out layouts (never trained on), leaving out
every layout any manifest under ``experiments/`` names (scenario layouts, users' true layouts).

Importance: per room, the agent plans from ``--queries`` random start states (anywhere left of
the wall, any direction, no key, door closed) and every plan is explained by ``explain_plan``
on the room's ideal world model, the default ``ImportanceConfig`` without the Monte Carlo check.
Each step is the key step, the door step, the goal step (the last), a plain move before the key
(forward, left, right before the key step) or another. Reported: the share of plans whose key /
door / goal step is important, whose goal step's concept is about the goal, and per plan the
median importance of the plain moves before the key over the key step's (median and 90th
percentile over plans; for each importance measure the scenes carry), and per kind of step the
distribution of each measure over the best reward reachable from the query state (the
time-weighted reward of a shortest way to the goal): what a threshold is chosen from.

User model: per room and family, up to ``--truths`` candidates other than the room itself are
taken in turn as the user's true map; a query is discriminating (optimal in the true room, not
in the agent's). "identifying": one query that only the true map is consistent with; "k=1..3":
k queries each consistent with more than one candidate. Accuracy of the paper's CAV estimate,
AND-search (as drawn, and its exact expectation over the draw: 1 / the number of consistent
candidates) and the posterior estimate (``user_model.method: posterior``, the default).

Same arguments, same numbers: every draw is seeded by the training seed and the room's index,
so the first rooms of a long run are the rooms of a short one.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch

from xar_pipeline.agents.evaluate import plan
from xar_pipeline.envs.keydoor import ACTION_NAMES, KeyDoorDynamics, KeyDoorLayout
from xar_pipeline.views.keydoor import KeyDoorView
from xar_pipeline.studies.keydoor.steps import STEP_KINDS, step_kinds
from xar_pipeline.importance import ImportanceConfig, explain_plan
from xar_pipeline.run import load_manifest
from xar_pipeline.run.registry import world_of
from xar_pipeline.run.seeds import Seeds
from xar_pipeline.run.training import TRAINING_MARKER, run_layouts, trained_agent
from xar_pipeline.studies.keydoor.run import SEEDS
from xar_pipeline.sweep.tasks import add_ray_options, map_seeds
from xar_pipeline.user_model import (
    FAMILIES,
    and_search,
    candidate_graphs,
    candidate_layouts,
)
from xar_pipeline.user_model.cav import (
    concept_activation_vector,
    discriminating_queries,
    query_labels,
)
from xar_pipeline.user_model.embed import WorldModelEmbedder
from xar_pipeline.user_model.estimate import estimate_user_model, posterior_estimate
from xar_pipeline.world_model import enumerate_world_model

MANIFEST = Path("experiments/paper.yaml")
FULL = {"seeds": [0, 1, 2, 3, 4], "rooms": 20, "queries": 2, "truths": 4}
QUICK = {"seeds": [0, 1], "rooms": 5, "queries": 1, "truths": 2}
MAX_QUERIES = 3  # k = 1..3 non-identifying queries
#: the importance measures a scene may carry: the chosen one, and each one by name
MEASURES = {"chosen": "importance", "policy": "importance_policy", "replan": "importance_replan"}
METHOD_ORDER = ("CAV", "AND-search drawn", "AND-search expected", "posterior")


# -- one training per seed, cached -------------------------------------------------------------

def seed_manifest(seed: int):
    """The paper's manifest with ``seed`` as its root seed: every training setting unchanged."""
    return dataclasses.replace(load_manifest(MANIFEST), seed=seed)


def layout_split(world, manifest) -> tuple[list[KeyDoorLayout], ...]:
    """The seed's own training and check layouts, as ``xar run`` splits them (the scenario
    rooms always trained on), and all its held-out ones (never trained on), in the world's
    order: the rooms are drawn from these, as before training checked itself on half."""
    train, check, _ = run_layouts(world, manifest, Seeds(manifest.seed, SEEDS))
    return train, check, world.split(manifest.seed)[1]


def training_summary(folder: Path) -> dict:
    """Timesteps trained and the last check's sampling success on the training layouts."""
    marker = json.loads((folder / TRAINING_MARKER).read_text())
    checks = marker.get("checks") or [{"success_rate": float("nan")}]
    return {"timesteps": marker.get("timesteps"), "success": checks[-1]["success_rate"]}


# -- the rooms ---------------------------------------------------------------------------------

def manifest_layout_ids(folder: Path = MANIFEST.parent) -> set[str]:
    """Every key/door room any manifest names: scenario layouts and users' true layouts."""
    ids = set()
    for path in sorted(folder.glob("*.yaml")):
        manifest = load_manifest(path)
        for scenario in getattr(manifest, "scenarios", ()):
            if not hasattr(scenario, "layout"):
                continue  # another kind of study
            world = world_of(manifest)
            ids.add(world.room(world.scenario_layout(scenario)).layout_id)
            user = getattr(scenario, "user_model", None)
            if user is not None:
                true = user.true_layout
                ids.add(KeyDoorLayout(manifest.env.size, true.keys, true.door).layout_id)
    return ids


def draw_rooms(held_out: list[KeyDoorLayout], excluded: set[str], n: int, seed: int
               ) -> list[KeyDoorLayout]:
    """``n`` held-out rooms in a seeded random order (a prefix of any longer draw)."""
    pool = [room for room in held_out if room.layout_id not in excluded]
    order = np.random.default_rng(seed).permutation(len(pool))
    return [pool[i] for i in order[:n]]


def room_rng(seed: int, room_index: int, purpose: str) -> np.random.Generator:
    """An independent stream per seed, room and purpose: changing one option (``--queries``)
    leaves the others' draws alone."""
    return np.random.default_rng([seed, room_index, ("importance", "user_model").index(purpose)])


# -- importance --------------------------------------------------------------------------------

@dataclass(frozen=True)
class StepRecord:
    kind: str
    important: bool
    concept: str
    measures: dict[str, float]  # by MEASURES' names


@dataclass(frozen=True)
class PlanRecord:
    room: str
    start: tuple
    best_reward: float  # V*(start): the best reward reachable from the start
    steps: tuple[StepRecord, ...]

    def first(self, kind: str) -> StepRecord | None:
        return next((step for step in self.steps if step.kind == kind), None)


def scene_measures(scene) -> dict[str, float]:
    """Each importance measure of the scene, by name."""
    return {name: float(getattr(scene, attribute)) for name, attribute in MEASURES.items()}


def explain_room(world, agent, room: KeyDoorLayout, n_queries: int, config: ImportanceConfig,
                 rng: np.random.Generator) -> tuple[list[PlanRecord], list[tuple]]:
    """The explained plans from ``n_queries`` random start states of ``room``, and the starts
    from which the policy found no way to the goal."""
    def make_room_env():
        return world.make_env([room])

    starts = room.start_states()
    world_model = enumerate_world_model(KeyDoorDynamics(room))
    rewards = world.rewards(room)
    records, failed = [], []
    for i in rng.permutation(len(starts))[:n_queries]:
        start = starts[i]
        plan_seed, explain_seed = (int(s) for s in rng.integers(2**31, size=2))
        steps = plan(make_room_env, agent, start, plan_seed)
        if steps is None:
            failed.append(start)
            continue
        scenes = explain_plan(steps, agent, KeyDoorView(room), world_model, ACTION_NAMES,
                              rewards, config, explain_seed)
        records.append(PlanRecord(
            room.layout_id, start, scenes[0].best_reward,
            tuple(StepRecord(kind, bool(scene.important), scene.concept.name,
                             scene_measures(scene))
                  for kind, scene in zip(step_kinds(steps), scenes))))
    return records, failed


def plain_over_key(record: PlanRecord, measure: str) -> float | None:
    """Median importance of the plain moves before the key over the key step's; None when the
    plan has no such move or the key step has no positive importance."""
    key = record.first("key")
    plain = [s.measures[measure] for s in record.steps
             if s.kind == "plain before key" and measure in s.measures]
    if key is None or not plain or key.measures.get(measure, 0.0) <= 0:
        return None
    return float(np.median(plain)) / key.measures[measure]


def importance_metrics(records: Sequence[PlanRecord]) -> dict[str, float]:
    """The figures of one seed (or of all seeds pooled): shares of plans, ratio quantiles."""
    def share(predicate: Callable[[PlanRecord], bool | None]) -> float:
        values = [v for v in map(predicate, records) if v is not None]
        return float(np.mean(values)) if values else float("nan")

    def important(kind: str):
        return lambda r: None if r.first(kind) is None else r.first(kind).important

    def goal_concept_about_goal(r: PlanRecord) -> bool | None:
        return None if r.first("goal") is None else "goal" in r.first("goal").concept

    metrics = {"plans": len(records),
               "key important": share(important("key")),
               "door important": share(important("door")),
               "goal important": share(important("goal")),
               "goal concept about the goal": share(goal_concept_about_goal)}
    for measure in MEASURES:
        ratios = [v for v in (plain_over_key(r, measure) for r in records) if v is not None]
        if ratios:
            metrics[f"{measure}: plain/key median"] = float(np.median(ratios))
            metrics[f"{measure}: plain/key p90"] = float(np.percentile(ratios, 90))
    return metrics


def kind_distribution(records: Sequence[PlanRecord]) -> list[list]:
    """Per kind of step: how many, the share important, and min / median / max of every
    measure over the plan's best reachable reward."""
    rows = []
    measures = [m for m in MEASURES if any(m in s.measures for r in records for s in r.steps)]
    for kind in STEP_KINDS:
        steps = [(s, r.best_reward) for r in records for s in r.steps if s.kind == kind]
        important = np.mean([s.important for s, _ in steps]) if steps else float("nan")
        row = [kind, len(steps), fraction(important)]
        for measure in measures:
            values = [s.measures[measure] / best for s, best in steps if measure in s.measures]
            row.append(" / ".join(f"{q:.2f}" for q in np.quantile(values, [0, 0.5, 1]))
                       if values else "-")
        rows.append(row)
    return [["step", "n", "important", *(f"{m} / best reward (min / median / max)"
                                         for m in measures)], *rows]


# -- user model --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Trial:
    family: str
    queries: str  # "identifying" or "k=<n>"
    correct: dict[str, float]  # method -> how right it was (1 or 0; an expectation for one)


def method_estimates(embeddings: np.ndarray, labels: list[np.ndarray], sizes: np.ndarray,
                     truth: int, rng: np.random.Generator) -> dict[str, float]:
    """How right each method is about the user's map ``truth``, from the queries' labels over
    the candidates: 1 or 0, and for AND-search also its exact expectation over its draw
    (1 / the number of consistent candidates), free of the draw's noise."""
    cavs = [concept_activation_vector(embeddings, l) for l in labels]
    consistent = np.flatnonzero(np.logical_and.reduce(np.asarray(labels), axis=0))
    # every query here is a discriminating one: not optimal in the agent's room
    surprising = [True] * len(labels)
    return {"CAV": float(estimate_user_model(embeddings[0], embeddings, cavs) == truth),
            "AND-search drawn": float(and_search(labels, rng) == truth),
            "AND-search expected": float(truth in consistent) / max(len(consistent), 1),
            "posterior": float(posterior_estimate(embeddings[0], embeddings, cavs, labels,
                                                  surprising, sizes) == truth)}


def query_sets(labels: list[np.ndarray], rng: np.random.Generator
               ) -> dict[str, list[np.ndarray]]:
    """The labels of each query set a user might give: one identifying query (when one
    exists), and k = 1..MAX_QUERIES queries each consistent with several candidates."""
    identifying = [l for l in labels if l.sum() == 1]
    ambiguous = [l for l in labels if l.sum() > 1]
    sets = {}
    if identifying:
        sets["identifying"] = [identifying[rng.integers(len(identifying))]]
    for k in range(1, MAX_QUERIES + 1):
        if len(ambiguous) >= k:
            sets[f"k={k}"] = [ambiguous[i] for i in rng.choice(len(ambiguous), k, replace=False)]
    return sets


def user_model_trials(room: KeyDoorLayout, n_truths: int, rng: np.random.Generator
                      ) -> list[Trial]:
    """Every family's trials in ``room``: per true map drawn (at most ``n_truths``), one per
    query set its discriminating queries allow (none when it has none)."""
    trials = []
    for family in FAMILIES:
        candidates = candidate_layouts(room, family)
        if len(candidates) < 2:
            continue
        embeddings = WorldModelEmbedder().fit(candidate_graphs(candidates)).get_embedding()
        pools = [discriminating_queries(candidate, room) for candidate in candidates]
        sizes = np.array([len(pool) for pool in pools])
        for truth in sorted(rng.permutation(np.arange(1, len(candidates)))[:n_truths]):
            labels = [query_labels(candidates, q) for q in pools[truth]]
            for name, chosen in query_sets(labels, rng).items():
                trials.append(Trial(family, name,
                                    method_estimates(embeddings, chosen, sizes, truth, rng)))
    return trials


def methods_and_groups(trials_by_seed: dict[int, list[Trial]]
                       ) -> tuple[list[str], list[tuple[str, str]]]:
    """The methods that ran, and every (family, query set) tried, in a fixed order."""
    trials = [t for ts in trials_by_seed.values() for t in ts]
    methods = sorted({m for t in trials for m in t.correct},
                     key=METHOD_ORDER.index)
    groups = sorted({(t.family, t.queries) for t in trials},
                    key=lambda g: (FAMILIES.index(g[0]), g[1]))
    return methods, groups


def accuracy(trials: Sequence[Trial], method: str) -> float:
    return float(np.mean([t.correct[method] for t in trials])) if trials else float("nan")


def accuracy_rows(trials_by_seed: dict[int, list[Trial]]) -> list[list]:
    """Per family and query set: pooled accuracy (n), and the spread of per-seed accuracy."""
    methods, groups = methods_and_groups(trials_by_seed)
    rows = [["family", "queries", "n", *(f"{m} pooled" for m in methods),
             *(f"{m} across seeds" for m in methods)]]
    for family, queries in groups:
        per_seed = {seed: [t for t in ts if (t.family, t.queries) == (family, queries)]
                    for seed, ts in trials_by_seed.items()}
        pooled = [t for ts in per_seed.values() for t in ts]
        rows.append([family, queries, len(pooled),
                     *(accuracy(pooled, m) for m in methods),
                     *(spread([accuracy(ts, m) for ts in per_seed.values()]) for m in methods)])
    return rows


def accuracy_by_seed(trials_by_seed: dict[int, list[Trial]]) -> list[list]:
    """Per family and query set, one column per seed: each method's accuracy and n."""
    methods, groups = methods_and_groups(trials_by_seed)
    rows = [["family", "queries", *(f"seed {s}: {' / '.join(methods)} (n)"
                                   for s in trials_by_seed)]]
    for family, queries in groups:
        cells = []
        for ts in trials_by_seed.values():
            chosen = [t for t in ts if (t.family, t.queries) == (family, queries)]
            cells.append(" / ".join(fraction(accuracy(chosen, m)) for m in methods)
                         + f" ({len(chosen)})" if chosen else "-")
        rows.append([family, queries, *cells])
    return rows


# -- one seed ----------------------------------------------------------------------------------

@dataclass
class SeedResult:
    seed: int
    held_out: int
    rooms: int
    training: dict  # training_summary
    plans: list[PlanRecord] = field(default_factory=list)
    failed: list[tuple[str, tuple]] = field(default_factory=list)  # (room, start) without a plan
    trials: list[Trial] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)


def run_seed(seed: int, args, excluded: set[str], config: ImportanceConfig, log) -> SeedResult:
    started = time.perf_counter()
    manifest = seed_manifest(seed)
    world = world_of(manifest)
    train_layouts, check_layouts, held_out = layout_split(world, manifest)
    folder = args.cache / f"seed-{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    if not (folder / TRAINING_MARKER).is_file():
        log(f"seed {seed}: training into {folder} (a few minutes)")
    agent, _, _ = trained_agent(world, manifest, train_layouts, check_layouts, folder,
                                Seeds(seed, SEEDS), log)
    rooms = draw_rooms(held_out, excluded, args.rooms, seed)
    result = SeedResult(seed, len(held_out), len(rooms), training_summary(folder))
    result.seconds["training (or loading)"] = time.perf_counter() - started
    started = time.perf_counter()
    for i, room in enumerate(rooms):
        records, failed = explain_room(world, agent, room, args.queries, config,
                                       room_rng(seed, i, "importance"))
        result.plans += records
        result.failed += [(room.layout_id, start) for start in failed]
    result.seconds["importance"] = time.perf_counter() - started
    started = time.perf_counter()
    for i, room in enumerate(rooms):
        result.trials += user_model_trials(room, args.truths, room_rng(seed, i, "user_model"))
    result.seconds["user model"] = time.perf_counter() - started
    log(f"seed {seed}: {len(rooms)} rooms, {len(result.plans)} plans, "
        f"{len(result.trials)} user-model trials, "
        + ", ".join(f"{k} {v:.0f} s" for k, v in result.seconds.items()))
    return result


# -- printing ----------------------------------------------------------------------------------

def fraction(value: float) -> str:
    return "-" if np.isnan(value) else f"{value:.2f}"


def spread(values: Sequence[float]) -> str:
    """``mean ± std (min..max)`` across seeds (sample std)."""
    values = [v for v in values if not np.isnan(v)]
    if not values:
        return "-"
    std = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
    return f"{np.mean(values):.2f} ± {std:.2f} ({min(values):.2f}..{max(values):.2f})"


def markdown_table(rows: Sequence[Sequence]) -> str:
    cells = [[fraction(v) if isinstance(v, float) else str(v) for v in row] for row in rows]
    lines = ["| " + " | ".join(row) + " |" for row in cells]
    return "\n".join([lines[0], "|" + "---|" * len(cells[0]), *lines[1:]])


def importance_table(results: list[SeedResult]) -> str:
    per_seed = {r.seed: importance_metrics(r.plans) for r in results}
    names = list(dict.fromkeys(name for m in per_seed.values() for name in m))
    rows = [["seed", *names]]
    rows += [[seed, *(m.get(name, float("nan")) for name in names)] for seed, m in per_seed.items()]
    pooled = importance_metrics([p for r in results for p in r.plans])
    rows.append(["all, pooled", *(pooled.get(name, float("nan")) for name in names)])
    rows.append(["across seeds", *(spread([m.get(name, float("nan")) for m in per_seed.values()])
                                  for name in names)])
    return markdown_table(rows)


def seeds_table(results: list[SeedResult]) -> str:
    rows = [["seed", "timesteps", "training success", "held-out layouts", "rooms", "plans",
             "no plan", *results[0].seconds]]
    rows += [[r.seed, r.training["timesteps"], r.training["success"], r.held_out, r.rooms,
              len(r.plans), len(r.failed),
              *(f"{s:.0f} s" for s in r.seconds.values())] for r in results]
    return markdown_table(rows)


def print_report(results: list[SeedResult], args, config: ImportanceConfig,
                 seconds: float) -> None:
    print(f"seeds {args.seeds}, {args.rooms} rooms a seed, {args.queries} queries a room, "
          f"up to {args.truths} true maps a room and family; {config}")
    print("## Seeds\n\n" + seeds_table(results) + "\n")
    for r in results:
        for room, start in r.failed:
            print(f"seed {r.seed}: no plan to the goal from {list(start)} in {room}")
    print("\n## Importance (share of plans; plain/key: median plain move before the key over "
          "the key step, per plan; chosen: the config's measure)\n\n"
          + importance_table(results) + "\n")
    print("## Importance by kind of step, all seeds pooled\n\n"
          + markdown_table(kind_distribution([p for r in results for p in r.plans])) + "\n")
    trials = {r.seed: r.trials for r in results}
    print("## User-model accuracy (pooled over seeds, and mean ± std (min..max) of the seeds)\n\n"
          + markdown_table(accuracy_rows(trials)) + "\n")
    print("## User-model accuracy per seed\n\n" + markdown_table(accuracy_by_seed(trials)) + "\n")
    print(f"total {seconds:.0f} s")


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", help=f"default {FULL['seeds']}")
    parser.add_argument("--rooms", type=int,
                        help=f"held-out rooms a seed (default {FULL['rooms']})")
    parser.add_argument("--queries", type=int,
                        help=f"query states a room (default {FULL['queries']})")
    parser.add_argument("--truths", type=int,
                        help=f"true maps a room and family, at most (default {FULL['truths']})")
    parser.add_argument("--cache", type=Path, default=Path("runs/robustness-cache"))
    parser.add_argument("--quick", action="store_true",
                        help=", ".join(f"{k} {v}" for k, v in QUICK.items()))
    add_ray_options(parser)
    args = parser.parse_args()
    args.cache = args.cache.resolve()  # Ray's workers may start elsewhere
    for name, default in (QUICK if args.quick else FULL).items():
        if getattr(args, name) is None:
            setattr(args, name, default)
    return args


def main() -> None:
    args = parse_args()
    torch.set_num_threads(1)
    started = time.perf_counter()
    config = dataclasses.replace(ImportanceConfig(), monte_carlo_rollouts=0)
    excluded = manifest_layout_ids()

    def log(message: str) -> None:
        print(message, flush=True)

    results = map_seeds(lambda seed: run_seed(seed, args, excluded, config, log), args.seeds,
                        args.ray, args.address, args.cpus)
    print()
    print_report(results, args, config, time.perf_counter() - started)


if __name__ == "__main__":
    main()
