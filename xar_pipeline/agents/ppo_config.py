"""PPO's training budget and hyperparameters, apart from SB3 so that reading a manifest does
not load torch."""

from __future__ import annotations

from dataclasses import dataclass, field

from xar_pipeline.errors import ManifestError

#: the most weights a policy may have (the paper's has 20,000; 20 million weights and their
#: optimiser state are about 300 MB): a manifest's net_arch and a loaded zip's are held to it
MAX_PARAMETERS = 20_000_000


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
        "stop early once the greedy policy succeeds this often on training layouts"})
    check_every: int = field(default=40_960, metadata={"min": 1})
    check_episodes: int = field(default=200, metadata={"min": 1})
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
    eval_episodes: int = field(default=300, metadata={"min": 1})


def check_training(training: PPOConfig, n_inputs: int, n_actions: int, source: str) -> None:
    """A :class:`ManifestError` for a ``training`` section PPO would build too big, or whose
    minibatch is larger than its rollout (SB3 would only warn, and train on a cut one)."""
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
