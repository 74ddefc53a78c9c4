"""The pet robot of Castro-González et al. (seed 002, §IV): battery survival and user preferences.

Two small MDPs, each a frozen dataclass that satisfies :class:`~xar_pipeline.world_model.Dynamics`
(``outcomes`` is the one place its dynamics live: the env samples from it and the ideal world
model enumerates it), and a gymnasium env with ``Discrete`` observations for the tabular agent.

Survival (§IV-A, Fig. 1)
    States: what the robot is doing, *playing* or *charging*, times its battery level, 9 (full)
    to 0 (almost empty), plus *dead*; named ``"P9"`` .. ``"P0"``, ``"C9"`` .. ``"C0"``,
    ``"dead"``. As tuples: ``(activity, battery)`` with activity 0 playing, 1 charging, and
    ``DEAD = (-1, -1)``; observation index ``activity * 10 + battery``, 20 for dead.

    Actions: 0 ``play`` (any game), 1 ``charge`` (go to the charger and stay there until the
    battery is full).

    Dynamics: ``play`` drops the battery by ``d`` levels with probability ``play_drain[d]``
    (the paper's levels fall by a random amount: a game lasts a random time) and the robot is
    playing afterwards; below level 0 it is dead. ``charge`` from a playing state first walks to
    the charger, dropping the battery by ``d`` levels with probability ``charger_drain[d]``:
    below 0 the robot dies on the way, otherwise it arrives and charges to 9 (state ``C9``).
    ``charge`` while charging stays at ``C9``. Only ``C9`` of the charging states is reachable
    (charging always fills the battery); the others exist for the paper's state space.

    Reward and termination: ``play_reward`` (100) just after every ``play``, also the one the
    battery dies in ("since I'm going to die, let's have fun first"); 0 otherwise. Episodes
    start at ``P9`` and end at death; the env also truncates them after ``max_steps`` steps
    (a robot that charges in time never dies). ``info["is_success"]`` is True on every step that
    ends at the charger, alive: for the probability of success, a battery cycle succeeds when
    the robot makes it (back) to the charger, and fails when it dies.

Preferences (§IV-B, Fig. 3)
    States: ``"not acting"`` (the start and end of every episode), ``"following the ball"``,
    ``"shaking the paw"``, ``"turning to sound"``; as tuples ``(k,)``, index ``k``, where
    behaviour ``b`` (an action index) runs in state ``b + 1``.

    Actions: 0 ``follow`` (the ball), 1 ``shake`` (the paw), 2 ``turn`` (to sound). The
    behaviour already running is not allowed (``info["action_mask"]``; there are no arrows
    from a state to itself in Fig. 3); in ``not acting`` all three are.

    Dynamics and reward: the simulated user (:class:`SimulatedUser`) likes behaviour ``a``
    after state ``s`` with probability ``user.like_probability(s, a)``. If liked, the user
    strokes the robot until bored of the behaviour, for a time drawn uniformly between half
    and one and a half times ``user.mean_seconds(s, a)``: that time is the reward and the
    robot is now in the behaviour's state. If not, the reward is 0, the robot stops (``not
    acting``) and the episode ends (terminated). ``info["is_success"]`` is True when the
    behaviour was liked.

    Sessions: a session is what a user stands before walking out tired, ``session_seconds``
    of the user's time. A liked behaviour takes its stroking time; an ignored one takes
    ``ignored_seconds`` (the robot waits three one-minute-and-a-half cycles of asking for a
    stroke before it gives up, §IV-B). The env keeps the clock across episodes:
    :meth:`PreferenceEnv.start_session` resets it, ``session_over`` says it ran out, and the
    step that runs it out ends the episode as truncated (the user walked away). Every step
    takes at least half a second (a manifest's mean stroking and ignored times are at least
    1 s), so every session ends.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from xar_pipeline.config import FILE_NAME
from xar_pipeline.envs.finite import FiniteMDPEnv
from xar_pipeline.errors import LayoutError
from xar_pipeline.types import State

# -- survival ----------------------------------------------------------------------------------

SURVIVAL_ACTIONS: tuple[str, ...] = ("play", "charge")
PLAY, CHARGE = 0, 1
PLAYING, CHARGING = 0, 1
LEVELS = 10  # battery 9 (full) .. 0 (almost empty)
FULL = LEVELS - 1
DEAD: State = (-1, -1)


def survival_state_label(state: State) -> str:
    """``"P9"`` .. ``"P0"``, ``"C9"`` .. ``"C0"`` or ``"dead"``."""
    if tuple(state) == DEAD:
        return "dead"
    return f"{'PC'[state[0]]}{state[1]}"


def survival_state_of_label(label: str) -> State:
    """The inverse of :func:`survival_state_label`."""
    if label == "dead":
        return DEAD
    return (PLAYING if label[0] == "P" else CHARGING, int(label[1:]))


@dataclass(frozen=True)
class Survival:
    """The survival MDP of §IV-A; see the module docstring for its spec.

    ``play_drain[d]`` and ``charger_drain[d]`` are the probabilities that a game, or the walk
    to the charger, drops the battery by ``d`` levels.
    """

    play_drain: tuple[float, ...] = (0.1, 0.1, 0.8)
    charger_drain: tuple[float, ...] = (0.0, 0.5, 0.5)
    play_reward: float = 100.0

    action_names = SURVIVAL_ACTIONS
    n_states = 2 * LEVELS + 1

    def __post_init__(self) -> None:
        for name in ("play_drain", "charger_drain"):
            object.__setattr__(self, name, tuple(float(p) for p in getattr(self, name)))

    def problems(self) -> list[tuple[str, str]]:
        """Every reason these dynamics are impossible, as ``(field, message)`` pairs."""
        found = []
        for name in ("play_drain", "charger_drain"):
            probs = getattr(self, name)
            if not 1 <= len(probs) <= LEVELS + 1:
                found.append((name, f"got {list(probs)}; allowed: 1 to {LEVELS + 1} "
                              "probabilities, of dropping 0, 1, 2, ... battery levels"))
            elif min(probs) < 0 or abs(sum(probs) - 1) > 1e-9:
                found.append((name, f"got {list(probs)} (sum {sum(probs):g}); allowed: "
                              "probabilities of dropping 0, 1, 2, ... levels, each >= 0, "
                              "summing to 1"))
        return found

    def check(self) -> "Survival":
        """Return self, or raise :class:`LayoutError` listing every problem."""
        problems = self.problems()
        if problems:
            raise LayoutError("; ".join(f"{name}: {message}" for name, message in problems))
        return self

    def index_of(self, state: State) -> int:
        return 2 * LEVELS if tuple(state) == DEAD else state[0] * LEVELS + state[1]

    def state_of(self, index: int) -> State:
        index = int(index)
        return DEAD if index == 2 * LEVELS else (index // LEVELS, index % LEVELS)

    def states(self) -> list[State]:
        """Every state, in the order of the paper's figures: P9 .. P0, C9 .. C0, dead."""
        return [(activity, b) for activity in (PLAYING, CHARGING)
                for b in range(FULL, -1, -1)] + [DEAD]

    def start_states(self) -> list[State]:
        return [(PLAYING, FULL)]

    def outcomes(self, state: State, action: int) -> list[tuple[State, float, float, bool]]:
        """``(next_state, probability, reward, terminated)`` of each outcome, merged where
        two drops lead to the same state (every drop past 0 is death), in a fixed order."""
        if tuple(state) == DEAD:
            return []
        activity, battery = state
        if action == PLAY:
            drops, reward = self.play_drain, self.play_reward
            landing = lambda level: (PLAYING, level)  # noqa: E731
        elif activity == CHARGING:  # already plugged in: stays full
            return [((CHARGING, FULL), 1.0, 0.0, False)]
        else:
            drops, reward = self.charger_drain, 0.0
            landing = lambda level: (CHARGING, FULL)  # noqa: E731
        merged: dict[State, float] = {}
        for drop, p in enumerate(drops):
            if p > 0:
                nxt = DEAD if battery - drop < 0 else landing(battery - drop)
                merged[nxt] = merged.get(nxt, 0.0) + p
        return [(nxt, p, reward, nxt == DEAD) for nxt, p in merged.items()]


class SurvivalEnv(FiniteMDPEnv):
    """A gymnasium env of one :class:`Survival` MDP; see the module docstring for its spec.

    The defaults are the paper's (experiments/petrobot_survival.yaml): the drains and reward of
    :class:`Survival`, episodes truncated after 1000 steps.
    """

    action_names = SURVIVAL_ACTIONS

    def __init__(self, mdp: Survival = Survival(), max_steps: int = 1000):
        super().__init__(mdp, max_steps)

    def is_success(self, state: State) -> bool:
        return state[0] == CHARGING


# -- preferences -------------------------------------------------------------------------------

BEHAVIOURS: tuple[str, ...] = ("follow", "shake", "turn")
NOT_ACTING: State = (0,)
PREFERENCE_STATE_NAMES: tuple[str, ...] = ("not acting", "following the ball", "shaking the paw",
                                           "turning to sound")


def preference_state_label(state: State) -> str:
    """``"not acting"``, ``"following the ball"``, ``"shaking the paw"`` or
    ``"turning to sound"``."""
    return PREFERENCE_STATE_NAMES[state[0]]


def running(state: State) -> int | None:
    """The behaviour (action index) running in ``state``; None when not acting."""
    return None if state[0] == 0 else state[0] - 1


def allowed_actions(state: State) -> np.ndarray:
    """Every behaviour but the one already running."""
    mask = np.ones(len(BEHAVIOURS), dtype=bool)
    if running(state) is not None:
        mask[running(state)] = False
    return mask


@dataclass(frozen=True)
class SimulatedUser:
    """A user whose tastes the robot has to learn.

    ``favourite`` is the user's favourite sequence of behaviours, which loops back to its
    start: after not acting and after a behaviour outside the sequence the user likes best
    its first behaviour; after a behaviour in it, the next one. That favourite next behaviour
    is liked with ``favourite_probability`` and stroked for ``favourite_seconds`` on average;
    any other is liked with ``liked_probability`` for ``liked_seconds``, except the
    ``dislikes``, which are never stroked.
    """

    # The metadata bound each field where a manifest lists users (``users:``).
    name: str = field(metadata=FILE_NAME)
    favourite: tuple[str, ...] = field(metadata={"choices": BEHAVIOURS})
    dislikes: tuple[str, ...] = field(default=(), metadata={"choices": BEHAVIOURS})
    favourite_probability: float = field(default=0.9, metadata={"min": 0.0, "max": 1.0})
    favourite_seconds: float = field(default=240.0, metadata={"min": 1.0})
    liked_probability: float = field(default=0.3, metadata={"min": 0.0, "max": 1.0})
    liked_seconds: float = field(default=60.0, metadata={"min": 1.0})

    def problems(self) -> list[tuple[str, str]]:
        """Every reason this user is impossible, as ``(field, message)`` pairs."""
        found = []
        for name in ("favourite", "dislikes"):
            for b in getattr(self, name):
                if b not in BEHAVIOURS:
                    found.append((name, f"got {b!r}; allowed: {', '.join(BEHAVIOURS)}"))
        if len(set(self.favourite)) != len(self.favourite) or len(self.favourite) < 2:
            found.append(("favourite", f"got {list(self.favourite)}; allowed: 2 or 3 different "
                          "behaviours (the same one cannot run twice in a row)"))
        both = sorted(set(self.favourite) & set(self.dislikes))
        if both:
            found.append(("dislikes", f"got {list(self.dislikes)}; {', '.join(both)} is in the "
                          "favourite sequence too"))
        return found

    def favourite_after(self, state: State) -> int:
        """The behaviour (action index) this user likes best after ``state``."""
        sequence = [BEHAVIOURS.index(b) for b in self.favourite]
        now = running(state)
        if now in sequence:
            return sequence[(sequence.index(now) + 1) % len(sequence)]
        return sequence[0]

    def like_probability(self, state: State, action: int) -> float:
        if BEHAVIOURS[action] in self.dislikes:
            return 0.0
        if action == self.favourite_after(state):
            return self.favourite_probability
        return self.liked_probability

    def mean_seconds(self, state: State, action: int) -> float:
        """Mean stroking time when the user likes ``action`` after ``state``."""
        favourite = action == self.favourite_after(state)
        return self.favourite_seconds if favourite else self.liked_seconds


#: The first of the study's simulated users (experiments/petrobot_preferences.yaml, user A): the
#: user a default :class:`PreferenceEnv` (``gymnasium.make("xar/AiboPreferences-v0")``) plays
#: with.
DEFAULT_USER = SimulatedUser("A", ("shake", "turn", "follow"))


@dataclass(frozen=True)
class Preferences:
    """The preferences MDP of §IV-B for one user; see the module docstring for its spec.

    The ideal world model's reward on a liked edge is the user's mean stroking time.
    """

    user: SimulatedUser

    action_names = BEHAVIOURS
    n_states = len(PREFERENCE_STATE_NAMES)

    def index_of(self, state: State) -> int:
        return state[0]

    def state_of(self, index: int) -> State:
        return (int(index),)

    def states(self) -> list[State]:
        return [(k,) for k in range(self.n_states)]

    def start_states(self) -> list[State]:
        return [NOT_ACTING]

    def outcomes(self, state: State, action: int) -> list[tuple[State, float, float, bool]]:
        """Liked: on to the behaviour's state, paid its mean stroking time; ignored: back to
        not acting, the episode over. The running behaviour has no outcomes (not allowed)."""
        if not allowed_actions(state)[action]:
            return []
        p = self.user.like_probability(state, action)
        found = []
        if p > 0:
            found.append(((action + 1,), p, self.user.mean_seconds(state, action), False))
        if p < 1:
            found.append((NOT_ACTING, 1.0 - p, 0.0, True))
        return found


class PreferenceEnv(gym.Env):
    """A gymnasium env of one user's :class:`Preferences`, with the user's session clock; see
    the module docstring for its spec.

    The defaults are the study's (experiments/petrobot_preferences.yaml): user A
    (:data:`DEFAULT_USER`), a 120-minute session, 270 s for an ignored behaviour.
    """

    metadata = {"render_modes": []}
    action_names = BEHAVIOURS

    def __init__(self, mdp: Preferences = Preferences(DEFAULT_USER),
                 session_seconds: float = 120 * 60.0, ignored_seconds: float = 270.0):
        self.mdp = mdp
        self.session_seconds = session_seconds
        self.ignored_seconds = ignored_seconds
        self.observation_space = spaces.Discrete(mdp.n_states)
        self.action_space = spaces.Discrete(len(BEHAVIOURS))
        self.state: State = NOT_ACTING
        self.elapsed = 0.0

    def state_of(self, index: int) -> State:
        return self.mdp.state_of(index)

    def start_session(self) -> None:
        """The user comes in rested: the session clock starts again."""
        self.elapsed = 0.0

    @property
    def session_over(self) -> bool:
        return self.elapsed >= self.session_seconds

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = NOT_ACTING
        return self.mdp.index_of(self.state), {"action_mask": allowed_actions(self.state)}

    def step(self, action):
        action = int(action)
        if not allowed_actions(self.state)[action]:
            raise ValueError(f"{BEHAVIOURS[action]!r} is already running in "
                             f"{preference_state_label(self.state)!r}; it cannot start again")
        liked = self.np_random.random() < self.mdp.user.like_probability(self.state, action)
        if liked:
            reward = self.mdp.user.mean_seconds(self.state, action) * (
                0.5 + self.np_random.random())
            self.state, seconds = (action + 1,), reward
        else:
            reward, self.state, seconds = 0.0, NOT_ACTING, self.ignored_seconds
        self.elapsed += seconds
        terminated = not liked
        info = {"is_success": liked, "action_mask": allowed_actions(self.state),
                "seconds": seconds}
        return (self.mdp.index_of(self.state), reward, terminated,
                not terminated and self.session_over, info)
