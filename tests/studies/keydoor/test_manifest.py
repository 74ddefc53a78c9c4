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
    (manifest(env={"size": 99}), r"env\.size: got 99; allowed: from 5 to 16 \(a larger room "
     r"has more than 20,000 key and door placements to enumerate\)"),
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
    (manifest(env={"size": 9, "n_keys": 3}),
     r"env: size 9 with n_keys 3 means 80,850 key and door placements"),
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


# --- issue 27: the advertised bounds are the real ones, and what a run allocates is bounded ---

def test_every_advertised_size_places_a_room_and_the_next_does_not():
    """env.size's bound is the largest room whose one-key placements are within the limit
    (row 13: size 32 was advertised, and refused by the placement limit)."""
    from xar_pipeline.envs.keydoor import count_placements
    from xar_pipeline.studies.keydoor.manifest import MAX_PLACEMENTS, MAX_SIZE

    assert MAX_SIZE == 16 and count_placements(16, 1) == 15_288 <= MAX_PLACEMENTS
    assert count_placements(17, 1) > MAX_PLACEMENTS
    room = {"id": "s", "layout": {"keys": [[1, 1]], "door": [2, 2]}}  # fits every size
    for size in range(5, MAX_SIZE + 1):
        found = parse_manifest({"name": "t", "env": {"size": size}, "scenarios": [room]})
        assert found.env.size == size
    with pytest.raises(ManifestError, match=r"env\.size: got 17; allowed: from 5 to 16"):
        parse_manifest({"name": "t", "env": {"size": 17}, "scenarios": [room]})


@pytest.mark.parametrize("data, message", [
    # row 10: passed validate, then a MemoryError building SB3's rollout buffer
    (manifest(training={"n_steps": 10**11}),
     r"training\.n_steps: got 100,000,000,000: n_envs 64 x n_steps = 6,400,000,000,000 "
     r"transitions, 792 TiB in SB3's rollout buffer and the copy it trains on; allowed: at "
     r"most 15,790,320 transitions \(2 GiB: 68 bytes each, for 9 inputs\)$"),
    (manifest(training={"n_envs": 256, "n_steps": 61_681}),
     r"training\.n_steps: got 61,681: n_envs 256 x n_steps = 15,790,336 transitions"),
    # the egocentric image: 147 bytes (uint8) where the symbolic observation has 36
    (manifest(env={"observation": "egocentric"}, training={"n_envs": 256, "n_steps": 23_432}),
     r"n_steps = 5,998,592 transitions, 2 GiB in SB3's rollout buffer and the copy it trains "
     r"on; allowed: at most 5,998,557 transitions \(2 GiB: 179 bytes each, for 147 inputs\)"),
    (manifest(training={"n_steps": 1.0e11}),
     r"training\.n_steps: got 100000000000\.0 \(float\); expected an integer \(write it in "
     r"digits: 100000000000\)"),
    (manifest(training={"n_envs": 256, "n_steps": 4096, "batch_size": 2**20}),
     r"training\.batch_size: got 1,048,576: x \(9 inputs \+ net_arch \[128, 128\] twice, "
     r"policy and value\) = 546,308,096 floats per minibatch, 2\.04 GiB; allowed: at most "
     r"268,435,456 \(1 GiB; a smaller batch_size or narrower layers\)$"),
    (manifest(training={"net_arch": [8] * 65}),
     r"training\.net_arch: got 65 layers; allowed: at most 64$"),
    (manifest(training={"eval_episodes": 10**9}),
     r"training\.eval_episodes: got 1000000000; allowed: from 1 to 100000 \(an evaluation keeps "
     r"every episode's return, and PPO's a random generator each\)"),
    (manifest(training={"check_episodes": 100_001}), r"training\.check_episodes: got 100001"),
    (manifest(user_model={"dimensions": 10**12}),
     r"user_model\.dimensions: got 1000000000000; allowed: from 2 to 1024 \(graph2vec keeps two "
     r"vectors of this many floats for every WL feature"),
    (manifest(user_model={"wl_iterations": 17}),
     r"user_model\.wl_iterations: got 17; allowed: from 1 to 16"),
    (manifest(importance={"monte_carlo_rollouts": 1001}),
     r"importance\.monte_carlo_rollouts: got 1001; allowed: from 0 to 1000 \(each rollout is a "
     r"copy of the env"),
    (manifest(env={"max_steps": 10**6}),
     r"env\.max_steps: got 1000000; allowed: from 1 to 100000 \(every step of an episode is "
     r"kept in memory\)"),
    ({"name": "t", "scenarios": [{**SCENARIO, "id": f"s{i}"} for i in range(21)],
      "evaluation": {"n_observers": 100_000}},
     r"evaluation\.n_observers: got 100,000: observers x 21 scenarios = 2,100,000 observed "
     r"scenarios; allowed: at most 2,000,000"),
])
def test_what_a_run_would_allocate_is_bounded_and_the_bound_said(data, message):
    with pytest.raises(ManifestError, match=message) as refused:
        parse_manifest(data)
    assert "\n" not in str(refused.value)


def test_the_allocation_bounds_themselves_are_allowed():
    """The bounds are the real ones: each at its limit validates."""
    floats = 2**28 // (9 + 2 * 8 * 32)  # the batch whose minibatch is 1 GiB of float32
    at_limits = manifest(
        env={"max_steps": 100_000},
        training={"n_envs": 256, "n_steps": 61_680, "batch_size": floats,
                  "eval_episodes": 100_000, "check_episodes": 100_000, "net_arch": [8] * 32},
        user_model={"dimensions": 1024, "wl_iterations": 16},
        importance={"monte_carlo_rollouts": 1000})
    found = parse_manifest(at_limits)
    assert found.training.n_envs * found.training.n_steps == 15_790_080  # <= 15,790,320
    assert parse_manifest(manifest(env={"observation": "egocentric"},
                                   training={"n_envs": 256, "n_steps": 23_431}))
    many = {"name": "t", "scenarios": [{**SCENARIO, "id": f"s{i}"} for i in range(20)],
            "evaluation": {"n_observers": 100_000}}
    assert len(parse_manifest(many).scenarios) == 20
