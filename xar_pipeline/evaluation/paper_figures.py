"""The human results of the paper's user study, as data, to show beside simulated ones.

Transcribed exactly from Sakai, Nagai & Abe, *Implementation and Evaluation of Algorithms for
Realizing Explainable Autonomous Robots*, IEEE Access 2023 (the text extract
``seeds/001_9bce3d19554774ce.txt``, §IV-B to §IV-E): Tables 1 to 7 and the Cronbach's alpha of
each Godspeed scale (§IV-C). 99 people took the main study (§IV-B): each saw all six scenarios,
each scenario under one of the six conditions drawn at random; questions 2 to 5 are rated on a
seven-point scale, question 2 only by those who answered question 1 correctly. 24 other people
took the additional, verbal study of Tables 6 and 7 (§IV-E).

Each figure is a :class:`PaperFigure`: its value, whether the paper prints it in bold (the
highest of its column) and its stars ("**": differs from the highest at alpha = 0.01 by the
Steel test; "*": at 0.05). Scenario ``i`` of Tables 4 and 5 is ``SCENARIOS[i - 1]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

SOURCE = ("Sakai, Nagai & Abe, IEEE Access 2023, "
          "doi:10.1109/ACCESS.2023.3303193, §IV (seed 001)")
N_PARTICIPANTS = 99
N_PARTICIPANTS_VERBAL = 24
SCENARIOS = (1, 2, 3, 4, 5, 6)


@dataclass(frozen=True)
class PaperFigure:
    """One number of a table of the paper, with its marks."""

    value: float
    best: bool = False  # printed in bold: the highest of its column
    stars: str = ""     # "**" p < 0.01 against the highest, "*" p < 0.05, "" not significant

    def __str__(self) -> str:
        return f"{self.value:.2f}{self.stars}{' (best)' if self.best else ''}"

    def to_dict(self) -> dict[str, Any]:
        return {"value": self.value, "best": self.best, "stars": self.stars}


def _row(*cells: float | tuple) -> tuple[PaperFigure, ...]:
    """Cells as written: a number, or (number, "bold") / (number, "**") / (number, "*")."""
    figures = []
    for cell in cells:
        value, *marks = cell if isinstance(cell, tuple) else (cell,)
        figures.append(PaperFigure(value, best="bold" in marks,
                                   stars=next((m for m in marks if "*" in m), "")))
    return tuple(figures)


#: Table 1, "Averages of all scenarios": per condition, question 1 accuracy (share of correct
#: maps), question 2 brevity, question 3 goodness, question 4 long-term goodness (1..7).
TABLE_1_COLUMNS = ("q1_accuracy", "q2_brevity", "q3_goodness", "q4_long_term")
TABLE_1: dict[str, tuple[PaperFigure, ...]] = {
    "wmimp": _row(0.61, 5.14, 4.53, (4.47, "bold")),
    "imp": _row((0.68, "bold"), (5.27, "bold"), (4.55, "bold"), 4.44),
    "compwm": _row((0.47, "**"), 4.93, 4.15, 4.08),
    "incompwm": _row((0.22, "**"), 4.57, (3.63, "**"), (3.59, "**")),
    "random": _row((0.20, "**"), (4.00, "**"), (3.20, "**"), (3.29, "**")),
    "all": _row(0.66, 5.01, 4.43, 4.46),
}

#: Table 2, Godspeed impression scores (1..7) per condition.
TABLE_2_COLUMNS = ("anthropomorphism", "animacy", "likability", "intelligence", "safety")
TABLE_2: dict[str, tuple[PaperFigure, ...]] = {
    "wmimp": _row(3.77, 3.94, (4.16, "bold"), (4.43, "bold"), (4.59, "bold")),
    "imp": _row((3.83, "bold"), (3.95, "bold"), 4.07, 4.31, 4.45),
    "compwm": _row(3.70, 3.87, (3.96, "*"), 4.29, 4.40),
    "incompwm": _row((3.44, "**"), (3.64, "**"), (3.64, "**"), (3.96, "**"), (4.01, "**")),
    "random": _row((3.39, "**"), (3.52, "**"), (3.53, "**"), (3.79, "**"), (4.03, "**")),
    "all": _row(3.76, 3.88, 4.04, 4.26, 4.50),
}

#: Table 3, the correlation of each Godspeed scale with question 3 ("**": p < 0.01).
TABLE_3: dict[str, PaperFigure] = dict(zip(TABLE_2_COLUMNS, _row(
    (0.59, "**"), (0.61, "**"), (0.78, "**"), (0.75, "**"), (0.65, "**"))))

#: Cronbach's alpha of each Godspeed scale (§IV-C, the paragraph before Table 2).
GODSPEED_ALPHA: dict[str, float] = {
    "anthropomorphism": 0.84, "animacy": 0.88, "likability": 0.95, "intelligence": 0.97,
    "safety": 0.94}

#: Table 4, question 1 accuracy by scenario (1..6), for the three best conditions only.
TABLE_4: dict[str, tuple[PaperFigure, ...]] = {
    "wmimp": _row(0.67, 0.74, 0.48, 0.61, 0.45, (0.63, "bold")),
    "imp": _row((0.71, "bold"), (0.90, "bold"), (0.65, "bold"), 0.50, 0.60, 0.60),
    "all": _row(0.53, 0.82, 0.63, (0.70, "bold"), (0.61, "bold"), 0.60),
}

#: Table 5, question 3 goodness (1..7) by scenario (1..6), for the same three conditions.
TABLE_5: dict[str, tuple[PaperFigure, ...]] = {
    "wmimp": _row((4.93, "bold"), (5.13, "bold"), 3.83, (4.64, "bold"), 4.55, 4.16),
    "imp": _row(4.90, 5.10, 4.53, 3.70, 4.00, (4.50, "bold")),
    "all": _row(3.94, 4.41, (4.96, "bold"), 4.13, (4.89, "bold"), 4.07),
}

#: Table 6, accuracy of the verbal explanations of scenario 4 (§IV-E, 24 people).
TABLE_6: dict[str, float] = {"wmimp": 0.92, "imp": 0.17, "all": 0.13}

#: Table 7, how many of the 24 ranked each verbal explanation best, second best, worst.
TABLE_7_COLUMNS = ("best", "second_best", "worst")
TABLE_7: dict[str, tuple[int, int, int]] = {
    "wmimp": (22, 1, 1), "imp": (1, 12, 11), "all": (1, 11, 12)}


def paper_figures() -> dict[str, Any]:
    """Every table above as plain JSON-ready data, with the source."""
    def table(rows: dict[str, tuple[PaperFigure, ...]], columns) -> dict[str, Any]:
        return {c: {col: f.to_dict() for col, f in zip(columns, row)} for c, row in rows.items()}

    return {
        "source": SOURCE, "n_participants": N_PARTICIPANTS,
        "table_1": table(TABLE_1, TABLE_1_COLUMNS),
        "table_2": table(TABLE_2, TABLE_2_COLUMNS),
        "table_3": {c: f.to_dict() for c, f in TABLE_3.items()},
        "godspeed_alpha": dict(GODSPEED_ALPHA),
        "table_4": table(TABLE_4, SCENARIOS),
        "table_5": table(TABLE_5, SCENARIOS),
        "table_6": dict(TABLE_6), "n_participants_verbal": N_PARTICIPANTS_VERBAL,
        "table_7": {c: dict(zip(TABLE_7_COLUMNS, row)) for c, row in TABLE_7.items()},
    }
