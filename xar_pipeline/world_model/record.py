"""Recording the agent's experience while it learns, and saving it beside the policy."""

from __future__ import annotations

import zipfile
from collections import Counter
from pathlib import Path
from typing import Any, Iterable

import gymnasium as gym
import numpy as np

from xar_pipeline._files import write_atomic
from xar_pipeline.agents.evaluate import choose_action
from xar_pipeline.errors import RunFolderError
from xar_pipeline.types import Policy, Transition

#: layout id -> how often each transition was experienced in that layout
Experience = dict[str, Counter]


class ExperienceRecorder(gym.Wrapper):
    """Counts every transition the wrapped env makes, per layout.

    The wrapped env must expose ``state`` (the abstract state), ``layout_id`` and
    ``action_names``: :class:`~xar_pipeline.envs.keydoor.KeyDoorEnv` does, and
    :class:`~xar_pipeline.envs.minigrid_world.MiniGridTask` for any MiniGrid env.
    """

    def __init__(self, env: gym.Env, experience: Experience | None = None):
        super().__init__(env)
        self.experience: Experience = {} if experience is None else experience

    def step(self, action):
        task = self.env
        state = task.state
        obs, reward, terminated, truncated, info = task.step(action)
        transition = Transition(state, task.action_names[int(action)], task.state,
                                float(reward), bool(terminated))
        self.experience.setdefault(task.layout_id, Counter())[transition] += 1
        return obs, reward, terminated, truncated, info


def merge_experience(parts: Iterable[Experience]) -> Experience:
    merged: Experience = {}
    for part in parts:
        for layout_id, counts in part.items():
            merged.setdefault(layout_id, Counter()).update(counts)
    return merged


def save_experience(experience: Experience, path: str | Path) -> Path:
    """Write experience as a compressed ``.npz`` of plain arrays (no pickle), atomically."""
    layout_ids = sorted(experience)
    rows = [(i, t, n) for i, lid in enumerate(layout_ids)
            for t, n in sorted(experience[lid].items(), key=lambda kv: _sort_key(kv[0]))]
    width = len(rows[0][1].state) if rows else 0
    actions = sorted({t.action for _, t, _ in rows})
    arrays = {
        "layout_ids": np.array(layout_ids, dtype=str),
        "action_names": np.array(actions, dtype=str),
        "layout": np.array([i for i, _, _ in rows], dtype=np.int32),
        "state": np.array([t.state for _, t, _ in rows], dtype=np.int32).reshape(-1, width),
        "action": np.array([actions.index(t.action) for _, t, _ in rows], dtype=np.int16),
        "next_state": np.array([t.next_state for _, t, _ in rows],
                               dtype=np.int32).reshape(-1, width),
        "reward": np.array([t.reward for _, t, _ in rows], dtype=np.float64),
        "terminated": np.array([t.terminated for _, t, _ in rows], dtype=bool),
        "count": np.array([n for _, _, n in rows], dtype=np.int64),
    }
    return write_atomic(path, lambda tmp: np.savez_compressed(tmp, **arrays))


def load_experience(path: str | Path) -> Experience:
    """Read what :func:`save_experience` wrote; a damaged file gives a :class:`RunFolderError`."""
    try:
        with np.load(path, allow_pickle=False) as data:
            layout_ids = [str(v) for v in data["layout_ids"]]
            actions = [str(v) for v in data["action_names"]]
            experience: Experience = {lid: Counter() for lid in layout_ids}
            for li, s, a, ns, r, term, n in zip(
                    data["layout"], data["state"], data["action"], data["next_state"],
                    data["reward"], data["terminated"], data["count"]):
                t = Transition(tuple(int(v) for v in s), actions[a],
                               tuple(int(v) for v in ns), float(r), bool(term))
                experience[layout_ids[li]][t] = int(n)
            return experience
    # EOFError: an empty file; TypeError: an array of the wrong shape or kind
    except (OSError, EOFError, KeyError, ValueError, IndexError, TypeError,
            zipfile.BadZipFile) as exc:
        raise RunFolderError(f"{path}: cannot read the recorded experience ({exc}); delete it "
                             "and the training marker beside it to train again") from None


def _sort_key(t: Transition):
    return (t.state, t.action, t.next_state, t.reward, t.terminated)


def explore(
    env: ExperienceRecorder,
    policy: Policy,
    layout: Any,
    min_transitions: int,
    max_episodes: int,
    seed: int,
) -> int:
    """Top up the experience of one layout with episodes of the learning (stochastic) policy.

    Runs episodes in ``layout`` until the recorder holds ``min_transitions`` steps of it or
    ``max_episodes`` episodes were run; returns the number of episodes run.
    """
    rng = np.random.default_rng(seed)
    layout_id = layout.layout_id
    episodes = 0
    while (sum(env.experience.get(layout_id, Counter()).values()) < min_transitions
           and episodes < max_episodes):
        obs, _ = env.reset(seed=int(rng.integers(2**31)), options={"layout": layout})
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(choose_action(policy, obs, rng))
            done = terminated or truncated
        episodes += 1
    return episodes
