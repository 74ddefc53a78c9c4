"""A model saved by stable-baselines3 (``model.save``) elsewhere, read as data and seen through
the :class:`~xar_pipeline.types.Policy` protocol: PPO, A2C and DQN, discrete actions.

An SB3 zip holds a JSON ``data`` entry (the algorithm's settings; whatever is not JSON, such
as the spaces, the policy class and the schedules, cloudpickled inside it) and the network
weights (``policy.pth``, read by torch with ``weights_only``). Unpickling runs whatever code
the file names, and a zip from elsewhere is untrusted, so nothing pickled is ever unpickled:
every pickled entry is replaced through SB3's own ``load(..., custom_objects=...)``, the spaces
by the env's, the classes by SB3's own, picked by name from the readable text SB3 writes beside
each pickled value (``:type:``, ``__module__``, ``__init__``, ``_shape``, ``dtype``, ...).

This module imports torch and SB3 only when a model is loaded: :class:`PolicyZip` and
:func:`check_policy_zip` read the zip's JSON alone, so ``xar validate`` can use them.
"""

from __future__ import annotations

import io
import json
import math
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from xar_pipeline._files import (MAX_JSON_DEPTH, json_depth, open_zip, read_bounded,
                                 read_member)
from xar_pipeline.agents.ppo_config import MAX_LAYERS
from xar_pipeline.errors import clipped, shown

#: the algorithms a policy may come from: name -> SB3's class name
ALGORITHMS = {"ppo": "PPO", "a2c": "A2C", "dqn": "DQN"}
#: each algorithm's policy classes (SB3's ``policy_aliases``: MlpPolicy, CnnPolicy,
#: MultiInputPolicy), by class name, as the readable text of a zip names them
POLICY_CLASSES = {
    "ppo": ("ActorCriticPolicy", "ActorCriticCnnPolicy", "MultiInputActorCriticPolicy"),
    "a2c": ("ActorCriticPolicy", "ActorCriticCnnPolicy", "MultiInputActorCriticPolicy"),
    "dqn": ("DQNPolicy", "CnnPolicy", "MultiInputPolicy"),
}
#: limits on an untrusted file: the largest policy a manifest may train (20 million weights)
#: with its Adam state is about 240 MB; SB3's ``data`` of PPO is about 10 KB
MAX_FILE_BYTES = 512 * 1024**2
MAX_UNPACKED_BYTES = 1024**3
MAX_DATA_BYTES = 4 * 1024**2
#: an SB3 zip has six members (data, policy.pth, policy.optimizer.pth, pytorch_variables.pth,
#: _stable_baselines3_version, system_info.txt); 1.6 million took 31 s and 1 GB to list
MAX_MEMBERS = 16


class AlgorithmMismatch(ValueError):
    """The zip holds another algorithm's model than the one named; ``found`` is the one its
    settings point to, where they do."""

    def __init__(self, message: str, found: str | None = None):
        super().__init__(message)
        self.found = found


class SpaceMismatch(ValueError):
    """The model's observation or action space is not the env's."""


@dataclass(frozen=True)
class SpaceInfo:
    """A space as the zip's readable text gives it (or as an env has it), to compare and show."""

    kind: str                              # Box, Discrete, Dict, ...
    shape: tuple[int, ...] | None = None
    dtype: str | None = None
    low: tuple[float, ...] | None = None   # every bound; None where the text cuts them short
    high: tuple[float, ...] | None = None
    n: int | None = None                   # Discrete's number of actions

    @classmethod
    def of(cls, space: Any) -> "SpaceInfo":
        """The description of a gymnasium space."""
        kind = type(space).__name__
        if kind == "Box":
            return cls(kind, tuple(space.shape), str(space.dtype),
                       tuple(np.ravel(space.low).tolist()), tuple(np.ravel(space.high).tolist()))
        if kind == "Discrete":
            return cls(kind, n=int(space.n))
        return cls(kind, getattr(space, "shape", None))

    @classmethod
    def read(cls, entry: Any) -> "SpaceInfo | None":
        """The description in a zip's ``data`` entry; None where there is none to read."""
        kind = re.fullmatch(r"<class '(?:gymnasium|gym)\.spaces\.[\w.]+\.(\w+)'>",
                            str(entry.get(":type:"))) if isinstance(entry, dict) else None
        if kind is None:  # not the text SB3 writes of a space: tell nothing from it
            return None
        kind = kind.group(1)
        shape = entry.get("_shape")
        shape = tuple(shape) if isinstance(shape, list) and all(
            isinstance(s, int) for s in shape) else None
        dtype = entry.get("dtype") if isinstance(entry.get("dtype"), str) else None
        size = math.prod(shape) if shape is not None else -1
        low, high = (_numbers(entry.get(key), size) for key in ("low", "high"))
        n = entry.get("n")
        n = int(n) if isinstance(n, (int, str)) and str(n).isdigit() else None
        return cls(kind, shape, dtype, low, high, n)

    def differs(self, other: "SpaceInfo") -> bool:
        """Whether a model made for ``self`` cannot act on ``other``: another kind, number of
        actions, shape or dtype, or other bounds (compared where both are known)."""
        if self.kind != other.kind or self.kind == "Discrete":
            return (self.kind, self.n) != (other.kind, other.n)
        if (self.shape, self.dtype) != (other.shape, other.dtype):
            return True
        # float32 bounds (0.1 is 0.10000000149...) against numpy's printed digits
        return any(a is not None and b is not None
                   and (len(a) != len(b) or not np.allclose(a, b, rtol=1e-6, atol=0))
                   for a, b in ((self.low, other.low), (self.high, other.high)))

    def __str__(self) -> str:
        if self.kind == "Discrete":
            return f"Discrete({self.n})"
        if self.kind != "Box":
            return self.kind
        shape = "?" if self.shape is None else str(self.shape)
        return f"Box({_bounds(self.low)}..{_bounds(self.high)}, shape {shape}, {self.dtype})"


def _numbers(text: Any, size: int) -> tuple[float, ...] | None:
    """The numbers of a numpy array's ``str`` (``'[0. 0. 4.]'``); None if not all are there
    (numpy cuts arrays of more than 1000 items short with ``...``)."""
    if not isinstance(text, str) or "..." in text:
        return None
    found = re.findall(r"-?inf|nan|-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?", text)
    return tuple(float(x) for x in found) if len(found) == size else None


def _bounds(values: tuple[float, ...] | None) -> str:
    if not values:
        return "?"
    low, high = min(values), max(values)
    return f"{low:g}" if low == high else f"{low:g}~{high:g}"


def _settings(raw: bytes) -> dict:
    """A zip's ``data`` entry as JSON: an object, nested at most :data:`MAX_JSON_DEPTH`."""
    try:
        data = json.loads(raw)
    except RecursionError:
        raise ValueError(f"its 'data' entry nests deeper than {MAX_JSON_DEPTH}") from None
    except ValueError as exc:  # not UTF-8, or not JSON
        raise ValueError(f"its 'data' entry is not JSON ({reason(exc)})") from None
    if not isinstance(data, dict):
        raise ValueError("its 'data' entry is not a JSON object")
    if json_depth(data) > MAX_JSON_DEPTH:
        raise ValueError(f"its 'data' entry nests deeper than {MAX_JSON_DEPTH}")
    return data


@dataclass(frozen=True)
class PolicyZip:
    """An SB3 zip read into memory once (loading and hashing then see the same bytes), with its
    ``data`` parsed as JSON. Nothing here unpickles or imports torch."""

    content: bytes
    data: dict

    @classmethod
    def read(cls, path: str | Path) -> "PolicyZip":
        """The zip at ``path``; a ValueError saying why it is not an SB3 model's zip."""
        path = Path(path)
        try:
            content = read_bounded(path, MAX_FILE_BYTES, ValueError, "file", "a policy zip")
        except ValueError as exc:  # the caller names the file: the reason alone
            raise ValueError(str(exc).removeprefix(f"{path}: ")) from None
        return cls.parse(content)

    @classmethod
    def parse(cls, content: bytes) -> "PolicyZip":
        try:
            with open_zip(content, MAX_MEMBERS, MAX_UNPACKED_BYTES) as archive:
                if "data" not in archive.namelist():
                    raise ValueError("no 'data' entry, so not a model saved by SB3's save")
                info = archive.getinfo("data")
                if info.file_size > MAX_DATA_BYTES:
                    raise ValueError(f"its 'data' entry is over {MAX_DATA_BYTES:,} bytes")
                raw = read_member(archive, info)
        except zipfile.BadZipFile as exc:
            if str(exc) != "File is not a zip file":  # a damaged one: zipfile says how
                raise ValueError(reason(exc)) from None
            raise ValueError("not a zip file (SB3's model.save writes one)") from None
        except ValueError:
            raise
        # A damaged entry fails in zipfile or zlib in their own ways (compression, ...).
        except Exception as exc:  # noqa: BLE001
            raise ValueError(reason(exc)) from None
        return cls(content, _settings(raw))

    def repacked(self) -> bytes:
        """The zip's members, each read within the size it declares, as a new zip that stores
        them unpacked: what SB3's ``load`` reads, so that it unpacks no more than
        :func:`open_zip` counted (it reads a member whole, and a deflated one that declares
        little can unpack to gigabytes in one go)."""
        packed = io.BytesIO()
        try:
            with open_zip(self.content, MAX_MEMBERS, MAX_UNPACKED_BYTES) as archive, \
                    zipfile.ZipFile(packed, "w", zipfile.ZIP_STORED) as copy:
                for info in archive.infolist():
                    copy.writestr(info.filename, read_member(archive, info))
        except ValueError:
            raise
        except Exception as exc:  # noqa: BLE001 - as in parse: zipfile's and zlib's own
            raise ValueError(reason(exc)) from None
        return packed.getvalue()

    @property
    def observation_space(self) -> SpaceInfo | None:
        return SpaceInfo.read(self.data.get("observation_space"))

    @property
    def action_space(self) -> SpaceInfo | None:
        return SpaceInfo.read(self.data.get("action_space"))

    @property
    def timesteps(self) -> int | None:
        """The steps it was trained for, as SB3 counted them."""
        steps = self.data.get("num_timesteps")
        return steps if isinstance(steps, int) and not isinstance(steps, bool) else None

    def policy_class(self) -> tuple[str | None, str | None]:
        """The policy class's module and name, from the text SB3 writes beside the pickle
        (the name from its ``__init__``, which each of SB3's policy classes defines)."""
        entry = self.data.get("policy_class")
        if not isinstance(entry, dict):
            return None, None
        module = entry.get("__module__") if isinstance(entry.get("__module__"), str) else None
        found = re.match(r"<function (\w+)\.__init__ at ", str(entry.get("__init__", "")))
        return module, found.group(1) if found else None

    def algorithm(self) -> str | None:
        """The algorithm the zip's readable settings point to, or None if they do not tell.
        SB3 does not write the algorithm's name; what it writes differs: DQN's policy is a
        Q-network, PPO saves a ``clip_range`` and A2C, the other on-policy one, does not."""
        module, _ = self.policy_class()
        if module == "stable_baselines3.dqn.policies" or "exploration_schedule" in self.data:
            return "dqn"
        if "clip_range" in self.data:
            return "ppo"
        return "a2c" if "rollout_buffer_class" in self.data else None


def check_policy_zip(policy: PolicyZip, algorithm: str, observation_space: Any,
                     action_space: Any) -> None:
    """That ``policy`` is an ``algorithm`` model for these spaces, as far as the zip's readable
    text tells (the weights are checked when loading). Raises :class:`AlgorithmMismatch`,
    :class:`SpaceMismatch` or a ValueError, each saying what the zip holds."""
    found = policy.algorithm()
    if found is not None and found != algorithm:
        raise AlgorithmMismatch(f"its saved settings are {ALGORITHMS[found]}'s, not "
                                f"{ALGORITHMS[algorithm]}'s", found)
    module, name = policy.policy_class()
    if module is not None and not module.startswith("stable_baselines3."):
        raise ValueError(f"its policy class comes from {module!r}; only stable-baselines3's own "
                         "policy classes load without running code from the file")
    if name is not None and name not in POLICY_CLASSES[algorithm]:
        raise AlgorithmMismatch(f"its policy class is {name}, not one of {ALGORITHMS[algorithm]}"
                                f"'s ({', '.join(POLICY_CLASSES[algorithm])})")
    model_observation_space(policy.data, observation_space)  # raises if none fits
    saved = policy.action_space
    if saved is not None and saved.differs(SpaceInfo.of(action_space)):
        raise SpaceMismatch(f"the policy expects actions {saved} but the env gives "
                            f"{SpaceInfo.of(action_space)}")


def model_observation_space(data: dict, env_space: Any) -> Any:
    """The observation space to give a model saved with ``data`` for an env's ``env_space``.

    SB3 trains on a channels-last image (MiniGrid's 7 x 7 x 3 view) through its
    ``VecTransposeImage``, so the model has, and saves, the channels-first space, and its
    ``predict`` and ``obs_to_tensor`` transpose the env's observations to it. Given the env's
    own space, the weights would still fit a flat net while it read every cell wrongly. So:
    the space the zip's readable text names, the env's own or transposed; SB3's convention
    where the text names none. A :class:`SpaceMismatch` if it names another."""
    transposed = _channels_first(env_space)
    saved = SpaceInfo.read(data.get("observation_space"))
    if saved is None:
        return transposed if transposed is not None else env_space
    for space in (env_space, transposed):
        if space is not None and not saved.differs(SpaceInfo.of(space)):
            return space
    raise SpaceMismatch(f"the policy expects observations {saved} but the env gives "
                        f"{SpaceInfo.of(env_space)}")


def _channels_first(space: Any) -> spaces.Box | None:
    """The channels-first space SB3 makes of a channels-last image space; None if it makes
    none (SB3's ``is_image_space`` and ``is_image_space_channels_first``)."""
    if not (isinstance(space, spaces.Box) and len(space.shape) == 3 and space.dtype == np.uint8
            and np.all(space.low == 0) and np.all(space.high == 255)):
        return None
    if int(np.argmin(space.shape)) == 0:
        return None
    return spaces.Box(np.transpose(space.low, (2, 0, 1)), np.transpose(space.high, (2, 0, 1)),
                      dtype=space.dtype)


def load_sb3(policy: PolicyZip, algorithm: str, observation_space: Any, action_space: Any
             ) -> "SB3Agent":
    """The model in ``policy`` as an agent (:func:`load_model`)."""
    model = load_model(policy, algorithm, observation_space, action_space)
    agent_class = QNetworkAgent if algorithm == "dqn" else ActorCriticAgent
    return agent_class(model)


def load_model(policy: PolicyZip, algorithm: str, observation_space: Any, action_space: Any):
    """The SB3 model in ``policy``, loaded by SB3's ``load`` from its members as they were
    counted (:meth:`PolicyZip.repacked`), with every pickled entry replaced (nothing in the
    file is unpickled). Raises what :func:`check_policy_zip` does, and a ValueError saying
    why SB3 could not load it (weights that do not fit the spaces among them) or why its
    weights cannot act (NaN or infinity)."""
    check_policy_zip(policy, algorithm, observation_space, action_space)
    custom = custom_objects(policy.data, algorithm, observation_space, action_space)
    cls = _algorithm_class(algorithm)
    members = policy.repacked()
    try:
        model = cls.load(io.BytesIO(members), device="cpu", custom_objects=custom)
    # A file from elsewhere fails deep in zipfile, torch or SB3, each in its own way
    # (RuntimeError for weights of another shape, KeyError, AssertionError, ...).
    except Exception as exc:  # noqa: BLE001
        misfit = [line.strip() for line in str(exc).splitlines()
                  if "size mismatch" in line or "Missing key" in line]
        if misfit:  # torch's first line only says "Error(s) in loading state_dict"
            raise SpaceMismatch("its weights do not fit the env's observations "
                                f"{SpaceInfo.of(observation_space)} "
                                f"({clipped(misfit[0], 160)})") from None
        raise ValueError(f"SB3 cannot load it as {ALGORITHMS[algorithm]} ({reason(exc)})") from None
    _check_finite(model)
    return model


def _check_finite(model) -> None:
    """A ValueError if a weight of the model's policy is NaN or infinite: its every action
    probability would be NaN."""
    import torch

    for name, tensor in model.policy.state_dict().items():
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            raise ValueError(f"its weights {name} hold NaN or infinity; allowed: finite "
                             "weights")


def custom_objects(data: dict, algorithm: str, observation_space: Any, action_space: Any
                   ) -> dict[str, Any]:
    """SB3's ``custom_objects`` for ``load``: a value for every pickled entry of ``data`` (so
    none is unpickled; the spaces are the env's, as the model was trained on them:
    :func:`model_observation_space`), and sizes that build no buffer an untrusted file could
    make huge (a loaded model acts; it is never trained on)."""
    from stable_baselines3.common.utils import ConstantSchedule

    custom: dict[str, Any] = {key: None for key, value in data.items() if _pickled(value)}
    model_space = model_observation_space(data, observation_space)
    custom.update(policy_class=_policy_class(data, algorithm), observation_space=model_space,
                  action_space=action_space,
                  learning_rate=0.0, lr_schedule=ConstantSchedule(0.0), n_envs=1,
                  # SB3's load makes an env of a plain "env" string (gym.make imports the
                  # module it names): the file must not choose code that way either
                  env=None)
    if "policy_kwargs" in data:
        kwargs = data["policy_kwargs"]
        custom["policy_kwargs"] = _bounded_kwargs(
            _readable_kwargs(kwargs) if _pickled(kwargs) else kwargs, algorithm,
            int(np.prod(model_space.shape)))
    if algorithm == "dqn":
        custom.update(buffer_size=1, optimize_memory_usage=False, train_freq=1)
    else:
        custom.update(n_steps=1, clip_range=0.2)
        if _pickled(data.get("clip_range_vf")):
            custom["clip_range_vf"] = None
    return custom


def _pickled(value: Any) -> bool:
    return isinstance(value, dict) and ":serialized:" in value


def _algorithm_class(algorithm: str):
    import stable_baselines3

    return getattr(stable_baselines3, ALGORITHMS[algorithm])


def _policy_class(data: dict, algorithm: str):
    """SB3's policy class the zip names (MlpPolicy's where it names none)."""
    aliases = _algorithm_class(algorithm).policy_aliases
    _, name = PolicyZip(b"", data).policy_class()
    by_name = {cls.__name__: cls for cls in aliases.values()}
    return by_name.get(name, aliases["MlpPolicy"])


#: where a class in ``policy_kwargs`` may come from (activation, optimizer, features extractor)
_KWARG_CLASSES = ("torch.nn.modules", "torch.optim", "stable_baselines3.common.torch_layers")


def _readable_kwargs(entry: dict) -> dict[str, Any]:
    """A pickled ``policy_kwargs`` rebuilt from its readable items: the JSON ones as they are,
    each class (``"<class 'torch.nn.modules.activation.ReLU'>"``) found by name in torch or
    SB3 (never imported from the file's say). Anything else cannot be rebuilt."""
    kwargs = {}
    for key, value in entry.items():
        if key.startswith(":"):
            continue
        named = (re.fullmatch(r"<class '([\w.]+)\.(\w+)'>", value)
                 if isinstance(value, str) else None)
        if named is None:
            kwargs[key] = value
            continue
        module, name = named.groups()
        if not any(module == home or module.startswith(home + ".") for home in _KWARG_CLASSES):
            raise ValueError(f"policy_kwargs.{key} is {module}.{name}; only torch's and "
                             "stable-baselines3's own classes load without running code from "
                             "the file")
        kwargs[key] = _known_class(module, name)
    return kwargs


#: the policy_kwargs a zip may set: the network's shape and how it is built, nothing that
#: reaches elsewhere
_POLICY_KWARGS = {"net_arch", "activation_fn", "ortho_init", "normalize_images",
                  "share_features_extractor", "optimizer_class", "optimizer_kwargs",
                  "features_extractor_class", "features_extractor_kwargs", "log_std_init",
                  "n_quantiles", "dueling"}


def _bounded_kwargs(kwargs: Any, algorithm: str, n_inputs: int) -> dict[str, Any]:
    """``policy_kwargs`` as a zip gives them, checked before SB3 builds (and initialises) the
    network they describe: known keys only, and at most :data:`MAX_PARAMETERS` weights, so a
    file cannot make the load allocate gigabytes before its weights are found not to fit."""
    from xar_pipeline.agents.ppo_config import MAX_PARAMETERS

    if not isinstance(kwargs, dict):
        raise ValueError(f"policy_kwargs is {shown(kwargs)}; allowed: a mapping")
    unknown = sorted(set(kwargs) - _POLICY_KWARGS)
    if unknown:
        raise ValueError(f"policy_kwargs.{unknown[0]} is not a setting xar loads; allowed: "
                         f"{', '.join(sorted(_POLICY_KWARGS))}")
    extractor = kwargs.get("features_extractor_kwargs") or {}
    width = extractor.get("features_dim", n_inputs) if isinstance(extractor, dict) else None
    arch = kwargs.get("net_arch", [64, 64])
    nets = _nets(arch)
    if not isinstance(width, int) or isinstance(width, bool) or width < 1:
        raise ValueError(f"policy_kwargs: features_dim {shown(width)} is not a layer width")
    weights = sum((a + 1) * b for net in nets for a, b in zip([width, *net], net))
    if width * n_inputs + weights > MAX_PARAMETERS:
        raise ValueError(f"policy_kwargs describe a net of more than {MAX_PARAMETERS:,} "
                         f"weights (net_arch {shown(arch)})")
    if algorithm != "dqn":
        kwargs = {**kwargs, "ortho_init": False}  # the saved weights replace them anyway
    return kwargs


def _nets(arch: Any) -> list[list[int]]:
    """The hidden layers' widths of each net ``net_arch`` describes (SB3's: one list for
    both, or ``pi`` and ``vf``), at most :data:`MAX_LAYERS` each: counted before a layer is
    built. A ValueError otherwise."""
    nets = list(arch.values()) if isinstance(arch, dict) else [arch, arch]
    if isinstance(arch, dict) and not set(arch) <= {"pi", "vf"}:
        raise ValueError(f"policy_kwargs: net_arch {shown(arch)} names other nets than pi "
                         "and vf")
    for net in nets:
        if not isinstance(net, list):
            raise ValueError(f"policy_kwargs: net_arch {shown(arch)} is not a list of layer "
                             "widths")
        if len(net) > MAX_LAYERS:
            raise ValueError(f"policy_kwargs: net_arch has {len(net):,} layers; allowed: at "
                             f"most {MAX_LAYERS}")
        if not all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in net):
            raise ValueError(f"policy_kwargs: net_arch {shown(arch)} is not a list of layer "
                             "widths")
    return nets


def _known_class(module: str, name: str):
    import stable_baselines3.common.torch_layers as layers
    import torch

    home = {"torch.nn": torch.nn, "torch.optim": torch.optim}.get(
        ".".join(module.split(".")[:2]), layers)
    found = getattr(home, name, None)
    if not isinstance(found, type):
        raise ValueError(f"{module}.{name} is not a class of {home.__name__}")
    return found


def reason(exc: Exception) -> str:
    """An exception as a few words on one line (torch's can run to a page)."""
    text = clipped((str(exc).strip().splitlines() or [""])[0], 160)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


# -- the models as policies --------------------------------------------------------------------

class SB3Agent:
    """An SB3 model for acting; subclasses give its action probabilities."""

    algorithm = "?"

    def __init__(self, model):
        self.model = model
        self.n_actions = int(model.action_space.n)

    def _tensor(self, observations: np.ndarray):
        return self.model.policy.obs_to_tensor(np.asarray(observations))[0]


class ActorCriticAgent(SB3Agent):
    """PPO or A2C: the probabilities of the policy's own action distribution (the actions it
    samples as it learns, and SB3's ``predict(deterministic=False)`` draws)."""

    def __init__(self, model):
        super().__init__(model)
        self.algorithm = type(model).__name__.lower()

    def action_probs(self, observations: np.ndarray) -> np.ndarray:
        """Probabilities of every action for a batch of observations, shape ``(n, n_actions)``."""
        import torch

        with torch.no_grad():
            dist = self.model.policy.get_distribution(self._tensor(observations))
        return dist.distribution.probs.cpu().numpy().reshape(-1, self.n_actions)


class QNetworkAgent(SB3Agent):
    """DQN: epsilon-greedy on its Q-values at the exploration rate it was saved with, the
    distribution SB3's ``predict(deterministic=False)`` draws from: the action of the largest
    Q-value with probability ``1 - eps``, any action with ``eps``. Its most probable action
    is the greedy one DQN takes at evaluation. Not a softmax of the Q-values: that would need a
    temperature nobody trained, and Q-values' scale is the reward's, not a probability's."""

    algorithm = "dqn"

    def __init__(self, model):
        super().__init__(model)
        eps = getattr(model, "exploration_rate", 0.0)
        if isinstance(eps, bool) or not isinstance(eps, (int, float)) or not 0 <= eps <= 1:
            raise ValueError(f"its exploration_rate is {eps!r}; a probability (0..1) is needed")
        self.exploration_rate = float(eps)

    def action_probs(self, observations: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            greedy = self.model.policy.q_net(self._tensor(observations)).argmax(dim=1)
        greedy = greedy.cpu().numpy().reshape(-1)
        probs = np.full((len(greedy), self.n_actions), self.exploration_rate / self.n_actions)
        probs[np.arange(len(greedy)), greedy] += 1.0 - self.exploration_rate
        return probs
