"""``xar analyze`` in a subprocess, as a user runs it: the example answers and malformed files."""

import json
from functools import partial
from pathlib import Path

import pytest

from xar_pipeline.errors import AnswersError
from xar_pipeline.evaluation import analyze
from xar_pipeline.evaluation.analyze import analyze_answers, read_answers

from tests.cli import xar as run_xar

xar = partial(run_xar, timeout=120)  # analysing a CSV takes seconds

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "example_answers.csv"
HEADER = "participant,condition,scenario,true_map,q1_answer,q2,like.1,like.2\n"


def write(tmp_path, text, name="answers.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.slow
def test_analyze_prints_the_tables_and_writes_json(tmp_path):
    done = xar("analyze", EXAMPLE, "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    assert "72 answers from 12 participants" in done.stdout
    assert "Table 1" in done.stdout and "Table 4" in done.stdout
    assert "likability: 3 items, alpha" in done.stdout
    analysis = json.loads((tmp_path / "out" / "analysis.json").read_text())
    assert analysis["conditions"] == ["wmimp", "imp", "compwm", "incompwm", "random", "all"]
    assert set(analysis["table_1"]) == {"q1_accuracy", "q2", "q3", "q4", "likability"}
    assert analysis["table_1"]["q1_accuracy"]["by_group"]["wmimp"]["n"] == 12
    assert analysis["table_4"]["imp"]["1"] == {"accuracy": 1.0, "n": 2}


def test_a_small_file_with_known_tables(tmp_path):
    rows = ["p1,imp,s1,A,A,6,5,6", "p2,imp,s1,A,A,7,6,6", "p3,random,s1,A,B,,2,3",
            "p4,random,s1,A,dont_know,,3,3", "p1,random,s2,B,B,5,4,5", "p2,random,s2,B,C,,1,2"]
    analysis = analyze_answers(read_answers(write(tmp_path, HEADER + "\n".join(rows) + "\n")))
    accuracy = analysis["table_1"]["q1_accuracy"]
    assert accuracy["best"] == "imp"
    assert accuracy["by_group"]["imp"]["mean"] == 1.0
    assert accuracy["by_group"]["random"]["mean"] == 0.25
    assert analysis["table_1"]["q2"]["by_group"]["imp"]["mean"] == 6.5
    assert analysis["table_1"]["q2"]["by_group"]["random"]["n"] == 1  # asked only if right
    assert analysis["table_4"] == {"imp": {"s1": {"accuracy": 1.0, "n": 2}},
                                   "random": {"s1": {"accuracy": 0.0, "n": 2},
                                              "s2": {"accuracy": 0.5, "n": 2}}}
    assert analysis["dont_know"] == {"imp": 0.0, "random": 0.25}
    # like = mean of like.1, like.2: imp 5.5, 6; random 2.5, 3, 4.5, 1.5
    assert analysis["table_1"]["like"]["by_group"]["random"]["mean"] == pytest.approx(2.875)
    assert analysis["scales"]["like"]["n"] == 6


#: Malformed files the CLI is run on: the file's text and what its one-line error must say.
MALFORMED = {
    "missing column": ("participant,condition,scenario,q1_answer\np1,imp,1,A\n",
                       "header: missing column 'true_map'"),
    "rating out of range": (HEADER + "p1,imp,1,A,A,9,5,5\n",
                            "row 2: column 'q2': got '9'; allowed: an integer from 1 to 7"),
    "same participant twice": (HEADER + "p1,imp,1,A,A,6,5,5\np1,all,1,A,B,,5,5\n",
                               "row 3: participant 'p1' answers scenario '1' again (first in "
                               "row 2)"),
    # the quote opened on row 2 swallows the rest of the file; it once read "row 73: got 1 cells"
    "unterminated quote": (EXAMPLE.read_text().replace("p01,wmimp", 'p01,"wmimp', 1),
                           "row 2: unterminated quote: the quote (\") that opens a cell on this "
                           "row is still open at line 73"),
    "5,000-digit rating": (HEADER + "p1,imp,1,A,A," + "1" * 5000 + ",5,5\n",
                           "row 2: column 'q2': got '1111"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
@pytest.mark.slow
def test_a_malformed_file_gets_one_line_naming_row_column_and_value(tmp_path, case):
    text, message = MALFORMED[case]
    done = xar("analyze", write(tmp_path, text))
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert done.stderr.startswith("xar: error: ") and done.stderr.count("\n") == 1
    assert message in done.stderr, done.stderr


@pytest.mark.parametrize("text, message", [
    ("", "the file is empty"),
    (HEADER, "no answer rows"),
    (HEADER + "p1,imp,1,A,A,6,5,5\np2,imp,1,A,A,6,five,5\n",
     "row 3: column 'like.1': got 'five'; allowed: an integer from 1 to 7, or empty"),
    (HEADER + "p1,imp,1,A,A,6,5\n", "row 2: got 7 cells; the header has 8 columns"),
    (HEADER + "p1,imp,1,A,A,6,5,5\np2,all,1,B,B,,5,5\n",
     "row 3: column 'true_map': got 'B', but row 2 gives scenario '1' the true map 'A'"),
    (HEADER + "p1,imp,1,A,,6,5,5\n", "row 2: column 'q1_answer': empty; allowed: a map name "
     "or 'dont_know'"),
    (HEADER + "p1,,1,A,A,6,5,5\n", "row 2: column 'condition': empty"),
    (HEADER + "p1,imp,1,A,A,6,5,5\n\n\np2,imp,1,A,A,6.5,5,5\n", "row 5: column 'q2': got '6.5'"),
    ("participant,condition,scenario,true_map,q1_answer,q2,q2\n", "column 'q2' appears twice"),
    ("participant,condition,scenario,true_map,q1_answer,like.1\n", "scale 'like' has only"),
    ("participant,condition,scenario,true_map,q1_answer,q 2\n", "column 'q 2': not a rating"),
    ("participant,condition,scenario,true_map,q1_answer,like.1,like." + "2" * 5000 + "\n",
     "222... (5005 characters): not a rating name"),
    (HEADER + "p1,imp,1,A,A,6,5," + "7" * 5000 + "\n",
     "777... (5000 characters); allowed: an integer from 1 to 7"),
    (HEADER + 'p1,"imp,1,A,A,6,5,5\np2,imp,1,A,A",6,5,5\n',
     "row 2: got 5 cells (a quoted cell runs from this row to line 3)"),
    (HEADER + '"p1"x,imp,1,A,A,6,5,5\n', "row 2: not valid CSV (',' expected after '\"')"),
    (HEADER + "p1,imp,1,A,A,6,5,5\n" + "p2," + "i" * 200_000 + ",1,A,A,6,5,5\n",
     "row 3: a cell over 131,072 characters"),
    (HEADER + 'p1,"imp,1,A,A,6,5,5\n' + "p2,imp,1,A,A,6,5,5\n" * 10_000,
     "row 2: unterminated quote"),  # past csv's cell limit before the end of the file
    ("\ufeff" + HEADER + "p1,imp,1,A,A,6,5,5\np1,imp,1,A,A,6,5,5\n",
     "row 3: participant 'p1' answers scenario '1' again"),  # a BOM is no column name
    (HEADER + "".join(f"p{i},c{i},1,A,A,6,5,5\n" for i in range(21)),
     "row 22: column 'condition': 'c20' makes 21 different conditions; allowed: at most 20"),
    (HEADER + "".join(f"p,imp,{i},A,A,6,5,5\n" for i in range(1001)),
     "row 1002: column 'scenario': '1000' makes 1001 different scenarios; allowed: at most 1000"),
    (",".join(["participant,condition,scenario,true_map,q1_answer"]
              + [f"q{i}" for i in range(200_000)]) + "\n",
     "header: 200005 columns; allowed: at most 100"),
])
def test_read_answers_rejects_more_malformed_files(tmp_path, text, message):
    with pytest.raises(AnswersError) as caught:
        read_answers(write(tmp_path, text))
    assert message in str(caught.value)
    assert str(caught.value).startswith(str(tmp_path))  # names the file


@pytest.mark.slow
def test_a_missing_file_a_binary_file_and_an_out_that_is_a_file(tmp_path):
    with pytest.raises(AnswersError, match="no such answers file"):
        read_answers(tmp_path / "nope.csv")
    with pytest.raises(AnswersError, match="a folder; allowed: an answers file"):
        read_answers(tmp_path)
    binary = tmp_path / "b.csv"
    binary.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(AnswersError, match="row 1: byte 0xff is not UTF-8"):
        read_answers(binary)
    taken = write(tmp_path, "x", name="taken")
    done = xar("analyze", EXAMPLE, "--out", taken)
    assert done.returncode == 2 and "--out: got" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("data, message", [
    ((HEADER + "p1,imp,1,A,A,6,5,5\np2,imp,1,\xc4,A,6,5,5\n").encode("latin-1"),
     "row 3: byte 0xc4 is not UTF-8; allowed: a UTF-8 text file"),
    ((HEADER + "p1,imp,1,A,A,6,5,5\n").encode("utf-16-le"), "row 1: a NUL character"),
    (HEADER.encode() + b"p1,imp,1,A,A,6,5,5\r\np2,i\x00mp,1,A,A,6,5,5\r\n",
     "row 3: a NUL character"),
])
def test_bytes_that_are_not_utf8_text_name_their_row(tmp_path, data, message):
    path = tmp_path / "answers.csv"
    path.write_bytes(data)
    with pytest.raises(AnswersError, match=message):
        read_answers(path)


@pytest.mark.slow
def test_a_bom_and_any_line_ending_read_as_the_plain_file(tmp_path):
    text = EXAMPLE.read_text()
    plain = analyze_answers(read_answers(EXAMPLE))
    for variant in ("\ufeff" + text, text.replace("\n", "\r\n"), text.replace("\n", "\r")):
        path = tmp_path / "answers.csv"
        path.write_bytes(variant.encode("utf-8"))
        assert analyze_answers(read_answers(path))["table_1"] == plain["table_1"]


def test_a_file_over_the_size_limit_is_not_read(tmp_path, monkeypatch):
    monkeypatch.setattr(analyze, "MAX_BYTES", 1000)
    path = write(tmp_path, HEADER + "p1,imp,1,A,A,6,5,5\n" * 100)
    with pytest.raises(AnswersError, match="over 1,000 bytes; allowed: an answers file of at most 1,000"):
        read_answers(path)
