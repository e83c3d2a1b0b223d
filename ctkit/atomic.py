"""Files that are whole or absent: atomic writes, and the checksum ctkit records of its files.

Every file ctkit writes for later reading (result files, a study's manifest and batch files) goes
through :func:`atomic_writer`: the content is written to a temporary file with a unique name next
to the target (``.<name>.<pid>.<host>.<random>.part``), flushed and ``fsync``-ed, then moved over
the target with :func:`os.replace` (atomic on POSIX and Windows), and the directory is
``fsync``-ed so that the rename itself survives a power loss. A reader therefore sees the old file
or the new one, never a mix. Two writers never share a temporary file.

**Killed writers.** A writer killed half-way (SIGKILL, a power loss) leaves only its temporary
file. The next write to the same target removes the temporaries of that target that are
*stale* (:func:`remove_stale_temporaries`): their writer's process, named in the file name
(``<pid>``, and ``<host>`` a hash of the host name), no longer runs on this host, or the file
has not been modified for :data:`STALE_AGE` seconds (a writer on another host sharing the
directory). A temporary of a live writer is never removed. A study clears every temporary of its
directory when it opens it (it holds the directory's lock: :func:`remove_temporaries`).

**What is kept.** Writing over a symbolic link writes the file the link points to (the link
stays); writing over an existing file keeps its permission bits (and, for root, its owner); a new
file gets the permissions of the umask. A target name too long for a temporary name of its own
(file names are at most 255 bytes) gets a temporary named by a prefix and a hash of it.

**Errors.** Any failure of the file system (read-only, full, a file-size limit, no permission, a
directory where the file should be) raises :class:`~ctkit.exceptions.ResultFileError`, an
:class:`OSError` with the same ``errno``, naming the path, the operating system's reason and a
fix; the target is then left untouched and the temporary file removed.

::

    with atomic_writer(path, "w") as handle:
        handle.write(text)
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import re
import secrets
import socket
import stat
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, Literal, overload

from ctkit.exceptions import ResultFileError

__all__ = [
    "NAME_MAX",
    "STALE_AGE",
    "TEMPORARY_SUFFIX",
    "atomic_writer",
    "fsync_directory",
    "pid_alive",
    "remove_stale_temporaries",
    "remove_temporaries",
    "sha256_hex",
    "temporary_prefix",
    "write_bytes",
    "write_text",
]

TEMPORARY_SUFFIX = ".part"
STALE_AGE = 86400.0
"""[s] after which a temporary file nobody modified is stale, whoever wrote it (a day)."""
NAME_MAX = 255
"""The longest file name [bytes] of the common file systems (ext4, XFS, Btrfs, APFS, NTFS)."""
_HOST = hashlib.sha256(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]
# ".<stem>.<pid: 10 digits at most>.<host: 8>.<random: 12>.part"
_TAIL = 1 + 10 + 1 + len(_HOST) + 1 + 12 + len(TEMPORARY_SUFFIX)
_OWNER = re.compile(r"(\d+)\.(?:([0-9a-f]{8})\.)?[0-9a-f]+" + re.escape(TEMPORARY_SUFFIX))
_FIXES = {
    errno.EROFS: "the file system is read-only: save elsewhere",
    errno.EACCES: "no permission to write there: save elsewhere or change the permissions",
    errno.EPERM: "no permission to write there: save elsewhere or change the permissions",
    errno.ENOSPC: "the disk is full: free space or save elsewhere",
    errno.EDQUOT: "the disk quota is exhausted: free space or save elsewhere",
    errno.EFBIG: (
        "the file would exceed the size limit (ulimit -f, RLIMIT_FSIZE) or the file system's "
        "largest file: raise the limit, or save fewer samples (a longer dt) or elsewhere"
    ),
    errno.EISDIR: "a directory is there: give the path of a file",
    errno.ENOTDIR: "a component of the path is a file, not a directory: give another path",
    errno.ENAMETOOLONG: "the name is too long for the file system: give a shorter name",
    errno.EEXIST: "a file is where a directory of the path should be: give another path",
}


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

    The parent directory is created when missing; the stale temporaries of ``path`` are removed
    first (see the module). Text mode (``"w"``) writes UTF-8 (``newline`` as :func:`open` takes
    it). When the block raises, the target is left untouched and the temporary file is removed.
    A symbolic link at ``path`` is written through (its target is replaced, the link stays); an
    existing file keeps its permission bits.

    Args:
        path: the file to write.
        mode: ``"wb"`` (bytes) or ``"w"`` (text).
        newline: the newline translation of text mode.

    Returns:
        A context manager yielding the open temporary file.

    Raises:
        ResultFileError: the file system refused (read-only, full, a file-size limit, no
            permission, a directory at ``path``): the message names the path, the reason and a
            fix; its ``errno`` is the operating system's. An :class:`OSError` raised inside the
            block (a write to the handle) becomes one too.
    """
    return _atomic_writer(Path(path), mode, newline)


@contextlib.contextmanager
def _atomic_writer(path: Path, mode: str, newline: str | None) -> Iterator[IO[Any]]:
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    if target.is_dir():
        raise _file_error(path, IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR)))
    temporary: Path | None = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(target)
        descriptor, temporary = _create_temporary(target)
        try:
            _keep_mode(descriptor, target)
            if mode == "w":
                handle: IO[Any] = os.fdopen(descriptor, "w", encoding="utf-8", newline=newline)
            else:
                handle = os.fdopen(descriptor, "wb")
        except BaseException:
            os.close(descriptor)
            raise
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, target)
        temporary = None
        fsync_directory(target.parent)
    except ResultFileError:
        raise
    except OSError as exc:
        raise _file_error(path, exc) from exc
    finally:
        if temporary is not None:
            with contextlib.suppress(OSError):
                temporary.unlink()


def _file_error(path: Path, exc: OSError) -> ResultFileError:
    """The named error for the file system's refusal ``exc`` to write ``path``."""
    code = exc.errno
    if code is not None and exc.strerror:
        reason = f"{exc.strerror} [errno {code}, {errno.errorcode.get(code, '?')}]"
    else:
        reason = f"{type(exc).__name__}: {exc}"
    fix = _FIXES.get(code if code is not None else -1, "check the path and the disk")
    return ResultFileError(f"cannot write {path}: {reason}; {fix}", path=path, errno=code)


def _keep_mode(descriptor: int, target: Path) -> None:
    """Give the temporary file the permission bits (and, for root, the owner) of ``target``."""
    try:
        existing = os.stat(target)
    except FileNotFoundError:
        return  # a new file: the umask's permissions
    if hasattr(os, "fchmod"):
        os.fchmod(descriptor, stat.S_IMODE(existing.st_mode))
    if hasattr(os, "fchown") and os.geteuid() == 0:
        with contextlib.suppress(OSError):  # a file system without owners
            os.fchown(descriptor, existing.st_uid, existing.st_gid)


def temporary_prefix(name: str) -> str:
    """The start of the temporary files' names of a target named ``name``: ``.<stem>.``.

    The stem is ``name`` itself when the whole temporary name fits in :data:`NAME_MAX` bytes;
    else the longest start of ``name`` that fits, ``~`` and 8 hexadecimal digits of its SHA-256
    (the same for every writer of that target).
    """
    budget = NAME_MAX - _TAIL - 1
    encoded = name.encode("utf-8", "surrogateescape")
    if len(encoded) <= budget:
        return f".{name}."
    digest = hashlib.sha256(encoded).hexdigest()[:8]
    kept = encoded[: budget - 1 - len(digest)].decode("utf-8", "ignore")
    return f".{kept}~{digest}."


def _create_temporary(target: Path) -> tuple[int, Path]:
    """A new, exclusively created temporary file next to ``target`` (its descriptor, its path)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    prefix = temporary_prefix(target.name)
    while True:
        name = f"{prefix}{os.getpid()}.{_HOST}.{secrets.token_hex(6)}{TEMPORARY_SUFFIX}"
        temporary = target.with_name(name)
        try:
            return os.open(temporary, flags, 0o666), temporary
        except FileExistsError:  # pragma: no cover - 48 random bits collided
            continue


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` runs on this host (``True`` when that cannot be told)."""
    if sys.platform == "win32":  # pragma: no cover - no signal 0 there
        return True
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OverflowError:  # larger than any process id
        return False
    except PermissionError:  # pragma: no cover - another user's process
        return True
    return True


def remove_stale_temporaries(target: str | os.PathLike[str], age: float = STALE_AGE) -> list[Path]:
    """Delete the temporary files of ``target`` whose writer is dead: killed half-way.

    A temporary file of ``target`` (named ``<prefix><pid>.<host>.<random>.part``, see
    :func:`temporary_prefix`; files of older ctkit versions have no ``<host>``) is stale when its
    writer's process no longer runs on this host, or when it has not been modified for ``age``
    seconds. The files of live writers are kept.

    Args:
        target: the file whose temporaries to clear.
        age: [s] the age after which a temporary is stale whoever wrote it.

    Returns:
        The files deleted.
    """
    path = Path(target)
    prefix = temporary_prefix(path.name)
    try:
        names = os.listdir(path.parent)
    except OSError:
        return []
    removed = []
    now = time.time()
    for name in names:
        owner = _OWNER.fullmatch(name[len(prefix) :]) if name.startswith(prefix) else None
        if owner is None:
            continue
        candidate = path.with_name(name)
        here = owner.group(2) in (None, _HOST)
        try:
            old = now - candidate.stat().st_mtime > age
            if (here and not pid_alive(int(owner.group(1)))) or old:
                candidate.unlink()
                removed.append(candidate)
        except OSError:  # gone already, or not ours to delete
            continue
    return removed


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
