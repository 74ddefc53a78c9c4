"""Reading a manifest file within limits (config.read_yaml, issue 14): hostile YAML (alias
bombs, deep nesting, duplicate keys, huge integers, unsafe tags) is refused quickly, in one line
naming the line; a file too big is refused before it is read; anchors and merge keys within the
limits still work."""

import pytest

from xar_pipeline.errors import ManifestError
from xar_pipeline.run import load_manifest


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
    ("name: t\nseed: " + "1" * 5000 + "\n", r"line 2: an integer of 5000 digits; allowed: at most 18"),
    ("name: t\nseed: !!int x\n", r"line 2: cannot read 'x' as int"),
    ("name: t\nseed: 2001-13-45\n", r"line 2: cannot read '2001-13-45' as timestamp \(month"),
    ("name: t\nseed: !!set [1]\n", r"line 2, column 7: expected a mapping node"),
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
