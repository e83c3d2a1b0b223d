"""A study's directory: its lock, its manifest and its batch files, safe for concurrent use.

Layout of a directory owned by a study::

    study.lock        held (``flock``) by the process running the study; names it
    manifest.json     format, fingerprint, the batches, and each finished batch's checksum
    batch-00000.csv   the rows of batch 0 (StudyTable CSV)
    ...

**Ownership.** :meth:`StudyStore.open` takes an exclusive, non-blocking lock on ``study.lock``
(``fcntl.flock``; ``msvcrt.locking`` on Windows) before it reads or writes anything else, and
keeps it until :meth:`StudyStore.close`. A second :func:`~ctkit.study.run_study` into the same
directory — the same study or another, in this process or any other — is refused with
:class:`StudyDirectoryError` naming the owner's fingerprint and process, never both writing. The
lock dies with its process (a SIGKILL releases it), so a killed study leaves nothing to clean up
by hand. The lock file is never deleted (a deleted lock file would let two owners lock two
files).

**Writes.** The manifest and every batch file are written by :func:`ctkit.atomic.write_bytes`:
unique temporary file, ``fsync``, ``os.replace``, directory ``fsync``. A batch is written first,
then its SHA-256 and size are recorded in the manifest, so a batch is finished exactly when the
manifest records it.

**Resume.** A finished batch whose file is missing, unreadable (not UTF-8, not CSV), shorter
than recorded (truncated) or with another checksum (altered), or a batch file the manifest does
not record (a run killed between writing it and recording it), is run again, and a
:class:`StudyResumeWarning` says which and why. A damaged manifest (not JSON, truncated, a field
altered) that still names the study's fingerprint is rebuilt with a :class:`StudyManifestWarning`:
its intact records are kept (checked against the batch files' checksums) and the other batch
files are checked by content (scenario indices and parameters), so no finished batch is lost.
Only a real fingerprint (or format) mismatch refuses the directory. Opening it removes the
temporary files left by killed writers.

**Read-only.** A directory that cannot be written but holds a finished study is read without
writing anything (a shared lock, a damaged manifest rebuilt in memory); one with batches left to
run is refused by name.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import socket
import sys
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from ctkit.atomic import pid_alive, remove_temporaries, sha256_hex, write_bytes
from ctkit.exceptions import CtkitError, CtkitWarning
from ctkit.study.spec import Study
from ctkit.study.sweep import PARAMETERS
from ctkit.study.table import StudyTable, StudyTableError

__all__ = [
    "FORMAT",
    "LOCK_NAME",
    "MANIFEST_NAME",
    "DirectoryLock",
    "StudyDirectoryError",
    "StudyManifestWarning",
    "StudyResumeWarning",
    "StudyStore",
]

FORMAT = "ctkit-study/3"  # 3: batch checksums in the manifest, a lock file
_LEGACY = "ctkit-study/2"  # no checksums: its batch files are checked by content, then recorded
MANIFEST_NAME = "manifest.json"
LOCK_NAME = "study.lock"
_OWNER_WAIT = 2.0  # [s] how long to wait for a lock's owner to record itself
_SHOWN = 8  # re-run batches named in a warning
_READ_ONLY = (errno.EROFS, errno.EACCES, errno.EPERM)  # a directory that cannot be written
_FINGERPRINT = re.compile(r'"fingerprint"\s*:\s*"([0-9a-f]{16})"')


class StudyDirectoryError(CtkitError, ValueError):
    """A study directory cannot be used: owned by another run, another study's, not a directory.

    Attributes:
        directory: the directory (``None`` when not given).
        owner: the fingerprint of the study that owns the directory (the running one's, or its
            manifest's), when that is the reason; else ``None``.
        pid: the process holding the directory's lock, when another run holds it; else ``None``.
    """

    def __init__(
        self,
        message: str,
        directory: str | os.PathLike[str] | None = None,
        owner: str | None = None,
        pid: int | None = None,
    ) -> None:
        self.directory = None if directory is None else Path(directory)
        self.owner = owner
        self.pid = pid
        super().__init__(message)


class StudyResumeWarning(CtkitWarning):
    """Finished batches of a study's directory were found damaged and are run again.

    Attributes:
        directory: the study's directory.
        reasons: batch index -> why it runs again (``"batch-00003.csv: missing"``, ...).
    """

    def __init__(self, message: str, directory: Path, reasons: Mapping[int, str]) -> None:
        self.directory = directory
        self.reasons = dict(reasons)
        super().__init__(message)


class StudyManifestWarning(StudyResumeWarning):
    """A study's manifest was found damaged and is rebuilt (see :meth:`StudyStore.open`).

    Attributes:
        directory: the study's directory.
        damage: what is wrong with the manifest.
        reasons: empty (the batches run again, if any, are in the next
            :class:`StudyResumeWarning`).
    """

    def __init__(self, message: str, directory: Path, damage: str) -> None:
        super().__init__(message, directory, {})
        self.damage = damage


class DirectoryLock:
    """An exclusive, non-blocking lock on a file, released by :meth:`release` or by process death.

    The owner records who it is in the file (JSON: fingerprint, pid, host), so that a refused
    process can name it.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._descriptor: int | None = None
        self._shared = False

    def acquire(self) -> bool:
        """Take the lock if free; ``False`` when another open of the file holds it.

        Raises:
            OSError: the file cannot be created or the file system does not support locks.
        """
        descriptor = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_BINARY", 0), 0o666)
        try:
            _lock(descriptor)
        except BlockingIOError:
            os.close(descriptor)
            return False
        except BaseException:
            os.close(descriptor)
            raise
        self._descriptor = descriptor
        return True

    def acquire_shared(self) -> bool:
        """Take a shared lock for reading a directory that cannot be written (read-only).

        A missing lock file (a directory copied without it) is no lock to take: ``True``.
        ``False`` when a writer holds the lock. The lock is never written to.
        """
        try:
            descriptor = os.open(self.path, os.O_RDONLY | getattr(os, "O_BINARY", 0))
        except FileNotFoundError:
            return True
        try:
            _lock(descriptor, shared=True)
        except BlockingIOError:
            os.close(descriptor)
            return False
        except OSError:  # a file system without locks: nobody can write there either
            os.close(descriptor)
            return True
        self._descriptor = descriptor
        self._shared = True
        return True

    def record(self, owner: Mapping[str, Any]) -> None:
        """Write the owner's description into the lock file (the lock must be held)."""
        if self._descriptor is None:
            raise RuntimeError("record() needs the lock")
        data = json.dumps(dict(owner)).encode("utf-8")
        os.ftruncate(self._descriptor, 0)
        os.lseek(self._descriptor, 0, os.SEEK_SET)
        os.write(self._descriptor, data)

    def release(self) -> None:
        """Clear the owner's description and release the lock (idempotent)."""
        if self._descriptor is None:
            return
        descriptor, self._descriptor = self._descriptor, None
        try:
            if not self._shared:
                os.ftruncate(descriptor, 0)
            _unlock(descriptor)
        finally:
            os.close(descriptor)

    def owner(self, wait: float = _OWNER_WAIT) -> dict[str, Any] | None:
        """The description recorded by the lock's current owner, waiting up to ``wait`` [s].

        A description left by an owner that was killed (its pid no longer runs, on this host) is
        not the current owner's; ``None`` when none is found in time.
        """
        deadline = time.monotonic() + wait
        while True:
            found = _parse_owner(self.path)
            if found is not None:
                return found
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.02)


def _parse_owner(path: Path) -> dict[str, Any] | None:
    try:
        content = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError):  # being written, or empty
        return None
    if not isinstance(content, dict) or not isinstance(content.get("pid"), int):
        return None
    if content.get("host") == socket.gethostname() and not pid_alive(content["pid"]):
        return None  # left by a killed owner: the new one has not recorded itself yet
    return content


if sys.platform == "win32":  # pragma: no cover - exercised on Windows only
    import msvcrt

    _REGION = 1 << 30  # lock a byte far past the owner's record, which others must read

    def _lock(descriptor: int, shared: bool = False) -> None:
        os.lseek(descriptor, _REGION, os.SEEK_SET)
        try:
            msvcrt.locking(descriptor, msvcrt.LK_NBRLCK if shared else msvcrt.LK_NBLCK, 1)
        except PermissionError as exc:  # held by another process
            raise BlockingIOError(*exc.args) from exc

    def _unlock(descriptor: int) -> None:
        os.lseek(descriptor, _REGION, os.SEEK_SET)
        msvcrt.locking(descriptor, msvcrt.LK_UNLCK, 1)

else:
    import fcntl

    def _lock(descriptor: int, shared: bool = False) -> None:
        fcntl.flock(descriptor, (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)

    def _unlock(descriptor: int) -> None:
        fcntl.flock(descriptor, fcntl.LOCK_UN)


class StudyStore:
    """The batch files and manifest of one study in one directory, which it owns while open.

    Attributes:
        directory: the study's directory.
        study: the study.
        batches: the scenario indices of each batch.
        fingerprint: the study's fingerprint, as the manifest records it.
        read_only: why the directory cannot be written (the OS reason), or ``None`` when it can.
    """

    def __init__(
        self,
        directory: Path,
        study: Study,
        batches: list[list[int]],
        lock: DirectoryLock,
        fingerprint: str,
    ) -> None:
        """Use :meth:`open`."""
        self.directory = directory
        self.study = study
        self.batches = batches
        self.fingerprint = fingerprint
        self._lock = lock
        self._finished: dict[str, dict[str, Any]] = {}  # batch index -> sha256, bytes
        self._legacy = False  # a ctkit-study/2 manifest: batch files checked by content
        self._fixed: list[str] | None = None  # the manifest's JSON around its "finished" value
        self.read_only: str | None = None  # why the directory cannot be written, when it cannot

    @classmethod
    def open(cls, directory: Path, study: Study, batches: list[list[int]]) -> StudyStore:
        """Take the directory for ``study``: lock it, then check, create or rebuild its manifest.

        A directory that cannot be written (read-only: ``EROFS``, ``EACCES``, ``EPERM``) but
        holds a manifest is opened for reading: the lock is taken shared (a writer's lock still
        refuses it), nothing is written, and :meth:`load_finished` refuses unless every batch is
        finished there (:attr:`read_only` says why it cannot be written).

        Raises:
            StudyDirectoryError: the path is a file; another run (of this study or another)
                holds the directory; it holds another study's manifest (or one of another
                format), a manifest that cannot be read at all, or batch files without a
                manifest; it cannot be written and holds no manifest.
        """
        if directory.exists() and not directory.is_dir():
            raise StudyDirectoryError(
                f"directory {directory} is a file, not a directory: give a directory's path",
                directory,
            )
        fingerprint = study.fingerprint()
        lock = DirectoryLock(directory / LOCK_NAME)
        read_only: str | None = None
        try:
            if not directory.is_dir():
                directory.mkdir(parents=True, exist_ok=True)
            acquired = lock.acquire()
        except OSError as exc:
            if exc.errno not in _READ_ONLY or not (directory / MANIFEST_NAME).is_file():
                raise StudyDirectoryError(
                    f"cannot lock {lock.path} ({type(exc).__name__}: {exc}): give a writable "
                    "directory on a file system with file locks",
                    directory,
                ) from exc
            read_only = f"{exc.strerror or exc}"  # a finished study can still be read
            acquired = lock.acquire_shared()
        if not acquired:
            raise _busy(directory, fingerprint, lock.owner())
        try:
            if read_only is None:
                lock.record(
                    {"fingerprint": fingerprint, "pid": os.getpid(), "host": socket.gethostname()}
                )
            store = cls(directory, study, batches, lock, fingerprint)
            store.read_only = read_only
            store._adopt()
        except BaseException:
            lock.release()
            raise
        return store

    def close(self) -> None:
        """Release the directory (idempotent)."""
        self._lock.release()

    def __enter__(self) -> StudyStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def manifest(self) -> Path:
        """The manifest's path."""
        return self.directory / MANIFEST_NAME

    def path(self, index: int) -> Path:
        """The file of batch ``index``."""
        return self.directory / f"batch-{index:05d}.csv"

    def _adopt(self) -> None:
        """Check the manifest (or create or rebuild it); clear temporaries of killed writers.

        A manifest that cannot be parsed, or whose fields are damaged, is rebuilt (with a
        :class:`StudyManifestWarning`) when it still names this study's fingerprint: its intact
        batch records are kept (each is checked against its file's checksum) and the other batch
        files are checked by content. When no fingerprint can be read from it, the batch files
        cannot be matched to a study and run again. Only another study's fingerprint (or a
        manifest of another ctkit-study format) refuses the directory.
        """
        if self.read_only is None:
            remove_temporaries(self.directory)
        self._legacy = False
        if not self.manifest.is_file():
            if any(self.directory.glob("batch-*.csv")):
                raise StudyDirectoryError(
                    f"{self.directory} holds batch files but no {MANIFEST_NAME}, so they cannot "
                    "be matched to this study: use another directory or empty this one",
                    self.directory,
                )
            self._write_manifest()
            return
        saved, damage = _read_manifest(self.manifest)
        found = saved.get("format")
        if damage is None and found not in (FORMAT, _LEGACY):
            if isinstance(found, str) and re.fullmatch(r"ctkit-study/\d+", found):
                raise StudyDirectoryError(
                    f"{self.directory} holds batches in format {found!r} (this ctkit writes "
                    f"{FORMAT!r}): use another directory or empty this one",
                    self.directory,
                )
            damage = f"its format {found!r} is not a ctkit-study format"
        owner = saved.get("fingerprint")
        if isinstance(owner, str) and _FINGERPRINT.fullmatch(f'"fingerprint":"{owner}"'):
            if owner != self.fingerprint:
                raise StudyDirectoryError(
                    f"{self.directory} holds another study (fingerprint {owner!r}, this one "
                    f"{self.fingerprint!r}): use another directory or empty this one",
                    self.directory,
                    owner,
                )
        elif damage is None:
            damage = f"its fingerprint {owner!r} is not a study fingerprint"
        if damage is None and saved.get("batches") != self.batches:
            damage = "it lists other batches than this study's"
        finished = saved.get("finished", {})
        if damage is None and not isinstance(finished, dict):
            damage = f"its finished batches are {type(finished).__name__}, not an object"
        self._finished = _records(finished, len(self.batches))
        if damage is None:
            self._legacy = saved["format"] == _LEGACY
            return
        ours = owner == self.fingerprint
        self._legacy = ours  # unrecorded batch files of this study: checked by content
        if ours:
            outcome = (
                "it names this study, so it is rebuilt: recorded batches are checked against "
                "their checksums, the other batch files by their content"
            )
        else:
            self._finished = {}
            outcome = (
                "no study fingerprint can be read from it, so its batch files cannot be "
                "matched to this study and run again; it is rebuilt"
            )
        warnings.warn(
            StudyManifestWarning(
                f"{self.manifest} is damaged ({damage}): {outcome}"
                + ("" if self.read_only is None else " (in memory: the directory is read-only)"),
                self.directory,
                damage,
            ),
            stacklevel=7,  # _adopt < open < opened < contextlib (2) < run_study < the caller
        )
        if self.read_only is None:
            self._write_manifest()

    def _write_manifest(self) -> None:
        """Write the manifest (atomically); its fixed part is serialised once."""
        if self._fixed is None:
            fixed = {
                "format": FORMAT,
                "fingerprint": self.fingerprint,
                "robot": self.study.robot,
                "scenarios": len(self.study.scenarios),
                "finished": None,
                "batches": self.batches,
            }
            self._fixed = json.dumps(fixed, separators=(",", ":")).split('"finished":null', 1)
        finished = dict(sorted(self._finished.items(), key=lambda item: int(item[0])))
        text = f'"finished":{json.dumps(finished, separators=(",", ":"))}'.join(self._fixed)
        write_bytes(self.manifest, text.encode("utf-8"))

    def load_finished(self) -> dict[int, str]:
        """Check the batches saved by earlier runs; those found damaged will run again.

        Returns:
            batch index -> why it runs again, for every finished batch found damaged (also
            reported by a :class:`StudyResumeWarning`). The finished batches are
            :meth:`finished`.

        Raises:
            StudyDirectoryError: the directory cannot be written and a batch is not finished
                there (missing, or found damaged).
        """
        reasons: dict[int, str] = {}
        adopted = False
        for index in range(len(self.batches)):
            reason = self._check(index)
            if reason == "adopted":
                adopted = True
            elif reason is not None:
                reasons[index] = f"{self.path(index).name}: {reason}"
                self._finished.pop(str(index), None)
        if self.read_only is not None:
            self._refuse_unfinished(reasons)
        elif reasons or adopted or self._legacy:
            self._write_manifest()
            self._legacy = False
        if reasons:
            shown = "; ".join(reasons[i] for i in sorted(reasons)[:_SHOWN])
            more = f"; and {len(reasons) - _SHOWN} more" if len(reasons) > _SHOWN else ""
            warnings.warn(
                StudyResumeWarning(
                    f"{len(reasons)} finished batch(es) of the study in {self.directory} run "
                    f"again: {shown}{more}",
                    self.directory,
                    reasons,
                ),
                stacklevel=4,  # load_finished < _run < run_study < the caller
            )
        return reasons

    def _refuse_unfinished(self, reasons: Mapping[int, str]) -> None:
        """In a read-only directory: nothing to do when every batch is finished, else refuse.

        Raises:
            StudyDirectoryError: a batch would have to run, and its file cannot be written.
        """
        missing = [i for i in range(len(self.batches)) if str(i) not in self._finished]
        if not missing:
            return
        why = "; ".join(reasons[i] for i in sorted(reasons)[:_SHOWN])
        raise StudyDirectoryError(
            f"{self.directory} cannot be written ({self.read_only}) and {len(missing)} of "
            f"{len(self.batches)} batches of this study are not finished there (batches "
            f"{missing[:_SHOWN]}{' ...' if len(missing) > _SHOWN else ''}"
            f"{'; ' + why if why else ''}): copy the directory to a writable place and run the "
            "study there, or make it writable",
            self.directory,
        )

    def finished(self) -> list[int]:
        """The batches whose files are recorded in the manifest, in order."""
        return sorted(int(index) for index in self._finished)

    def _check(self, index: int) -> str | None:
        """Why batch ``index``'s file is not a finished batch (``None``: it is, or was never)."""
        path = self.path(index)
        record = self._finished.get(str(index))
        if record is None and not self._legacy:
            if path.exists():
                return (
                    "written but not recorded in the manifest (the run that wrote it stopped "
                    "before recording it)"
                )
            return None
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return None if record is None else "missing"
        except OSError as exc:
            return f"unreadable ({type(exc).__name__}: {exc})"
        if record is not None:
            if len(data) < record["bytes"]:
                return (
                    f"truncated or altered (shorter than recorded: {len(data)} of "
                    f"{record['bytes']} bytes)"
                )
            if sha256_hex(data) != record["sha256"]:
                return (
                    f"altered ({len(data)} bytes, {record['bytes']} recorded; its SHA-256 "
                    "differs from the manifest's)"
                )
        try:
            table = StudyTable.from_csv_bytes(data, path.name)
        except StudyTableError as exc:
            return f"unreadable ({exc})"
        mismatch = self._mismatch(table, self.batches[index])
        if mismatch is not None:
            return mismatch
        if record is None:  # a legacy batch file, checked by content: record it
            self._finished[str(index)] = {"sha256": sha256_hex(data), "bytes": len(data)}
            return "adopted"
        return None

    def _mismatch(self, table: StudyTable, batch: list[int]) -> str | None:
        """Why ``table`` does not hold the scenarios of ``batch`` with this study's parameters."""
        if len(table) == 0:
            return "holds no rows"
        if "scenario" not in table.columns or table["scenario"].tolist() != batch:
            return f"does not hold the scenarios {batch} of this batch"
        for name in PARAMETERS:
            expected = [self.study.scenarios[i][name] for i in batch]
            if name not in table.columns or table[name].tolist() != expected:
                return f"its {name!r} values are not this study's"
        return None

    def save(self, index: int, table: StudyTable) -> None:
        """Write batch ``index``'s rows, then record its checksum in the manifest."""
        data = table.to_csv_text().encode("utf-8")
        write_bytes(self.path(index), data)
        self._finished[str(index)] = {"sha256": sha256_hex(data), "bytes": len(data)}
        self._write_manifest()

    def read(self, indices: Sequence[int]) -> Iterator[StudyTable]:
        """The saved tables of the batches ``indices``, read back one by one.

        Raises:
            StudyDirectoryError: a file changed since it was checked or written.
        """
        for index in indices:
            path = self.path(index)
            record = self._finished[str(index)]
            try:
                data = path.read_bytes()
            except OSError as exc:
                raise StudyDirectoryError(
                    f"{path} cannot be read any more ({exc}): run the study again", self.directory
                ) from exc
            if sha256_hex(data) != record["sha256"]:
                raise StudyDirectoryError(
                    f"{path} changed while the study ran (its SHA-256 differs from the "
                    "manifest's): run the study again to redo it",
                    self.directory,
                )
            yield StudyTable.from_csv_bytes(data, path.name)


def _busy(directory: Path, fingerprint: str, owner: dict[str, Any] | None) -> StudyDirectoryError:
    """The error for a directory whose lock another run holds."""
    if owner is None:
        return StudyDirectoryError(
            f"{directory} is in use by another run_study (its lock {LOCK_NAME} is held; the "
            "owner did not say which study it runs): wait for it, or use another directory",
            directory,
        )
    found = str(owner.get("fingerprint"))
    pid = owner.get("pid")
    where = f"process {pid} on {owner.get('host')}"
    if found == fingerprint:
        return StudyDirectoryError(
            f"{directory} is in use: this study (fingerprint {found!r}) is already running "
            f"there ({where}); wait for it to finish (a rerun then loads its batches) or use "
            "another directory",
            directory,
            found,
            pid if isinstance(pid, int) else None,
        )
    return StudyDirectoryError(
        f"{directory} is in use by another study (fingerprint {found!r}, {where}; this one "
        f"{fingerprint!r}): use another directory",
        directory,
        found,
        pid if isinstance(pid, int) else None,
    )


def _read_manifest(path: Path) -> tuple[dict[str, Any], str | None]:
    """The manifest's content, and what is damaged in it (``None``: it is a JSON object).

    A manifest that is not a JSON object (empty, truncated, not UTF-8, altered) gives what can
    still be read of it: its fingerprint, when one is written in it.

    Raises:
        StudyDirectoryError: the file cannot be read at all.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise StudyDirectoryError(
            f"{path} cannot be read ({type(exc).__name__}: {exc}): check its permissions, or "
            "use another directory",
            path.parent,
        ) from None
    try:
        content = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        damage = f"not JSON: {exc}"
    else:
        if isinstance(content, dict):
            return content, None
        damage = f"a JSON {type(content).__name__}, not an object"
    fingerprints = set(_FINGERPRINT.findall(data.decode("utf-8", "replace")))
    if len(fingerprints) == 1:
        return {"fingerprint": fingerprints.pop()}, damage
    return {}, damage


def _records(finished: Any, batches: int) -> dict[str, dict[str, Any]]:
    """The well-formed batch records of a manifest's ``finished`` object (index -> record)."""
    if not isinstance(finished, dict):
        return {}
    return {
        str(k): v
        for k, v in finished.items()
        if str(k).isascii()
        and str(k).isdigit()  # ("²".isdigit(), but int("²") raises)
        and int(k) < batches
        and isinstance(v, dict)
        and isinstance(v.get("sha256"), str)
        and isinstance(v.get("bytes"), int)
    }


@contextlib.contextmanager
def opened(
    directory: Path | None, study: Study, batches: list[list[int]]
) -> Iterator[StudyStore | None]:
    """:meth:`StudyStore.open` as a context manager (``None`` when ``directory`` is)."""
    if directory is None:
        yield None
        return
    store = StudyStore.open(directory, study, batches)
    try:
        yield store
    finally:
        store.close()
