"""The pet-robot studies' manifests (Castro-González et al.): battery survival and user
preferences, their sections and checks."""

from __future__ import annotations

from dataclasses import dataclass, field

from xar_pipeline.agents.tabular import TabularConfig
from xar_pipeline.config import EPISODE_STEPS, EVAL_EPISODES, ManifestBase, unique_names
from xar_pipeline.envs.petrobot import SimulatedUser, Survival
from xar_pipeline.errors import ManifestError


@dataclass(frozen=True)
class SurvivalEnvConfig:
    id: str = field(default="aibo_survival", metadata={"choices": ("aibo_survival",)})
    # P(a game drops the battery by 0, 1, 2, ... levels); P(the walk to the charger does)
    play_drain: tuple[float, ...] = field(default=(0.1, 0.1, 0.8), metadata={"min": 0.0})
    charger_drain: tuple[float, ...] = field(default=(0.0, 0.5, 0.5), metadata={"min": 0.0})
    play_reward: float = field(default=100.0, metadata={"min": 0.0})
    max_steps: int = field(default=1000, metadata=EPISODE_STEPS)  # one that charges never dies

    def mdp(self) -> Survival:
        return Survival(self.play_drain, self.charger_drain, self.play_reward)


@dataclass(frozen=True)
class SurvivalAgentConfig(TabularConfig):
    # The paper's: Boltzmann at T = 200, alpha 0.1 then 0.01 from episode 1000, gamma 0.9.
    temperature: float = field(default=200.0, metadata={"min": 1e-6})
    episodes: int = field(default=2000, metadata={"min": 1})
    alpha_schedule: tuple[tuple[int, float], ...] = ((1000, 0.01),)  # (from episode, alpha)
    exploit_temperature: float = field(default=1.0, metadata={"min": 1e-6})  # after learning
    eval_episodes: int = field(default=100, metadata=EVAL_EPISODES)


@dataclass(frozen=True)
class SurvivalManifest(ManifestBase):
    env: SurvivalEnvConfig = SurvivalEnvConfig()
    agent: SurvivalAgentConfig = SurvivalAgentConfig()



def check_survival(manifest: SurvivalManifest, source: str) -> None:
    for name, message in manifest.env.mdp().problems():
        raise ManifestError(f"{source}: env.{name}: {message}")
    previous = 0
    for i, (episode, alpha) in enumerate(manifest.agent.alpha_schedule):
        if not previous < episode < manifest.agent.episodes or not 0 < alpha <= 1:
            raise ManifestError(
                f"{source}: agent.alpha_schedule[{i}]: got {[episode, alpha]}; allowed: "
                f"[episode, alpha] with episodes increasing, above {previous} and below "
                f"agent.episodes ({manifest.agent.episodes}), and alpha in (0, 1]")
        previous = episode



@dataclass(frozen=True)
class PreferenceEnvConfig:
    id: str = field(default="aibo_preferences", metadata={"choices": ("aibo_preferences",)})
    session_minutes: float = field(default=120.0, metadata={"min": 0.1})  # until the user is tired
    ignored_seconds: float = field(default=270.0, metadata={"min": 1.0})  # an unliked behaviour


@dataclass(frozen=True)
class PreferenceAgentConfig:
    # The paper's: Q-learning, alpha 0.5, gamma 0.8; semi-random learning sessions (uniform
    # over the behaviours not running), then one session of softmax at a low temperature.
    algorithm: str = field(default="q_learning", metadata={"choices": ("q_learning", "sarsa")})
    alpha: float = field(default=0.5, metadata={"min": 1e-6, "max": 1.0})
    gamma: float = field(default=0.8, metadata={"min": 0.0, "max": 1.0})
    learning_sessions: int = field(default=2, metadata={"min": 1})
    exploit_temperature: float = field(default=20.0, metadata={"min": 1e-6})  # seconds of Q

    def tabular(self) -> TabularConfig:
        return TabularConfig(self.algorithm, self.alpha, self.gamma, self.exploit_temperature)


DEFAULT_USERS = (SimulatedUser("A", ("shake", "turn", "follow")),
                 SimulatedUser("B", ("follow", "shake", "turn")),
                 SimulatedUser("C", ("follow", "shake"), dislikes=("turn",)))


@dataclass(frozen=True)
class PreferenceManifest(ManifestBase):
    env: PreferenceEnvConfig = PreferenceEnvConfig()
    agent: PreferenceAgentConfig = PreferenceAgentConfig()
    users: tuple[SimulatedUser, ...] = DEFAULT_USERS



#: the user's time of all sessions together: every episode of a session keeps its length
MAX_SESSION_MINUTES = 100_000


def check_preferences(manifest: PreferenceManifest, source: str) -> None:
    sessions = manifest.agent.learning_sessions + 1  # and the exploiting one
    minutes = manifest.env.session_minutes * sessions
    if minutes > MAX_SESSION_MINUTES:
        raise ManifestError(f"{source}: env.session_minutes: got {manifest.env.session_minutes:g}"
                            f", {sessions:,} sessions (agent.learning_sessions + 1) of it make "
                            f"{minutes:,.0f} minutes; allowed: at most {MAX_SESSION_MINUTES:,} "
                            "minutes in all (every episode's length is kept)")
    if not manifest.users:
        raise ManifestError(f"{source}: users: got []; allowed: at least one user")
    unique_names([u.name for u in manifest.users], "users[{}].name", source)
    for i, user in enumerate(manifest.users):
        for name, message in user.problems():
            raise ManifestError(f"{source}: users[{i}].{name}: {message}")
