"""Saving the agent's experience beside the policy, and reading it back (the experience
itself and the wrapper that counts it are :mod:`xar_pipeline.envs.experience`'s)."""

from __future__ import annotations

import zipfile
from collections import Counter
from pathlib import Path

import numpy as np

from xar_pipeline._files import write_atomic
from xar_pipeline.envs.experience import Experience
from xar_pipeline.errors import RunFolderError
from xar_pipeline.types import Transition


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
