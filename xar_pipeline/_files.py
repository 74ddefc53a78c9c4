"""Atomic file writes: a file is either absent or complete, never half-written; and the one
bounded read of a file a user hands xar (:func:`read_bounded`).

Every file xar writes goes through :func:`write_atomic`, so a run folder
(:mod:`xar_pipeline.run.folder`) hears of each one by :func:`recording_writes`.
"""

from __future__ import annotations

import json
import os
import re
import secrets
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Any, Callable, Iterator

_TEMP_TOKEN_BYTES = 6  # 12 hex digits in a temporary file's name
#: the name of a temporary file :func:`write_atomic` creates: ``.{stem}.{12 hex}{suffix}``
_TEMP_NAME = re.compile(r"\.(?P<stem>.*)\.[0-9a-f]{%d}(?P<suffix>\.[^.]+)?"
                        % (2 * _TEMP_TOKEN_BYTES))

#: who hears of each file written (a run folder's record), or None
_on_write: ContextVar[Callable[[Path], None] | None] = ContextVar("on_write", default=None)


def write_atomic(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it into place.

    The temporary name keeps the suffix of ``path``, so libraries that append or check a
    suffix (SB3 adds ``.zip``) write where we expect.
    """
    path = Path(path)
    note_written(path)  # before the file exists: a run killed after the rename still knows it
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _create_beside(path)
    try:
        write(tmp)
        with open(tmp, "rb") as written:  # on disk before the rename makes it visible
            os.fsync(written.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _create_beside(path: Path) -> Path:
    """A new, empty, hidden file beside ``path``, with the permissions ``open()`` gives.

    Not :func:`tempfile.mkstemp`: it makes the file 0600, and giving the usual permissions
    back would need the process umask, which can only be read by changing it (a process-wide
    side effect, and a race with other threads). Asking for 0666 here lets the kernel apply
    the umask, as it does for any file the process creates.
    """
    while True:
        token = secrets.token_hex(_TEMP_TOKEN_BYTES)
        tmp = path.with_name(f".{path.stem}.{token}{path.suffix}")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:  # a name already taken, however unlikely: draw another
            continue
        return tmp


def temp_target(name: str) -> str | None:
    """The name of the file a temporary file named ``name`` was to become (``policy.zip`` for
    ``.policy.0123456789ab.zip``), or None if :func:`_create_beside` makes no such name."""
    found = _TEMP_NAME.fullmatch(name)
    return None if found is None else found["stem"] + (found["suffix"] or "")


@contextmanager
def recording_writes(callback: Callable[[Path], None]) -> Iterator[None]:
    """Within the block, ``callback(path)`` hears of every file :func:`write_atomic` writes."""
    token = _on_write.set(callback)
    try:
        yield
    finally:
        _on_write.reset(token)


def note_written(path: str | Path) -> None:
    """Tell the recorder in force (if any) that ``path`` is written, or kept as written."""
    callback = _on_write.get()
    if callback is not None:
        callback(Path(path))


def read_bounded(path: Path, limit: int, error: type[Exception], name: str, allowed: str,
                 hint: str = "") -> bytes:
    """The bytes of a user's file ``path`` (a manifest, an answers CSV, a GraphML file), at
    most ``limit`` of them, or ``error`` with one line: a folder, a missing or unreadable file,
    one over the limit (``name`` is what the file should be, "answers file"; ``allowed`` the
    same with its article; ``hint`` follows the size). Read, not ``stat()``-ed: a growing or
    ``/proc`` file lies about its size, and no more than ``limit + 1`` bytes are read."""
    if path.is_dir():
        raise error(f"{path}: a folder; allowed: {allowed}")
    if not path.is_file():
        raise error(f"{path}: no such {name}")
    try:
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except OSError as exc:
        raise error(f"{path}: cannot read it ({exc.strerror})") from None
    if len(data) > limit:
        raise error(f"{path}: over {limit:,} bytes; allowed: {allowed} of at most {limit:,} "
                    f"bytes{hint}")
    return data


def write_json(path: str | Path, data: Any) -> Path:
    """Write ``data`` as indented JSON, atomically."""
    text = json.dumps(data, indent=2, sort_keys=False) + "\n"
    return write_atomic(path, lambda tmp: tmp.write_text(text))
