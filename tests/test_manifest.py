import pytest

from xar_pipeline.errors import ManifestError
from xar_pipeline.run import load_manifest, parse_manifest

SCENARIO = {"id": "s", "layout": {"keys": [[1, 4]], "door": [3, 2]}}


def manifest(**sections):
    return {"name": "t", "scenarios": [SCENARIO], **sections}


def test_defaults_fill_in_and_the_default_manifest_is_valid():
    m = parse_manifest(manifest())
    assert m.env.size == 7 and m.training.algorithm == "ppo" and m.seed == 0
    assert m.scenarios[0].layout.keys == ((1, 4),)
    assert load_manifest("experiments/default.yaml").name == "keydoor-default"


@pytest.mark.parametrize("data, message", [
    (manifest(env={"sise": 7}),
     r"env\.sise: unknown key \(did you mean 'size'\?\); allowed: id, size"),
    (manifest(traning={}), r"traning: unknown key \(did you mean 'training'\?\)"),
    (manifest(env={"size": "seven"}), r"env\.size: got 'seven' \(str\); expected an integer"),
    (manifest(env={"size": 7.5}), r"env\.size: got 7\.5 \(float\); expected an integer"),
    (manifest(env={"size": 99}), r"env\.size: got 99; allowed: from 5 to 32"),
    (manifest(env={"observation": "pixels"}),
     r"env\.observation: got 'pixels'; allowed: 'symbolic', 'egocentric'"),
    (manifest(training={"learning_rate": True}), r"training\.learning_rate: got True"),
    (manifest(training="fast"), r"training: got 'fast' \(str\); expected a mapping"),
    ({"scenarios": []}, r"name: missing; this key is required"),
    ({"name": "t", "scenarios": [{"id": "s"}]}, r"scenarios\[0\]\.layout: missing"),
    ({"name": "t", "scenarios": [{"id": "s", "layout": {"keys": [[1, 4]], "door": [3]}}]},
     r"scenarios\[0\]\.layout\.door: got \[3\] \(list\); expected a list of 2 numbers"),
    ({"name": "t", "scenarios": [SCENARIO, SCENARIO]}, r"scenarios\[1\]\.id: got 's'"),
    ([1, 2], r"top level: got \[1, 2\] \(list\); expected a mapping"),
    (manifest(env={"holdout_fraction": float("nan")}),
     r"env\.holdout_fraction: got nan \(float\); expected a finite number"),
    (manifest(training={"net_arch": [64, 0]}), r"training\.net_arch\[1\]: got 0; allowed: from 1 to 65536"),
    (manifest(env={"size": 5, "n_keys": 3}), r"env\.n_keys: got 3; .* allowed: at most 2"),
    ({"name": "t", "scenarios": [{**SCENARIO, "id": "../out"}]},
     r"scenarios\[0\]\.id: got '\.\./out'; allowed: letters, digits"),
])
def test_bad_values_name_the_field_and_what_is_allowed(data, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest(data)


@pytest.mark.parametrize("layout, message", [
    ({"keys": [[3, 1]], "door": [3, 2]}, r"layout\.keys\[0\]: got \[3, 1\]; a key must be"),
    ({"keys": [[1, 1]], "door": [0, 2]}, r"layout\.door: got \[0, 2\]; the door must be in the"),
    ({"keys": [[1, 1]], "door": [3, 9]}, r"layout\.door: got \[3, 9\]"),
    ({"keys": [[1, 1]], "door": [3, 2], "agent": [1, 1, 0]}, r"layout\.agent: .*on a key"),
    ({"keys": [[-1, 1]], "door": [3, 2]}, r"layout\.keys\[0\]: got \[-1, 1\]"),
])
def test_impossible_layouts_are_manifest_errors(layout, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest({"name": "t", "scenarios": [{"id": "s", "layout": layout}]})


def test_user_model_true_layout_must_be_a_candidate():
    scenario = {**SCENARIO, "user_model": {"family": "door",
                                           "true_layout": {"keys": [[2, 2]], "door": [3, 2]}}}
    with pytest.raises(ManifestError, match=r"scenarios\[0\]\.user_model\.true_layout: keys "
                                            r"\[\[2, 2\]\], door \[3, 2\] is not a candidate "
                                            "of family 'door'"):
        parse_manifest({"name": "t", "scenarios": [scenario]})


def test_both_observations_allow_importance():
    for observation in ("symbolic", "egocentric"):
        assert parse_manifest(manifest(env={"observation": observation})).importance


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ManifestError, match="no such manifest file"):
        load_manifest(tmp_path / "absent.yaml")
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ManifestError, match="the manifest is empty"):
        load_manifest(empty)
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ManifestError, match="not valid YAML"):
        load_manifest(bad)


# -- limits on what a manifest file may ask for (issue 14) --------------------------------------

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
    (alias_chain(37), r"seed: got \['x', \[\[\[\.\.\.\]\]\].*expected an integer"),
    (aliases_of_a_long_string(150_000, 19_000), r"seed: got \['xxxx+\.\.\. \(list\)"),
    (alias_bomb(9), r"line \d+: this value expands to more than 20000 values \(through aliases\)"),
    ("name: t\nseed: " + "[" * 20_000 + "]" * 20_000 + "\n",
     r"line 2: nested more than 32 levels deep"),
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


@pytest.mark.parametrize("data, message", [
    ({"name": "t", "scenarios": [{**SCENARIO, "id": "s" * 65}]},
     r"scenarios\[0\]\.id: got 's+\.\.\. \(65 characters\); allowed: .* at most 64 characters"),
    # a dot could make an id plus xar's suffix another id's file: s1 + _start.png
    ({"name": "t", "scenarios": [{**SCENARIO, "id": "s1_start.png"}]},
     r"scenarios\[0\]\.id: got 's1_start\.png'; allowed: letters, digits, _ and -"),
    ({"name": "t", "scenarios": [SCENARIO, {**SCENARIO, "id": "S"}]},
     r"scenarios\[1\]\.id: got 'S', which scenarios\[0\]\.id already uses \('s'\); each must "
     r"be unique, ignoring case"),
    ({"name": "t" * 201, "scenarios": [SCENARIO]}, r"name: got 't+\.\.\. \(201 characters\); allowed: at most 200 characters"),
    ({"name": "t"}, r"scenarios: missing or empty; a key/door run explains at least one"),
    (manifest(env={"size": 32, "n_keys": 3}),
     r"env: size 32 with n_keys 3 means 22,148,842,800 key and door placements"),
    (manifest(training={"net_arch": [30000, 30000]}),
     r"training\.net_arch: got \[30000, 30000\], a policy of [\d,]+ weights; allowed: at most "
     r"20,000,000"),
    # SB3 would only warn and train on a cut minibatch
    (manifest(training={"n_envs": 8}),
     r"training\.batch_size: got 1024, more than one rollout \(n_envs 8 x n_steps 64 = 512\); "
     r"allowed: at most 512"),
])
def test_what_a_run_would_need_is_checked_by_validate(data, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest(data)


@pytest.mark.parametrize("users, message", [
    ([{"name": "u" * 65, "favourite": ["shake"]}], r"users\[0\]\.name: got 'u+\.\.\. \(65 characters\)"),
    ([{"name": "Ann", "favourite": ["shake"]}, {"name": "ann", "favourite": ["turn"]}],
     r"users\[1\]\.name: got 'ann', which users\[0\]\.name already uses \('Ann'\)"),
])
def test_pet_robot_user_names_are_safe_file_names(users, message):
    with pytest.raises(ManifestError, match=message):
        parse_manifest({"name": "t", "env": {"id": "aibo_preferences"}, "users": users})


def test_the_weight_estimate_is_what_sb3_builds():
    from xar_pipeline.agents.ppo import PPOAgent
    from xar_pipeline.envs.keydoor import KeyDoorLayout, keydoor_spaces
    from xar_pipeline.envs.keydoor_batch import KeyDoorVecEnv

    m = parse_manifest(manifest(training={"net_arch": [16, 8], "n_steps": 128, "batch_size": 64}))
    room = KeyDoorLayout(7, ((1, 4),), (3, 2))
    agent = PPOAgent.create(KeyDoorVecEnv([room], 1), m.training, 0)
    built = sum(p.numel() for p in agent.model.policy.parameters())
    seen, actions = keydoor_spaces(7, "symbolic")
    assert built == m.training.parameter_count(seen.shape[0], actions.n)


def test_validate_loads_no_heavy_library():
    """`xar validate` stays fast: no torch, SB3, scipy, sklearn, shap or matplotlib."""
    import subprocess
    import sys

    code = ("import sys; from xar_pipeline.run import load_manifest; "
            "[load_manifest(f'experiments/{n}.yaml') for n in ('paper', 'cruz_gridworld', "
            "'aibo_survival', 'aibo_preferences')]; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'torch', 'stable_baselines3',"
            " 'scipy', 'sklearn', 'shap', 'matplotlib', 'karateclub', 'pandas'}))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True).stdout.strip()
    assert loaded == "[]"
