"""The key/door study's manifest: defaults, and every bad value, impossible room and
unaffordable run named in one line by its field."""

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


@pytest.mark.slow
def test_the_weight_estimate_is_what_sb3_builds():
    from xar_pipeline.agents.ppo import PPOAgent
    from xar_pipeline.envs.keydoor import KeyDoorLayout, keydoor_spaces
    from xar_pipeline.envs.keydoor_vec import KeyDoorVecEnv

    m = parse_manifest(manifest(training={"net_arch": [16, 8], "n_steps": 128, "batch_size": 64}))
    room = KeyDoorLayout(7, ((1, 4),), (3, 2))
    agent = PPOAgent.create(KeyDoorVecEnv([room], 1), m.training, 0)
    built = sum(p.numel() for p in agent.model.policy.parameters())
    seen, actions = keydoor_spaces(7, "symbolic")
    assert built == m.training.parameter_count(seen.shape[0], actions.n)
