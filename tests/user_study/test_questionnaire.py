"""questionnaire.yaml (xar_pipeline/user_study/questionnaire.py): the paper's questions load as
written; every edit that would break the study or its analysis is a ManifestError of one line
naming the field."""

import pytest
import yaml

from xar_pipeline.errors import ManifestError
from xar_pipeline.evaluation.analyze import REQUIRED_COLUMNS
from xar_pipeline.user_study.questionnaire import DEFAULT_YAML, load_questionnaire

def write(tmp_path, text):
    path = tmp_path / "questionnaire.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def edited(old, new, count=1):
    assert DEFAULT_YAML.count(old) >= count, old
    return DEFAULT_YAML.replace(old, new, count)


def test_the_default_questionnaire(tmp_path):
    questionnaire = load_questionnaire(write(tmp_path, DEFAULT_YAML))
    pages = questionnaire.pages
    assert [[item.id for item in page.items] for page in pages] == [
        ["q1"], ["q2", "q3", "q4"], [f"likability.{n}" for n in range(1, 6)]]
    assert [page.title for page in pages] == ["Which room is the robot in?", "The explanation",
                                              "Your impression of the robot"]
    by_id = {item.id: item for item in questionnaire.items}
    assert by_id["q1"].kind == "map" and "I don't know" in by_id["q1"].text
    assert all(item.kind == "rating" for id_, item in by_id.items() if id_ != "q1")
    assert [id_ for id_, item in by_id.items() if item.only_if_correct] == ["q2"]
    assert (by_id["q2"].low, by_id["q2"].high) == ("not at all concise", "very concise")
    assert (by_id["likability.3"].low, by_id["likability.3"].high) == ("unkind", "kind")
    assert by_id["q1"].allowed(("m1", "m2")) == ("m1", "m2", "dont_know")
    assert by_id["q3"].allowed(("m1",)) == tuple("1234567")


def test_the_fingerprint_follows_the_items_and_their_pages(tmp_path):
    base = load_questionnaire(write(tmp_path, DEFAULT_YAML)).fingerprint()
    assert load_questionnaire(write(tmp_path, DEFAULT_YAML)).fingerprint() == base
    retitled = edited("title: The explanation", "title: What the robot said")
    assert load_questionnaire(write(tmp_path, retitled)).fingerprint() == base
    reworded = edited("high: very concise", "high: concise")
    assert load_questionnaire(write(tmp_path, reworded)).fingerprint() != base
    data = yaml.safe_load(DEFAULT_YAML)  # q4 moved onto the likability page: same items
    data["pages"][2]["items"].insert(0, data["pages"][1]["items"].pop())
    moved = load_questionnaire(write(tmp_path, yaml.safe_dump(data)))
    assert sorted(i.id for i in moved.items) == sorted(
        i.id for i in load_questionnaire(write(tmp_path, DEFAULT_YAML)).items)
    assert moved.fingerprint() != base


def test_a_shorter_questionnaire_loads(tmp_path):
    text = """\
pages:
  - title: Maps
    items:
      - {id: q1, kind: map, text: "Which map?"}
      - {id: sure, kind: rating, text: "How sure are you?", low: guess, high: certain}
  - title: More
    items:
      - {id: concise, kind: rating, only_if_correct: true, text: "Concise?"}
"""
    questionnaire = load_questionnaire(write(tmp_path, text))
    assert [item.id for item in questionnaire.items] == ["q1", "sure", "concise"]
    assert questionnaire.items[2].only_if_correct and questionnaire.items[2].low == ""


def changed(change):
    """DEFAULT_YAML as data, changed by ``change(data)``, written back as YAML."""
    data = yaml.safe_load(DEFAULT_YAML)
    change(data)
    return yaml.safe_dump(data, sort_keys=False)


def item(page, i):
    return lambda data: data["pages"][page]["items"][i]


def setting(page, i, **values):
    return lambda data: data["pages"][page]["items"][i].update(values)


def renamed_key(page, i, old, new):
    def change(data):
        entry = data["pages"][page]["items"][i]
        entry[new] = entry.pop(old)
    return change


def inserted(page, at, entry):
    return lambda data: data["pages"][page]["items"].insert(at, entry)


def both(*changes):
    def change(data):
        for one in changes:
            one(data)
    return change


def without_q1(data):
    data["pages"][0]["items"][0] = {"id": "q0", "kind": "rating", "text": "Sure?"}


MAP = {"id": "q1", "kind": "map", "text": "Which map?"}
BAD_EDITS = {
    "typo in a key": (changed(renamed_key(1, 0, "only_if_correct", "only_if_corect")),
                      ["pages[1].items[0].only_if_corect", "unknown key", "only_if_correct"]),
    "typo at the top": (edited("pages:", "page:"), ["page", "unknown key"]),
    "missing q1": (changed(without_q1), ["pages[0].items", "'q1'"]),
    "q1 renamed": (changed(setting(0, 0, id="question1")), ["pages[0].items[0]", "'q1'",
                                                           "map"]),
    "q1 not on the first page": (changed(both(without_q1, inserted(1, 1, MAP))),
                                 ["pages[0].items", "'q1'", "first page"]),
    "a second map item": (changed(setting(1, 1, kind="map")),
                          ["pages[1].items[1]", "'q3'", "map"]),
    "q1 a rating": (changed(setting(0, 0, kind="rating")), ["pages[0].items[0]", "'q1'"]),
    "q1 twice": (changed(setting(1, 1, id="q1")), ["pages[1].items[1].id", "'q1'",
                                                    "pages[0]"]),
    "q1 twice, both maps": (changed(inserted(0, 1, MAP)), ["pages[0].items[1].id", "'q1'"]),
    "a duplicate id": (changed(setting(1, 2, id="q3")), ["pages[1].items[2].id", "'q3'",
                                                         "pages[1].items[1]"]),
    "a duplicate scale item": (changed(setting(2, 4, id="likability.4")),
                               ["pages[2].items[4].id", "'likability.4'"]),
    "only_if_correct on the first page": (
        changed(inserted(0, 1, {"id": "q0", "kind": "rating", "only_if_correct": True,
                                "text": "Sure?"})),
        ["pages[0].items[1].only_if_correct"]),
    "only_if_correct on q1": (changed(setting(0, 0, only_if_correct=True)),
                              ["pages[0].items[0].only_if_correct"]),
    "only_if_correct not a boolean": (changed(setting(1, 0, only_if_correct="yes")),
                                      ["pages[1].items[0].only_if_correct"]),
    "a single-item scale": (changed(setting(2, 4, id="warmth.1")),
                            ["pages[2].items[4].id", "'warmth.1'", "scale 'warmth'", "2 items"]),
    "a bad id": (changed(setting(1, 1, id="3q")), ["pages[1].items[1].id", "'3q'"]),
    "an id with a space": (changed(setting(1, 1, id="q 3")), ["pages[1].items[1].id", "'q 3'"]),
    "an id not a text": (changed(setting(1, 1, id=3)), ["pages[1].items[1].id"]),
    "a scale item that is not a number": (changed(setting(2, 4, id="likability.x")),
                                          ["pages[2].items[4].id", "'likability.x'"]),
    "a rating kind typo": (changed(setting(1, 1, kind="ratng")),
                           ["pages[1].items[1].kind", "'ratng'", "'rating'"]),
    "an item without text": (changed(lambda data: item(1, 1)(data).pop("text")),
                             ["pages[1].items[1]", "text"]),
    "no pages": ("pages: []\n", ["pages", "empty"]),
    "a page without items": (changed(lambda data: data["pages"].append(
        {"title": "Empty", "items": []})), ["pages[3].items", "empty"]),
    "a text too long": (changed(setting(1, 1, text="x" * 1001)), ["pages[1].items[1].text"]),
    # the export would hold columns 'likability' and 'likability.1': xar analyze refuses them
    "a question named like a scale": (changed(setting(1, 1, id="likability")),
                                      ["'likability'", "scale"]),
    **{f"reserved id {name}": (changed(setting(1, 1, id=name)),
                               ["pages[1].items[1].id", repr(name)])
       for name in (*REQUIRED_COLUMNS, "page")},  # page: a field of the page's own form
}


@pytest.mark.parametrize("text, fields", BAD_EDITS.values(), ids=BAD_EDITS.keys())
def test_a_bad_edit_is_a_manifest_error_naming_the_field(tmp_path, text, fields):
    path = write(tmp_path, text)
    with pytest.raises(ManifestError) as raised:
        load_questionnaire(path)
    message = str(raised.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    for field in fields:
        assert field in message, (field, message)


def test_a_file_that_is_not_yaml(tmp_path):
    with pytest.raises(ManifestError) as raised:
        load_questionnaire(write(tmp_path, "pages: [\n  - {id: q1"))
    assert "questionnaire.yaml" in str(raised.value)
