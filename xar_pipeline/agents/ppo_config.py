"""PPO's training budget and hyperparameters, apart from SB3 so that reading a manifest does
not load torch."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from xar_pipeline.config import EVAL_EPISODES, in_bytes
from xar_pipeline.errors import ManifestError

#: the most weights a policy may have (the paper's has 20,000; 20 million weights and their
#: optimiser state are about 300 MB): a manifest's net_arch and a loaded zip's are held to it
MAX_PARAMETERS = 20_000_000
#: SB3's rollout buffer and the copy of it it trains on
MAX_ROLLOUT_BYTES = 2 * 2**30
#: the float32 of one minibatch: batch_size x (its inputs + both networks' hidden units)
MAX_ACTIVATIONS = 2**28
#: the most hidden layers a net may have, a manifest's or a zip's (SB3's default has 2):
#: 300,000 layers of width 1 are few weights, yet took 368 s and 4.2 GB to build
MAX_LAYERS = 64


@dataclass(frozen=True)
class PPOConfig:
    """Training budget and PPO hyperparameters (SB3's names).

    The defaults are the key/door room's, swept with ``benchmarks/train_ppo.py`` over three
    seeds and confirmed on three others (README, "Speed"): 64 copies stepped as
    arrays make a rollout of 4,096 steps, one policy call per 64 of them; a minibatch of
    1,024 costs little more than one of 256, and 8 epochs at a learning rate of 3e-3 make up
    for the fewer updates.
    """

    total_timesteps: int = field(default=800_000, metadata={"min": 1})
    stop_at_success: float = field(default=0.98, metadata={"min": 0.0, "max": 1.0, "doc":
        "stop early once the sampling policy succeeds this often on training layouts ..."})
    # 0.95, not the 0.90 it is to guarantee: training stops at the first check that passes,
    # and the other half of the held-out rooms came out lower (README, When training stops)
    stop_greedy_at: float = field(default=0.95, metadata={"min": 0.0, "max": 1.0, "doc":
        "... and, on held-out check layouts, greedily this often (and 95 % sampling)"})
    check_every: int = field(default=40_960, metadata={"min": 1})
    check_episodes: int = field(default=200, metadata=EVAL_EPISODES)
    n_envs: int = field(default=64, metadata={"min": 1, "max": 256})
    n_steps: int = field(default=64, metadata={"min": 2})
    batch_size: int = field(default=1024, metadata={"min": 2})
    n_epochs: int = field(default=8, metadata={"min": 1})
    learning_rate: float = field(default=3e-3, metadata={"min": 0.0})
    learning_rate_schedule: str = field(default="linear", metadata={"choices": (
        "constant", "linear")})  # linear: down to 0 at total_timesteps
    gamma: float = field(default=0.99, metadata={"min": 0.0, "max": 1.0})
    gae_lambda: float = field(default=0.95, metadata={"min": 0.0, "max": 1.0})
    clip_range: float = field(default=0.2, metadata={"min": 0.0})
    ent_coef: float = field(default=0.03, metadata={"min": 0.0})
    net_arch: tuple[int, ...] = field(default=(128, 128), metadata={"min": 1, "max": 65536})
    # (at most MAX_LAYERS of them: check_training)

    def parameter_count(self, n_inputs: int, n_actions: int) -> int:
        """The weights of SB3's actor-critic with this ``net_arch``: separate policy and value
        networks, each the hidden layers then an output layer (n_actions logits, one value)."""
        hidden = [n_inputs, *self.net_arch]
        layers = sum((a + 1) * b for a, b in zip(hidden, hidden[1:]))
        return 2 * layers + (hidden[-1] + 1) * (n_actions + 1)


@dataclass(frozen=True)
class TrainingConfig(PPOConfig):
    """A manifest's ``training``: PPO's budget and hyperparameters, and how many episodes
    evaluate the policy on held-out layouts."""

    algorithm: str = field(default="ppo", metadata={"choices": ("ppo",)})
    eval_episodes: int = field(default=300, metadata=EVAL_EPISODES)


def check_training(training: PPOConfig, seen: Any, n_actions: int, source: str) -> None:
    """A :class:`ManifestError` for a ``training`` section PPO would build too big for the
    observation space ``seen`` (a gymnasium ``Box``) or too big to hold in memory, or whose
    minibatch is larger than its rollout (SB3 would only warn, and train on a cut one)."""
    n_inputs = math.prod(seen.shape)
    if len(training.net_arch) > MAX_LAYERS:
        raise ManifestError(f"{source}: training.net_arch: got {len(training.net_arch)} layers; "
                            f"allowed: at most {MAX_LAYERS}")
    weights = training.parameter_count(n_inputs, n_actions)
    if weights > MAX_PARAMETERS:
        raise ManifestError(f"{source}: training.net_arch: got {list(training.net_arch)}, a "
                            f"policy of {weights:,} weights; allowed: at most "
                            f"{MAX_PARAMETERS:,} (narrower or fewer layers)")
    rollout = training.n_envs * training.n_steps
    if training.batch_size > rollout:
        raise ManifestError(f"{source}: training.batch_size: got {training.batch_size}, more "
                            f"than one rollout (n_envs {training.n_envs} x n_steps "
                            f"{training.n_steps} = {rollout}); allowed: at most {rollout} "
                            "(a smaller batch_size, or more n_envs or n_steps)")
    _check_memory(training, n_inputs, seen.dtype.itemsize, source)


def _check_memory(training: PPOConfig, n_inputs: int, itemsize: int, source: str) -> None:
    """SB3's rollout buffer (the observation in its own dtype, an int64 action and six
    float32 per transition, and a flattened copy to train on) and the floats of one
    minibatch (its inputs and both networks' hidden units)."""
    per_transition = n_inputs * itemsize + 8 + 6 * 4
    transitions = training.n_envs * training.n_steps
    most = MAX_ROLLOUT_BYTES // (2 * per_transition)
    if transitions > most:
        raise ManifestError(
            f"{source}: training.n_steps: got {training.n_steps:,}: n_envs {training.n_envs} "
            f"x n_steps = {transitions:,} transitions, "
            f"{in_bytes(2 * transitions * per_transition)} in SB3's rollout buffer and the "
            f"copy it trains on; allowed: at most {most:,} transitions "
            f"({in_bytes(MAX_ROLLOUT_BYTES)}: {per_transition} bytes each, for {n_inputs} "
            "inputs)")
    floats = training.batch_size * (n_inputs + 2 * sum(training.net_arch))
    if floats > MAX_ACTIVATIONS:
        raise ManifestError(
            f"{source}: training.batch_size: got {training.batch_size:,}: x ({n_inputs} inputs "
            f"+ net_arch {list(training.net_arch)} twice, policy and value) = {floats:,} "
            f"floats per minibatch, {in_bytes(4 * floats)}; allowed: at most "
            f"{MAX_ACTIVATIONS:,} ({in_bytes(4 * MAX_ACTIVATIONS)}; a smaller batch_size or "
            "narrower layers)")
