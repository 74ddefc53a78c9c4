"""The simulated Tables 1 and 4 for ``report.html``, beside the paper's human figures.

Rows and cells are plain values (for ``results.json`` or a text table);
:func:`report_sections` lays them out with :mod:`xar_pipeline.present.report`. Scenario ``i``
of a run (in manifest order) stands beside the paper's scenario ``i + 1``: a manifest that
compares with the paper lists its scenarios in the paper's order.
"""

from __future__ import annotations

from typing import Sequence

from xar_pipeline.evaluation.evaluate import Evaluation
from xar_pipeline.evaluation.paper_figures import TABLE_1, TABLE_4
from xar_pipeline.present.report import Section, paragraph, table

OBSERVER_NOTE = (
    "Simulated observers stand in for the paper's question 1 (which of the candidate maps is "
    "the robot in?). Each knows the scenario's candidate maps, keeps those consistent with "
    "every fact the explanation's scenes show (this move is or is not possible here) and "
    "names one of them at random, or 'I don't know' when none is left. A bounded observer "
    "takes in only the first k scenes. Accuracy is the share of answers naming the true map "
    "(sampled over {n} observers; its closed form, 1 / number of maps left when the true one "
    "is among them, agrees); conciseness is the number of scenes shown.")


def table_1_rows(evaluation: Evaluation) -> tuple[list[str], list[list[object]]]:
    """Table 1: per condition, each observer's accuracy, the exact observer's "I don't know"
    share, the scenes shown, and the paper's question 1 and 2 figures where compared."""
    headers = ["condition", "accuracy (exact)",
               *(f"accuracy (first {s.k} scenes)" for s in evaluation.bounded),
               "I don't know (exact)", "scenes shown"]
    if evaluation.compare_with_paper:
        headers += ["paper: Q1 accuracy", "paper: Q2 brevity (1-7)"]
    summaries = [s.by_condition() for s in evaluation.studies]
    rows = []
    for condition in evaluation.exact.conditions:
        exact = summaries[0][condition]
        row: list[object] = [condition, *(s[condition].accuracy for s in summaries),
                             exact.dont_know, exact.scenes_shown]
        if evaluation.compare_with_paper:
            paper = TABLE_1.get(condition)
            row += [str(paper[0]), str(paper[1])] if paper else ["", ""]
        rows.append(row)
    return headers, rows


def table_4_rows(evaluation: Evaluation) -> tuple[list[str], list[list[object]]]:
    """Table 4: the exact observer's accuracy per condition and scenario; where compared,
    each cell also gives the paper's figure (Table 4 has wmimp, imp and all only)."""
    study = evaluation.exact
    headers = ["condition", *study.scenarios]
    rows = []
    for condition in study.conditions:
        row: list[object] = [condition]
        for index, scenario in enumerate(study.scenarios):
            accuracy = study.cell(condition, scenario).accuracy
            paper = TABLE_4.get(condition, ())
            if evaluation.compare_with_paper and index < len(paper):
                row.append(f"{accuracy:.2f} (paper {paper[index]})")
            else:
                row.append(accuracy)
        rows.append(row)
    return headers, rows


def report_sections(evaluation: Evaluation) -> Sequence[Section]:
    """The evaluation's part of ``report.html``: a note and the two tables."""
    blocks = [paragraph(OBSERVER_NOTE.format(n=evaluation.exact.n_observers), "note"),
              table(*table_1_rows(evaluation), digits=2)]
    if evaluation.compare_with_paper:
        blocks.append(paragraph(
            "Paper: 99 people, Table 1 of Sakai, Nagai & Abe (2023); bold there is marked "
            "(best) here, ** differs from it at p < 0.01 by the Steel test. The paper asked "
            "question 2 only of those who answered question 1 correctly.", "note"))
    return [Section("Evaluation: simulated question 1 per condition (Table 1)", blocks),
            Section("Evaluation: question 1 by scenario (Table 4)",
                    [table(*table_4_rows(evaluation), digits=2)])]
