"""Atomic file writes: a file is either absent or complete, never half-written; and the one
bounded read of a file a user hands xar (:func:`read_bounded`, :func:`read_json`).

Every file xar writes goes through :func:`write_atomic`, so a run folder
(:mod:`xar_pipeline.run.folder`) hears of each one by :func:`recording_writes`.

A folder xar writes into (a run, a study, an ask session) may hold links someone else put
there. Within :func:`confined_to` a write refuses any path below the folder that passes a link
or a non-folder, and creates the folders it needs one at a time, so nothing is written
outside; the final rename replaces a link at the file's own name rather than writing through
it. The few files xar appends to or locks (a journal, a lock) are opened by
:func:`open_owned`: no link followed, no FIFO or device, no second hard link.
"""

from __future__ import annotations

import fcntl
import io
import json
import os
import re
import secrets
import stat
import zipfile
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Any, Callable, Iterator

from xar_pipeline.errors import FileWriteError, LinkError, clipped, shown

_TEMP_TOKEN_BYTES = 6  # 12 hex digits in a temporary file's name
#: the name of a temporary file :func:`write_atomic` creates: ``.{stem}.{12 hex}{suffix}``
_TEMP_NAME = re.compile(r"\.(?P<stem>.*)\.[0-9a-f]{%d}(?P<suffix>\.[^.]+)?"
                        % (2 * _TEMP_TOKEN_BYTES))

#: who hears of each file written (a run folder's record), or None
_on_write: ContextVar[Callable[[Path], None] | None] = ContextVar("on_write", default=None)
#: the folders no write may leave through a link (innermost last)
_roots: ContextVar[tuple[Path, ...]] = ContextVar("roots", default=())

#: the deepest nesting a JSON file xar reads back may have: its own files nest 6 deep at most
MAX_JSON_DEPTH = 32


def write_atomic(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it into place.

    The temporary name keeps the suffix of ``path``, so libraries that append or check a
    suffix (SB3 adds ``.zip``) write where we expect. Its folders are made by
    :func:`make_folders` (never through a link below a :func:`confined_to` root); a failure
    of the disk or the folder is a :class:`FileWriteError` naming ``path``.
    """
    path = Path(path)
    note_written(path)  # before the file exists: a run killed after the rename still knows it
    try:
        make_folders(path.parent)
        tmp = _create_beside(path)
        try:
            write(tmp)
            with open(tmp, "rb") as written:  # on disk before the rename makes it visible
                os.fsync(written.fileno())
            os.replace(tmp, path)
        finally:
            if os.path.lexists(tmp):
                os.unlink(tmp)
    except OSError as exc:  # a full disk, a read-only or immutable folder, a name too long
        raise FileWriteError(f"{path}: cannot write it ({exc.strerror or exc}); allowed: a "
                             "folder you can write to, with space left") from None
    return path


@contextmanager
def confined_to(root: str | Path) -> Iterator[None]:
    """Within the block, no write below ``root`` passes a link or a non-folder."""
    token = _roots.set((*_roots.get(), Path(os.path.abspath(root))))
    try:
        yield
    finally:
        _roots.reset(token)


def make_folders(folder: str | Path) -> Path:
    """``folder`` and its missing parents, created; below the innermost :func:`confined_to`
    root (if ``folder`` is under one), one at a time and never through a link, so a link
    someone placed in a run folder cannot lead a write elsewhere."""
    folder = Path(os.path.abspath(folder))
    root = next((r for r in reversed(_roots.get()) if folder == r or r in folder.parents), None)
    if root is None:
        folder.mkdir(parents=True, exist_ok=True)
        return folder
    where = root
    for part in folder.relative_to(root).parts:
        where = where / part
        try:
            mode = os.lstat(where).st_mode
        except FileNotFoundError:
            os.mkdir(where)
            continue
        if stat.S_ISLNK(mode):
            raise LinkError(f"{where}: a link, where xar writes a folder of its own; allowed: "
                            "a plain folder (remove the link)")
        if not stat.S_ISDIR(mode):
            raise LinkError(f"{where}: {_kind(mode)}, where xar writes a folder of its own; "
                            "allowed: a plain folder (move it away)")
    return folder


@contextmanager
def folder_lock(folder: str | Path, busy: Exception) -> Iterator[None]:
    """``folder`` for this process alone while the block runs (a run folder, a sweep's):
    ``busy`` is raised if another process holds it. The lock is on the folder itself, so it
    leaves no file behind and goes with the process, however it ends; an OSError if the
    folder cannot be opened."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise busy from None
        yield
    finally:
        os.close(fd)  # and the lock with it


def open_owned(path: str | Path, flags: int, error: type[Exception]) -> int:
    """A descriptor of ``path``, a file xar owns and appends to or locks (a journal, a
    lock), created if missing: never through a link, and ``error`` (one line) for a FIFO,
    a device, a folder or a file with a second hard link (a write to it would change the
    other name's file)."""
    path = Path(path)
    make_folders(path.parent)
    try:
        fd = os.open(path, flags | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC,
                     0o666)
    except OSError as exc:
        if os.path.islink(path):
            raise error(f"{path}: a link, where xar keeps a file of its own; allowed: a "
                        "plain file (remove the link)") from None
        raise error(f"{path}: cannot open it ({exc.strerror})") from None
    info = os.fstat(fd)
    why = None if stat.S_ISREG(info.st_mode) else _kind(info.st_mode)
    if why is None and info.st_nlink != 1:
        why = f"a file with {info.st_nlink} hard links"
    if why is not None:
        os.close(fd)
        raise error(f"{path}: {why}, where xar keeps a file of its own; allowed: a plain file "
                    "(remove it)")
    return fd


def _kind(mode: int) -> str:
    """What a non-regular file is, in words: "a FIFO", "a folder"."""
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISLNK, "a link")):
        if test(mode):
            return name
    return "a file" if stat.S_ISREG(mode) else "not a regular file"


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
                 hint: str = "", inside: Path | None = None) -> bytes:
    """The bytes of a user's file ``path`` (a manifest, an answers CSV, a GraphML file), at
    most ``limit`` of them, or ``error`` with one line: a folder, a FIFO or device, a missing
    or unreadable file, one over the limit (``name`` is what the file should be, "answers
    file"; ``allowed`` the same with its article; ``hint`` follows the size). Read, not
    ``stat()``-ed: a growing or ``/proc`` file lies about its size, and no more than
    ``limit + 1`` bytes are read. With ``inside`` (a run or study folder), a file that
    resolves outside that folder, through a link, is refused too."""
    path = Path(path)
    if inside is not None and not is_inside(path, inside):
        raise error(f"{path}: leads out of {inside} (a link); allowed: {allowed} inside the "
                    "folder")
    try:  # non-blocking: opening a FIFO must not wait for a writer
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise error(f"{path}: no such {name}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read it ({exc.strerror}); allowed: {allowed}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):  # a folder opens too, on Linux
        os.close(fd)
        what = "a folder" if stat.S_ISDIR(mode) else f"{_kind(mode)}, not a file"
        raise error(f"{path}: {what}; allowed: {allowed}")
    with os.fdopen(fd, "rb") as handle:
        try:
            data = handle.read(limit + 1)
        except OSError as exc:
            raise error(f"{path}: cannot read it ({exc.strerror})") from None
    if len(data) > limit:
        raise error(f"{path}: over {limit:,} bytes; allowed: {allowed} of at most {limit:,} "
                    f"bytes{hint}")
    return data


def read_json(path: Path, limit: int, error: type[Exception], name: str, allowed: str,
              inside: Path | None = None) -> Any:
    """The JSON value of a file xar wrote and now reads back (a run's results, a marker, a
    session), through :func:`read_bounded`'s checks, and nested at most
    :data:`MAX_JSON_DEPTH` deep; ``error`` with one line for anything else."""
    data = read_bounded(path, limit, error, name, allowed, inside=inside)
    try:
        value = json.loads(data.decode("utf-8"))
    except RecursionError:
        raise error(f"{path}: nested deeper than {MAX_JSON_DEPTH}; allowed: {allowed}") \
            from None
    except ValueError as exc:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise error(f"{path}: not JSON ({clipped(str(exc), 80)}); allowed: {allowed}") \
            from None
    if json_depth(value) > MAX_JSON_DEPTH:
        raise error(f"{path}: nested deeper than {MAX_JSON_DEPTH}; allowed: {allowed}")
    return value


def json_depth(value: Any) -> int:
    """How deep lists and mappings nest in ``value`` (a scalar: 0), without recursion."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, depth = stack.pop()
        children = item.values() if isinstance(item, dict) else item \
            if isinstance(item, list) else None
        if children is None:
            continue
        deepest = max(deepest, depth)
        if deepest > MAX_JSON_DEPTH:
            return deepest
        stack.extend((child, depth + 1) for child in children)
    return deepest


def is_inside(path: str | Path, folder: str | Path) -> bool:
    """Whether ``path``, its links resolved, is ``folder`` or lies within it."""
    real, root = Path(os.path.realpath(path)), Path(os.path.realpath(folder))
    return real == root or root in real.parents


def write_json(path: str | Path, data: Any) -> Path:
    """Write ``data`` as indented JSON, atomically."""
    text = json.dumps(data, indent=2, sort_keys=False) + "\n"
    return write_atomic(path, lambda tmp: tmp.write_text(text))


# -- zips from elsewhere (a policy, an experience), counted before they are unpacked -----

#: the most bytes a zip's directory may give each member it lists (SB3's need about 100)
_DIRECTORY_BYTES_PER_MEMBER = 1024
#: deflate unpacks at most 1032 bytes of each byte it reads
_DEFLATE_RATIO = 1032


def open_zip(content: bytes, max_members: int, max_unpacked: int) -> zipfile.ZipFile:
    """The zip archive ``content``, counted before anything is unpacked: its directory's size
    before :mod:`zipfile` lists it, then every entry (a name given twice counts twice, and
    is refused): at most ``max_members``, each stored or deflated, declaring at most
    ``max_unpacked`` bytes in all and no more than its packed bytes can hold. A
    :class:`zipfile.BadZipFile` for what is no zip, a ValueError saying what is wrong."""
    # the record ZipFile itself reads (zip64's where there is one); None: no zip at all
    record = zipfile._EndRecData(io.BytesIO(content))
    if not record:
        raise zipfile.BadZipFile("File is not a zip file")
    listed, size = record[zipfile._ECD_ENTRIES_TOTAL], record[zipfile._ECD_SIZE]
    most = max_members * _DIRECTORY_BYTES_PER_MEMBER
    if listed > max_members or size > most:
        raise ValueError(f"its directory lists {listed:,} members in {size:,} bytes; "
                         f"allowed: at most {max_members} members in {most:,} bytes")
    archive = zipfile.ZipFile(io.BytesIO(content))
    try:
        _check_members(archive.infolist(), max_members, max_unpacked)
    except ValueError:
        archive.close()
        raise
    return archive


def _check_members(infos: list[zipfile.ZipInfo], max_members: int, max_unpacked: int
                   ) -> None:
    """A ValueError unless the entries are few, named once each and of bounded size."""
    if len(infos) > max_members:
        raise ValueError(f"it has {len(infos):,} members; allowed: at most {max_members}")
    names = [info.filename for info in infos]
    twice = next((name for name in names if names.count(name) > 1), None)
    if twice is not None:
        raise ValueError(f"it has two members named {shown(twice)}; allowed: each name once")
    for info in infos:
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise ValueError(f"its member {shown(info.filename)} is packed by method "
                             f"{info.compress_type}; allowed: stored or deflated")
        ratio = 1 if info.compress_type == zipfile.ZIP_STORED else _DEFLATE_RATIO
        if info.file_size > info.compress_size * ratio + 1024:
            raise ValueError(f"its member {shown(info.filename)} declares {info.file_size:,} "
                             f"bytes, more than its {info.compress_size:,} packed bytes hold")
    unpacked = sum(info.file_size for info in infos)
    if unpacked > max_unpacked:
        raise ValueError(f"it unpacks to {unpacked:,} bytes; allowed: at most "
                         f"{max_unpacked:,}")


def read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> bytes:
    """The bytes of ``archive``'s member ``info``, no more read than it declares and one; a
    ValueError if it holds other than it declares (a declared size is never trusted)."""
    with archive.open(info) as member:
        data = member.read(info.file_size + 1)
    if len(data) != info.file_size:
        raise ValueError(f"its member {shown(info.filename)} holds {len(data):,} bytes, not "
                         f"the {info.file_size:,} it declares")
    return data
