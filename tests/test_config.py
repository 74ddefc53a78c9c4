"""Reading a manifest file within limits (config.read_yaml, issue 14): hostile YAML (alias
bombs, deep nesting, duplicate keys, huge integers, unsafe tags, values JSON has not) is
refused quickly, in one line naming the line; a file too big is refused before it is read;
anchors and merge keys within the limits still work. Issue 27: the reader's integer limit
agrees with the seed's bound, a FIFO, a device or a folder is named, Windows' device names are
no ids, and a number YAML reads as a text says how to write it."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from xar_pipeline.config import FILE_NAME, parse_yaml_text
from xar_pipeline.errors import ManifestError
from xar_pipeline.run import load_manifest, parse_manifest


def alias_bomb(levels: int) -> str:
    """Each level is a list of nine aliases of the one before: 9**levels values from a few
    hundred bytes."""
    lines = ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, levels)]
    return "\n".join(lines) + f"\nname: t\nseed: *a{levels - 1}\n"


def alias_chain(links: int) -> str:
    """Each anchor is the one before, 28 lists deep: every level of the file is within the
    depth limit, and the value is 28 * links levels deep once its aliases are expanded."""
    items = ["&a0 x"] + [f"&a{i} " + "[" * 28 + f"*a{i - 1}" + "]" * 28 for i in range(1, links)]
    return f"name: t\nseed: [{', '.join(items)}]\n"


def aliases_of_a_long_string(length: int, aliases: int) -> str:
    """A 226 KB file that expands to gigabytes of text: quoting it whole took 5.5 GB."""
    return f"name: t\nseed: [&a {'x' * length}, " + ", ".join(["*a"] * aliases) + "]\n"


@pytest.mark.parametrize("text, message", [
    pytest.param(alias_chain(37), r"seed: got \['x', \[\[\[\.\.\.\]\]\].*expected an integer",
                 marks=pytest.mark.slow),  # 0.2 s
    pytest.param(aliases_of_a_long_string(150_000, 19_000), r"seed: got \['xxxx+\.\.\. \(list\)",
                 marks=pytest.mark.slow),  # 0.3 s
    (alias_bomb(9), r"line \d+: this value expands to more than 20000 values \(through aliases\)"),
    pytest.param("name: t\nseed: " + "[" * 20_000 + "]" * 20_000 + "\n",
                 r"line 2: nested more than 32 levels deep", marks=pytest.mark.slow),  # 0.2 s
    ("name: t\nseed: &a [*a]\n", r"line 2: an alias refers to a value that contains it"),
    ("name: t\nseed: 1\nseed: 2\n", r"line 3: key 'seed' appears twice in one mapping"),
    ("name: t\nenv: {size: 7, size: 9}\n", r"line 2: key 'size' appears twice"),
    ("name: t\nseed: " + "1" * 5000 + "\n", r"line 2: an integer of 5000 digits; allowed: at most 19"),
    ("name: t\nseed: " + "9" * 20 + "\n", r"line 2: an integer of 20 digits; allowed: at most 19"),
    ("name: t\nseed: !!int x\n", r"line 2: cannot read 'x' as int"),
    ("name: t\nseed: 2001-13-45\n", r"line 2: a YAML date \('2001-13-45'\); quote it for a text"),
    ("name: 2001-12-14\n", r"line 1: a YAML date \('2001-12-14'\); quote it for a text; "
     r"allowed: texts, numbers, true/false, null, lists and mappings"),
    ("name: t\nseed: !!set [1]\n", r"line 2: a YAML set; write the value without its tag \(!!set\)"),
    ("name: t\nseed: !!set {a: null}\n", r"line 2: a YAML set"),
    ("name: !!binary aGVsbG8=\n", r"line 1: a YAML binary value; write the value without its tag"),
    ("name: t\nseed: !!omap [a: 1]\n", r"line 2: a YAML ordered map"),
    ("name: t\nseed: !!pairs [a: 1]\n", r"line 2: a YAML list of pairs"),
    ("name: t\nx: !!python/object/apply:os.system ['true']\n",
     r"could not determine a constructor for the tag"),
    ("name: '\n", r"not valid YAML: line 2, column 1: while scanning a quoted scalar"),
])
def test_hostile_yaml_is_refused_quickly_naming_the_line(tmp_path, text, message):
    path = tmp_path / "m.yaml"
    path.write_text(text)
    with pytest.raises(ManifestError, match=message) as error:
        load_manifest(path)
    assert len(str(error.value)) < 300  # the message never quotes an expanded value
    assert "\n" not in str(error.value)  # the CLI prints it as one line


def test_a_huge_file_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("name: t\n# " + "x" * 300_000 + "\n")
    with pytest.raises(ManifestError, match=r"over 262,144 bytes; allowed: a manifest \(YAML\) of at "
                                            r"most 262,144 bytes"):
        load_manifest(path)


def test_anchors_and_merge_keys_within_limits_still_work(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("name: t\nscenarios:\n  - {id: a, layout: &room {keys: [[1, 4]], door: [3, 2]}}"
                    "\n  - {id: b, layout: {<<: *room, door: [3, 3]}}\n")
    found = load_manifest(path)
    assert [s.layout.door for s in found.scenarios] == [(3, 2), (3, 3)]
    assert found.scenarios[1].layout.keys == ((1, 4),)


# --- issue 27: the reader's bounds and messages agree with the fields' ----------------------

@pytest.mark.parametrize("seed", [2**63 - 1, 1234567890123456789])
def test_a_19_digit_seed_within_64_bits_is_read(tmp_path, seed):
    """The seed's bound allows 9223372036854775807: the reader must not refuse its 19 digits."""
    path = tmp_path / "m.yaml"
    path.write_text(f"name: t\nseed: {seed}\nscenarios: [{{id: a, layout: {{keys: [[1, 4]], "
                    "door: [3, 2]}}]\n")
    assert load_manifest(path).seed == seed


def test_a_19_digit_seed_past_64_bits_names_the_bound(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(f"name: t\nseed: {2**63}\n")
    with pytest.raises(ManifestError, match=r"seed: got 9223372036854775808; allowed: from 0 "
                                            r"to 9223372036854775807$"):
        load_manifest(path)


def test_a_fifo_or_a_device_is_one_line_naming_what_it_is(tmp_path):
    fifo = tmp_path / "manifest.fifo"
    os.mkfifo(fifo)  # opened without waiting for a writer
    for path, what in [(fifo, "a FIFO"), (Path("/dev/zero"), "a device")]:
        with pytest.raises(ManifestError, match=re.escape(f"{path}: {what}, not a file; "
                                                          "allowed: a manifest (YAML)")):
            load_manifest(path)


def test_a_folder_is_one_line_naming_it(tmp_path):
    with pytest.raises(ManifestError, match=re.escape(f"{tmp_path}: a folder; allowed: a "
                                                      "manifest (YAML)")):
        load_manifest(tmp_path)


@pytest.mark.slow  # two interpreters, 1 s
def test_xar_validate_of_a_fifo_or_a_device_is_one_line(tmp_path):
    fifo = tmp_path / "manifest.fifo"
    os.mkfifo(fifo)
    for path, what in [(fifo, "a FIFO"), ("/dev/zero", "a device")]:
        done = subprocess.run([sys.executable, "-m", "xar_pipeline.cli", "validate", str(path)],
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and done.stdout == "", done.stderr
        assert done.stderr.splitlines() == [f"xar: error: {path}: {what}, not a file; "
                                            "allowed: a manifest (YAML)"]


@pytest.mark.parametrize("name", ["CON", "con", "Aux", "nul", "PRN", "COM1", "com9", "LPT1",
                                  "lpt0"])
def test_windows_device_names_are_refused_as_ids_saying_why(name):
    data = {"name": "t", "scenarios": [{"id": name, "layout": {"keys": [[1, 4]],
                                                               "door": [3, 2]}}]}
    with pytest.raises(ManifestError, match=rf"scenarios\[0\]\.id: got '{name}', a name "
                                            r"Windows keeps for a device"):
        parse_manifest(data)
    assert not re.fullmatch(FILE_NAME["pattern"], name)  # those matching the pattern alone too


@pytest.mark.parametrize("name", ["CONSOLE", "con1", "COM10", "nul_room", "auxiliary", "lpt-1"])
def test_names_that_only_begin_like_a_device_are_ids(name):
    data = {"name": "t", "scenarios": [{"id": name, "layout": {"keys": [[1, 4]],
                                                               "door": [3, 2]}}]}
    assert parse_manifest(data).scenarios[0].id == name


@pytest.mark.parametrize("line, message", [
    ("size: 1e11", r"env\.size: got '1e11' \(str\); expected an integer \(YAML reads '1e11' as "
                   r"a text; write the number in digits\)"),
    ("size: 7.0", r"env\.size: got 7\.0 \(float\); expected an integer \(write it in digits: 7\)"),
    ("holdout_fraction: 2e-1", r"env\.holdout_fraction: got '2e-1' \(str\); expected a finite "
                               r"number \(YAML reads '2e-1' as a text; write the number with a "
                               r"dot and a signed exponent, e\.g\. 1\.0e-3\)"),
])
def test_a_number_yaml_read_as_text_says_how_to_write_it(tmp_path, line, message):
    path = tmp_path / "m.yaml"
    path.write_text(f"name: t\nenv: {{{line}}}\n")
    with pytest.raises(ManifestError, match=message):
        load_manifest(path)


def test_parse_yaml_text_is_the_file_reader_without_the_file():
    assert parse_yaml_text("{a: [1, 2], <<: {b: x}}", "--set a") == {"a": [1, 2], "b": "x"}
    with pytest.raises(ManifestError, match=r"^--set a: 300,000 characters; allowed: at most "
                                            r"262,144$"):
        parse_yaml_text("x" * 300_000, "--set a")
    with pytest.raises(ManifestError, match=r"^src: line 1: key 'a' appears twice"):
        parse_yaml_text("{a: 1, a: 2}", "src")
