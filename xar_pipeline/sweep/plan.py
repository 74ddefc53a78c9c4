"""What a sweep runs: one run folder per combination of seed and ``--set`` values.

    jobs = plan_sweep(Path("experiments/paper.yaml"), parse_seeds("0-4"),
                      [parse_setting("training.ent_coef=0.01,0.03")], Path("runs/sweep"))

Each job is the manifest with its root ``seed`` and the setting's fields replaced, checked as
``xar validate`` checks a manifest (a typo in a field is an error naming it, before anything
runs), and a folder ``DIR/SETTING/seed-N`` (``DIR/seed-N`` without ``--set``). A job is
finished when its folder holds a ``results.json`` written for the same resolved manifest by
the same xar version: a sweep started again skips it.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from xar_pipeline._files import read_json
from xar_pipeline._version import __version__
from xar_pipeline.config import parse_yaml_text, read_yaml
from xar_pipeline.errors import ManifestError, XarError, shown
from xar_pipeline.run.registry import parse_manifest
from xar_pipeline.run.results import RESULTS_LIMIT

MAX_JOBS = 10_000
_SEEDS = re.compile(r"([0-9]{1,9})(?:-([0-9]{1,9}))?")
_FOLDER = re.compile(r"[A-Za-z0-9_.,=+\-\[\]]{1,200}")
_FIELD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


class SweepError(XarError):
    """A sweep cannot be planned, run or aggregated as asked."""


@dataclass(frozen=True)
class Setting:
    """One combination of ``--set`` values: ``{"training.ent_coef": 0.01}``."""

    values: tuple[tuple[str, Any], ...]

    @property
    def name(self) -> str:
        """The folder it runs in: ``training.ent_coef=0.01`` (fields joined by ``,``)."""
        return ",".join(f"{path}={_text(value)}" for path, value in self.values) or "default"


@dataclass(frozen=True)
class Job:
    setting: Setting
    seed: int
    manifest: dict  # the resolved manifest (defaults filled in), as results.json records it
    folder: Path

    @property
    def name(self) -> str:
        return job_name(self.setting, self.seed)

    def results(self) -> dict | None:
        """The folder's ``results.json`` if it is this job's (same manifest, same xar)."""
        try:
            results = read_json(self.folder / "results.json", RESULTS_LIMIT, SweepError,
                                "results file", "the results.json a run wrote",
                                inside=self.folder)
        except SweepError:  # missing, cut short, or not a file: the job runs (again)
            return None
        ours = (isinstance(results, dict) and results.get("manifest") == self.manifest
                and results.get("xar_version") == __version__)
        return results if ours else None

    def finished(self) -> bool:
        """Whether the folder holds this job's results."""
        return self.results() is not None


def parse_seeds(text: str) -> list[int]:
    """``"0-4,10"`` -> ``[0, 1, 2, 3, 4, 10]``: ranges (both ends included) and single seeds."""
    seeds: dict[int, None] = {}  # in the order given, each once
    for part in str(text).split(","):
        match = _SEEDS.fullmatch(part.strip())
        if match is None:
            raise SweepError(f"--seeds: got {shown(text)}; allowed: seeds and ranges, e.g. "
                             "0-19 or 0,3,5-7")
        low, high = int(match[1]), int(match[2] or match[1])
        if high < low or high - low >= MAX_JOBS:
            raise SweepError(f"--seeds: {part.strip()}: allowed: a range low-high with low <= "
                             f"high, at most {MAX_JOBS:,} seeds")
        seeds.update(dict.fromkeys(range(low, high + 1)))
        if len(seeds) > MAX_JOBS:
            raise SweepError(f"--seeds: got {shown(text)}, more than {MAX_JOBS:,} seeds; "
                             f"allowed: at most {MAX_JOBS:,} seeds in all")
    return list(seeds)


def parse_setting(text: str) -> tuple[str, list[Any]]:
    """``"training.ent_coef=0.01,0.03"`` -> ``("training.ent_coef", [0.01, 0.03])``; each
    value is read by the manifest's own reader, with its limits (``0.01`` a number, ``true``
    a flag, ``[64, 64]`` a list; no alias bomb, date or 5,000-digit number), so that it
    means what it would in the manifest."""
    path, sep, values = str(text).partition("=")
    path = path.strip()
    if not sep or not _FIELD.fullmatch(path) or not values.strip():
        raise SweepError(f"--set: got {shown(text)}; allowed: FIELD=VALUE[,VALUE...], e.g. "
                         "training.ent_coef=0.01,0.03")
    parsed = []
    for value in _split_values(values):
        try:
            parsed.append(parse_yaml_text(value, f"--set {path}: value {shown(value)}"))
        except ManifestError as exc:
            raise SweepError(str(exc)) from None
    return path, parsed


def plan_sweep(manifest_path: Path, seeds: Sequence[int],
               settings: Sequence[tuple[str, list[Any]]], out: Path) -> list[Job]:
    """Every job of the sweep, settings in the order given, seeds within each."""
    base = read_yaml(Path(manifest_path))
    if not isinstance(base, dict):
        raise ManifestError(f"{manifest_path}: top level: expected a mapping")
    paths = [path for path, _ in settings]
    if len(set(paths)) != len(paths):
        raise SweepError(f"--set: a field given twice ({', '.join(paths)}); give its values "
                         "once, comma-separated")
    if "seed" in paths:
        raise SweepError("--set seed: the sweep's seeds are --seeds (e.g. --seeds 0-4); "
                         "allowed: --set of the other fields")
    runs = math.prod(len(values) for _, values in settings) * len(seeds)
    if not 1 <= runs <= MAX_JOBS:  # counted before a combination is built
        raise SweepError(f"the sweep has {runs:,} runs; allowed: 1 to {MAX_JOBS:,}")
    combinations = itertools.product(*(values for _, values in settings))
    jobs, names, manifests = [], set(), {}
    for combination in combinations:
        setting = Setting(tuple(zip(paths, combination)))
        if setting.name.casefold() in names:  # one folder, also where case is ignored
            raise SweepError(f"--set: {shown(setting.name)} comes twice (values that read "
                             "alike, e.g. 0.1 and 0.10, or x and X); give each value once")
        names.add(setting.name.casefold())
        if not _FOLDER.fullmatch(setting.name):
            raise SweepError(f"--set: {shown(setting.name)} names the setting's folder; "
                             "allowed values: numbers, flags, lists and words of letters, "
                             "digits, _ and -")
        for seed in seeds:
            data = copy.deepcopy(base)
            for path, value in (("seed", seed), *setting.values):
                _set_field(data, path, value, manifest_path)
            source = f"{manifest_path} with {setting.name}, seed {seed}"
            manifest = parse_manifest(data, source=source).to_dict()
            twin = manifests.setdefault(json.dumps(manifest, sort_keys=True), setting.name)
            if twin != setting.name:  # 0 and 0.0: two folders, one run
                raise SweepError(f"--set: {setting.name} and {twin} are the same manifest; "
                                 "give each value once")
            jobs.append(Job(setting, seed, manifest, out / job_name(setting, seed)))
    return jobs


def job_name(setting: Setting, seed: int) -> str:
    """``SETTING/seed-N``, or ``seed-N`` for a sweep of seeds alone."""
    return f"{setting.name}/seed-{seed}" if setting.values else f"seed-{seed}"


def _set_field(data: dict, path: str, value: Any, source: Path) -> None:
    """Replace ``data``'s field at the dotted ``path`` (sections are made where missing; the
    manifest's check then says whether the field exists)."""
    *sections, name = path.split(".")
    where = data
    for i, section in enumerate(sections):
        if where.get(section) is None:  # missing, or written empty (``importance:``)
            where[section] = {}
        where = where[section]
        if not isinstance(where, dict):
            raise SweepError(f"--set {path}: {'.'.join(sections[:i + 1])} in {source} is not a "
                             "section; allowed: a field of a section, e.g. training.ent_coef")
    where[name] = value


def _split_values(text: str) -> list[str]:
    """Values split at commas outside brackets: ``[64,64],[128,128]`` is two values."""
    values, depth, current = [], 0, ""
    for char in text:
        if char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        if char == "," and depth == 0:
            values.append(current.strip())
            current = ""
        else:
            current += char
    values.append(current.strip())
    if any(not v for v in values):
        raise SweepError(f"--set: an empty value in {shown(text)}")
    return values


def _text(value: Any) -> str:
    """A value as a folder name shows it: ``0.01``, ``true``, ``[64,64]``."""
    return json.dumps(value, separators=(",", ":")).strip('"')
