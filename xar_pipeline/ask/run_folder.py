"""Opening a finished run folder to be asked: :func:`open_run` reads the run folder once and
returns the asker of its study: the key/door world's (:mod:`~xar_pipeline.ask.scenario`, for
every study the scenario pipeline runs: the key/door room, any MiniGrid env; the paper's
explanations under its six conditions, with the user's map estimated from the questions) or a
tabular study's (:mod:`~xar_pipeline.ask.tabular`: the grid world's probabilities of success,
the pet robot's survival and preference reasons). ``asker.ask(text, scenario, condition,
session)`` answers one question; every question it cannot answer is an
:class:`~xar_pipeline.ask.questions.AskError` of one line.
"""

from __future__ import annotations

from pathlib import Path

from xar_pipeline.ask.questions import AskError
from xar_pipeline.errors import shown
from xar_pipeline.run.results import read_results

#: the studies whose run folders can be asked, env.id -> what answers
ASKABLE = ("keydoor", "minigrid", "gridworld", "aibo_survival", "aibo_preferences")


def open_run(run_dir: str | Path):
    """The asker of the finished run in ``run_dir``; an :class:`AskError` naming what is
    wrong for a folder that is missing, holds no finished run, or one of a study that cannot
    be asked. Its results.json is read bounded (:func:`~xar_pipeline.run.results.
    read_results`), and the asker checks each field it uses: a run folder is anyone's."""
    run = Path(run_dir).resolve()
    results, study = read_results(run, AskError, "to ask about")
    if study not in ASKABLE:
        raise AskError(f"{run_dir}: a run of the {shown(study)} study; xar ask answers runs of "
                       f"{', '.join(ASKABLE)}")
    from xar_pipeline.run.registry import STUDIES

    if STUDIES[study].has_world:
        from xar_pipeline.ask.scenario import ScenarioAsker

        return ScenarioAsker(run, results)
    from xar_pipeline.ask.tabular import TabularAsker

    return TabularAsker(run, results)
