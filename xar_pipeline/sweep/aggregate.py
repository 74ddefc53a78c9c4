"""A sweep's figures across seeds: ``sweep.json`` and ``sweep.html`` from its run folders.

Per run, :func:`run_metrics` reads the figures of its ``results.json`` (whatever the study
wrote of them); per setting, each figure's mean and 95 % t interval across the seeds that
have it. The figures, in groups (one plot each):

- **policy**: success on held-out layouts (sampling, as the agent acts) and greedy;
- **training**: the training steps to the stop rule (or the budget);
- **plans**: how many of the run's scenarios have a plan to explain (the policy found a way
  to the goal); the shares of important steps are of these;
- **important steps**: the share of the scenarios' plans whose key / door / goal step is
  important (the kinds of :func:`~xar_pipeline.studies.keydoor.steps.step_kinds`; key/door runs only);
- **user model**: the share of scenarios whose user map each method (CAV, posterior,
  AND-search) estimated right;
- **simulated Table 1**: each simulated observer's question 1 accuracy per condition;
- **seconds**: each stage's time (the machine's load moves these: compare them within one
  sweep only).

Every interval is cut to what its figure can be: [0, 1] for a share (every group but the
training steps, the plans and the seconds), at least 0 for the rest.
"""

from __future__ import annotations

import math
from collections import namedtuple
from pathlib import Path
from typing import Any, Mapping, Sequence

from xar_pipeline._files import write_json
from xar_pipeline.evaluation.statistics import mean_interval
from xar_pipeline.present.plots import save_figure
from xar_pipeline.present.report import Section, figure, paragraph, table, write_report
from xar_pipeline.studies.keydoor.steps import step_kinds

SWEEP_JSON, SWEEP_HTML = "sweep.json", "sweep.html"
IMPORTANT_KINDS = ("key", "door", "goal")
METHODS = ("cav", "posterior", "and_search")
SHARE_GROUPS = ("important steps", "user model", "simulated Table 1")
_Step = namedtuple("_Step", "state action next_state terminated")


#: the largest figure taken from a run: more steps or seconds than any run has, and small
#: enough that a mean and interval of 10,000 of them stay finite
MAX_FIGURE = 1e15


def run_metrics(results: Mapping[str, Any]) -> dict[str, dict[str, float]]:
    """``{group: {figure: value}}`` of one run's ``results.json``; a figure the run does not
    have is left out (a grid-world run has no user model), and so is one it has as anything
    but a number the figure can be (a NaN: no episode; a flag, a text, a list, a share over
    1 or a negative count in a file xar did not write): :func:`figure_value`."""
    groups: dict[str, dict[str, float]] = {}

    def add(group: str, name: str, value: Any) -> None:
        number = figure_value(value, is_share(group, name))
        if number is not None:
            groups.setdefault(group, {})[name] = number

    policy = _mapping(results.get("policy"))
    add("policy", "held-out success", policy.get("success_rate"))
    add("policy", "held-out success, greedy", _mapping(policy.get("greedy")).get("success_rate"))
    add("training", "steps to stop", policy.get("timesteps"))
    scenarios = [s for s in _list(results.get("scenarios")) if isinstance(s, dict)]
    if _mapping(_mapping(results.get("manifest")).get("env")).get("id") == "keydoor":
        plans = [s["scenes"] for s in scenarios if _list(s.get("scenes"))]
        add("plans", "scenarios with a plan", len(plans))  # the shares below are of these
        for kind in IMPORTANT_KINDS:
            flags = [flag for flag in (_important(plan, kind) for plan in plans)
                     if flag is not None]
            if flags:
                add("important steps", f"{kind} step important", sum(flags) / len(flags))
    users = [s["user_model"] for s in scenarios if isinstance(s.get("user_model"), dict)]
    for method in METHODS:
        right = [_mapping(u.get(method)).get("correct") for u in users]
        right = [flag for flag in right if isinstance(flag, bool)]
        if right:
            add("user model", method, sum(right) / len(right))
    observers = _mapping(_mapping(results.get("evaluation")).get("observers"))
    for observer, found in observers.items():
        for condition, figures in _mapping(_mapping(found).get("by_condition")).items():
            add("simulated Table 1", f"{observer}: {condition}",
                _mapping(figures).get("accuracy"))
    for stage, seconds in _mapping(results.get("timings")).items():
        add("seconds", stage, seconds)
    return groups


def figure_value(value: Any, share: bool) -> float | None:
    """``value`` as a figure: a finite number (not a flag) of at least 0, at most 1 for a
    share and :data:`MAX_FIGURE` for the rest; None for anything else."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    number = float(min(value, MAX_FIGURE + 1))  # an int of 400 digits is no float
    return number if 0 <= number <= (1 if share else MAX_FIGURE) else None


def _mapping(value: Any) -> Mapping:
    return value if isinstance(value, dict) else {}


def _list(value: Any) -> list:
    return value if isinstance(value, list) else []


def _important(plan: Sequence, kind: str) -> bool | None:
    """Whether the plan's first step of ``kind`` is important; None if it has none, or is not
    a plan of key/door steps (each a state and next state of 5 integers or more, an action,
    flags)."""
    if not all(_is_step(scene) for scene in plan):
        return None
    steps = [_Step(tuple(s["state"]), s["action"], tuple(s["next_state"]), s["terminated"])
             for s in plan]
    for scene, found in zip(plan, step_kinds(steps)):
        if found == kind:
            return bool(scene["important"])
    return None


def _is_step(scene: Any) -> bool:
    return isinstance(scene, dict) and isinstance(scene.get("action"), str) and all(
        isinstance(scene.get(key), list) and len(scene[key]) >= 5
        and all(isinstance(v, int) for v in scene[key]) for key in ("state", "next_state")) \
        and isinstance(scene.get("terminated"), bool) \
        and isinstance(scene.get("important"), bool)


def aggregate(out: Path, jobs: Sequence, failures: Mapping[str, str] | None = None) -> dict:
    """``sweep.json`` and ``sweep.html`` in ``out`` from the finished runs of ``jobs``
    (those without results are counted as missing); returns what sweep.json holds."""
    settings: dict[str, dict] = {}
    for job in jobs:
        entry = settings.setdefault(job.setting.name, {
            "setting": dict(job.setting.values), "runs": [], "missing": [], "not_learned": [],
            "metrics": {}})
        results = job.results()
        if results is None:
            entry["missing"].append(job.name)
            continue
        entry["runs"].append(job.name)
        if _mapping(results.get("policy")).get("learned") is False:
            entry["not_learned"].append(job.name)
        for group, figures in run_metrics(results).items():
            for name, value in figures.items():
                entry["metrics"].setdefault(group, {}).setdefault(name, []).append(value)
    for entry in settings.values():
        entry["metrics"] = {group: {name: _summary(values, is_share(group, name))
                                    for name, values in figures.items()}
                            for group, figures in entry["metrics"].items()}
    summary = {"runs": len(jobs), "finished": sum(len(e["runs"]) for e in settings.values()),
               "not_learned": sum(len(e["not_learned"]) for e in settings.values()),
               "failed": dict(failures or {}), "settings": settings}
    write_json(out / SWEEP_JSON, summary)
    write_report(out / SWEEP_HTML, f"xar sweep: {out.name}", _sections(out, summary))
    return summary


def _summary(values: Sequence[float], share: bool) -> dict[str, Any]:
    """Mean, 95 % t interval (None for one seed) and the values, across seeds. The interval
    is cut to what the figure can be, [0, 1] for a share and at least 0 for the rest: with
    few seeds a t interval can pass those bounds."""
    found = mean_interval(values)
    low, high = found.low, found.high
    if low is not None:  # every figure is at least 0 (steps, seconds), a share at most 1
        low, high = max(0.0, low), (min(1.0, high) if share else high)
    return {"mean": found.mean, "low": low, "high": high, "n": len(values),
            "values": list(values)}


def is_share(group: str, name: str) -> bool:
    """Whether a figure is a share (of episodes, plans, scenarios or answers) in [0, 1]."""
    return group in SHARE_GROUPS or name.startswith("held-out success")


def _sections(out: Path, summary: dict) -> list[Section]:
    settings = summary["settings"]
    names = list(settings)
    intro = [paragraph(f"{summary['finished']} of {summary['runs']} runs finished, "
                       f"{summary['not_learned']} of them with an agent that did not learn its "
                       "task (held-out success under 95 %, sampling); each figure is the mean "
                       "across seeds with its 95 % t interval.")]
    for job, error in summary["failed"].items():
        intro.append(paragraph(f"failed: {job}: {error}", "note"))
    sections = [Section("Runs", intro + [table(
        ["setting", "seeds finished", "did not learn", "missing"],
        [[name, len(e["runs"]), ", ".join(e["not_learned"]) or "-", ", ".join(e["missing"]) or "-"]
         for name, e in settings.items()])])]
    groups = list(dict.fromkeys(g for e in settings.values() for g in e["metrics"]))
    for number, group in enumerate(groups):
        figures = list(dict.fromkeys(f for e in settings.values()
                                     for f in e["metrics"].get(group, {})))
        rows = [[name] + [_cell(settings[s]["metrics"].get(group, {}).get(name)) for s in names]
                for name in figures]
        plot = _plot(out / "sweep_plots" / f"{number}.png", group, figures, settings)
        sections.append(Section(group, [table(["figure", *names], rows), figure(plot, group)]))
    return sections


def _cell(found: dict | None) -> str:
    if found is None:
        return "-"
    if found["low"] is None:
        return f"{found['mean']:.3g} (n={found['n']})"
    return f"{found['mean']:.3g} [{found['low']:.3g}, {found['high']:.3g}] (n={found['n']})"


def _plot(path: Path, group: str, figures: Sequence[str], settings: Mapping[str, dict]) -> Path:
    """Each figure's mean and interval per setting, as points with error bars. Figures named
    ``SERIES: X`` (the simulated Table 1's ``exact: wmimp``) are drawn as one series per
    SERIES over the X's, so that the observers' conditions line up."""
    import matplotlib.pyplot as plt  # xar_pipeline.present.plots has chosen the Agg backend

    split = [name.split(": ", 1) if ": " in name else ["", name] for name in figures]
    xs_of = list(dict.fromkeys(x for _, x in split))
    series = [(name, entry, kind) for name, entry in settings.items()
              for kind in dict.fromkeys(k for k, _ in split)]
    fig, ax = plt.subplots(figsize=(max(5.0, 0.8 * len(xs_of) + 2.5), 3.4))
    width = 0.8 / max(1, len(series))
    for i, (name, entry, kind) in enumerate(series):
        xs, means, below, above = [], [], [], []
        for figure_name, (k, x) in zip(figures, split):
            found = entry["metrics"].get(group, {}).get(figure_name)
            if k != kind or found is None or not math.isfinite(found["mean"]):
                continue
            xs.append(xs_of.index(x) + (i - (len(series) - 1) / 2) * width)
            means.append(found["mean"])
            low = found["low"] if found["low"] is not None else found["mean"]
            high = found["high"] if found["high"] is not None else found["mean"]
            below.append(max(0.0, found["mean"] - low))  # matplotlib refuses a negative bar
            above.append(max(0.0, high - found["mean"]))
        label = ", ".join(part for part in (name if len(settings) > 1 else "", kind) if part)
        ax.errorbar(xs, means, yerr=[below, above], fmt="o", capsize=3, label=label or None)
    ax.set_xticks(range(len(xs_of)), xs_of, rotation=30, ha="right", fontsize=8)
    ax.set_title(group)
    ax.grid(axis="y", alpha=0.3)
    if len(series) > 1:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)
