"""The grid-world study's manifest (Cruz et al.): its sections and checks."""

from __future__ import annotations

from dataclasses import dataclass, field

from xar_pipeline.agents.tabular import TabularConfig
from xar_pipeline.config import EPISODE_STEPS, EVAL_EPISODES, ManifestBase
from xar_pipeline.envs.gridworld import ACTION_NAMES as GRID_ACTIONS
from xar_pipeline.envs.gridworld import OFF_GRID_MODES, GridWorld
from xar_pipeline.errors import ManifestError
from xar_pipeline.importance.success import NORMALIZATIONS

GRID_TASKS = ("deterministic", "stochastic")


@dataclass(frozen=True)
class GridRewardsConfig:
    goal: float = field(default=1.0, metadata={"min": 1e-6})  # R^T of the introspection formula
    fail: float = -1.0   # the aversive state, or off the grid
    step: float = -0.01  # every other step


@dataclass(frozen=True)
class GridEnvConfig:
    id: str = field(default="gridworld", metadata={"choices": ("gridworld",)})
    width: int = field(default=4, metadata={"min": 2, "max": 64})
    height: int = field(default=3, metadata={"min": 1, "max": 64})
    start: tuple[int, int] = (0, 0)
    goal: tuple[int, int] = (3, 2)
    aversive: tuple[tuple[int, int], ...] = ((3, 1),)
    walls: tuple[tuple[int, int], ...] = ()
    off_grid: str = field(default="fail", metadata={"choices": OFF_GRID_MODES})
    slip: float = field(default=0.2, metadata={"min": 0.0, "max": 1.0})  # the stochastic task's
    max_steps: int = field(default=100, metadata=EPISODE_STEPS)
    rewards: GridRewardsConfig = GridRewardsConfig()

    def world(self, task: str) -> GridWorld:
        """The grid world of one task: the stochastic one slips, the deterministic one not."""
        return GridWorld(self.width, self.height, self.start, self.goal, self.aversive,
                         self.walls, self.slip if task == "stochastic" else 0.0, self.off_grid,
                         self.rewards.goal, self.rewards.fail, self.rewards.step)


@dataclass(frozen=True)
class GridAgentConfig(TabularConfig):
    # SARSA, as in the talk's three algorithms: on-policy, so Q, memory and the learnt P all
    # describe the softmax policy the agent follows.
    algorithm: str = field(default="sarsa", metadata={"choices": ("q_learning", "sarsa")})
    temperature: float = field(default=0.2, metadata={"min": 1e-6})
    episodes: int = field(default=2000, metadata={"min": 1})
    eval_episodes: int = field(default=500, metadata=EVAL_EPISODES)


@dataclass(frozen=True)
class SuccessConfig:
    introspection_normalization: str = field(default="min_max",
                                             metadata={"choices": NORMALIZATIONS})


@dataclass(frozen=True)
class ExplainConfig:
    state: tuple[int, int]
    # the "why not?" action; by default the runner-up by Q among the actions tried there
    why_not: str | None = field(default=None, metadata={"choices": GRID_ACTIONS})


@dataclass(frozen=True)
class GridManifest(ManifestBase):
    env: GridEnvConfig = GridEnvConfig()
    tasks: tuple[str, ...] = field(default=GRID_TASKS, metadata={"choices": GRID_TASKS})
    agent: GridAgentConfig = GridAgentConfig()
    success: SuccessConfig = SuccessConfig()
    explain: tuple[ExplainConfig, ...] = (ExplainConfig((0, 0)),)



def check(manifest: GridManifest, source: str) -> None:
    if not manifest.tasks or len(set(manifest.tasks)) != len(manifest.tasks):
        raise ManifestError(f"{source}: tasks: got {list(manifest.tasks)}; allowed: one or both "
                            f"of {', '.join(map(repr, GRID_TASKS))}, each once")
    if "stochastic" in manifest.tasks and manifest.env.slip == 0:
        raise ManifestError(f"{source}: env.slip: got 0.0; the stochastic task needs a slip "
                            "above 0 (or leave 'stochastic' out of tasks)")
    world = manifest.env.world(manifest.tasks[0])
    for name, message in world.problems():
        raise ManifestError(f"{source}: env.{name}: {message}")
    for i, item in enumerate(manifest.explain):
        if not world.inside(item.state) or world.is_terminal(item.state) or (
                item.state in world.walls):
            raise ManifestError(f"{source}: explain[{i}].state: got {list(item.state)}; allowed: "
                                "a cell of the grid that is not the goal, an aversive state or "
                                "a wall")
