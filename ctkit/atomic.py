"""Files that are whole or absent: atomic writes, and the checksum ctkit records of its files.

Every file ctkit writes for later reading (result files, a study's manifest and batch files) goes
through :func:`atomic_writer`: the content is written to a temporary file with a unique name next
to the target (``.<name>.<pid>.<random>.part``), flushed and ``fsync``-ed, then moved over the
target with :func:`os.replace` (atomic on POSIX and Windows), and the directory is ``fsync``-ed so
that the rename itself survives a power loss. A reader therefore sees the old file or the new
one, never a mix; a writer killed half-way leaves only its temporary file, which
:func:`remove_temporaries` clears (by whoever owns the directory). Two writers never share a
temporary file.

::

    with atomic_writer(path, "w") as handle:
        handle.write(text)
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, Literal, overload

__all__ = [
    "TEMPORARY_SUFFIX",
    "atomic_writer",
    "fsync_directory",
    "remove_temporaries",
    "sha256_hex",
    "write_bytes",
    "write_text",
]

TEMPORARY_SUFFIX = ".part"


@overload
def atomic_writer(
    path: str | os.PathLike[str], mode: Literal["w"], *, newline: str | None = ...
) -> contextlib.AbstractContextManager[IO[str]]: ...


@overload
def atomic_writer(
    path: str | os.PathLike[str], mode: Literal["wb"] = ..., *, newline: str | None = ...
) -> contextlib.AbstractContextManager[IO[bytes]]: ...


def atomic_writer(
    path: str | os.PathLike[str], mode: Literal["w", "wb"] = "wb", *, newline: str | None = None
) -> contextlib.AbstractContextManager[IO[Any]]:
    """A handle whose content replaces ``path`` atomically when the ``with`` block ends.

    The parent directory is created when missing. Text mode (``"w"``) writes UTF-8 (``newline``
    as :func:`open` takes it). When the block raises, the target is left untouched and the
    temporary file is removed.

    Args:
        path: the file to write.
        mode: ``"wb"`` (bytes) or ``"w"`` (text).
        newline: the newline translation of text mode.

    Returns:
        A context manager yielding the open temporary file.
    """
    return _atomic_writer(Path(path), mode, newline)


@contextlib.contextmanager
def _atomic_writer(target: Path, mode: str, newline: str | None) -> Iterator[IO[Any]]:
    target.parent.mkdir(parents=True, exist_ok=True)
    descriptor, temporary = _create_temporary(target)
    try:
        if mode == "w":
            handle: IO[Any] = os.fdopen(descriptor, "w", encoding="utf-8", newline=newline)
        else:
            handle = os.fdopen(descriptor, "wb")
    except BaseException:
        os.close(descriptor)
        temporary.unlink(missing_ok=True)
        raise
    try:
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    fsync_directory(target.parent)


def _create_temporary(target: Path) -> tuple[int, Path]:
    """A new, exclusively created temporary file next to ``target`` (its descriptor, its path)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    while True:
        name = f".{target.name}.{os.getpid()}.{secrets.token_hex(6)}{TEMPORARY_SUFFIX}"
        temporary = target.with_name(name)
        try:
            return os.open(temporary, flags, 0o666), temporary
        except FileExistsError:  # pragma: no cover - 48 random bits collided
            continue


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see the module); returns the path."""
    with atomic_writer(path, "wb") as handle:
        handle.write(data)
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` as UTF-8 to ``path`` atomically (no newline translation); returns the path."""
    return write_bytes(path, text.encode("utf-8"))


def fsync_directory(directory: str | os.PathLike[str]) -> None:
    """Flush a directory's entries (a rename in it) to disk; a no-op where unsupported (Windows)."""
    if os.name == "nt":  # pragma: no cover - directories cannot be opened there
        return
    descriptor = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    except OSError:  # pragma: no cover - some file systems refuse fsync on a directory
        pass
    finally:
        os.close(descriptor)


def remove_temporaries(directory: str | os.PathLike[str], name: str = "*") -> list[Path]:
    """Delete the temporary files left in ``directory`` by writers of ``name`` that were killed.

    Only the owner of the directory may call this (a study holding the directory's lock): a
    writer still running would lose its temporary file.

    Args:
        directory: the directory.
        name: the target file name (a glob pattern) whose temporaries to delete.

    Returns:
        The files deleted.
    """
    removed = []
    for path in Path(directory).glob(f".{name}.*{TEMPORARY_SUFFIX}"):
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
            removed.append(path)
    return removed


def sha256_hex(data: bytes) -> str:
    """The SHA-256 digest of ``data`` in hexadecimal (the checksum ctkit records of its files)."""
    return hashlib.sha256(data).hexdigest()
