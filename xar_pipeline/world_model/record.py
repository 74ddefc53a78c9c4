"""Saving the agent's experience beside the policy, and reading it back (the experience
itself and the wrapper that counts it are :mod:`xar_pipeline.envs.experience`'s)."""

from __future__ import annotations

import zipfile
from collections import Counter
from pathlib import Path

import numpy as np

from xar_pipeline._files import open_zip, read_bounded, write_atomic
from xar_pipeline.envs.experience import Experience
from xar_pipeline.errors import RunFolderError, shown
from xar_pipeline.types import Transition

#: bounds on a run's experience.npz, far above what a run records (the tiny key/door run's
#: is a few KB): the file, what its arrays unpack to, their rows and a state's numbers
MAX_FILE_BYTES = 256 * 1024**2
MAX_UNPACKED_BYTES = 1024**3
MAX_ROWS = 5_000_000
MAX_STATE_WIDTH = 1024
#: each array save_experience writes: its dtype's kind (text, integers, floats, flags) and
#: number of dimensions
ARRAYS = {"layout_ids": ("U", 1), "action_names": ("U", 1), "layout": ("i", 1),
          "state": ("i", 2), "action": ("i", 1), "next_state": ("i", 2), "reward": ("f", 1),
          "terminated": ("b", 1), "count": ("i", 1)}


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
        # (rows, width), not (-1, width): numpy cannot make -1 of no rows of no numbers
        "state": np.array([t.state for _, t, _ in rows],
                          dtype=np.int32).reshape(len(rows), width),
        "action": np.array([actions.index(t.action) for _, t, _ in rows], dtype=np.int16),
        "next_state": np.array([t.next_state for _, t, _ in rows],
                               dtype=np.int32).reshape(len(rows), width),
        "reward": np.array([t.reward for _, t, _ in rows], dtype=np.float64),
        "terminated": np.array([t.terminated for _, t, _ in rows], dtype=bool),
        "count": np.array([n for _, _, n in rows], dtype=np.int64),
    }
    return write_atomic(path, lambda tmp: np.savez_compressed(tmp, **arrays))


def load_experience(path: str | Path) -> Experience:
    """Read what :func:`save_experience` wrote; a damaged file, or arrays other than it
    writes (each checked against the size it declares before it is allocated), give a
    :class:`RunFolderError`."""
    content = read_bounded(Path(path), MAX_FILE_BYTES, RunFolderError, "experience file",
                           "an experience.npz that xar wrote")
    try:
        return _experience(_arrays(content))
    # EOFError: a cut array; TypeError: an array of the wrong shape or kind
    except (OSError, EOFError, KeyError, ValueError, IndexError, TypeError,
            zipfile.BadZipFile) as exc:
        raise RunFolderError(f"{path}: cannot read the recorded experience ({exc}); delete it "
                             "and the training marker beside it to train again") from None


def _arrays(content: bytes) -> dict[str, np.ndarray]:
    """The arrays of the ``.npz`` ``content``, each checked by its header first."""
    with open_zip(content, 2 * len(ARRAYS), MAX_UNPACKED_BYTES) as archive:
        arrays = {}
        for name, (kind, ndim) in ARRAYS.items():
            try:
                info = archive.getinfo(f"{name}.npy")
            except KeyError:
                raise ValueError(f"no {name!r} array") from None
            with archive.open(info) as member:
                _check_header(member, info, name, kind, ndim)
            with archive.open(info) as member:
                arrays[name] = np.lib.format.read_array(member, allow_pickle=False)
        return arrays


def _check_header(member, info: zipfile.ZipInfo, name: str, kind: str, ndim: int) -> None:
    """A ValueError unless the ``.npy`` header of ``member`` declares an array save_experience
    writes (``kind``, ``ndim``) that its member's bytes can hold, within the bounds."""
    version = np.lib.format.read_magic(member)
    if version not in ((1, 0), (2, 0)):
        raise ValueError(f"its {name!r} array is of .npy format {version}; allowed: 1.0, 2.0")
    read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                   else np.lib.format.read_array_header_2_0)
    shape, _, dtype = read_header(member)
    if dtype.kind != kind or dtype.fields is not None or len(shape) != ndim:
        raise ValueError(f"its {name!r} array is {len(shape)}-dimensional of {dtype}; "
                         f"allowed: {ndim}-dimensional of kind {kind!r}")
    rows, width = shape[0], shape[1] if ndim == 2 else 1
    if min(shape) < 0 or rows > MAX_ROWS or width > MAX_STATE_WIDTH:
        raise ValueError(f"its {name!r} array has shape {shown(shape)}; allowed: at most "
                         f"{MAX_ROWS:,} rows of at most {MAX_STATE_WIDTH} numbers")
    size = rows * width * dtype.itemsize
    if size > info.file_size - member.tell():
        raise ValueError(f"its {name!r} array declares {size:,} bytes of data, more than its "
                         f"{info.file_size:,} bytes hold")


def _experience(arrays: dict[str, np.ndarray]) -> Experience:
    """The experience the arrays hold, rows and indexes checked."""
    layout_ids = [str(v) for v in arrays["layout_ids"]]
    actions = [str(v) for v in arrays["action_names"]]
    rows = len(arrays["layout"])
    for name in ARRAYS:
        if name not in ("layout_ids", "action_names") and len(arrays[name]) != rows:
            raise ValueError(f"its {name!r} array has {len(arrays[name]):,} rows, its "
                             f"'layout' array {rows:,}")
    if arrays["state"].shape != arrays["next_state"].shape:
        raise ValueError("its 'state' and 'next_state' arrays differ in shape")
    for name, names in (("layout", layout_ids), ("action", actions)):
        if rows and not 0 <= arrays[name].min() <= arrays[name].max() < len(names):
            raise ValueError(f"its {name!r} array indexes past its {len(names)} names")
    experience: Experience = {lid: Counter() for lid in layout_ids}
    for li, s, a, ns, r, term, n in zip(
            arrays["layout"], arrays["state"], arrays["action"], arrays["next_state"],
            arrays["reward"], arrays["terminated"], arrays["count"]):
        t = Transition(tuple(int(v) for v in s), actions[a], tuple(int(v) for v in ns),
                       float(r), bool(term))
        experience[layout_ids[li]][t] = int(n)
    return experience


def _sort_key(t: Transition):
    return (t.state, t.action, t.next_state, t.reward, t.terminated)
