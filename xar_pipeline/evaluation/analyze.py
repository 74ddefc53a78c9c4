"""``xar analyze ANSWERS.csv``: the paper's analysis (§IV-C, Tables 1, 2 and 4) of real answers.

The answers file
----------------
A CSV file (UTF-8, comma-separated, a header row first) with one row per participant and
scenario: the answers of one person after seeing one condition's explanation of one scenario.

=============== ================================================================================
column          what it holds
=============== ================================================================================
``participant`` who answered (any non-empty text)
``condition``   the condition of the explanation shown, e.g. ``wmimp`` (any non-empty text)
``scenario``    the scenario, e.g. ``1`` (any non-empty text)
``true_map``    the name of the map the robot was really in (the same in every row of a scenario)
``q1_answer``   the map the participant chose (question 1), or ``dont_know``
any other       a rating: an integer from 1 to 7 (the paper's seven-point scale), or empty where
                the question was not asked (the paper asked question 2 only of those who answered
                question 1 correctly). A name ``SCALE.N`` (``likability.1``, ``likability.2``,
                ...) makes the column item ``N`` of the multi-item scale ``SCALE``, which needs
                at least 2 items; other names (``q2``, ``q3``) are single questions. Names are
                letters, digits and ``_``, starting with a letter.
=============== ================================================================================

Columns may come in any order; blank lines are skipped; cells are stripped of spaces. A cell
that starts with ``'`` and then ``=``, ``+``, ``-``, ``@``, a tab, a CR or another ``'`` reads
without the first ``'``: that is how ``xar study export`` keeps a cell from running as a
spreadsheet formula (:func:`csv_line`), so its cells analyse as what they say. Reverse
items (the paper swapped the adjectives of two Godspeed safety items) before writing the file.
Quoting is strict CSV: a quoted cell is quoted whole (``"a, b"``), a quote inside it doubled
(``""``). Limits, far above a real study's (the paper's file is 3 KB): at most
:data:`MAX_BYTES` bytes, :data:`MAX_COLUMNS` columns, :data:`MAX_CONDITIONS` conditions and
:data:`MAX_SCENARIOS` scenarios.

What it computes
----------------
- Table 1 (per condition, over every scenario): question 1 accuracy (the share of rows whose
  ``q1_answer`` is the ``true_map``; ``dont_know`` counts as wrong), the mean of each rating
  and of each scale's score (the mean of its items, for rows that answered all of them), each
  with its 95 % interval (Wilson's score interval for the accuracy, a share; Student's t for
  the rest), and Steel's many-to-one test of every condition against the best one (``**``
  p < 0.01, ``*`` p < 0.05), as the paper marks its tables.
- Table 4: question 1 accuracy per condition and scenario.
- Cronbach's alpha of each scale, over the rows that answered all its items.

Every row counts as one independent answer, as in the paper's analysis, although one
participant gives a row per scenario.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from xar_pipeline._files import read_bounded
from xar_pipeline.errors import AnswersError, clipped, printable, shown
from xar_pipeline.evaluation.statistics import compare_with_best, cronbach_alpha

REQUIRED_COLUMNS = ("participant", "condition", "scenario", "true_map", "q1_answer")
DONT_KNOW = "dont_know"
RATING_MIN, RATING_MAX = 1, 7
ACCURACY = "q1_accuracy"
# At most 3 digits in an item number or a rating: int() never sees a 5,000-digit number (it
# refuses more than 4,300 digits with a ValueError), and 1..7 or item 12 need no more.
_RATING_NAME = re.compile(r"([A-Za-z][A-Za-z0-9_]*)(?:\.([0-9]{1,3}))?")
_RATING = re.compile(r"[+-]?[0-9]{1,3}")

#: Limits of an answers file. Table 1 runs Steel's test, every condition against the best,
#: for every rating column; Table 4 has a column per scenario. A file at every limit at once
#: (47,000 rows of 100 columns, 20 conditions) takes about 20 s; the paper's, under 1 s.
MAX_BYTES = 10_000_000
MAX_COLUMNS = 100
MAX_CONDITIONS = 20
MAX_SCENARIOS = 1000

#: a cell's first characters a spreadsheet takes for a formula (OWASP, "CSV Injection")
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
#: the cells :func:`csv_line` prefixes with ``'``: a formula's, and one that starts with
#: ``'`` itself, so that :func:`unprefixed` gives back every cell exactly
_PREFIXED = (*FORMULA_START, "'")


def csv_line(cells: Sequence[object]) -> str:
    """One line of a CSV file xar writes for people to open (a study's schedule, its answers):
    a cell a spreadsheet would run (its first character one of :data:`FORMULA_START`)
    prefixed with ``'`` and quoted, as OWASP's CSV-injection advice has it (a cell that
    starts with ``'`` too, so the prefix is never ambiguous); the others quoted only where
    CSV needs it. :func:`read_answers` (and the schedule's reader, through
    :func:`unprefixed`) read every cell back as it was."""
    return ",".join(_csv_cell(str(cell)) for cell in cells) + "\n"


def _csv_cell(text: str) -> str:
    risky = text.startswith(_PREFIXED)
    if risky:
        text = "'" + text
    if risky or any(c in text for c in ',"\r\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def unprefixed(cell: str) -> str:
    """``cell`` without the ``'`` :func:`csv_line` puts before a cell a spreadsheet would run
    (or one starting with ``'``); any other cell as it is (``'a`` stays ``'a``)."""
    return cell[1:] if cell.startswith("'") and cell[1:].startswith(_PREFIXED) else cell


@dataclass(frozen=True)
class AnswerRow:
    """One row of the answers file; ``line`` is the line it starts on (the header is line 1)."""

    line: int
    participant: str
    condition: str
    scenario: str
    true_map: str
    q1_answer: str
    ratings: dict[str, int | None]

    @property
    def correct(self) -> bool:
        return self.q1_answer == self.true_map


@dataclass(frozen=True)
class Answers:
    """A validated answers file: its rows, its single-question columns and its scales."""

    path: str
    rows: tuple[AnswerRow, ...]
    questions: tuple[str, ...]              # single-item rating columns, in file order
    scales: dict[str, tuple[str, ...]]      # scale -> its item columns, by item number

    @property
    def conditions(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(row.condition for row in self.rows))

    @property
    def scenarios(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(row.scenario for row in self.rows))


def read_answers(path: str | Path) -> Answers:
    """Read and check an answers file (format in the module docstring).

    Raises
    ------
    AnswersError
        Naming the file, the row (line number) and column, the bad value and what is allowed,
        in one line that is safe to print (:func:`printable`).
    """
    try:
        return _read_answers(Path(path))
    except AnswersError as exc:  # a cell or a file name may hold ESC or a newline
        raise AnswersError(printable(exc)) from None


def _read_answers(path: Path) -> Answers:
    """:func:`read_answers`, its messages as they are."""
    data = read_bounded(path, MAX_BYTES, AnswersError, "answers file", "an answers file",
                        " (some 100,000 rows of a few ratings)")
    numbered = [(start, end, row) for start, end, row in _csv_rows(path, _text(path, data))
                if any(cell.strip() for cell in row)]
    if not numbered:
        raise AnswersError(f"{path}: the file is empty; it needs a header row "
                           f"({', '.join(REQUIRED_COLUMNS)}, ratings...) and answers")
    (_, _, header), body = numbered[0], numbered[1:]
    columns = [cell_value(cell) for cell in header]
    questions, scales = _check_header(path, columns)
    if not body:
        raise AnswersError(f"{path}: the header has no answer rows below it")
    rows = [_parse_row(path, start, end, columns, cells) for start, end, cells in body]
    _check_rows(path, rows)
    return Answers(str(path), tuple(rows), questions, scales)


def cell_value(text: str) -> str:
    """A cell as xar reads it back (an answers file, a schedule): stripped of spaces, the
    ``'`` an export puts before a formula-like cell dropped (:func:`csv_line`)."""
    return unprefixed(text.strip()).strip()


def _text(path: Path, data: bytes) -> str:
    """``data`` as text: UTF-8 (a leading BOM, as Excel's "CSV UTF-8" writes, dropped), no NUL."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = _line_number(exc.object[:exc.start].decode("utf-8"))
        raise AnswersError(f"{path}: row {line}: byte {exc.object[exc.start]:#04x} is not "
                           "UTF-8; allowed: a UTF-8 text file (save it as CSV UTF-8)") from None
    if "\0" in text:  # csv reads NUL as a character; it means a UTF-16 or binary file
        line = _line_number(text[:text.index("\0")])
        raise AnswersError(f"{path}: row {line}: a NUL character; allowed: a UTF-8 text file "
                           "(a file saved as UTF-16 has them: save it as CSV UTF-8)")
    return text


def _line_number(before: str) -> int:
    """The line of the character after ``before``: lines end as csv ends them (\\n, \\r\\n, \\r)."""
    return before.count("\n") + before.count("\r") - before.count("\r\n") + 1


def _csv_rows(path: Path, text: str) -> list[tuple[int, int, list[str]]]:
    """``(first line, last line, cells)`` of every record of ``text``; the lines differ where a
    quoted cell spans several."""
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    rows, start = [], 1
    try:
        for cells in reader:
            rows.append((start, reader.line_num, cells))
            start = reader.line_num + 1
    except csv.Error as exc:
        # strict: a quote left open reads the rest of the file as one cell, which ends in
        # "unexpected end of data" or, past the csv module's cell limit, "field larger than
        # field limit"; name the row the quote opens on, not the line the reader gave up on.
        spans = reader.line_num > start
        if "end of data" in str(exc) or (spans and "field limit" in str(exc)):
            raise AnswersError(f"{path}: row {start}: unterminated quote: the quote (\") that "
                               "opens a cell on this row is still open at line "
                               f"{reader.line_num}; allowed: every quoted cell closed "
                               "(\"a, b\"), a quote inside one doubled (\"\")") from None
        if "field limit" in str(exc):
            raise AnswersError(f"{path}: row {start}: a cell over {csv.field_size_limit():,} "
                               "characters; allowed: shorter cells") from None
        raise AnswersError(f"{path}: row {start}: not valid CSV ({exc}); allowed: a cell "
                           "quoted whole (\"a, b\"), a quote inside one doubled (\"\")") from None
    return rows


def _check_header(path: Path, columns: list[str]) -> tuple[tuple[str, ...], dict]:
    if len(columns) > MAX_COLUMNS:
        raise AnswersError(f"{path}: header: {len(columns)} columns; allowed: at most "
                           f"{MAX_COLUMNS}")
    first: dict[str, int] = {}
    for i, name in enumerate(columns):
        if name in first:
            raise AnswersError(f"{path}: header: column {shown(name)} appears twice (columns "
                               f"{first[name] + 1} and {i + 1}); names must be unique")
        first[name] = i
    missing = [c for c in REQUIRED_COLUMNS if c not in columns]
    if missing:
        raise AnswersError(f"{path}: header: missing column {missing[0]!r}; required: "
                           f"{', '.join(REQUIRED_COLUMNS)}, then rating columns; got: "
                           f"{clipped(', '.join(columns))}")
    questions, items = [], {}
    for name in columns:
        if name in REQUIRED_COLUMNS:
            continue
        match = _RATING_NAME.fullmatch(name)
        if match is None:
            raise AnswersError(f"{path}: header: column {shown(name)}: not a rating name; "
                               "allowed: letters, digits and _ starting with a letter (a "
                               "question such as q2), or SCALE.N for item N (up to 3 digits) "
                               "of a scale (likability.1)")
        scale, item = match.groups()
        if item is None:
            questions.append(name)
        else:
            items.setdefault(scale, []).append((int(item), name))
    for scale, named in items.items():
        if len(named) < 2:
            raise AnswersError(f"{path}: header: column {named[0][1]!r}: scale {scale!r} has "
                               "only this item; a scale needs at least 2 (SCALE.1, SCALE.2, "
                               "...); name a single question without a dot")
        if scale in questions:
            raise AnswersError(f"{path}: header: column {scale!r}: also the name of a scale "
                               f"({named[0][1]}, ...); rename one of them")
    scales = {scale: tuple(name for _, name in sorted(named)) for scale, named in items.items()}
    return tuple(questions), scales


def _parse_row(path: Path, line: int, end: int, columns: list[str], cells: list[str]
               ) -> AnswerRow:
    where = f"{path}: row {line}"
    if len(cells) != len(columns):
        # a quoted cell that spans lines, most likely a quote closed on a later row by mistake
        spans = f" (a quoted cell runs from this row to line {end})" if end > line else ""
        raise AnswersError(f"{where}: got {len(cells)} cells{spans}; the header has "
                           f"{len(columns)} columns ({clipped(', '.join(columns))})")
    values = dict(zip(columns, (cell_value(cell) for cell in cells)))
    for name in REQUIRED_COLUMNS:
        if not values[name]:
            allowed = (f"a map name or {DONT_KNOW!r}" if name == "q1_answer"
                       else "any non-empty text")
            raise AnswersError(f"{where}: column {name!r}: empty; allowed: {allowed}")
    ratings: dict[str, int | None] = {}
    for name in columns:
        if name in REQUIRED_COLUMNS:
            continue
        text = values[name]
        if not text:
            ratings[name] = None
            continue
        if not _RATING.fullmatch(text) or not RATING_MIN <= int(text) <= RATING_MAX:
            raise AnswersError(f"{where}: column {name!r}: got {shown(text)}; allowed: an "
                               f"integer from {RATING_MIN} to {RATING_MAX}, or empty if not "
                               "asked")
        ratings[name] = int(text)
    return AnswerRow(line, values["participant"], values["condition"], values["scenario"],
                     values["true_map"], values["q1_answer"], ratings)


def _check_rows(path: Path, rows: list[AnswerRow]) -> None:
    seen: dict[tuple[str, str], int] = {}
    truth: dict[str, AnswerRow] = {}
    conditions: set[str] = set()
    for row in rows:
        key = (row.participant, row.scenario)
        if key in seen:
            raise AnswersError(f"{path}: row {row.line}: participant {shown(row.participant)} "
                               f"answers scenario {shown(row.scenario)} again (first in row "
                               f"{seen[key]}); allowed: one row per participant and scenario")
        seen[key] = row.line
        first = truth.setdefault(row.scenario, row)
        if row.true_map != first.true_map:
            raise AnswersError(f"{path}: row {row.line}: column 'true_map': got "
                               f"{shown(row.true_map)}, but row {first.line} gives scenario "
                               f"{shown(row.scenario)} the true map {shown(first.true_map)}; a "
                               "scenario has one true map")
        conditions.add(row.condition)
        for column, count, limit in (("condition", len(conditions), MAX_CONDITIONS),
                                     ("scenario", len(truth), MAX_SCENARIOS)):
            if count > limit:
                raise AnswersError(f"{path}: row {row.line}: column {column!r}: "
                                   f"{shown(getattr(row, column))} makes {count} different "
                                   f"{column}s; allowed: at most {limit}")


def analyze_answers(answers: Answers, confidence: float = 0.95) -> dict[str, Any]:
    """Tables 1 and 4 and every scale's alpha, as plain JSON-ready data.

    Returns
    -------
    dict
        ``n_rows, n_participants, conditions, scenarios, confidence``;
        ``table_1: {measure: {best, by_group: {condition: {mean, low, high, n, stars,
        steel}}}}`` for ``q1_accuracy``, every question and every scale;
        ``dont_know: {condition: share}``;
        ``table_4: {condition: {scenario: {accuracy, n}}}``;
        ``scales: {scale: {items, alpha, n}}`` (alpha None, with ``why``, where undefined).
    """
    rows = answers.rows
    measures: dict[str, dict[str, list[float]]] = {}

    def add(measure: str, row: AnswerRow, value: float | None) -> None:
        group = measures.setdefault(measure, {})
        if value is not None:
            group.setdefault(row.condition, []).append(value)

    for row in rows:
        add(ACCURACY, row, float(row.correct))
        for question in answers.questions:
            add(question, row, row.ratings[question])
        for scale, items in answers.scales.items():
            scores = [row.ratings[item] for item in items]
            add(scale, row, None if None in scores else float(np.mean(scores)))
    table_1 = {}
    for measure, groups in measures.items():
        ordered = {c: groups[c] for c in answers.conditions if c in groups}
        interval = "wilson" if measure == ACCURACY else "t"
        table_1[measure] = (compare_with_best(ordered, confidence, interval).to_dict()
                            if ordered else None)
    return {
        "answers": answers.path, "n_rows": len(rows),
        "n_participants": len({r.participant for r in rows}),
        "conditions": list(answers.conditions), "scenarios": list(answers.scenarios),
        "confidence": confidence, "table_1": table_1,
        "dont_know": {c: float(np.mean([r.q1_answer == DONT_KNOW for r in rows
                                        if r.condition == c])) for c in answers.conditions},
        "table_4": _table_4(answers), "scales": _scales(answers),
    }


def _table_4(answers: Answers) -> dict[str, dict[str, dict[str, Any]]]:
    """Question 1's accuracy per condition and scenario."""
    # one pass over the rows: filtering them per (condition, scenario) is quadratic
    correct: dict[str, dict[str, list[bool]]] = {}
    for row in answers.rows:
        correct.setdefault(row.condition, {}).setdefault(row.scenario, []).append(row.correct)
    return {condition: {scenario: {"accuracy": float(np.mean(cell)), "n": len(cell)}
                        for scenario in answers.scenarios
                        if (cell := correct[condition].get(scenario))}
            for condition in answers.conditions}


def _scales(answers: Answers) -> dict[str, dict[str, Any]]:
    """Cronbach's alpha of each multi-item scale, over the rows that answered every item
    (None, with ``why``, where it is undefined)."""
    scales = {}
    for scale, items in answers.scales.items():
        complete = [[r.ratings[i] for i in items] for r in answers.rows
                    if all(r.ratings[i] is not None for i in items)]
        try:
            scales[scale] = {"items": list(items), "alpha": cronbach_alpha(complete),
                             "n": len(complete)}
        except ValueError as exc:
            scales[scale] = {"items": list(items), "alpha": None, "n": len(complete),
                             "why": str(exc)}
    return scales


def format_analysis(analysis: dict[str, Any]) -> list[str]:
    """The analysis as text tables, the way ``xar analyze`` prints them; the file's names
    (conditions, scenarios) :func:`printable`."""
    conditions = analysis["conditions"]
    measures = [m for m, table in analysis["table_1"].items() if table is not None]
    lines = [f"{analysis['n_rows']} answers from {analysis['n_participants']} participants: "
             f"{len(conditions)} conditions, {len(analysis['scenarios'])} scenarios",
             "",
             f"Table 1: means over every scenario [{analysis['confidence']:.0%} interval: Wilson "
             "for q1_accuracy, t for ratings]; "
             "^ best, ** p < 0.01 and * p < 0.05 against it (Steel's test)"]

    def cell(measure: str, condition: str) -> str:
        table = analysis["table_1"][measure]
        entry = table["by_group"].get(condition)
        if entry is None:
            return "-"
        mark = "^" if condition == table["best"] else entry["stars"]
        interval = ("" if entry["low"] is None
                    else f" [{entry['low']:.2f}, {entry['high']:.2f}]")
        return f"{entry['mean']:.2f}{mark}{interval} n={entry['n']}"

    rows = [[c, *(cell(m, c) for m in measures), f"{analysis['dont_know'][c]:.2f}"]
            for c in conditions]
    lines += text_table(["condition", *measures, "dont_know"], rows)
    lines += ["", "Table 4: question 1 accuracy by scenario (n answers)"]
    scenarios = analysis["scenarios"]
    rows = [[c, *(f"{analysis['table_4'][c][s]['accuracy']:.2f} ({analysis['table_4'][c][s]['n']})"
                  if s in analysis["table_4"][c] else "-" for s in scenarios)]
            for c in conditions]
    lines += text_table(["condition", *scenarios], rows)
    if analysis["scales"]:
        lines += ["", "Scales: Cronbach's alpha over the rows that answered every item"]
        for scale, entry in analysis["scales"].items():
            alpha = (f"{entry['alpha']:.3f}" if entry["alpha"] is not None
                     else f"undefined ({entry['why']})")
            lines.append(f"  {printable(scale)}: {len(entry['items'])} items, alpha {alpha}, "
                         f"n={entry['n']}")
    return lines


def text_table(headers: Sequence[str], rows: Sequence[Sequence[object]], digits: int = 2
               ) -> list[str]:
    """Left-aligned columns of text, floats rounded to ``digits``, every cell
    :func:`printable`: the lines of a table."""
    cells = [[f"{v:.{digits}f}" if isinstance(v, float) else printable(v) for v in row]
             for row in [headers, *rows]]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    return ["  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() for row in cells]
