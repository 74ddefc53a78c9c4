"""The run folder (``xar run --out DIR``) is xar's: a marker file, ``xar-run.json``, says so.

- ``--out`` on a non-empty folder without the marker is refused (``force=True``, the CLI's
  ``--force``, uses it anyway); an empty or new folder gets the marker when a run starts.
- xar removes only files it wrote itself. A run hears of every file it writes (each goes
  through :func:`xar_pipeline._files.write_atomic`) and of the files it reuses
  (:func:`keep`); each one is journalled (``.xar-run.log``) before it is written, so even a
  killed run's files are known. When a run finishes, the files earlier runs here wrote (the
  marker's list and the journal's) that this run neither wrote nor reused are removed, and
  the marker lists this run's files.
- ``results.json`` and ``report.html`` exist only for a run that finished: a run removes
  the ones xar wrote when it starts, and writes them last.
- The temporary files a killed atomic write left, anywhere in the folder, are removed when
  the next run starts (those of files xar wrote: the journal names a file before its
  temporary file is made).
- One run at a time: a run holds a lock on the folder itself (no file to link or replace),
  and a second run into it is refused.
- Nothing a run writes leaves the folder: every write is confined to it
  (:func:`xar_pipeline._files.confined_to`), so a link someone put where xar writes a folder
  (``panels/``) or a file of its own (the journal) is refused, and the marker and journal are
  read with bounds.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path, PurePosixPath
from typing import Any, Iterator

from xar_pipeline._files import (confined_to, folder_lock, note_written, open_owned,
                                 read_bounded, read_json, recording_writes, temp_target,
                                 write_json)
from xar_pipeline._version import __version__
from xar_pipeline.errors import RunFolderError, shown
from xar_pipeline.run.results import RESULTS_FILE

MARKER = "xar-run.json"
JOURNAL = ".xar-run.log"  # one path a line: files written since the last finished run
#: written last by every study, so they must not outlive a run that did not finish
RESULTS = (RESULTS_FILE, "report.html")
#: the largest marker or journal read back: a run writes a few thousand files, each named
#: in under 200 bytes, so 16 MB is far past any run and still a small read
MAX_RECORD_BYTES = 16 * 2**20


@contextmanager
def run_folder(out_dir: str | Path, manifest: Any, force: bool = False) -> Iterator[Path]:
    """The run folder ``out_dir`` for a run of ``manifest``, ready: created, claimed (its
    marker), cleared of temporary files and of results that would outlive the run. Within the
    block every file written is recorded; when the block ends without an error, the files of
    earlier runs this one did not write are removed. Raises :class:`RunFolderError` for a
    folder that is not xar's (unless ``force``)."""
    out = _created(Path(out_dir))
    # a second run into one folder would replace the first one's results and leave its
    # files listed nowhere
    busy = RunFolderError(f"{out}: another xar run is writing into this folder; wait for it "
                          "to finish, or give --out another folder")
    with folder_lock(out, busy), confined_to(out):
        _claim(out, manifest, force)
        owned = _owned_files(out)
        remove_temp_files(out, owned)
        for name in RESULTS:
            if name in owned:
                (out / name).unlink(missing_ok=True)
        written: set[str] = set()
        with recording_writes(lambda path: _record(out, written, path)):
            yield out
        for relative in sorted(owned - written):
            _remove(out, relative)
        _write_marker(out, manifest, sorted(written))
        (out / JOURNAL).unlink(missing_ok=True)  # after the marker: it now lists every file


def keep(path: str | Path) -> None:
    """``path``, a file an earlier run wrote, is reused by this one: it stays."""
    note_written(path)


def remove_temp_files(out: Path, owned: set[str]) -> None:
    """Remove, anywhere under ``out``, the temporary files killed atomic writes of the
    ``owned`` files left."""
    for folder, _, names in os.walk(out):  # does not follow links out of the folder
        where = Path(os.path.relpath(folder, out))
        for name in names:
            target = temp_target(name)
            if target is not None and (where / target).as_posix() in owned:
                os.unlink(os.path.join(folder, name))


def _created(out: Path) -> Path:
    """``out``, created if needed; an error if it is a file or cannot be made."""
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"{out}: exists and is not a folder; give --out a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFolderError(f"{out}: cannot create the run folder ({exc.strerror}); give "
                             "--out a folder you can write to") from None
    return out


def _claim(out: Path, manifest: Any, force: bool) -> None:
    """Make ``out`` this run's folder, unless it already is an xar run folder."""
    if _read_marker(out) is not None:
        return
    entries = sorted(p.name for p in out.iterdir())
    if entries and not force:
        count = "1 entry" if len(entries) == 1 else f"{len(entries)} entries"
        raise RunFolderError(
            f"{out}: holds {count} (e.g. {shown(entries[0])}) but no {MARKER}, so it "
            "is not an xar run folder; give --out a new or empty folder, or add --force to "
            "write into it anyway (xar then removes nothing it did not write)")
    _write_marker(out, manifest, [])


def _read_marker(out: Path) -> dict | None:
    """The marker's contents, None if there is none; an error if it is not xar's."""
    path = out / MARKER
    if not os.path.lexists(path):
        return None
    try:
        marker = read_json(path, MAX_RECORD_BYTES, RunFolderError, "marker",
                           "the marker xar writes", inside=out)
    except RunFolderError as exc:
        raise _bad_marker(path, str(exc).removeprefix(f"{path}: ")) from None
    if not isinstance(marker, dict) or not isinstance(marker.get("files"), list) or not all(
            isinstance(f, str) for f in marker["files"]):
        raise _bad_marker(path, "no list of file names under 'files'")
    return marker


def _bad_marker(path: Path, why: str) -> RunFolderError:
    return RunFolderError(f"{path}: not a run-folder marker xar wrote ({why}); delete it and "
                          "add --force to use the folder anyway")


def _write_marker(out: Path, manifest: Any, files: list[str]) -> None:
    write_json(out / MARKER, {"xar_version": __version__, "study": manifest.env.id,
                              "manifest": manifest.name, "files": files})


def _owned_files(out: Path) -> set[str]:
    """The files earlier runs here wrote: the marker's list and the journal's lines (a
    killed run's last line may be cut short; it then names no file, or one xar wrote)."""
    marker = _read_marker(out) or {"files": []}
    journal = out / JOURNAL
    lines = read_bounded(journal, MAX_RECORD_BYTES, RunFolderError, "journal",
                         "the journal xar writes", inside=out).decode(
        "utf-8", errors="replace").splitlines() if os.path.lexists(journal) else []
    return {name for name in [*marker["files"], *lines] if _inside(name)}


def _inside(relative: str) -> bool:
    """Whether a recorded name stays inside the folder (a hand-edited marker may not)."""
    path = PurePosixPath(relative)
    return bool(relative) and not path.is_absolute() and ".." not in path.parts \
        and str(path) not in (MARKER, JOURNAL, ".")


def _record(out: Path, written: set[str], path: Path) -> None:
    """Note ``path`` as this run's, in memory and in the journal (before it is written)."""
    relative = Path(os.path.relpath(os.path.abspath(path), os.path.abspath(out))).as_posix()
    if not _inside(relative) or relative in written:
        return  # outside the run folder, the marker itself, or already noted
    written.add(relative)
    journal = open_owned(out / JOURNAL, os.O_WRONLY | os.O_APPEND, RunFolderError)
    with open(journal, "a", encoding="utf-8") as written_to:
        written_to.write(relative + "\n")


def _remove(out: Path, relative: str) -> None:
    """Remove a stale file of an earlier run, and the folders it leaves empty."""
    path = out / relative
    root = out.resolve()
    if path.is_symlink() or not path.is_file() or root not in path.resolve().parents:
        return  # gone, not a plain file, or reached through a link out of the folder
    path.unlink()
    for parent in path.parents:
        if parent == out:
            break
        try:
            parent.rmdir()
        except OSError:  # not empty: other files live there
            break
