"""The MiniGrid study's manifest (``env.id: minigrid``): any registered MiniGrid env, its
layouts drawn by MiniGrid's own seeded generation, and its checks."""

from __future__ import annotations

from dataclasses import dataclass, field

from gymnasium import spaces

from xar_pipeline.agents.policy_file import PolicyConfig, read_policy
from xar_pipeline.agents.ppo_config import TrainingConfig, check_training
from xar_pipeline.config import (
    EPISODE_STEPS,
    FILE_NAME,
    ManifestBase,
    unique_names,
)
from xar_pipeline.errors import LayoutError, ManifestError, QueryError, shown
from xar_pipeline.evaluation.config import EvaluationConfig, check_evaluation
from xar_pipeline.importance import ImportanceConfig
from xar_pipeline.user_model import UserModelConfig

#: the largest integer keyword argument an env may be given: MiniGrid's sizes and counts are
#: small, and a grid is allocated before anything could check it; but for ``max_steps``,
#: an episode's length (DoorKey-16x16 takes 2,560)
MAX_KWARG = 64
MAX_KWARG_STEPS = EPISODE_STEPS["max"]
#: the most envs a curriculum may have (MiniGrid's DoorKey has four sizes)
MAX_CURRICULUM = 8
#: the layout signatures of every train and held-out seed, kept to tell new layouts apart
MAX_SIGNATURE_BYTES = 2**30


@dataclass(frozen=True)
class EnvConfig:
    id: str = field(default="minigrid", metadata={"choices": ("minigrid",)})
    #: a registered MiniGrid env id, made with gymnasium.make(name, **kwargs)
    name: str = field(default="MiniGrid-DoorKey-5x5-v0", metadata={"max_length": 100})
    kwargs: dict[str, bool | int | float | str] = field(default_factory=dict)
    #: env seeds 0 .. train_seeds - 1 are trained on (with the scenarios' seeds) ...
    train_seeds: int = field(default=10_000, metadata={"min": 1, "max": 1_000_000})
    #: ... and the next held_out_seeds, never trained on: half check training, half evaluate
    held_out_seeds: int = field(default=200, metadata={"min": 1, "max": 100_000})
    #: MiniGrid env ids PPO learns first, in order, each as registered (env.kwargs are the
    #: env's alone) until it succeeds in stop_at_success of its training seeds' episodes:
    #: smaller rooms of the same task (DoorKey-5x5 before DoorKey-16x16); their view and
    #: actions must be the env's
    curriculum: tuple[str, ...] = field(default=(), metadata={"max_length": 100})


@dataclass(frozen=True)
class WorldModelConfig:
    min_transitions: int = field(default=2000, metadata={"min": 0})
    max_exploration_episodes: int = field(default=200, metadata={"min": 0})
    #: the ideal world model's breadth-first search stops with an error beyond this
    max_states: int = field(default=200_000, metadata={"min": 1, "max": 2_000_000})


@dataclass(frozen=True)
class MovedObjectConfig:
    """One object of the room at another cell: what the user believes (family "one object
    elsewhere", user_model/minigrid.py)."""

    object: str = field(metadata={"max_length": 100})  # as the room names it: yellow_key, goal
    cell: tuple[int, int]


@dataclass(frozen=True)
class UserQueriesConfig:
    """The user's queries about the scenario, and the room they really hold (to score the
    estimate by): one object elsewhere."""

    true_room: MovedObjectConfig
    queries: tuple[str, ...] = ()


@dataclass(frozen=True)
class ScenarioConfig:
    id: str = field(metadata=FILE_NAME)
    #: the layout: MiniGrid's generation with this env seed
    env_seed: int = field(metadata={"min": 0, "max": 2**31 - 1})
    #: where the agent starts, [x, y, direction 0 east .. 3 north]; the reset's pose if absent
    agent: tuple[int, int, int] | None = None
    #: names for cells the explanations mention: {A: [1, 2]} -> "location A"
    locations: dict[str, tuple[int, int]] = field(default_factory=dict)
    user_model: UserQueriesConfig | None = None


@dataclass(frozen=True)
class MiniGridManifest(ManifestBase):
    env: EnvConfig = EnvConfig()
    training: TrainingConfig = TrainingConfig()
    policy: PolicyConfig | None = None   # an agent trained elsewhere, instead of training
    world_model: WorldModelConfig = WorldModelConfig()
    importance: ImportanceConfig | None = ImportanceConfig()
    user_model: UserModelConfig = UserModelConfig()
    scenarios: tuple[ScenarioConfig, ...] = ()
    evaluation: EvaluationConfig | None = None   # simulated observers of question 1

    def layout(self, scenario: ScenarioConfig):
        from xar_pipeline.envs.minigrid_world import MiniGridLayout

        return MiniGridLayout(scenario.env_seed, scenario.agent)

    def spaces(self) -> tuple[spaces.Box, spaces.Discrete]:
        """The egocentric image MiniGrid's ``ImgObsWrapper`` gives, and the env's actions."""
        from xar_pipeline.envs.minigrid_world import MiniGridTask

        env = MiniGridTask(self.env.name, [], self.env.kwargs)
        try:
            return env.observation_space, env.action_space
        finally:
            env.close()

    def space_fix(self) -> str:
        """What to do about a policy whose spaces are not the env's."""
        kwargs = "".join(f", {k}={v!r}" for k, v in self.env.kwargs.items())
        return (f"train it on ImgObsWrapper(gymnasium.make({self.env.name!r}{kwargs})), "
                "MiniGrid's egocentric image (see docs/train_elsewhere.py), or set env.name "
                "and env.kwargs to the ones it was trained on")


def check(manifest: MiniGridManifest, source: str) -> None:
    """The env exists and is one whose states can be restored and stepped (deterministic),
    every scenario's layout and pose are valid, the policy fits: before anything trains."""
    from xar_pipeline.envs.minigrid_world import MiniGridDynamics

    env = manifest.env
    _check_env(env, source)
    if not manifest.scenarios:
        raise ManifestError(f"{source}: scenarios: missing or empty; a MiniGrid run explains at "
                            "least one scenario: - {id: s1, env_seed: 7}")
    unique_names([s.id for s in manifest.scenarios], "scenarios[{}].id", source)
    try:
        seen, actions = manifest.spaces()
    except ManifestError as exc:
        raise ManifestError(f"{source}: {exc}") from None
    check_training(manifest.training, seen, int(actions.n), source)
    _check_curriculum(env, seen, actions, manifest.policy, source)
    check_evaluation(manifest.evaluation, len(manifest.scenarios), source)
    for i, scenario in enumerate(manifest.scenarios):
        try:
            room = MiniGridDynamics(env.name, scenario.env_seed, agent=scenario.agent,
                                    **env.kwargs)
        except LayoutError as exc:
            raise ManifestError(f"{source}: scenarios[{i}].{exc}") from None
        except ManifestError as exc:
            raise ManifestError(f"{source}: {exc}") from None
        if i == 0:
            _check_signatures(env, room.env.unwrapped, source)
        if scenario.user_model is not None:
            _check_user_queries(manifest, scenario, room, f"{source}: scenarios[{i}].user_model")
    if manifest.policy is not None:
        read_policy(manifest, source)


def _check_env(env: EnvConfig, source: str) -> None:
    """``env.name`` a MiniGrid id (checked as text: no gymnasium call imports a module for
    it), and ``env.kwargs`` within bounds, before any env is made of them."""
    _check_minigrid_id(env.name, "env.name", source)
    fixed = {"render_mode": "xar renders headless itself", "agent_view_size":
             "the study sees the paper's 7 x 7 view"}
    for key, why in fixed.items():
        if key in env.kwargs and not (key == "agent_view_size" and env.kwargs[key] == 7):
            raise ManifestError(f"{source}: env.kwargs.{key}: got {env.kwargs[key]!r}; not "
                                f"allowed: {why}")
    steps = env.kwargs.get("max_steps", 1)
    if not isinstance(steps, int) or isinstance(steps, bool) or not 1 <= steps <= MAX_KWARG_STEPS:
        raise ManifestError(f"{source}: env.kwargs.max_steps: got {shown(steps)}; allowed: an "
                            f"integer from 1 to {MAX_KWARG_STEPS} ({EPISODE_STEPS['why']})")
    for key, value in env.kwargs.items():
        if (isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_KWARG
                and key != "max_steps"):
            raise ManifestError(f"{source}: env.kwargs.{key}: got {value}; allowed: at most "
                                f"{MAX_KWARG} (MiniGrid's sizes and counts are small, and its "
                                "grid is made before it could be checked)")
        if isinstance(value, str) and len(value) > 100:
            raise ManifestError(f"{source}: env.kwargs.{key}: a string of {len(value)} "
                                "characters; allowed: at most 100")


def _check_minigrid_id(name: str, field: str, source: str) -> None:
    """``name`` (the manifest's ``field``) a MiniGrid id, checked as text: no gymnasium call
    imports a module for it."""
    from xar_pipeline.envs.minigrid_world import check_env_name

    if name.startswith("xar/"):
        raise ManifestError(f"{source}: {field}: got {name!r}, one of xar's own envs; allowed: "
                            "a MiniGrid env id (the key/door room is env.id: keydoor)")
    try:
        check_env_name(name)  # its message names env.name
    except ManifestError as exc:
        within = "" if field == "env.name" else f"{field}: "
        raise ManifestError(f"{source}: {within}{exc}") from None


def _check_curriculum(env: EnvConfig, seen: spaces.Box, actions: spaces.Discrete,
                      manifest_policy, source: str) -> None:
    """Each of ``env.curriculum`` a MiniGrid id whose view and actions are the env's: one
    policy learns them all."""
    if env.curriculum and manifest_policy:
        raise ManifestError(f"{source}: env.curriculum: a policy trained elsewhere (policy:) is "
                            "explained, not trained; allowed: no curriculum with a policy")
    if len(env.curriculum) > MAX_CURRICULUM:
        raise ManifestError(f"{source}: env.curriculum: got {len(env.curriculum)} envs; "
                            f"allowed: at most {MAX_CURRICULUM}")
    for i, name in enumerate(env.curriculum):
        where = f"{source}: env.curriculum[{i}]"
        _check_minigrid_id(name, f"env.curriculum[{i}]", source)
        stage = MiniGridManifest(name=name, env=EnvConfig(name=name)).spaces()
        if stage != (seen, actions):
            raise ManifestError(f"{where}: {name} gives the view {stage[0]} and actions "
                                f"{stage[1]}, {env.name} {seen} and {actions}; allowed: an env "
                                "whose view and actions are the env's (the same policy "
                                "learns both)")


def _check_signatures(env: EnvConfig, room, source: str) -> None:
    """The run keeps each train and held-out seed's layout (its grid's encoding, 3 bytes a
    cell) to tell new layouts from seen ones: bounded by what they take."""
    each = 3 * room.width * room.height + 3 + 100  # and a set's and a dict's entry, about
    seeds = env.train_seeds + env.held_out_seeds
    if seeds * each > MAX_SIGNATURE_BYTES:
        raise ManifestError(f"{source}: env.train_seeds: got {env.train_seeds:,}: with "
                            f"held_out_seeds, {seeds:,} layouts of a {room.width} x "
                            f"{room.height} grid, about {seeds * each / 2**30:.1f} GiB of "
                            f"layout signatures; allowed: at most "
                            f"{MAX_SIGNATURE_BYTES // each - env.held_out_seeds:,} train seeds "
                            "for this grid (1 GiB in all)")


def _check_user_queries(manifest: MiniGridManifest, scenario: ScenarioConfig, room,
                        where: str) -> None:
    """The true room must be one of the family's candidates; every query must parse."""
    from xar_pipeline.user_model.minigrid import candidate_rooms, parse_minigrid_query

    true = scenario.user_model.true_room
    candidates = candidate_rooms(manifest.env.name, manifest.env.kwargs, scenario.env_seed,
                                 room.start_states()[0][:3])
    moved = {(c.name, c.cell) for c in candidates if c is not None}
    if (true.object, true.cell) not in moved:
        names = sorted({name for name, _ in moved})
        raise ManifestError(f"{where}.true_room: {true.object} at {list(true.cell)} is not a "
                            "room with one object elsewhere: allowed: one of "
                            f"{', '.join(names) or 'no object'} at another free cell (a door "
                            "at another cell of its wall)")
    for j, text in enumerate(scenario.user_model.queries):
        try:
            parse_minigrid_query(text, room)
        except QueryError as exc:
            raise ManifestError(f"{where}.queries[{j}]: {exc}") from None
