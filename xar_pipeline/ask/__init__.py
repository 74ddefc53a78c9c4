"""Ask a trained robot: why / why-not questions about a finished run folder, with no
retraining (``xar ask RUN "..."``, ``xar serve RUN``).

:func:`open_run` (:mod:`~xar_pipeline.ask.run_folder`) reads the run folder once and returns
the asker of its study (:mod:`~xar_pipeline.ask.scenario` or :mod:`~xar_pipeline.ask.tabular`);
``asker.ask(text, scenario, condition, session)`` answers one question; every question it
cannot answer is an :class:`AskError` (:mod:`~xar_pipeline.ask.questions`) of one line. This
file only hands those names on.
"""

from __future__ import annotations

from xar_pipeline.ask.questions import AskError, Question, parse_question, question_text
from xar_pipeline.ask.run_folder import ASKABLE, open_run

__all__ = ["ASKABLE", "AskError", "Question", "open_run", "parse_question", "question_text"]
