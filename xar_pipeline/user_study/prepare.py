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
over (its answers are beside it).
"""

from __future__ import annotations

import csv
import io
import json
import os
import secrets
import shutil
from pathlib import Path
from typing import Sequence

import numpy as np

from xar_pipeline._files import write_atomic
from xar_pipeline._version import __version__
from xar_pipeline.envs.grid import DIRECTION_NAMES
from xar_pipeline.errors import StudyError, XarError, shown
from xar_pipeline.run.results import read_results
from xar_pipeline.run.seeds import derive
from xar_pipeline.scenario.results import ScenarioResult
from xar_pipeline.user_study.design import DESIGNS, schedule
from xar_pipeline.user_study.questionnaire import DEFAULT_YAML
from xar_pipeline.user_study.study import SCHEDULE_COLUMNS, STUDY_FILE, is_study_folder

MEDIA = ("panels", "sentence", "both")
#: letters and digits no one misreads (no 0/o, 1/l/i): a code is typed from a printed sheet
CODE_ALPHABET = "abcdefghjkmnpqrstuvwxyz23456789"
CODE_LENGTH = 10  # 31**10: nobody guesses another participant's code
MAX_PARTICIPANTS = 100_000


def prepare_study(run_dir: str | Path, out: str | Path, participants: int = 24,
                  design: str = "latin-square", medium: str = "both", seed: int = 0,
                  scenarios: Sequence[str] | None = None) -> Path:
    """Write the study folder ``out`` for the run in ``run_dir`` (see the module docstring).

    ``scenarios``: the ids to show (default: every scenario with a user model and
    explanations, in the run's order). Raises :class:`StudyError` naming the option.
    """
    run, out = Path(run_dir), Path(out)
    if medium not in MEDIA:
        raise StudyError(f"--medium: got {shown(medium)}; allowed: {', '.join(MEDIA)}")
    if design not in DESIGNS:
        raise StudyError(f"--design: got {shown(design)}; allowed: {', '.join(DESIGNS)}")
    if not 1 <= participants <= MAX_PARTICIPANTS:
        raise StudyError(f"--participants: got {participants}; allowed: 1 to "
                         f"{MAX_PARTICIPANTS:,}")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        what = "a study" if is_study_folder(out) else "not an empty folder"
        raise StudyError(f"--out {out}: is {what}; a study is prepared into a new folder (an "
                         "existing one may hold answers, which are never written over)")
    world, chosen = _study_scenarios(run, scenarios)
    conditions = list(chosen[0].conditions)
    try:
        visits = schedule(participants, [s.id for s in chosen], conditions, design, seed)
    except ValueError as exc:
        raise StudyError(f"--participants: {exc}") from None

    building = out.with_name(f".{out.name}.preparing-{secrets.token_hex(4)}")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        building.mkdir()
    except OSError as exc:
        raise StudyError(f"--out {out}: cannot be created ({exc.strerror}); allowed: a new "
                         "folder in a folder you can write to") from None
    try:
        for scenario in chosen:  # before anything is written: a run missing a panel
            for panel in (p for c in scenario.conditions.values() for p in c.panels):
                if not (run / panel).is_file():
                    raise StudyError(f"{run / panel}: missing; the run folder {run} is "
                                     "incomplete: run its manifest again")
        try:
            entries = [_scenario_entry(world, run, building, scenario, derive(seed, i))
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
    finally:
        if building.exists():
            shutil.rmtree(building)
    return out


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


def _scenario_entry(world, run: Path, folder: Path, scenario: ScenarioResult, seed: int
                    ) -> dict:
    """One scenario of ``study.json``, its images written under ``folder/images/ID/``: the
    situation (the room as the participant believes it, the robot at its start) and the maps
    of question 1 (the robot's first: the right answer), in a shuffled order."""
    images = Path("images") / scenario.id
    user = scenario.user_model
    world.render_room(scenario.layout, folder / images / "situation.png", user.true,
                      coordinates=True)
    rooms = world.question_maps(scenario)
    order = np.random.default_rng(seed).permutation(len(rooms))
    maps = []
    for i in order:
        name = world.map_id(rooms[i])
        image = images / f"map_{name}.png"
        world.render_room(scenario.layout, folder / image, rooms[i], coordinates=True)
        maps.append({"id": name, "image": str(image)})
    first = scenario.scenes[0]
    state = tuple(first.transition.state)
    explanations = {}
    for name, condition in scenario.conditions.items():
        panels = []
        for number, panel in enumerate(condition.panels, start=1):
            image = images / f"{name}_{number}.png"
            (folder / image).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(run / panel, folder / image)
            panels.append(str(image))
        explanations[name] = {"text": condition.text, "panels": panels}
    believed = world.map_room(scenario.layout, user.true)
    return {"id": scenario.id, "situation": str(images / "situation.png"),
            "robot": {"x": state[0], "y": state[1], "facing": DIRECTION_NAMES[state[2]],
                      "next_action": world.action_words(believed, state,
                                                        first.transition.action)},
            "queries": list(scenario.queries), "true_map": world.map_id(rooms[0]),
            "maps": maps, "explanations": explanations}


def _schedule_csv(visits) -> str:
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(SCHEDULE_COLUMNS)
    codes: set[str] = set()
    for p, participant in enumerate(visits, start=1):
        code = new_code(codes)
        for order, visit in enumerate(participant, start=1):
            writer.writerow((f"p{p:03d}", code, order, visit.scenario, visit.condition))
    return text.getvalue()


def new_code(taken: set[str]) -> str:
    """A participant code no one else has (added to ``taken``)."""
    while True:
        code = "".join(secrets.choice(CODE_ALPHABET) for _ in range(CODE_LENGTH))
        if code not in taken:
            taken.add(code)
            return code
