"""Atomic file writes (nothing drinklib writes is ever left half-written, alone or as a set of
files), bounded JSON reading (:func:`read_json`) and file discovery."""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import io
import json
import os
import re
import shutil
import tempfile
import threading
import zipfile
from pathlib import Path

import numpy as np

from drinklib.errors import DataError


def _plain_file_mode(path) -> None:
    """Give ``path`` (made 0600 by mkstemp / mkdtemp) the mode a plain open() would: 0666 less
    the umask."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def check_writable_target(target: Path, folder: bool = False) -> None:
    """Refuse, before anything is written, an output path that cannot become what it should.

    ``target`` is a file to write (``folder=False``; an existing directory is refused) or a
    folder to write into (``folder=True``; an existing file is refused); either way, a file where
    one of its parent folders should be is refused. Raises ``IsADirectoryError`` /
    ``NotADirectoryError`` naming the offending path and what was expected (the CLI prints it as
    one line, exit 4).
    """
    target = Path(target)
    if not folder and target.is_dir():
        raise IsADirectoryError(
            errno.EISDIR, "is a directory; expected a file path to write", str(target)
        )
    for path in ((target,) if folder else ()) + tuple(target.parents):
        if path.exists():
            if not path.is_dir():
                what = "" if path == target else f" to write {target} into"
                raise NotADirectoryError(
                    errno.ENOTDIR, f"is a file; expected a folder{what}", str(path)
                )
            return


_JSON_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"?', re.DOTALL)  # an unclosed one runs to the end


def json_depth(raw: bytes) -> int:
    """The deepest nesting of arrays / objects in the JSON text ``raw`` (brackets inside strings
    do not count); 0 for a scalar. Counted without parsing, so no depth raises RecursionError."""
    brackets = np.frombuffer(_JSON_STRING.sub(b'""', raw), dtype=np.uint8)
    step = np.isin(brackets, (ord("["), ord("{"))).astype(np.int64) - np.isin(
        brackets, (ord("]"), ord("}"))
    )
    return int(np.cumsum(step).max(initial=0))


def read_json(path, *, what: str, max_bytes: int = 1_000_000, max_depth: int = 32):
    """Read the JSON file ``path`` (``what`` it should hold, e.g. "a training-config JSON
    object", is named in every error) with a size and a nesting-depth limit.

    At most ``max_bytes + 1`` bytes are read, so a symlink to an endless file (``/dev/zero``)
    is refused rather than read until memory runs out; the depth is counted before parsing, so
    deep nesting is refused rather than ending in RecursionError. ``NaN`` / ``Infinity``
    literals are parsed (to float) for the caller's range checks to name the key.

    Returns
    -------
    The parsed value (dict, list, str, int, float, bool or None).

    Raises
    ------
    DataError
        Missing, a directory, larger than ``max_bytes``, not UTF-8, not JSON (row and column
        named) or nested deeper than ``max_depth``.
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            raw = f.read(max_bytes + 1)
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError) as exc:
        raise DataError(path, f"cannot read ({exc.strerror})", expected=what) from None
    if len(raw) > max_bytes:
        raise DataError(path, f"larger than {max_bytes} bytes", expected=what)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataError(path, f"not UTF-8 text (byte {exc.start})", expected=what) from None
    depth = json_depth(raw)
    if depth > max_depth:
        raise DataError(
            path, f"JSON nested {depth} levels deep (more than {max_depth})", expected=what
        )
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(
            path, f"not JSON ({exc.msg})", row=exc.lineno, column=str(exc.colno), expected=what
        ) from None


TERMINATION_REQUESTED = threading.Event()
"""Set by :func:`request_termination` (the CLI's SIGTERM handler): no output set commits after
it."""


def request_termination() -> None:
    """Mark this process as terminating: every later :meth:`FileSet.commit` discards its set and
    every later :func:`atomic_write` its file.

    The CLI also raises KeyboardInterrupt from its signal handler; this flag holds even where
    that exception is swallowed on the way (a C extension that clears a pending error), so a
    terminated command never writes a complete-looking set.
    """
    TERMINATION_REQUESTED.set()


@contextlib.contextmanager
def atomic_write(path, mode: str = "w", **open_kwargs):
    """Open a temporary file beside ``path``; rename it onto ``path`` only if the block succeeds.

    Usage::

        with atomic_write(out, "wb") as f:
            np.savez(f, ...)
    """
    path = Path(path)
    check_writable_target(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    _plain_file_mode(tmp)
    try:
        with open(tmp, mode, **open_kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        if TERMINATION_REQUESTED.is_set():
            raise KeyboardInterrupt  # a terminated command leaves nothing new behind
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_npz(path, arrays: dict) -> None:
    """Write ``arrays`` (name -> array_like) to ``path`` atomically as a deflated NPZ, no pickles.

    ``np.savez`` cannot take a key named "file" (its own first parameter), so the NPZ (a zip of
    .npy members) is assembled member by member; ``np.load`` reads it as usual.
    """
    with atomic_write(path, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
        for key, a in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(a), allow_pickle=False)
            zf.writestr(f"{key}.npy", buf.getvalue())


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_write(path, "w", encoding="utf-8", newline="") as f:
        f.write(text)


class FileSet:
    """Files that appear together or not at all: a command's whole output set.

    Every file is first written and fsynced to a hidden temporary ``.<name>.<random>.tmp`` beside
    its target (:meth:`write`), or produced by any code inside a hidden staging folder
    ``.staged.<random>.tmp`` in the target folder (:meth:`stage_directory`, for writers that take
    a folder or a path of their own, such as the synthetic protocol). :meth:`commit` -- only when
    everything is written -- removes the old files of the set and renames the new ones into place
    (a rename within one file system: nothing is copied); :meth:`discard` (or a failure inside a
    ``with`` block) removes every temporary and every folder the set created and leaves the old
    files untouched. A failure while renaming removes the renamed files too, so a folder never
    holds a mix of an old and a new set. Only a SIGKILL leaves hidden ``.tmp`` temporaries, which
    :func:`remove_stale_temporaries` removes.

    Usage::

        with FileSet() as files:
            files.write(out / "result.json", text)
            stage = files.stage_directory(out / "figures")   # write anything under stage
    """

    def __init__(self) -> None:
        self._files: list[tuple[Path, Path]] = []  # (temporary, target)
        self._stages: list[tuple[Path, Path]] = []  # (staging folder, target folder)
        self._removed: list[Path] = []
        self._created: list[Path] = []  # folders made for the set
        self.written: list[Path] = []

    def _make_folder(self, folder: Path) -> None:
        missing = [d for d in (folder, *folder.parents) if not d.exists()]
        folder.mkdir(parents=True, exist_ok=True)
        self._created += missing

    def write(self, target, content: bytes | str) -> Path:
        """Write ``content`` (``str`` as UTF-8) to a temporary beside ``target``; returns
        ``target``."""
        target = Path(target)
        check_writable_target(target)
        self._make_folder(target.parent)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        self._files.append((Path(tmp), target))
        with os.fdopen(fd, "wb") as f:
            f.write(content.encode("utf-8") if isinstance(content, str) else content)
            f.flush()
            os.fsync(f.fileno())
        _plain_file_mode(tmp)
        return target

    def stage_directory(self, directory) -> Path:
        """An empty hidden folder in ``directory`` whose files (any depth) :meth:`commit` moves to
        the same relative paths under ``directory``."""
        directory = Path(directory)
        check_writable_target(directory, folder=True)
        self._make_folder(directory)
        stage = Path(tempfile.mkdtemp(prefix=".staged.", suffix=".tmp", dir=directory))
        self._stages.append((stage, directory))
        return stage

    def remove(self, target) -> None:
        """Delete ``target`` (an earlier output this set has no new version of) on :meth:`commit`,
        with the set's old files; a failure before then leaves it."""
        self._removed.append(Path(target))

    def _pending(self) -> list[tuple[Path, Path]]:
        pairs = list(self._files)
        for stage, directory in self._stages:
            pairs += [
                (p, directory / p.relative_to(stage))
                for p in sorted(stage.rglob("*"))
                if p.is_file()
            ]
        return pairs

    def commit(self) -> list[Path]:
        """Move every written file into place; returns the targets (files first, then staged).

        Raises KeyboardInterrupt (after discarding the set) when a termination was requested
        (:func:`request_termination`), even if the interrupt the request raised was lost on the way.
        """
        if TERMINATION_REQUESTED.is_set():
            self.discard()
            raise KeyboardInterrupt
        pairs = self._pending()
        folders = sorted(
            {
                d
                for _, target in pairs
                for d in (target.parent, *target.parent.parents)
                if not d.exists()
            },
            key=lambda d: len(d.parts),
        )
        for target in [t for _, t in pairs] + self._removed:
            with contextlib.suppress(FileNotFoundError):
                target.unlink()
        done: list[Path] = []
        try:
            for folder in folders:
                folder.mkdir(exist_ok=True)
                self._created.append(folder)
            for tmp, target in pairs:
                os.replace(tmp, target)
                done.append(target)
        except BaseException:
            for path in done:
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()
            self.discard()
            raise
        self._created = []  # they hold the set now
        self.discard()
        self.written = done
        return done

    def discard(self) -> None:
        """Remove every temporary, staging folder and (now empty) folder made for the set."""
        for tmp, _ in self._files:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        for stage, _ in self._stages:
            shutil.rmtree(stage, ignore_errors=True)
        for folder in sorted(self._created, key=lambda d: len(d.parts), reverse=True):
            with contextlib.suppress(OSError):  # not empty: something else lives there
                folder.rmdir()
        self._files, self._stages, self._created = [], [], []

    def __enter__(self) -> FileSet:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def write_file_set(directory, files: dict[str, bytes | str]) -> list[Path]:
    """Write several files into ``directory`` as one :class:`FileSet`: all of them or none.

    Returns
    -------
    list of Path, the written files in the order of ``files``.
    """
    directory = Path(directory)
    check_writable_target(directory, folder=True)
    directory.mkdir(parents=True, exist_ok=True)
    with FileSet() as file_set:
        for name, content in files.items():
            file_set.write(directory / name, content)
    return file_set.written


def remove_files(directory, names) -> list[Path]:
    """Delete the files ``names`` in ``directory`` where they exist (e.g. an earlier export that a
    refusal invalidates); returns the paths removed."""
    removed = []
    for name in names:
        path = Path(directory) / name
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
            removed.append(path)
    return removed


def remove_stale_temporaries(directory) -> list[Path]:
    """Delete the hidden ``.<name>.<random>.tmp`` files (and :meth:`FileSet.stage_directory`
    folders) an interrupted :func:`atomic_write` or :class:`FileSet` left in ``directory`` (a kill
    between write and rename); returns them."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    stale = [p for p in directory.iterdir() if p.name.startswith(".") and p.name.endswith(".tmp")]
    for p in stale:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
    return stale


def existing_directory(root, expected: str) -> Path:
    """``root`` as a Path, checked to be a directory (``expected`` says which, for the error).

    Raises
    ------
    DataError
        ``root`` is not a directory.
    """
    root = Path(root)
    if not root.is_dir():
        raise DataError(root, "not a directory", expected=expected)
    return root


def find_files(root, pattern: str) -> list[Path]:
    """Files under ``root`` (any depth) whose name matches the glob ``pattern``, sorted.

    Unlike ``Path.rglob`` (Python 3.11) this follows symlinked directories, so a participant
    folder linked into a data tree is read rather than silently skipped; a directory reached twice
    (a link cycle) is walked once.
    """
    seen, found = set(), []
    for dirpath, dirnames, filenames in os.walk(root, followlinks=True):
        real = os.path.realpath(dirpath)
        if real in seen:
            dirnames[:] = []
            continue
        seen.add(real)
        found += [
            Path(dirpath) / f
            for f in filenames
            if fnmatch.fnmatchcase(f, pattern) and os.path.isfile(os.path.join(dirpath, f))
        ]
    return sorted(found)
