"""The key/door study's manifest (Sakai, Nagai & Abe 2023): its sections and checks."""

from __future__ import annotations

from dataclasses import dataclass, field


from xar_pipeline.agents.policy_file import PolicyConfig, read_policy
from xar_pipeline.agents.ppo_config import TrainingConfig, check_training
from xar_pipeline.config import (
    EPISODE_STEPS,
    FILE_NAME,
    ManifestBase,
    unique_names,
)
from xar_pipeline.envs.keydoor import (
    OBSERVATION_MODES,
    KeyDoorLayout,
    count_placements,
    keydoor_spaces,
)
from xar_pipeline.errors import ManifestError, QueryError
from xar_pipeline.evaluation.config import EvaluationConfig, check_evaluation
from xar_pipeline.importance import ImportanceConfig
from xar_pipeline.user_model import (
    FAMILIES,
    UserModelConfig,
    candidate_layouts,
    parse_query,
)


#: the most rooms :func:`all_layouts` may try, checked before a run starts (two keys in a 9x9
#: room, 9,065 placements, take about 40 s); the policy's weights are held to MAX_PARAMETERS
MAX_PLACEMENTS = 20_000
#: the largest room whose placements of one key are within the limit (16: 15,288 of them), so
#: that env.size advertises no size that :func:`check` then refuses
MAX_SIZE = max(size for size in range(5, 64) if count_placements(size, 1) <= MAX_PLACEMENTS)


@dataclass(frozen=True)
class EnvConfig:
    id: str = field(default="keydoor", metadata={"choices": ("keydoor",)})
    size: int = field(default=7, metadata={
        "min": 5, "max": MAX_SIZE, "why": f"a larger room has more than {MAX_PLACEMENTS:,} "
        "key and door placements to enumerate"})
    observation: str = field(default="symbolic", metadata={"choices": OBSERVATION_MODES})
    n_keys: int = field(default=1, metadata={"min": 1, "max": 3})
    max_steps: int | None = field(default=None, metadata=EPISODE_STEPS)
    holdout_fraction: float = field(default=0.2, metadata={"min": 0.01, "max": 0.9})


@dataclass(frozen=True)
class WorldModelConfig:
    min_transitions: int = field(default=2000, metadata={"min": 0})
    max_exploration_episodes: int = field(default=200, metadata={"min": 0})


@dataclass(frozen=True)
class LayoutConfig:
    keys: tuple[tuple[int, int], ...]
    door: tuple[int, int]
    agent: tuple[int, int, int] | None = None


@dataclass(frozen=True)
class UserQueriesConfig:
    family: str = field(metadata={"choices": FAMILIES})
    true_layout: LayoutConfig
    queries: tuple[str, ...] = ()


@dataclass(frozen=True)
class ScenarioConfig:
    id: str = field(metadata=FILE_NAME)
    layout: LayoutConfig
    user_model: UserQueriesConfig | None = None
    #: names for cells the explanations mention: {A: [1, 2], B: [2, 4]} -> "location A"
    locations: dict[str, tuple[int, int]] = field(default_factory=dict)


@dataclass(frozen=True)
class Manifest(ManifestBase):
    env: EnvConfig = EnvConfig()
    training: TrainingConfig = TrainingConfig()
    policy: PolicyConfig | None = None   # an agent trained elsewhere, instead of training
    world_model: WorldModelConfig = WorldModelConfig()
    importance: ImportanceConfig | None = ImportanceConfig()
    user_model: UserModelConfig = UserModelConfig()
    scenarios: tuple[ScenarioConfig, ...] = ()
    evaluation: EvaluationConfig | None = None   # simulated observers of question 1

    def layout(self, scenario: ScenarioConfig) -> KeyDoorLayout:
        return KeyDoorLayout(self.env.size, scenario.layout.keys, scenario.layout.door,
                             scenario.layout.agent)

    def spaces(self):
        """The env's observation and action spaces (a policy from elsewhere must have them)."""
        return keydoor_spaces(self.env.size, self.env.observation)

    def space_fix(self) -> str:
        """What to do about a policy whose spaces are not the env's."""
        return (f"train it on gymnasium.make('xar/KeyDoor-v0', size={self.env.size}, "
                f"observation={self.env.observation!r}), or set env.size and env.observation "
                "to the ones it was trained on")


def check(manifest: Manifest, source: str) -> None:
    if not manifest.scenarios:
        raise ManifestError(f"{source}: scenarios: missing or empty; a key/door run explains "
                            "at least one scenario: - {id: s1, layout: {keys: [[1, 1]], door: "
                            "[3, 2]}} (see experiments/default.yaml)")
    _check_sizes(manifest, source)
    widest = (manifest.env.size - 4) * (manifest.env.size - 2)  # cells left of the wall, at most
    if manifest.env.n_keys >= widest:
        raise ManifestError(f"{source}: env.n_keys: got {manifest.env.n_keys}; a "
                            f"{manifest.env.size}x{manifest.env.size} room has at most {widest} "
                            "cells left of the wall and the agent needs one: allowed: at most "
                            f"{widest - 1}")
    unique_names([s.id for s in manifest.scenarios], "scenarios[{}].id", source)
    for i, scenario in enumerate(manifest.scenarios):
        for fld, message in manifest.layout(scenario).problems():
            where = "env.size" if fld == "size" else f"scenarios[{i}].layout.{fld}"
            raise ManifestError(f"{source}: {where}: {message}")
        if scenario.user_model is not None:
            _check_user_queries(manifest, scenario, f"{source}: scenarios[{i}].user_model")
        for name, (x, y) in scenario.locations.items():
            if not (0 < x < manifest.env.size - 1 and 0 < y < manifest.env.size - 1):
                raise ManifestError(f"{source}: scenarios[{i}].locations.{name}: got [{x}, {y}]; "
                                    "allowed: a cell inside the outer wall, 1.."
                                    f"{manifest.env.size - 2} for x and y")
    if manifest.policy is not None:
        read_policy(manifest, source)


def _check_sizes(manifest: Manifest, source: str) -> None:
    """What the run would enumerate and allocate, against the limits above."""
    env = manifest.env
    placements = count_placements(env.size, env.n_keys)
    if placements > MAX_PLACEMENTS:
        raise ManifestError(f"{source}: env: size {env.size} with n_keys {env.n_keys} means "
                            f"{placements:,} key and door placements to enumerate; allowed: at "
                            f"most {MAX_PLACEMENTS:,} (a smaller size or fewer keys)")
    seen, actions = keydoor_spaces(env.size, env.observation)
    check_training(manifest.training, seen, int(actions.n), source)
    check_evaluation(manifest.evaluation, len(manifest.scenarios), source)


def _check_user_queries(manifest: "Manifest", scenario: "ScenarioConfig", where: str) -> None:
    """The true layout must be one of the family's candidates; every query must parse."""
    layout, queries = manifest.layout(scenario), scenario.user_model
    room = layout.room
    true = KeyDoorLayout(layout.size, queries.true_layout.keys, queries.true_layout.door)
    candidates = {(c.keys, c.door) for c in candidate_layouts(room, queries.family)}
    if (true.keys, true.door) not in candidates:
        raise ManifestError(f"{where}.true_layout: keys {[list(k) for k in true.keys]}, door "
                            f"{list(true.door)} is not a candidate of family "
                            f"{queries.family!r} for this room")
    for j, text in enumerate(queries.queries):
        try:
            parse_query(text, room)
        except QueryError as exc:
            raise ManifestError(f"{where}.queries[{j}]: {exc}") from None
