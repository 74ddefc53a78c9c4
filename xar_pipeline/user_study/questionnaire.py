"""The questions a participant answers after each scenario's explanation, from the study's
``questionnaire.yaml`` (written by ``xar study`` with the paper's items; edit it before the
study starts).

The file holds ``pages``, shown one after another for every scenario; each page has a
``title`` and ``items``. An item has an ``id`` (the column of the answers file ``xar analyze``
reads), a ``kind`` and a ``text``:

- ``kind: map``: question 1, "which of these maps is the robot's?", answered by choosing one
  of the scenario's four maps or "I don't know". Exactly one item, ``id: q1``, on the first
  page.
- ``kind: rating``: a seven-point scale from ``low`` (1) to ``high`` (7). ``only_if_correct:
  true`` asks it only of those whose question 1 answer was right (the paper's question 2);
  such an item comes on a page after question 1's. An id ``SCALE.N`` makes the item ``N`` of
  the multi-item scale ``SCALE`` (``likability.1`` ... ``likability.5``, Godspeed's).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from xar_pipeline.config import convert, plain, read_yaml
from xar_pipeline.errors import ManifestError
from xar_pipeline.evaluation.analyze import RATING_MAX, RATING_MIN, REQUIRED_COLUMNS

MAP_ITEM = "q1"
#: the fields a page's form sends beside its answers
FORM_FIELDS = ("scenario", "condition", "page")
#: ids an item cannot have: the answers file's own columns and the page form's own fields
RESERVED_IDS = tuple(dict.fromkeys((*REQUIRED_COLUMNS, *FORM_FIELDS)))
KINDS = ("map", "rating")
#: an item id as ``xar analyze`` reads a rating column (``q3``, ``likability.2``)
ITEM_ID = {"pattern": r"[A-Za-z][A-Za-z0-9_]{0,39}(\.[0-9]{1,3})?",
           "pattern_text": "a letter, then letters, digits and _, optionally .N (an item of "
                           "a scale, as likability.1)"}

#: The paper's questions (Sakai et al. 2023, §IV-B, Q1-Q4) and Godspeed's likability items
#: (Bartneck et al. 2009), on the paper's seven-point scale.
DEFAULT_YAML = """\
# The questions asked after each scenario's explanation; edit before the study starts.
# kind: map is question 1 (the four maps); kind: rating is a scale from 1 (low) to 7 (high).
# only_if_correct: asked only of those who chose the robot's map in question 1.
# An id SCALE.N is item N of a multi-item scale; xar analyze scores and checks each scale.
pages:
  - title: Which room is the robot in?
    items:
      - id: q1
        kind: map
        text: >-
          Which of the following maps do you think is the map of the room the robot is in?
          The correct answer is always one of these; if you do not know, choose "I don't
          know".
  - title: The explanation
    items:
      - id: q2
        kind: rating
        only_if_correct: true
        text: Was the robot's explanation concise (simple and free of unnecessary information)?
        low: not at all concise
        high: very concise
      - id: q3
        kind: rating
        text: Was the robot's explanation a "good explanation" for you?
        low: a very bad explanation
        high: a very good explanation
      - id: q4
        kind: rating
        text: >-
          Assume you have been doing surveillance work for a long time and are familiar with
          the task. Every time you ask a question, the robot offers this explanation. Would
          you then think the robot's explanation is a "good explanation"?
        low: a very bad explanation
        high: a very good explanation
  - title: Your impression of the robot
    items:
      - {id: likability.1, kind: rating, text: "The robot is ...", low: dislike, high: like}
      - {id: likability.2, kind: rating, text: "The robot is ...", low: unfriendly, high: friendly}
      - {id: likability.3, kind: rating, text: "The robot is ...", low: unkind, high: kind}
      - {id: likability.4, kind: rating, text: "The robot is ...", low: unpleasant, high: pleasant}
      - {id: likability.5, kind: rating, text: "The robot is ...", low: awful, high: nice}
"""


@dataclass(frozen=True)
class Item:
    id: str = field(metadata=ITEM_ID)
    kind: str = field(metadata={"choices": KINDS})
    text: str = field(metadata={"max_length": 1000})
    low: str = field(default="", metadata={"max_length": 100})
    high: str = field(default="", metadata={"max_length": 100})
    only_if_correct: bool = False

    def allowed(self, maps: tuple[str, ...]) -> tuple[str, ...]:
        """The values an answer may take: a map's id or ``dont_know``, or 1..7."""
        if self.kind == "map":
            return (*maps, "dont_know")
        return tuple(str(v) for v in range(RATING_MIN, RATING_MAX + 1))


@dataclass(frozen=True)
class Page:
    title: str = field(metadata={"max_length": 200})
    items: tuple[Item, ...] = ()


@dataclass(frozen=True)
class Questionnaire:
    pages: tuple[Page, ...]

    @property
    def items(self) -> tuple[Item, ...]:
        return tuple(item for page in self.pages for item in page.items)

    def fingerprint(self) -> str:
        """A hash of the pages and their items: answers collected under one questionnaire are
        refused under another (an edit after the study started would mix their meanings, and
        an item moved to another page would leave pages half answered)."""
        text = json.dumps(plain([[item.__dict__ for item in page.items] for page in self.pages]),
                          sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_questionnaire(path: Path) -> Questionnaire:
    """Read and check ``questionnaire.yaml``; a :class:`ManifestError` names the field."""
    questionnaire = convert(read_yaml(path), Questionnaire, "", str(path))
    where = str(path)
    if not questionnaire.pages:
        raise ManifestError(f"{where}: pages: empty; allowed: at least one page of items")
    seen: dict[str, str] = {}
    for p, page in enumerate(questionnaire.pages):
        if not page.items:
            raise ManifestError(f"{where}: pages[{p}].items: empty; allowed: at least one item")
        for i, item in enumerate(page.items):
            at = f"pages[{p}].items[{i}]"
            if item.id in seen:
                raise ManifestError(f"{where}: {at}.id: {item.id!r} is also {seen[item.id]}; "
                                    "each item needs its own id")
            seen[item.id] = at
            if item.id in RESERVED_IDS:
                raise ManifestError(f"{where}: {at}.id: {item.id!r} is a column of the answers "
                                    "file or a field of the page's form; pick another id")
            if (item.kind == "map") != (item.id == MAP_ITEM):
                raise ManifestError(f"{where}: {at}: question 1 is the one item with kind map "
                                    f"and id {MAP_ITEM!r}; got id {item.id!r}, kind "
                                    f"{item.kind!r}")
            if item.only_if_correct and (item.kind == "map" or p == 0):
                raise ManifestError(f"{where}: {at}.only_if_correct: needs question 1's answer, "
                                    "so allowed only for a rating on a page after the first")
    scales: dict[str, list[str]] = {}
    for item in questionnaire.items:
        if "." in item.id:
            scales.setdefault(item.id.split(".")[0], []).append(item.id)
    for scale, members in scales.items():
        if len(members) < 2:
            raise ManifestError(f"{where}: {seen[members[0]]}.id: {members[0]!r} is the only "
                                f"item of scale {scale!r}; a scale needs at least 2 items "
                                f"(or name it {scale!r} alone)")
    for scale, members in scales.items():
        if scale in seen:
            raise ManifestError(f"{where}: {seen[scale]}.id: {scale!r} is also the name of a "
                                f"scale ({members[0]}, ...); xar analyze needs them apart, so "
                                "rename one")
    first = [item.id for item in questionnaire.pages[0].items]
    if MAP_ITEM not in first:
        raise ManifestError(f"{where}: pages[0].items: no item {MAP_ITEM!r} (kind map); "
                            "question 1 comes on the first page")
    return questionnaire
