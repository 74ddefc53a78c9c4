"""What ``xar analyze`` prints of an answers file is safe to print (issue 27, row 12): a
cell's ESC sequence or CR is shown escaped, in the tables and in an error's one line; and the
``'`` ``xar study export`` puts before a formula-like cell (row 2) is dropped on reading, so
such a cell analyses as what it says."""

import pytest

from xar_pipeline.errors import AnswersError
from xar_pipeline.evaluation.analyze import (
    analyze_answers,
    csv_line,
    format_analysis,
    printable,
    read_answers,
    unprefixed,
)

HEADER = "participant,condition,scenario,true_map,q1_answer,q2\n"
CLEAR = "\x1b[2J\x1b[1;31m"  # clear the screen, turn red
TITLE = "\x1b]0;owned\x07"  # set the terminal's title


def write(tmp_path, text, name="answers.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def no_control(text):
    return all(c.isprintable() for c in text)


@pytest.mark.parametrize("text, shown", [
    ("plain text, é, 漢字", "plain text, é, 漢字"),
    (CLEAR, "\\x1b[2J\\x1b[1;31m"),
    (TITLE, "\\x1b]0;owned\\x07"),
    ("a\rb\nc\td", "a\\rb\\nc\\td"),
    ("\u202egnp.exe", "\\u202egnp.exe"),  # a right-to-left override
    ("\x9b31m", "\\x9b31m"),  # the one-byte CSI
    ("back\\slash", "back\\slash"),
])
def test_printable(text, shown):
    assert printable(text) == shown and no_control(printable(text))


def test_escape_sequences_in_cells_are_printed_escaped(tmp_path):
    rows = [f"p1,imp{CLEAR},s1{TITLE},A,A,6", f"p2,imp{CLEAR},s1{TITLE},A,B,",
            f"p3,all,s1{TITLE},A,A,5"]
    analysis = analyze_answers(read_answers(write(tmp_path, HEADER + "\n".join(rows) + "\n")))
    assert analysis["conditions"] == [f"imp{CLEAR}", "all"]  # the data as it is
    lines = format_analysis(analysis)
    assert all(no_control(line) for line in lines), lines
    text = "\n".join(lines)
    assert "imp\\x1b[2J\\x1b[1;31m" in text and "s1\\x1b]0;owned\\x07" in text


@pytest.mark.parametrize("text, says", [
    # a header the file names: its columns were quoted raw
    (f"participant,condition,scenario,q1_answer{CLEAR}\np1,imp,1,A\n", "q1_answer\\x1b[2J"),
    (HEADER + f"p1,imp,1,A,A,{CLEAR}\n", "got '\\x1b[2J"),
    (HEADER + f"p1,imp,1,A,A,6\np2,imp,1,B{TITLE},A,6\n", "true map 'A'"),
])
def test_an_error_about_a_cell_is_one_printable_line(tmp_path, text, says):
    with pytest.raises(AnswersError) as raised:
        read_answers(write(tmp_path, text))
    message = str(raised.value)
    assert no_control(message) and says in message, message


def test_a_file_name_with_an_escape_is_shown_escaped(tmp_path):
    with pytest.raises(AnswersError) as raised:
        read_answers(tmp_path / f"nope{CLEAR}\n.csv")
    message = str(raised.value)
    assert no_control(message) and "nope\\x1b[2J\\x1b[1;31m\\n.csv" in message


@pytest.mark.parametrize("cell, line", [
    ("p001", "p001"),
    ("=1+1", "\"'=1+1\""),
    ('=HYPERLINK("http://evil.example","x")', '"\'=HYPERLINK(""http://evil.example"",""x"")"'),
    ("+1", "\"'+1\""), ("-1", "\"'-1\""), ("@SUM(A1)", "\"'@SUM(A1)\""),
    ("\tx", "\"'\tx\""), ("\rx", "\"'\rx\""),
    ("a,b", '"a,b"'), ('say "hi"', '"say ""hi"""'), ("a=b", "a=b"), (7, "7"),
])
def test_csv_line_keeps_a_formula_inert(cell, line):
    assert csv_line([cell]) == line + "\n"
    assert csv_line(["a", cell, "b"]) == f"a,{line},b\n"


def test_a_prefixed_cell_reads_back_as_it_was():
    for cell in ("=1+1", "+1", "-x", "@x", "\tx", "'=x", "'", "''", "'a", "plain"):
        written = csv_line([cell]).rstrip("\n")
        read = written[1:-1].replace('""', '"') if written.startswith('"') else written
        assert unprefixed(read) == cell, (cell, written)


def test_an_exported_file_with_prefixed_ids_analyses_as_the_plain_one(tmp_path):
    """A cell the export kept inert (``'-s1``) analyses as ``-s1``: the same tables."""
    rows = [("p1", "-imp", "=s1", "@A", "@A", "6"), ("p2", "-imp", "=s1", "@A", "B", ""),
            ("p3", "all", "+s2", "C", "C", "5"), ("p4", "all", "+s2", "C", "dont_know", "")]
    header = csv_line(["participant", "condition", "scenario", "true_map", "q1_answer", "q2"])
    exported = write(tmp_path, header + "".join(csv_line(r) for r in rows), "exported.csv")
    assert "'-imp" in exported.read_text(encoding="utf-8")
    plain = write(tmp_path, header + "".join(",".join(r) + "\n" for r in rows), "plain.csv")
    ours, theirs = (analyze_answers(read_answers(p)) for p in (exported, plain))
    ours.pop("answers"), theirs.pop("answers")
    assert ours == theirs
    assert ours["conditions"] == ["-imp", "all"] and ours["scenarios"] == ["=s1", "+s2"]
    assert ours["table_1"]["q1_accuracy"]["by_group"]["-imp"]["mean"] == 0.5
