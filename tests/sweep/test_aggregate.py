"""``sweep.json`` and ``sweep.html`` from run folders, without Ray: synthetic ``results.json``
files (only the keys :func:`run_metrics` reads) with known figures, and the means, t intervals,
clipping, missing and failed runs the aggregate must give for them."""

from __future__ import annotations

import json
import math
import re
import statistics

import pytest
from scipy import stats

from xar_pipeline import __version__
from xar_pipeline.sweep.aggregate import aggregate, is_share, run_metrics
from xar_pipeline.sweep.plan import parse_setting, plan_sweep

from tests.tiny_manifest import write_tiny

GROUPS = ["policy", "training", "plans", "important steps", "user model",
          "simulated Table 1", "seconds"]


def step(state, action, next_state, important, terminated=False):
    return {"state": list(state), "action": action, "next_state": list(next_state),
            "terminated": terminated, "important": important}


def plan(key: bool, door: bool | None, goal: bool, before: bool = True):
    """A key/door plan: a plain move, the key step (state[3] 0 -> 1), the door step (state[4]
    0 -> 1; left out with ``door=None``), a move, the goal step (terminated); each of its
    three steps important as given, the others as ``before``."""
    steps = [step((1, 3, 3, 0, 0), "forward", (1, 2, 3, 0, 0), before),
             step((1, 2, 3, 0, 0), "pickup", (1, 2, 3, 1, 0), key)]
    if door is not None:
        steps.append(step((1, 2, 0, 1, 0), "toggle", (1, 2, 0, 1, 1), door))
    steps += [step((2, 2, 0, 1, 1), "forward", (3, 2, 0, 1, 1), not before),
              step((3, 2, 0, 1, 1), "forward", (3, 3, 0, 1, 1), goal, terminated=True)]
    return steps


def results(success, greedy, timesteps, plans, users, exact, bounded, train_seconds):
    """What run_metrics reads of a results.json; each plan a scenario, each user a
    scenario's user model (cav, posterior, and_search right?) or None."""
    scenarios = [{"id": f"s{i}", "scenes": scenes} for i, scenes in enumerate(plans)]
    for scenario, user in zip(scenarios, users):
        if user is not None:
            scenario["user_model"] = {
                "correct": user[1], **{m: {"correct": c}
                                       for m, c in zip(("cav", "posterior", "and_search"), user)}}
    # a scenario with no scenes (the policy found no plan): not one of the plans
    scenarios.append({"id": "none", "scenes": []})
    return {"manifest": {"env": {"id": "keydoor"}}, "policy": {"success_rate": success, "greedy": {"success_rate": greedy},
                       "timesteps": timesteps, "mean_return": 0.5},
            "scenarios": scenarios,
            "evaluation": {"observers": {
                "exact": {"by_condition": {"wmimp": {"accuracy": exact[0]},
                                           "random": {"accuracy": exact[1]}}},
                "bounded_k1": {"by_condition": {"wmimp": {"accuracy": bounded}}}}},
            "timings": {"train": train_seconds, "evaluate": 0.25}}


#: setting A's three seeds; B's seed 0 (its seed 1 holds another manifest's run, seed 2 none)
RUNS_A = [
    results(0.2, 0.0, 1000, [plan(True, True, True), plan(False, None, True)],
            [(True, True, False), (False, True, False)], (1.0, 0.4), 0.5, 1.0),
    results(0.9, 0.0, 2000, [plan(True, False, True), plan(True, None, True)],
            [(True, True, True), None], (1.0, 0.5), 0.25, 2.0),
    results(1.0, 0.0, 9000, [plan(False, True, True), plan(False, False, True)],
            [(False, True, False), (False, True, True)], (1.0, 0.6), 0.75, 4.5),
]
RUN_B = results(0.5, 1.0, 2048, [plan(True, True, False)], [(True, False, False)],
                (0.0, 0.5), 0.5, 3.0)

#: what run_metrics must read of each of RUNS_A
METRICS_A = [
    {"policy": {"held-out success": 0.2, "held-out success, greedy": 0.0},
     "training": {"steps to stop": 1000}, "plans": {"scenarios with a plan": 2},
     "important steps": {"key step important": 0.5, "door step important": 1.0,
                         "goal step important": 1.0},
     "user model": {"cav": 0.5, "posterior": 1.0, "and_search": 0.0},
     "simulated Table 1": {"exact: wmimp": 1.0, "exact: random": 0.4, "bounded_k1: wmimp": 0.5},
     "seconds": {"train": 1.0, "evaluate": 0.25}},
    {"policy": {"held-out success": 0.9, "held-out success, greedy": 0.0},
     "training": {"steps to stop": 2000}, "plans": {"scenarios with a plan": 2},
     "important steps": {"key step important": 1.0, "door step important": 0.0,
                         "goal step important": 1.0},
     "user model": {"cav": 1.0, "posterior": 1.0, "and_search": 1.0},
     "simulated Table 1": {"exact: wmimp": 1.0, "exact: random": 0.5,
                           "bounded_k1: wmimp": 0.25},
     "seconds": {"train": 2.0, "evaluate": 0.25}},
    {"policy": {"held-out success": 1.0, "held-out success, greedy": 0.0},
     "training": {"steps to stop": 9000}, "plans": {"scenarios with a plan": 2},
     "important steps": {"key step important": 0.0, "door step important": 0.5,
                         "goal step important": 1.0},
     "user model": {"cav": 0.0, "posterior": 1.0, "and_search": 0.5},
     "simulated Table 1": {"exact: wmimp": 1.0, "exact: random": 0.6, "bounded_k1: wmimp": 0.75},
     "seconds": {"train": 4.5, "evaluate": 0.25}},
]


def t_interval(values, share=None):
    """The 95 % Student t interval of the mean, by hand; with ``share`` given, cut to what
    the figure can be: [0, 1] for a share, at least 0 for the others (steps, seconds)."""
    n, mean = len(values), statistics.fmean(values)
    half = stats.t.ppf(0.975, n - 1) * statistics.stdev(values) / math.sqrt(n)
    low, high = mean - half, mean + half
    if share is not None:
        low, high = max(0.0, low), min(1.0, high) if share else high
    return mean, low, high


@pytest.mark.parametrize("index", range(3))
def test_run_metrics_of_a_run(index):
    found = run_metrics(RUNS_A[index])
    assert list(found) == GROUPS
    for group, figures in METRICS_A[index].items():
        assert found[group] == pytest.approx(figures), group


def test_run_metrics_leaves_out_what_a_run_does_not_have():
    assert run_metrics({}) == {}


def test_only_a_key_door_run_has_important_steps():
    """Another study's states are not the key/door world's (a MiniGrid LavaGap state has 5
    numbers too): step_kinds would read them wrongly, so they are left out."""
    other = {**RUNS_A[0], "manifest": {"env": {"id": "minigrid"}}}
    found = run_metrics(other)
    assert "important steps" not in found and "plans" not in found
    assert found["policy"] == run_metrics(RUNS_A[0])["policy"]


def test_a_figure_that_is_not_a_number_is_left_out():
    found = run_metrics({**RUNS_A[0], "policy": {"success_rate": float("nan")}})
    assert "policy" not in found
    grid = {"policy": {"success_rate": 1, "greedy": {"success_rate": True}, "timesteps": None},
            "scenarios": [{"id": "g", "scenes": [step((1, 1), "up", (1, 2), True, True)]}],
            "timings": {"train": 2, "note": "not a number"}}
    # a flag is no figure; an int is one; a grid-world plan has no key/door steps
    assert run_metrics(grid) == {"policy": {"held-out success": 1.0}, "seconds": {"train": 2.0}}
    no_door = results(0.5, 0.5, 10, [plan(True, None, False)], [None], (0.5, 0.5), 0.5, 1.0)
    found = run_metrics(no_door)
    assert found["important steps"] == {"key step important": 1.0, "goal step important": 0.0}
    assert "user model" not in found


def test_is_share():
    assert is_share("policy", "held-out success") and is_share("policy", "held-out success, greedy")
    assert not is_share("training", "steps to stop") and not is_share("seconds", "train")
    assert all(is_share(g, "x") for g in ("important steps", "user model", "simulated Table 1"))


@pytest.fixture
def sweep(tmp_path):
    """Setting A (ent_coef 0.01): three finished seeds; setting B (0.03): seed 0 finished,
    seed 1 a run of another manifest, seed 2 no run; B/seed-2 reported failed."""
    manifest = write_tiny(tmp_path / "tiny.yaml")
    out = tmp_path / "sweep"
    jobs = plan_sweep(manifest, [0, 1, 2], [parse_setting("training.ent_coef=0.01,0.03")], out)
    a, b = jobs[:3], jobs[3:]
    for job, data in [*zip(a, RUNS_A), (b[0], RUN_B), (b[1], RUN_B)]:
        job.folder.mkdir(parents=True)
        stamp = {"manifest": job.manifest if job is not b[1] else a[1].manifest,
                 "xar_version": __version__}
        # written as JSON, as a run writes it: Job.finished() compares the round trip
        (job.folder / "results.json").write_text(json.dumps({**data, **stamp}))
    assert [job.finished() for job in jobs] == [True] * 4 + [False] * 2
    failures = {b[2].name: "RunFolderError: it broke"}
    return out, jobs, aggregate(out, jobs, failures)


@pytest.mark.slow
def test_sweep_json_known_answers(sweep):
    out, jobs, summary = sweep
    assert json.loads((out / "sweep.json").read_text()) == summary
    a_name, b_name = "training.ent_coef=0.01", "training.ent_coef=0.03"
    assert summary["runs"] == 6 and summary["finished"] == 4
    assert summary["failed"] == {f"{b_name}/seed-2": "RunFolderError: it broke"}
    assert list(summary["settings"]) == [a_name, b_name]
    a, b = summary["settings"][a_name], summary["settings"][b_name]
    assert a["setting"] == {"training.ent_coef": 0.01}
    assert b["setting"] == {"training.ent_coef": 0.03}
    assert a["runs"] == [f"{a_name}/seed-{s}" for s in range(3)] and a["missing"] == []
    assert b["runs"] == [f"{b_name}/seed-0"]
    assert b["missing"] == [f"{b_name}/seed-1", f"{b_name}/seed-2"]
    assert list(a["metrics"]) == GROUPS
    for group, figures in METRICS_A[0].items():
        assert list(a["metrics"][group]) == list(figures)
        for name in figures:
            values = [m[group][name] for m in METRICS_A]
            found = a["metrics"][group][name]
            mean, low, high = t_interval(values, is_share(group, name))
            assert found["n"] == 3, (group, name)
            assert found["values"] == pytest.approx(values), (group, name)
            assert found["mean"] == pytest.approx(mean), (group, name)
            assert found["low"] == pytest.approx(low), (group, name)
            assert found["high"] == pytest.approx(high), (group, name)
    # one seed: its mean, no interval
    held_out = b["metrics"]["policy"]["held-out success"]
    assert held_out == {"mean": 0.5, "low": None, "high": None, "n": 1, "values": [0.5]}
    assert b["metrics"]["user model"]["cav"]["mean"] == 1.0


@pytest.mark.slow
def test_intervals_are_cut_to_what_the_figure_can_be(sweep):
    _, _, summary = sweep
    metrics = summary["settings"]["training.ent_coef=0.01"]["metrics"]
    # held-out success 0.2, 0.9, 1.0: the t interval passes both 0 and 1; a share is in [0, 1]
    raw = t_interval([0.2, 0.9, 1.0])
    assert raw[1] < 0 and raw[2] > 1
    assert (metrics["policy"]["held-out success"]["low"],
            metrics["policy"]["held-out success"]["high"]) == (0.0, 1.0)
    # the same values, all alike: the interval is the point
    assert metrics["policy"]["held-out success, greedy"] == {
        "mean": 0.0, "low": 0.0, "high": 0.0, "n": 3, "values": [0.0, 0.0, 0.0]}
    # steps and seconds are no shares: at least 0, with no upper bound
    steps = metrics["training"]["steps to stop"]
    raw = t_interval([1000, 2000, 9000])
    assert raw[1] < 0 and raw[2] > 9000
    assert (steps["low"], steps["high"]) == (0.0, pytest.approx(raw[2]))
    raw = t_interval([1.0, 2.0, 4.5])
    assert raw[1] < 0 and raw[2] > 1
    assert (metrics["seconds"]["train"]["low"], metrics["seconds"]["train"]["high"]) == (
        0.0, pytest.approx(raw[2]))
    for group in ("important steps", "user model", "simulated Table 1"):
        for found in metrics[group].values():
            assert 0.0 <= found["low"] <= found["mean"] <= found["high"] <= 1.0
    # an interval inside the bounds is the t interval itself
    raw = t_interval([0.4, 0.5, 0.6])
    assert 0 < raw[1] < raw[2] < 1
    found = metrics["simulated Table 1"]["exact: random"]
    assert (found["low"], found["high"]) == (pytest.approx(raw[1]), pytest.approx(raw[2]))


@pytest.mark.slow
def test_sweep_html(sweep):
    out, jobs, summary = sweep
    page = (out / "sweep.html").read_text()
    for name in summary["settings"]:
        assert name in page
    assert page.count("data:image/png;base64,") == len(GROUPS)  # one plot per group
    for group in GROUPS:
        assert f">{group}<" in page
    assert "4 of 6 runs finished" in page
    assert "failed: training.ent_coef=0.03/seed-2: RunFolderError: it broke" in page
    assert "training.ent_coef=0.03/seed-1, training.ent_coef=0.03/seed-2" in page  # missing
    plots = sorted(p.name for p in (out / "sweep_plots").iterdir())
    assert plots == [f"{i}.png" for i in range(len(GROUPS))]
    # no temporary file left of any atomic write
    assert not [p for p in out.rglob(".*") if re.search(r"\.[0-9a-f]{12}", p.name)]


@pytest.mark.slow
def test_a_setting_with_no_finished_run(tmp_path):
    """A setting whose every run failed: its row says so, and the plots of the others are
    drawn without it."""
    manifest = write_tiny(tmp_path / "tiny.yaml")
    out = tmp_path / "sweep"
    jobs = plan_sweep(manifest, [0, 1], [parse_setting("training.gamma=0.9,0.99")], out)
    for job, data in zip(jobs[:2], RUNS_A):
        job.folder.mkdir(parents=True)
        (job.folder / "results.json").write_text(json.dumps(
            {**data, "manifest": job.manifest, "xar_version": __version__}))
    summary = aggregate(out, jobs)
    assert summary["finished"] == 2 and summary["failed"] == {}
    empty = summary["settings"]["training.gamma=0.99"]
    assert empty["runs"] == [] and empty["metrics"] == {} and len(empty["missing"]) == 2
    page = (out / "sweep.html").read_text()
    assert page.count("data:image/png;base64,") == len(GROUPS)
    assert "training.gamma=0.99" in page


def test_a_sweep_with_no_finished_run(tmp_path):
    manifest = write_tiny(tmp_path / "tiny.yaml")
    jobs = plan_sweep(manifest, [0], [], tmp_path / "sweep")
    summary = aggregate(tmp_path / "sweep", jobs, {"seed-0": "boom"})
    assert summary == {"runs": 1, "finished": 0, "not_learned": 0, "failed": {"seed-0": "boom"},
                       "settings": {"default": {"setting": {}, "runs": [], "missing": ["seed-0"],
                                                "not_learned": [], "metrics": {}}}}
    page = (tmp_path / "sweep" / "sweep.html").read_text()
    assert "0 of 1 runs finished" in page and "data:image/png" not in page


def test_runs_whose_agent_did_not_learn_are_counted_apart(tmp_path):
    manifest = write_tiny(tmp_path / "tiny.yaml")
    jobs = plan_sweep(manifest, [0, 1, 2], [], tmp_path / "sweep")
    for job, learned in zip(jobs, [True, False, None]):  # None: a run of an older xar
        job.folder.mkdir(parents=True)
        policy = {"success_rate": 0.99 if learned is not False else 0.2,
                  **({} if learned is None else {"learned": learned})}
        (job.folder / "results.json").write_text(json.dumps(
            {"policy": policy, "manifest": job.manifest, "xar_version": __version__}))
    summary = aggregate(tmp_path / "sweep", jobs)
    assert summary["finished"] == 3 and summary["not_learned"] == 1
    assert summary["settings"]["default"]["not_learned"] == ["seed-1"]
    page = (tmp_path / "sweep" / "sweep.html").read_text()
    assert "3 of 3 runs finished, 1 of them with an agent that did not learn" in page
