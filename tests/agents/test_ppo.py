import numpy as np
import pytest

from xar_pipeline.agents import EnvRollouts, PPOAgent, PPOConfig, evaluate_policy
from xar_pipeline.envs.keydoor import (
    KeyDoorEnv,
    all_layouts,
    keydoor_spaces,
    symbolic_observation,
)
from xar_pipeline.envs.keydoor_batch import KeyDoorBatch
from xar_pipeline.envs.keydoor_vec import KeyDoorVecEnv
from xar_pipeline.errors import RunFolderError
from xar_pipeline.types import Policy

#: every test here loads torch and SB3 (1.5 s): the fast part (make check) leaves them out
pytestmark = pytest.mark.slow

TINY = PPOConfig(n_envs=2, n_steps=128, batch_size=64, n_epochs=2)


def trained(observation="symbolic", seed=0, steps=512):
    vec = KeyDoorVecEnv(all_layouts(5), TINY.n_envs, observation)
    vec.seed(seed)
    agent = PPOAgent.create(vec, TINY, seed)
    agent.learn(steps)
    return agent, vec


@pytest.fixture(scope="module")
def agent():
    return trained()[0]


def observations(n=16, seed=0):
    env = KeyDoorEnv(size=5)
    rng = np.random.default_rng(seed)
    obs = [env.reset(seed=int(rng.integers(1000)))[0] for _ in range(n)]
    return np.stack(obs)


@pytest.mark.slow
def test_satisfies_the_policy_protocol(agent):
    assert isinstance(agent, Policy) and agent.n_actions == 5
    probs = agent.action_probs(observations())
    assert probs.shape == (16, 5)
    np.testing.assert_allclose(probs.sum(axis=1), 1.0, rtol=1e-5)
    np.testing.assert_allclose(agent.action_probs(observations()[:1]), probs[:1], rtol=1e-6)


SPACES = keydoor_spaces(5, "symbolic")


@pytest.mark.slow
def test_save_and_load_keep_the_policy(agent, tmp_path):
    path = agent.save(tmp_path / "policy.zip")
    loaded = PPOAgent.load(path, *SPACES)
    np.testing.assert_allclose(loaded.action_probs(observations()),
                               agent.action_probs(observations()), rtol=1e-6)


def test_loading_garbage_is_a_clear_error(tmp_path):
    bad = tmp_path / "policy.zip"
    bad.write_bytes(b"no zip")
    with pytest.raises(RunFolderError, match="cannot load the saved policy"):
        PPOAgent.load(bad, *SPACES)


class _CreatesAFile:
    """Unpickled, it creates the file it names: what a crafted policy.zip could run."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


@pytest.mark.slow
def test_loading_unpickles_nothing_from_the_file(agent, tmp_path):
    """A zip whose pickled entries would create a file when unpickled: loading it runs none
    of them, and the policy still acts as saved."""
    import base64
    import json
    import pickle
    import zipfile

    path = agent.save(tmp_path / "policy.zip")
    marker = tmp_path / "ran"
    payload = {":type:": "x", ":serialized:": base64.b64encode(
        pickle.dumps(_CreatesAFile(marker))).decode()}
    crafted = tmp_path / "crafted.zip"
    with zipfile.ZipFile(path) as source, zipfile.ZipFile(crafted, "w") as target:
        for item in source.infolist():
            content = source.read(item.filename)
            if item.filename == "data":
                data = json.loads(content)
                for key in ("learning_rate", "observation_space", "not_a_setting"):
                    data[key] = payload
                content = json.dumps(data).encode()
            target.writestr(item, content)
    loaded = PPOAgent.load(crafted, *SPACES)
    assert not marker.exists()
    np.testing.assert_allclose(loaded.action_probs(observations()),
                               agent.action_probs(observations()), rtol=1e-6)


@pytest.mark.slow
def test_a_policy_for_another_room_size_is_a_clear_error(agent, tmp_path):
    """The 9 numbers fit any size; a 7x7 view does not fit them: the weights do not load."""
    path = agent.save(tmp_path / "policy.zip")
    with pytest.raises(RunFolderError, match="cannot load the saved policy"):
        PPOAgent.load(path, *keydoor_spaces(5, "egocentric"))


@pytest.mark.slow
def test_same_seed_trains_the_same_policy(agent):
    again, _ = trained()
    np.testing.assert_allclose(again.action_probs(observations()),
                               agent.action_probs(observations()), rtol=1e-5)


@pytest.mark.slow
def test_egocentric_observations_train_too():
    agent, _ = trained("egocentric", steps=256)
    env = KeyDoorEnv(size=5, observation="egocentric")
    obs, _ = env.reset(seed=0)
    assert agent.action_probs(obs[None]).shape == (1, 5)


class ScriptedPolicy:
    """Plays a fixed action per observation: a policy whose success is known."""

    n_actions = 5

    def __init__(self, layout, states_and_actions):
        self.table = {symbolic_observation(layout, s).tobytes(): a for s, a in states_and_actions}

    def action_probs(self, observations):
        probs = np.zeros((len(observations), 5))
        for i, obs in enumerate(observations):
            probs[i, self.table.get(np.asarray(obs, np.float32).tobytes(), 1)] = 1.0
        return probs


def test_evaluate_policy_known_answers(tiny_layout):
    from tests.envs.test_keydoor import SOLUTION
    from xar_pipeline.envs.keydoor import transition

    state, path = (1, 2, 3, 0, 0), []
    for action in SOLUTION:
        path.append((state, int(action)))
        state = transition(tiny_layout, state, action)[0]
    # the env one by one and the room as arrays give the same answers
    for rollouts in (lambda n: EnvRollouts([KeyDoorEnv(size=5, layouts=[tiny_layout],
                                                       max_steps=20) for _ in range(n)]),
                     lambda n: KeyDoorBatch([tiny_layout], n, max_steps=20)):
        solver = ScriptedPolicy(tiny_layout, path)
        result = evaluate_policy(solver, rollouts, [tiny_layout], n_episodes=4, seed=0)
        assert result.success_rate == 1.0
        assert result.mean_return == pytest.approx(1 - 0.9 * 7 / 20)
        spinner = ScriptedPolicy(tiny_layout, [])  # always turns left
        assert evaluate_policy(spinner, rollouts, [tiny_layout], 4, 0).success_rate == 0.0


@pytest.mark.slow
def test_evaluation_does_not_depend_on_the_batch(agent):
    layouts = all_layouts(5)[:5]
    one_by_one = [lambda n: EnvRollouts([KeyDoorEnv(size=5, layouts=layouts) for _ in range(n)])]
    results = {evaluate_policy(agent, rollouts, layouts, 12, seed=1, deterministic=False,
                               batch=b)
               for b in (1, 5, 12)
               for rollouts in [lambda n: KeyDoorBatch(layouts, n)] + one_by_one}
    assert len(results) == 1
