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
    (manifest(training={"net_arch": [64, 0]}), r"training\.net_arch\[1\]: got 0; allowed: at least 1"),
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


def test_importance_needs_the_symbolic_observation():
    with pytest.raises(ManifestError, match="importance: needs env.observation 'symbolic'"):
        parse_manifest(manifest(env={"observation": "egocentric"}))
    assert parse_manifest(manifest(env={"observation": "egocentric"}, importance=None))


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
