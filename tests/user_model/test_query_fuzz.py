"""Fuzz of user-model queries (``parse_query``): random text and near-valid queries end in a
query or a one-line XarError, in time. The shared property and settings: tests/fuzz.py."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz import FUZZ, ends_cleanly, mutate_text
from xar_pipeline.envs.grid import DIRECTION_NAMES
from xar_pipeline.envs.keydoor import ACTION_NAMES, KeyDoorLayout
from xar_pipeline.user_model import parse_query

pytestmark = pytest.mark.slow  # 400 generated queries

ROOM = KeyDoorLayout(7, ((1, 4),), (3, 2))


HOSTILE_NUMBERS = st.integers(-10**60, 10**60).map(str) | st.sampled_from(
    ["1" * 5000, "-" + "9" * 150, "\u0663", "1_0", "+1", "0x1", "", " ", "0007", "-0"])
ODD_WORDS = st.sampled_from(["jump", "FORWARD", "", "\u017f", "K", "left left", ",,", "??",
                            " with the key" * 30, " " * 300, " with  the KEY", "why"]
                           ) | st.text(max_size=6)


def near_valid_query(data) -> str:
    """A valid-looking query, then 0 to 2 of its parts made hostile, then maybe a cut or an
    insertion anywhere."""
    parts = {"why": data.draw(st.sampled_from(["why not ", "", "WHY NOT ", "why  not "])),
             "action": data.draw(st.sampled_from(ACTION_NAMES)),
             "x": str(data.draw(st.integers(0, 6))), "y": str(data.draw(st.integers(0, 6))),
             "dir": data.draw(st.sampled_from(DIRECTION_NAMES)),
             "rest": data.draw(st.sampled_from(["", " with the key", ", door open",
                                                " with the key, door open"])),
             "end": data.draw(st.sampled_from(["", "?", " ?"]))}
    for _ in range(data.draw(st.integers(0, 2))):
        part = data.draw(st.sampled_from(sorted(parts)))
        parts[part] = data.draw(HOSTILE_NUMBERS if part in ("x", "y") else ODD_WORDS)
    text = "{why}{action} at ({x},{y}) facing {dir}{rest}{end}".format(**parts)
    if data.draw(st.integers(0, 3)) == 0:
        text = mutate_text(data, text, ["(", ")", ",", "-", "9" * 5000, " at ", "\n", "\0"])
    return text


@FUZZ
@given(text=st.text(max_size=300))
def test_random_queries(text):
    ends_cleanly("query (random text)", parse_query, text, ROOM)


@settings(FUZZ, max_examples=300)
@given(data=st.data())
def test_near_valid_queries(data):
    ends_cleanly("query (near-valid)", parse_query, near_valid_query(data), ROOM)
