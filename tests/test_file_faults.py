"""Writes under faults: killed writers' temporaries, refusing file systems, links, permissions.

A SIGKILLed writer (a real child process) leaves its temporary file; the next write to the same
target removes it, never a live writer's. A file system that refuses (read-only, full, past
RLIMIT_FSIZE, a directory in the way) gives a ``ResultFileError`` naming the path and the
reason; links and permission bits survive a save; long names get temporary names that fit.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _benchmarks import load_benchmark
from test_result_files import assert_same, sample_result

from ctkit.atomic import (
    NAME_MAX,
    STALE_AGE,
    TEMPORARY_SUFFIX,
    atomic_writer,
    remove_stale_temporaries,
    temporary_prefix,
    write_bytes,
    write_text,
)
from ctkit.exceptions import CtkitError, ResultFileError
from ctkit.result import SimulationResult

TESTS = Path(__file__).resolve().parent


# a child that opens an atomic writer on argv[1], writes, says so, and waits to be killed
WRITER = """
import sys, time
from ctkit.atomic import atomic_writer
with atomic_writer(sys.argv[1], "wb") as handle:
    handle.write(b"half of a new file" * 1000)
    handle.flush()
    print("writing", flush=True)
    time.sleep(60)
"""


def temporaries(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.endswith(TEMPORARY_SUFFIX))


def start_writer(target: Path) -> subprocess.Popen[str]:
    child = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(target)], stdout=subprocess.PIPE, text=True
    )
    assert child.stdout is not None
    assert child.stdout.readline().strip() == "writing"  # it is inside the with block
    return child


def kill(child: subprocess.Popen[str]) -> None:
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=10)
    assert child.returncode == -signal.SIGKILL


# ------------------------------------------------------------------------------ killed writers


def test_a_sigkilled_save_s_temporary_is_removed_by_the_next_save_of_that_target(tmp_path):
    target = tmp_path / "run.npz"
    original = sample_result()
    original.save(target)
    before = target.read_bytes()
    children = [start_writer(target) for _ in range(3)]  # live together: each keeps the others'
    names = temporaries(tmp_path)
    assert len(names) == 3
    assert all(any(f".{child.pid}." in name for name in names) for child in children)
    for child in children:
        kill(child)
    assert temporaries(tmp_path) == names  # left behind, as the probe's 39
    assert target.read_bytes() == before  # the target is whole: the old file
    other = tmp_path / "other.npz"
    original.save(other)  # a write to another target leaves them
    assert len(temporaries(tmp_path)) == 3
    original.save(target)
    assert temporaries(tmp_path) == []
    assert_same(SimulationResult.load(target), original)


def test_a_live_writer_s_temporary_is_kept_until_it_dies(tmp_path):
    target = tmp_path / "run.csv"
    child = start_writer(target)
    try:
        sample_result(steps=5).save(target)  # a concurrent save of the same target
        assert len(temporaries(tmp_path)) == 1  # the live child's, untouched
        with atomic_writer(target, "w") as handle:  # and a live writer in this process
            handle.write("x")
            mine = temporaries(tmp_path)
            assert len(mine) == 2
            write_text(target, "y")  # a nested write keeps both
            assert temporaries(tmp_path) == mine
    finally:
        kill(child)
    assert target.read_text() == "x"
    write_text(target, "z")
    assert temporaries(tmp_path) == []


def test_staleness_of_temporaries_by_owner_host_and_age(tmp_path):
    target = tmp_path / "run.csv"
    prefix = temporary_prefix(target.name)
    with atomic_writer(tmp_path / "probe"):  # .probe.<pid>.<host>.<random>.part
        host = temporaries(tmp_path)[0].split(".")[-3]
    dead = 2**22 + 12345  # above Linux's default pid_max: no such process
    names = {
        "dead writer, this ctkit": f"{prefix}{dead}.{host}.0123456789ab.part",
        "dead writer, ctkit 0.x": f"{prefix}{dead}.0123456789ab.part",
        "live writer (this process)": f"{prefix}{os.getpid()}.0123456789ab.part",
        "another host, recent": f"{prefix}{dead}.ffffffff.0123456789ab.part",
        "another host, old": f"{prefix}{dead}.fffffffe.0123456789ab.part",
        "another target": f".run.csv.bak.{dead}.0123456789ab.part",
        "not a temporary": f"{prefix}{dead}.notes.part",
    }
    for name in names.values():
        (tmp_path / name).write_text("left over")
    old = time.time() - STALE_AGE - 60
    os.utime(tmp_path / names["another host, old"], (old, old))
    removed = {p.name for p in remove_stale_temporaries(target)}
    assert removed == {
        names["dead writer, this ctkit"],
        names["dead writer, ctkit 0.x"],
        names["another host, old"],
    }
    assert len(temporaries(tmp_path)) == len(names) - 3


# ------------------------------------------------------------------------------ refusals


@pytest.mark.parametrize(
    ("call", "code", "words"),
    [
        ("open", errno.EROFS, "Read-only file system"),
        ("open", errno.EACCES, "Permission denied"),
        ("replace", errno.ENOSPC, "No space left on device"),
        ("replace", errno.EDQUOT, "quota"),
    ],
)
def test_a_refusing_file_system_is_a_named_result_file_error(
    tmp_path, monkeypatch, call, code, words
):
    target = tmp_path / "run.npz"
    sample_result(steps=3).save(target)
    before = target.read_bytes()
    real = getattr(os, call)

    def refuse(*args, **kwargs):  # type: ignore[no-untyped-def]
        if str(args[0]).endswith(TEMPORARY_SUFFIX):
            raise OSError(code, os.strerror(code))
        return real(*args, **kwargs)

    monkeypatch.setattr(os, call, refuse)
    with pytest.raises(ResultFileError) as caught:
        sample_result().save(target)
    monkeypatch.undo()
    error = caught.value
    assert isinstance(error, OSError)
    assert isinstance(error, CtkitError)
    assert error.errno == code
    assert error.path == target
    message = str(error)
    assert message.startswith(f"cannot write {target}: ")
    assert words.lower() in message.lower()
    assert "save elsewhere" in message
    assert target.read_bytes() == before
    assert temporaries(tmp_path) == []


def test_a_full_disk_while_writing_is_a_named_error_and_leaves_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "run.npz"
    sample_result(steps=3).save(target)
    before = target.read_bytes()

    def full(handle, *args, **kwargs):  # type: ignore[no-untyped-def]
        handle.write(b"PK\x03\x04 part of an archive")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(np, "savez_compressed", full)
    with pytest.raises(ResultFileError, match=r"run.npz: No space left on device.*disk is full"):
        sample_result().save(target)
    assert target.read_bytes() == before
    assert temporaries(tmp_path) == []


RLIMIT_CHILD = """
import json, resource, signal, sys
sys.path.insert(0, sys.argv[2])
from test_result_files import sample_result
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # else the kernel kills the process at the limit
resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))
try:
    sample_result(steps=2000).save(sys.argv[1])
except OSError as exc:
    print(json.dumps({"type": type(exc).__name__, "errno": exc.errno, "message": str(exc)}))
else:
    print(json.dumps({"type": None}))
"""


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX resource limits")
def test_a_save_past_rlimit_fsize_is_a_named_result_file_error(tmp_path):
    target = tmp_path / "run.csv"
    target.write_text("the previous file")
    completed = subprocess.run(
        [sys.executable, "-c", RLIMIT_CHILD, str(target), str(TESTS)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr
    report = json.loads(completed.stdout.strip().splitlines()[-1])
    assert report["type"] == "ResultFileError"
    assert report["errno"] == errno.EFBIG
    assert "File too large" in report["message"]
    assert "RLIMIT_FSIZE" in report["message"]
    assert target.read_text() == "the previous file"
    assert temporaries(tmp_path) == []


def test_saving_onto_a_directory_is_a_named_error(tmp_path):
    target = tmp_path / "run.npz"
    target.mkdir()
    (target / "inside").write_text("kept")
    with pytest.raises(ResultFileError, match="a directory is there") as caught:
        sample_result().save(target)
    assert caught.value.errno == errno.EISDIR
    assert (target / "inside").read_text() == "kept"
    assert os.listdir(tmp_path) == ["run.npz"]


def test_a_parent_that_is_a_file_is_a_named_error(tmp_path):
    (tmp_path / "results").write_text("a file")
    with pytest.raises(ResultFileError, match=r"cannot write .*results/run.npz"):
        sample_result().save(tmp_path / "results" / "run.npz")


# ------------------------------------------------------------------------------ names, links, modes


@pytest.mark.parametrize("stem", ["a" * 246, "é" * 125, "x" * 251, "ζ" * 83])
def test_a_long_file_name_saves_and_its_temporary_name_fits(tmp_path, stem):
    suffix = ".npz"
    target = tmp_path / f"{stem}{suffix}"
    assert len(target.name.encode()) <= NAME_MAX
    original = sample_result()
    with atomic_writer(target, "wb"):
        (temporary,) = temporaries(tmp_path)
        assert len(temporary.encode()) <= NAME_MAX
        assert temporary.startswith(temporary_prefix(target.name))
    assert original.save(target) == target
    assert_same(SimulationResult.load(target), original)
    assert temporaries(tmp_path) == []
    prefix = temporary_prefix(target.name)
    assert prefix == temporary_prefix(target.name)  # the same for every writer of the target
    if len(target.name.encode()) > NAME_MAX - 40:
        assert "~" in prefix
        assert prefix != temporary_prefix(target.name[:-5] + "y.npz")


def test_saving_over_a_symlink_writes_its_target_and_keeps_the_link(tmp_path):
    store = tmp_path / "store"
    store.mkdir()
    real = store / "run.npz"
    sample_result(steps=3).save(real)
    link = tmp_path / "latest.npz"
    link.symlink_to(real)
    original = sample_result()
    original.save(link)
    assert link.is_symlink()
    assert link.resolve() == real.resolve()
    assert_same(SimulationResult.load(real), original)
    assert temporaries(tmp_path) == []
    assert temporaries(store) == []
    dangling = tmp_path / "next.npz"
    dangling.symlink_to(store / "next.npz")  # a link to a file not written yet
    original.save(dangling)
    assert dangling.is_symlink()
    assert_same(SimulationResult.load(store / "next.npz"), original)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX permission bits")
def test_a_save_keeps_the_file_s_permissions_and_a_new_file_gets_the_umask_s(tmp_path):
    target = tmp_path / "private.csv"
    sample_result(steps=3).save(target)
    for mode in (0o600, 0o640, 0o444):
        target.chmod(mode)
        sample_result().save(target)
        assert stat.S_IMODE(target.stat().st_mode) == mode
    previous = os.umask(0o027)
    try:
        write_bytes(tmp_path / "new.bin", b"data")
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "new.bin").stat().st_mode) == 0o640


# ------------------------------------------------------------------------------ the benchmark


def test_fault_injection_benchmark_kills_savers_and_the_next_save_leaves_no_temporary(tmp_path):
    faults = load_benchmark("bench_file_faults")
    counts = faults.inject(rounds=1, writers=2, samples=2_000, seed=15, work=tmp_path)
    print(counts)
    assert counts.failures == []
    assert counts.kills == 2
    assert counts.target_whole == 1  # every kill left the target loadable
    assert counts.temporaries_after == 0
    assert counts.bytes_after == 0
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]
