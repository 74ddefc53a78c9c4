"""Models trained by plain stable-baselines3 and saved with ``model.save``, loaded as data."""

import base64
import io
import json
import pickle
import time
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import A2C, DQN, PPO

import xar_pipeline.envs  # noqa: F401  (registers xar/KeyDoor-v0)
from xar_pipeline.agents import PPOAgent
from xar_pipeline.agents.sb3 import (
    MAX_DATA_BYTES,
    AlgorithmMismatch,
    PolicyZip,
    SpaceMismatch,
    check_policy_zip,
    load_sb3,
)
from xar_pipeline.envs.keydoor import KeyDoorEnv, keydoor_spaces
from xar_pipeline.types import Policy

#: every test here loads torch and SB3 (1.5 s): the fast part (make check) leaves them out
pytestmark = pytest.mark.slow

SPACES = keydoor_spaces(5, "symbolic")
#: each algorithm as someone elsewhere might train it, a few hundred steps; A2C with another
#: net and activation, so that its pickled policy_kwargs must be rebuilt to act the same
TRAINED = {
    "ppo": (PPO, {"n_steps": 128, "batch_size": 64, "n_epochs": 2}),
    "a2c": (A2C, {"policy_kwargs": {"net_arch": [32, 16], "activation_fn": torch.nn.ReLU}}),
    "dqn": (DQN, {"learning_starts": 100, "exploration_fraction": 0.5}),
}


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """algorithm -> (the SB3 model in memory, the zip its ``save`` wrote)."""
    folder = tmp_path_factory.mktemp("sb3")
    models, threads = {}, torch.get_num_threads()
    torch.set_num_threads(1)  # these nets are tiny: more threads only contend (4x slower)
    try:
        for name, (cls, kwargs) in TRAINED.items():
            model = cls("MlpPolicy", gym.make("xar/KeyDoor-v0", size=5), seed=0, device="cpu",
                        **kwargs)
            model.learn(512)
            model.save(folder / f"{name}.zip")
            models[name] = (model, folder / f"{name}.zip")
    finally:
        torch.set_num_threads(threads)
    return models


def observations(n=16):
    env = KeyDoorEnv(size=5)
    return np.stack([env.reset(seed=i)[0] for i in range(n)])


def loaded(path, algorithm, spaces=SPACES):
    return load_sb3(PolicyZip.read(path), algorithm, *spaces)


@pytest.mark.parametrize("algorithm", ["ppo", "a2c"])
@pytest.mark.slow
def test_actor_critic_gives_its_distributions_probabilities(saved, algorithm):
    model, path = saved[algorithm]
    agent = loaded(path, algorithm)
    assert isinstance(agent, Policy) and agent.n_actions == 5 and agent.algorithm == algorithm
    with torch.no_grad():
        dist = model.policy.get_distribution(model.policy.obs_to_tensor(observations())[0])
    np.testing.assert_allclose(agent.action_probs(observations()),
                               dist.distribution.probs.numpy(), rtol=1e-6)


@pytest.mark.slow
def test_dqn_is_epsilon_greedy_on_its_q_values(saved):
    """As SB3's predict(deterministic=False) acts: the largest Q-value's action with
    probability 1 - eps, any action with eps; its most probable action is predict's greedy."""
    model, path = saved["dqn"]
    agent = loaded(path, "dqn")
    probs = agent.action_probs(observations())
    eps = model.exploration_rate
    assert agent.exploration_rate == pytest.approx(eps) and 0 < eps < 1
    greedy, _ = model.predict(observations(), deterministic=True)
    expected = np.full((16, 5), eps / 5)
    expected[np.arange(16), greedy] += 1 - eps
    np.testing.assert_allclose(probs, expected, rtol=1e-9)
    assert isinstance(agent, Policy)


@pytest.mark.parametrize("algorithm", sorted(TRAINED))
@pytest.mark.slow
def test_the_algorithm_is_read_from_the_saved_settings(saved, algorithm):
    policy = PolicyZip.read(saved[algorithm][1])
    assert policy.algorithm() == algorithm and policy.timesteps == saved[algorithm][0].num_timesteps
    for other in set(TRAINED) - {algorithm}:
        with pytest.raises(AlgorithmMismatch) as caught:
            check_policy_zip(policy, other, *SPACES)
        assert caught.value.found == algorithm


@pytest.mark.parametrize("spaces, expects, gives", [
    (keydoor_spaces(7, "symbolic"), "Box(0..4, shape (9,), float32)",
     "Box(0..6, shape (9,), float32)"),
    (keydoor_spaces(5, "egocentric"), "Box(0..4, shape (9,), float32)",
     "Box(0..255, shape (7, 7, 3), uint8)")])
@pytest.mark.slow
def test_another_observation_space_is_named_from_the_readable_settings(saved, spaces, expects,
                                                                        gives):
    """A 5x5 room's numbers fit a 7x7 room's weights, but not its bounds: caught before
    loading, from the text SB3 writes beside the pickled space."""
    with pytest.raises(SpaceMismatch) as caught:
        check_policy_zip(PolicyZip.read(saved["ppo"][1]), "ppo", *spaces)
    assert str(caught.value) == f"the policy expects observations {expects} but the env gives {gives}"


@pytest.mark.slow
def test_an_image_policy_sees_the_env_as_sb3_trained_it(tmp_path):
    """SB3 trains on the 7 x 7 x 3 view channels first (VecTransposeImage) and saves that
    space; given the env's own, a flat net's weights would fit and read every cell wrongly."""
    torch.set_num_threads(1)
    model = PPO("MlpPolicy", gym.make("xar/KeyDoor-v0", size=5, observation="egocentric"),
                n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    model.save(tmp_path / "ego.zip")
    env = KeyDoorEnv(size=5, observation="egocentric")
    views = np.stack([env.reset(seed=i)[0] for i in range(8)])
    with torch.no_grad():
        dist = model.policy.get_distribution(model.policy.obs_to_tensor(views)[0])
    for agent in (loaded(tmp_path / "ego.zip", "ppo", keydoor_spaces(5, "egocentric")),
                  PPOAgent.load(tmp_path / "ego.zip", *keydoor_spaces(5, "egocentric"))):
        assert agent.model.observation_space.shape == (3, 7, 7)
        np.testing.assert_allclose(agent.action_probs(views), dist.distribution.probs.numpy(),
                                   rtol=1e-6)


def rewritten(path, target, change):
    """A copy of the zip at ``path`` whose ``data`` went through ``change(data)``."""
    with zipfile.ZipFile(path) as source, zipfile.ZipFile(target, "w") as copy:
        for item in source.infolist():
            content = source.read(item.filename)
            if item.filename == "data":
                data = json.loads(content)
                change(data)
                content = json.dumps(data).encode()
            copy.writestr(item, content)
    return target


@pytest.mark.slow
def test_weights_that_do_not_fit_are_found_without_readable_spaces(saved, tmp_path):
    def unreadable(data):
        data["observation_space"] = {":serialized:": data["observation_space"][":serialized:"]}

    path = rewritten(saved["ppo"][1], tmp_path / "p.zip", unreadable)
    with pytest.raises(SpaceMismatch, match="its weights do not fit the env's observations"):
        loaded(path, "ppo", keydoor_spaces(5, "egocentric"))


class _CreatesAFile:
    """Unpickled, it creates the file it names: what a crafted zip could run."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


@pytest.mark.parametrize("algorithm", sorted(TRAINED))
@pytest.mark.slow
def test_loading_unpickles_nothing_from_the_file(saved, tmp_path, algorithm):
    """Every pickled entry (and one SB3 does not know) would create a file when unpickled:
    loading runs none of them, and the model acts as saved."""
    model, path = saved[algorithm]
    marker = tmp_path / "ran"
    payload = base64.b64encode(pickle.dumps(_CreatesAFile(marker))).decode()

    def crafted(data):
        for key, value in list(data.items()):
            if isinstance(value, dict) and ":serialized:" in value:
                value[":serialized:"] = payload
        data["not_a_setting"] = {":type:": "x", ":serialized:": payload}

    agent = loaded(rewritten(path, tmp_path / "c.zip", crafted), algorithm)
    assert not marker.exists()
    np.testing.assert_allclose(agent.action_probs(observations()),
                               loaded(path, algorithm).action_probs(observations()), rtol=1e-9)


@pytest.mark.slow
def test_classes_from_elsewhere_are_refused(saved, tmp_path):
    def policy_class(data):
        data["policy_class"]["__module__"] = "evil.policies"

    def kwargs_class(data):
        data["policy_kwargs"]["activation_fn"] = "<class 'os.system'>"

    with pytest.raises(ValueError, match="its policy class comes from 'evil.policies'"):
        check_policy_zip(PolicyZip.read(rewritten(saved["a2c"][1], tmp_path / "a.zip",
                                                  policy_class)), "a2c", *SPACES)
    with pytest.raises(ValueError, match="policy_kwargs.activation_fn is os.system"):
        loaded(rewritten(saved["a2c"][1], tmp_path / "b.zip", kwargs_class), "a2c")


def test_files_that_are_not_sb3_zips_are_clear_errors(tmp_path):
    garbage = tmp_path / "g.zip"
    garbage.write_bytes(b"no zip")
    with pytest.raises(ValueError, match="not a zip file"):
        PolicyZip.read(garbage)
    with pytest.raises(ValueError, match="no such file"):
        PolicyZip.read(tmp_path / "missing.zip")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("policy.pth", b"")
    with pytest.raises(ValueError, match="no 'data' entry"):
        PolicyZip.parse(buffer.getvalue())
    bomb = io.BytesIO()  # a few KB that would unpack to more than the limit
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("data", b" " * (MAX_DATA_BYTES + 1))
    with pytest.raises(ValueError, match="its 'data' entry is over"):
        PolicyZip.parse(bomb.getvalue())


@pytest.mark.parametrize("algorithm", sorted(TRAINED))
@pytest.mark.slow
def test_an_env_named_in_the_file_is_never_made(saved, tmp_path, monkeypatch, algorithm):
    """SB3's load makes an env of a plain "env" string, and gym.make imports the module it
    names: a module that would create a file on import is not imported."""
    marker = tmp_path / "imported"
    (tmp_path / "planted_env.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))

    def name_an_env(data):
        data["env"] = "planted_env:Planted-v0"

    agent = loaded(rewritten(saved[algorithm][1], tmp_path / "e.zip", name_an_env), algorithm)
    assert not marker.exists()
    assert agent.action_probs(observations()).shape == (16, SPACES[1].n)


@pytest.mark.parametrize("kwargs, message", [
    ({"net_arch": [6000, 6000, 6000]}, r"policy_kwargs describe a net of more than 20,000,000"),
    ({"net_arch": [64, 64], "features_extractor_kwargs": {"features_dim": 10**6}},
     r"policy_kwargs describe a net of more than 20,000,000"),
    ({"net_arch": [64], "squash_output": True}, r"policy_kwargs.squash_output is not a setting"),
    ({"net_arch": "wide"}, r"net_arch 'wide' is not a list of layer widths"),
    # few weights, but 368 s and 4.2 GB to build: refused by its depth
    ({"net_arch": [1] * 300_000}, r"net_arch has 300,000 layers; allowed: at most 64"),
    ({"net_arch": {"pi": [64], "qf": [64]}}, r"names other nets than pi and vf"),
])
@pytest.mark.slow
def test_a_net_the_file_describes_is_bounded_before_it_is_built(saved, tmp_path, kwargs,
                                                                message):
    """A zip's policy_kwargs size the network SB3 builds and initialises before the weights
    are found not to fit: [6000] * 3 took 24 s and 1.3 GB; now refused first."""
    def describe(data):
        data["policy_kwargs"] = kwargs

    with pytest.raises(ValueError, match=message):
        loaded(rewritten(saved["ppo"][1], tmp_path / "n.zip", describe), "ppo")


@pytest.mark.slow
def test_a_deep_net_is_refused_before_a_layer_is_built(saved, tmp_path):
    """net_arch [1] * 300,000 fit the weight bound and took 368 s and 4.2 GB to build."""
    def deep(data):
        data["policy_kwargs"] = {"net_arch": [1] * 300_000}

    path = rewritten(saved["ppo"][1], tmp_path / "deep.zip", deep)
    started = time.perf_counter()
    with pytest.raises(ValueError, match=r"^policy_kwargs: net_arch has 300,000 layers"):
        loaded(path, "ppo")
    assert time.perf_counter() - started < 2


def with_weights(path, target, change):
    """A copy of the zip at ``path`` whose policy.pth went through ``change(state_dict)``."""
    with zipfile.ZipFile(path) as source, zipfile.ZipFile(target, "w") as copy:
        for item in source.infolist():
            content = source.read(item.filename)
            if item.filename == "policy.pth":
                weights = torch.load(io.BytesIO(content), weights_only=True)
                change(weights)
                buffer = io.BytesIO()
                torch.save(weights, buffer)
                content = buffer.getvalue()
            copy.writestr(item, content)
    return target


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
@pytest.mark.parametrize("algorithm", ["ppo", "dqn"])
@pytest.mark.slow
def test_weights_that_are_not_finite_are_refused(saved, tmp_path, bad, algorithm):
    """Every action probability of such a net is NaN: the policy is refused when loaded."""
    def spoil(weights):
        name = next(key for key, value in weights.items() if value.is_floating_point())
        weights[name].view(-1)[0] = bad

    path = with_weights(saved[algorithm][1], tmp_path / "bad.zip", spoil)
    with pytest.raises(ValueError, match=r"^its weights [\w.]+ hold NaN or infinity; allowed: "
                                         r"finite weights$"):
        loaded(path, algorithm)
