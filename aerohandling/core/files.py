"""Atomic file writes: a reader sees the old file or the whole new one, never a part of it.

:func:`atomic_write` is the one implementation; every output file the package writes (store
exports, campaign traces and reports, ratings, paper figures, identification reports) goes
through it or through :func:`atomic_write_text` / :func:`atomic_write_bytes`.

The guarantee: the content goes to a new temporary file in the destination's folder (same
file system, so the rename is atomic), is flushed and fsync'ed, and ``os.replace`` puts it
over the destination; the folder is then fsync'ed where the platform allows, so the rename
itself survives a crash. On any failure, in the caller's writer too, the temporary file is
removed and an existing destination is left as it was. The new file gets the usual mode
(0o666 less the umask), as a plain ``open`` would give it.
"""

from __future__ import annotations

import codecs
import contextlib
import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)


def _create_temp(path: Path) -> tuple[int, Path]:
    """A new, empty, hidden file beside ``path``: (descriptor, its path)."""
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
        try:
            return os.open(tmp, _FLAGS, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary file name beside {path}")


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable; a no-op where folders cannot be opened (Windows)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse fsync on a folder; the file itself is already synced
    finally:
        os.close(fd)


def atomic_write(
    path: str | Path,
    write: Callable[[IO[Any]], object],
    *,
    binary: bool = False,
    encoding: str = "utf-8",
) -> Path:
    """Write ``path`` atomically (see the module docstring) and return it as a ``Path``.

    ``write(fh)`` writes the content to ``fh``, an open file in text mode (``encoding``, no
    newline translation, so a ``csv`` writer's line ends stay as they are) or, with
    ``binary``, in binary mode; it must not close ``fh``. The folder is created if needed.
    """
    path = Path(path)
    mode = {"mode": "wb"} if binary else {"mode": "w", "encoding": encoding, "newline": ""}
    if not binary:
        codecs.lookup(encoding)  # an unknown encoding fails before any file is made
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_temp(path)
    try:
        with open(fd, **mode) as fh:  # the file object owns (and closes) the descriptor
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)
    return path


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write the string ``text`` to ``path`` atomically (no newline translation)."""
    return atomic_write(path, lambda fh: fh.write(text), encoding=encoding)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return atomic_write(path, lambda fh: fh.write(data), binary=True)


class OutputDirError(ValueError):
    """An output folder cannot be written (a file, a read-only file system, no permission)."""


def check_writable_dir(path: str | Path, what: str = "--out") -> Path:
    """``path`` as a ``Path`` if files can be created in it, else :class:`OutputDirError`.

    Nothing is left behind: an existing folder is probed with a hidden file that is removed at
    once; a folder that does not exist yet is not created, its nearest existing parent is
    probed instead (the folder would be made there). A probe, not ``os.access``: root passes
    permission bits, but not a read-only file system.
    """
    path = Path(path)
    probe_in = path
    while not probe_in.exists():
        if probe_in.is_symlink():  # a dangling link: mkdir would fail on it
            raise OutputDirError(f"{what} {path}: {probe_in} is a broken symbolic link")
        parent = probe_in.parent
        if parent == probe_in:
            break
        probe_in = parent
    if not probe_in.is_dir():
        where = "is" if probe_in == path else f"is inside {probe_in}, which is"
        raise OutputDirError(f"{what} {path} {where} not a folder: name a folder")
    try:
        fd, tmp = _create_temp(probe_in / ".aerohandling-write-probe")
    except OSError as err:
        reason = err.strerror or type(err).__name__
        raise OutputDirError(
            f"{what} {path}: cannot write in {probe_in} ({reason}); choose a writable folder"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)
    return path
