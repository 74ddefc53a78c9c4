"""``xar study RUN --out STUDY``: a user study people take in a browser, from a finished run of
any study the scenario pipeline runs (the key/door room, a MiniGrid env).

The study folder holds everything the server needs, so it can be moved or served without the
run:

- ``study.json``: each scenario's situation (the room as the participant believes it, the
  robot in it, its next action, the question put to it), its four maps for question 1 (in
  the shuffled order they are shown in) and every condition's explanation (sentence and
  panels); the medium (panels, sentence or both) and the study's id;
- ``schedule.csv``: who sees which scenario under which condition, in order, with each
  participant's code (the part of their link that lets them in);
- ``questionnaire.yaml``: the questions (edit before the study starts);
- ``images/``: the situations, the maps and the panels, as PNG;
- ``admin_token``: the admin page's password (readable by its owner only).

The folder is built under a temporary name and renamed into place at the end, so a prepare
that fails or is interrupted leaves no half-made study; an existing study is never written
over (its answers are beside it), and none is made inside a run folder (``xar serve RUN``
must never reach its codes and token).

The run's ``results.json`` is not trusted: a scenario id, a condition or a map that names a
file must be a name by the id rule (:data:`~xar_pipeline.config.FILE_NAME`), and every panel
copied a plain file inside the run folder (no absolute path, no ``..``, no link out).
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
from pathlib import Path, PurePath
from typing import Sequence

import numpy as np

from xar_pipeline._files import confined_to, is_inside, read_bounded, write_atomic
from xar_pipeline._version import __version__
from xar_pipeline.envs.grid import DIRECTION_NAMES
from xar_pipeline.errors import FileWriteError, StudyError, XarError, shown
from xar_pipeline.evaluation.analyze import csv_line
from xar_pipeline.run.folder import MARKER
from xar_pipeline.run.results import read_results
from xar_pipeline.run.seeds import derive
from xar_pipeline.scenario.results import ScenarioResult
from xar_pipeline.user_study.design import DESIGNS, schedule
from xar_pipeline.user_study.questionnaire import DEFAULT_YAML
from xar_pipeline.user_study.study import (
    MEDIA,
    SCHEDULE_COLUMNS,
    STUDY_FILE,
    file_name,
    is_study_folder,
)

#: letters and digits no one misreads (no 0/o, 1/l/i): a code is typed from a printed sheet
CODE_ALPHABET = "abcdefghjkmnpqrstuvwxyz23456789"
CODE_LENGTH = 10  # 31**10: nobody guesses another participant's code
MAX_PARTICIPANTS = 100_000
MAX_PANEL_BYTES = 64 * 2**20  # a panel is some 20 KB


def prepare_study(run_dir: str | Path, out: str | Path, participants: int = 24,
                  design: str = "latin-square", medium: str = "both", seed: int = 0,
                  scenarios: Sequence[str] | None = None) -> Path:
    """Write the study folder ``out`` for the run in ``run_dir`` (see the module docstring).

    ``scenarios``: the ids to show (default: every scenario with a user model and
    explanations, in the run's order). Raises :class:`StudyError` naming the option.
    """
    run, out = Path(run_dir), Path(out)
    _check_options(participants, design, medium)
    _check_out(run, out)
    world, chosen = _study_scenarios(run, scenarios)
    conditions = list(chosen[0].conditions)
    try:
        visits = schedule(participants, [s.id for s in chosen], conditions, design, seed)
    except ValueError as exc:
        raise StudyError(f"--participants: {exc}") from None
    panels = _panel_files(run, chosen)  # before anything is written
    building = out.with_name(f".{out.name}.preparing-{secrets.token_hex(4)}")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        building.mkdir()
    except OSError as exc:
        raise StudyError(f"--out {out}: cannot be created ({exc.strerror}); allowed: a new "
                         "folder in a folder you can write to") from None
    try:
        with confined_to(building):
            entries = [_scenario_entry(world, run, building, scenario, derive(seed, i), panels)
                       for i, scenario in enumerate(chosen)]
            study = {"xar_version": __version__, "study_id": secrets.token_hex(8),
                     "run": str(run.resolve()), "design": design, "medium": medium,
                     "seed": seed, "conditions": conditions, "scenarios": entries}
            _write_files(building, study, visits)
        if out.exists():
            out.rmdir()  # the empty folder the caller made
        os.rename(building, out)
    except OSError as exc:  # a full disk, a folder made read-only meanwhile
        raise StudyError(f"--out {out}: cannot write {exc.filename or out} "
                         f"({exc.strerror}); nothing of the study was kept") from None
    except FileWriteError as exc:  # the same, met by write_atomic
        raise StudyError(f"--out {out}: {exc}; nothing of the study was kept") from None
    finally:
        if building.exists():
            shutil.rmtree(building)
    return out


def _check_options(participants: int, design: str, medium: str) -> None:
    if medium not in MEDIA:
        raise StudyError(f"--medium: got {shown(medium)}; allowed: {', '.join(MEDIA)}")
    if design not in DESIGNS:
        raise StudyError(f"--design: got {shown(design)}; allowed: {', '.join(DESIGNS)}")
    if not 1 <= participants <= MAX_PARTICIPANTS:
        raise StudyError(f"--participants: got {participants}; allowed: 1 to "
                         f"{MAX_PARTICIPANTS:,}")


def _check_out(run: Path, out: Path) -> None:
    """``out`` is a new or empty folder outside every run folder: a study inside one would be
    among the run's files (``xar serve RUN`` serves only its report and panels, but a copy of
    the run would carry the study's codes and token along)."""
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        what = "a study" if is_study_folder(out) else "not an empty folder"
        raise StudyError(f"--out {out}: is {what}; a study is prepared into a new folder (an "
                         "existing one may hold answers, which are never written over)")
    real = Path(os.path.realpath(out))
    inside = run if is_inside(out, run) else next(
        (folder for folder in (real, *real.parents) if (folder / MARKER).is_file()), None)
    if inside is not None:
        raise StudyError(f"--out {out}: inside the run folder {inside}; allowed: a folder "
                         "outside every run folder (a study's schedule and token are not a "
                         "run's files)")


def _panel_files(run: Path, chosen: Sequence[ScenarioResult]) -> dict[str, Path]:
    """Every panel of the ``chosen`` scenarios (as results.json gives it) -> its file in the
    run folder (:func:`_panel_file`)."""
    files = {}
    for scenario in chosen:
        for panel in (p for c in scenario.conditions.values() for p in c.panels):
            files[_checked(run, scenario.id, panel)] = _panel_file(run, panel)
    return files


def _checked(run: Path, scenario: str, panel: object) -> str:
    """``panel`` if it is a relative path with no ``..``; else a :class:`StudyError`."""
    if not isinstance(panel, str) or not panel or PurePath(panel).is_absolute() \
            or ".." in PurePath(panel).parts:
        raise StudyError(f"{run / 'results.json'}: scenario {scenario}: panel {shown(panel)}; "
                         "allowed: a relative path to a PNG file inside the run folder "
                         "(panels/...)")
    return panel


def _panel_file(run: Path, panel: str) -> Path:
    """The file of ``panel`` (:func:`_checked`) in the run folder, resolved: a plain file
    inside the run, through any link."""
    found = run / panel
    if not is_inside(found, run):
        raise StudyError(f"{found}: leads out of the run folder {run} (a link); allowed: a "
                         "PNG file inside the run folder")
    if not found.is_file():
        raise StudyError(f"{found}: missing (or not a file); the run folder {run} is "
                         "incomplete: run its manifest again")
    return Path(os.path.realpath(found))


def _write_files(building: Path, study: dict, visits) -> None:
    """study.json, the questionnaire, the schedule and the admin token, into ``building``."""
    write_atomic(building / STUDY_FILE, lambda tmp: tmp.write_text(
        json.dumps(study, indent=1), encoding="utf-8"))
    write_atomic(building / "questionnaire.yaml",
                 lambda tmp: tmp.write_text(DEFAULT_YAML, encoding="utf-8"))
    write_atomic(building / "schedule.csv", lambda tmp: tmp.write_text(
        _schedule_csv(visits), encoding="utf-8"))
    token = os.open(building / "admin_token", os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(token, "w", encoding="utf-8") as file:  # readable by its owner only
        file.write(secrets.token_urlsafe(18) + "\n")


def _study_scenarios(run: Path, wanted: Sequence[str] | None) -> tuple[object, list]:
    """The run's world, and its scenarios a study can show: each with a user model (the
    participant's map) and the conditions' explanations."""
    from xar_pipeline.run.registry import STUDIES, parse_manifest, world_of

    results, study = read_results(run, StudyError, "to build a study from")
    if study not in STUDIES or not STUDIES[study].has_world:
        allowed = ", ".join(name for name, s in STUDIES.items() if s.has_world)
        raise StudyError(f"{run}: a run of the {study!r} study; xar study builds user studies "
                         f"of the scenario pipeline's runs (env.id {allowed})")
    data = {k: v for k, v in results["manifest"].items() if k != "policy"}
    try:
        world = world_of(parse_manifest(data, source=str(run / "results.json")))
    except XarError as exc:
        raise StudyError(f"{run}: its results.json holds no manifest this xar reads ({exc})"
                         ) from None
    try:
        found = [ScenarioResult.from_dict(s, world) for s in results["scenarios"]]
    except (ValueError, KeyError, TypeError) as exc:
        raise StudyError(f"{run / 'results.json'}: not the results of a run xar wrote "
                         f"({exc!r}); run the manifest again") from None
    where = f"{run / 'results.json'}: scenario"
    for scenario in found:  # its id names a folder of images/, its conditions files there
        file_name(scenario.id, "id", where)
        for condition in scenario.conditions or ():
            file_name(condition, "condition", f"{where} {scenario.id}")
    usable = [s for s in found if s.user_model is not None and s.conditions]
    if not usable:
        raise StudyError(f"{run}: no scenario has both a user model (the participant's map) "
                         "and explanations; a study needs scenarios with user_model queries")
    if wanted is None:
        return world, usable
    by_id = {s.id: s for s in usable}
    for name in wanted:
        if name not in by_id:
            raise StudyError(f"--scenarios: got {shown(name)}; allowed: "
                             f"{', '.join(by_id)}")
    if len(set(wanted)) != len(wanted) or not wanted:
        raise StudyError(f"--scenarios: got {', '.join(wanted) or 'none'}; allowed: one or "
                         "more scenarios, each once")
    return world, [by_id[name] for name in wanted]


def _scenario_entry(world, run: Path, folder: Path, scenario: ScenarioResult, seed: int,
                    panels: dict[str, Path]) -> dict:
    """One scenario of ``study.json``, its images written under ``folder/images/ID/``: the
    situation (the room as the participant believes it, the robot at its start), the maps
    of question 1 (the robot's first: the right answer), in a shuffled order, and each
    condition's panels (``panels``: the run's file of each, checked)."""
    images = Path("images") / scenario.id
    user = scenario.user_model
    world.render_room(scenario.layout, folder / images / "situation.png", user.true,
                      coordinates=True)
    rooms = world.question_maps(scenario)
    order = np.random.default_rng(seed).permutation(len(rooms))
    maps = []
    for i in order:
        name = file_name(world.map_id(rooms[i]), "map",
                         f"{run / 'results.json'}: scenario {scenario.id}")
        image = images / f"map_{name}.png"
        world.render_room(scenario.layout, folder / image, rooms[i], coordinates=True)
        maps.append({"id": name, "image": str(image)})
    first = scenario.scenes[0]
    state = tuple(first.transition.state)
    explanations = {name: {"text": condition.text, "panels": [
        _copy_panel(run, panels[panel], folder, images / f"{name}_{number}.png")
        for number, panel in enumerate(condition.panels, start=1)]}
        for name, condition in scenario.conditions.items()}
    believed = world.map_room(scenario.layout, user.true)
    return {"id": scenario.id, "situation": str(images / "situation.png"),
            "robot": {"x": state[0], "y": state[1], "facing": DIRECTION_NAMES[state[2]],
                      "next_action": world.action_words(believed, state,
                                                        first.transition.action)},
            "queries": list(scenario.queries), "true_map": world.map_id(rooms[0]),
            "maps": maps, "explanations": explanations}


def _copy_panel(run: Path, panel: Path, folder: Path, image: Path) -> str:
    """The run's ``panel`` copied to ``folder/image``: read once, a plain file of the run
    (:func:`~xar_pipeline._files.read_bounded`), and written atomically; ``image`` as text."""
    data = read_bounded(panel, MAX_PANEL_BYTES, StudyError, "panel",
                        "a PNG panel of the run", inside=run)
    write_atomic(folder / image, lambda tmp: tmp.write_bytes(data))
    return str(image)


def _schedule_csv(visits) -> str:
    """schedule.csv's text, a cell a spreadsheet would run written as
    :func:`~xar_pipeline.evaluation.analyze.csv_line` writes it."""
    lines = [csv_line(SCHEDULE_COLUMNS)]
    codes: set[str] = set()
    for p, participant in enumerate(visits, start=1):
        code = new_code(codes)
        lines += [csv_line((f"p{p:03d}", code, order, visit.scenario, visit.condition))
                  for order, visit in enumerate(participant, start=1)]
    return "".join(lines)


def new_code(taken: set[str]) -> str:
    """A participant code no one else has (added to ``taken``)."""
    while True:
        code = "".join(secrets.choice(CODE_ALPHABET) for _ in range(CODE_LENGTH))
        if code not in taken:
            taken.add(code)
            return code
