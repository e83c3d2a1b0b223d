"""Studies under faults: schedulers that are not, damaged manifests, read-only directories.

Every scheduler here is a local socket on 127.0.0.1 served by a thread of this process: one that
accepts and stays silent, an HTTP server, one that greets with a banner, one that hangs up, and
one that sends a Dask-like handshake frame.
"""

from __future__ import annotations

import errno
import http.server
import json
import os
import socket
import struct
import threading
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from ctkit import InvalidParameterError
from ctkit.study import (
    SchedulerConnectionError,
    Study,
    StudyDirectoryError,
    StudyManifestWarning,
    StudyResumeWarning,
    StudyTable,
    grid,
    run_study,
)
from ctkit.study.dask_backend import probe_scheduler
from ctkit.study.store import MANIFEST_NAME

DURATION = 0.03  # [s]


def small_study(duration: float = DURATION) -> Study:
    return Study(
        "planar2dof",
        grid(payload=[0.0, 0.5, 1.0], controller=["exact CT"]),
        duration,
        batch_size=1,
        initial_error=0.05,
    )


def run(study: Study, directory: Path | None = None, **options: Any) -> Any:
    return run_study(study, directory=directory, progress=False, threads=1, **options)


def csv(table: StudyTable) -> str:
    return table.to_csv_text()


# ------------------------------------------------------------------------------ local servers


@pytest.fixture
def serve() -> Iterator[Callable[[Callable[[socket.socket], None]], int]]:
    """Start a TCP server on 127.0.0.1 whose thread hands each accepted connection to a handler."""
    servers: list[socket.socket] = []
    held: list[socket.socket] = []
    stop = threading.Event()

    def start(handler: Callable[[socket.socket], None]) -> int:
        server = socket.create_server(("127.0.0.1", 0))
        server.settimeout(0.05)
        servers.append(server)

        def loop() -> None:
            while not stop.is_set():  # bounded by the fixture's end
                try:
                    connection, _ = server.accept()
                except (TimeoutError, OSError):
                    continue
                held.append(connection)
                handler(connection)

        threading.Thread(target=loop, daemon=True).start()
        return int(server.getsockname()[1])

    yield start
    stop.set()
    for item in servers + held:
        item.close()


def silent(connection: socket.socket) -> None:
    """Accept and never answer (the connection stays open until the test ends)."""


def banner(connection: socket.socket) -> None:
    connection.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")


def hang_up(connection: socket.socket) -> None:
    connection.close()


def dask_like(connection: socket.socket) -> None:
    connection.sendall(struct.pack("Q", 120) + b"\x00" * 120)


def in_thread(call: Callable[[], Any]) -> BaseException | None:
    """Run ``call`` in a thread, bounded: what it raised (``None`` if it returned)."""
    outcome: list[BaseException | None] = []

    def body() -> None:
        try:
            call()
        except BaseException as exc:
            outcome.append(exc)
        else:
            outcome.append(None)

    thread = threading.Thread(target=body, daemon=True)
    thread.start()
    thread.join(60)  # a liveness bound, not a speed test: the call must not block for ever
    assert not thread.is_alive(), "run_study blocked on the scheduler address"
    return outcome[0]


# ------------------------------------------------------------------------------ schedulers


def test_a_server_that_accepts_but_never_answers_is_a_named_error_after_the_timeout(serve):
    port = serve(silent)
    address = f"tcp://127.0.0.1:{port}"
    error = in_thread(lambda: run(small_study(), scheduler=address, connect_timeout=0.3))
    assert isinstance(error, SchedulerConnectionError)
    assert error.address == address
    assert "sent no Dask handshake within 0.3 s" in str(error)
    assert "connect_timeout" in str(error)


def test_an_http_server_is_a_named_error_not_numpy_s_memory_error():
    handler = http.server.BaseHTTPRequestHandler
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    serving = threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True)
    serving.start()
    try:
        address = f"tcp://127.0.0.1:{server.server_address[1]}"
        error = in_thread(lambda: run(small_study(), scheduler=address, connect_timeout=0.3))
    finally:
        server.shutdown()
        server.server_close()
    assert isinstance(error, SchedulerConnectionError)
    assert not isinstance(error, MemoryError)
    assert "no Dask handshake" in str(error)


def test_a_server_greeting_with_another_protocol_is_refused_at_once(serve):
    address = f"tcp://127.0.0.1:{serve(banner)}"
    error = in_thread(lambda: run(small_study(), scheduler=address, connect_timeout=30.0))
    assert isinstance(error, SchedulerConnectionError)
    assert "b'HTTP/1.1' are no Dask handshake" in str(error)


def test_a_server_that_hangs_up_is_a_named_error(serve):
    address = f"tcp://127.0.0.1:{serve(hang_up)}"
    error = in_thread(lambda: run(small_study(), scheduler=address, connect_timeout=30.0))
    assert isinstance(error, SchedulerConnectionError)
    assert "closed the connection without a Dask handshake" in str(error)


def test_the_probe_accepts_a_dask_handshake_frame(serve):
    port = serve(dask_like)
    probe_scheduler("127.0.0.1", port, 5.0)  # no exception: a length prefix of 120 bytes


@pytest.mark.parametrize(
    ("address", "words"),
    [
        ("inproc://x", "not an in-process address of this process"),
        ("inproc://{ip}/{pid}/999999", "no scheduler of this process listens"),
        ("inproc://127.0.0.1/1/1", "not an in-process address of this process"),
        ("ucx://127.0.0.1:8786", "UCX transport is not installed"),
    ],
)
def test_an_address_dask_refuses_is_a_scheduler_connection_error(address, words):
    pytest.importorskip("distributed")
    if address.startswith("ucx"):
        import importlib.util

        if importlib.util.find_spec("distributed_ucxx") is not None:
            pytest.skip("distributed-ucxx is installed")
    from distributed.comm.inproc import global_manager

    address = address.format(ip=global_manager.ip, pid=os.getpid())
    with pytest.raises(SchedulerConnectionError, match=words) as caught:
        run(small_study(), scheduler=address)
    assert not isinstance(caught.value, ValueError)


@pytest.mark.parametrize("timeout", [0, -1.0, float("nan"), float("inf"), "5", True])
def test_a_bad_connect_timeout_is_refused_by_name(timeout):
    pytest.importorskip("distributed")
    with pytest.raises(InvalidParameterError, match="connect_timeout"):
        run(small_study(), scheduler="tcp://127.0.0.1:1", connect_timeout=timeout)


# ------------------------------------------------------------------------------ manifests


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A finished study's directory (copied by each test) and its table's CSV."""
    directory = tmp_path_factory.mktemp("finished") / "study"
    return directory, csv(run(small_study(), directory).table)


def copy(source: Path, target: Path) -> Path:
    target.mkdir()
    for path in source.iterdir():
        (target / path.name).write_bytes(path.read_bytes())
    return target


@pytest.mark.parametrize(
    "damage",
    [
        lambda text: text[: len(text) // 2],  # truncated after the fingerprint
        lambda text: text.replace('"finished":{', '"finished":[{', 1),  # not JSON any more
        lambda text: json.dumps({**json.loads(text), "batches": [[2], [1], [0]]}),
        lambda text: json.dumps({**json.loads(text), "finished": "lost"}),
        lambda text: json.dumps({**json.loads(text), "format": "ctkit-sudy/3"}),
    ],
    ids=["truncated", "not-json", "batches", "finished", "format"],
)
def test_a_damaged_manifest_naming_this_study_is_rebuilt_from_its_batches(
    tmp_path, finished, damage
):
    directory = copy(finished[0], tmp_path / "study")
    manifest = directory / MANIFEST_NAME
    manifest.write_text(damage(manifest.read_text()))
    with pytest.warns(StudyManifestWarning, match="is damaged .* it names this study, so it is"):
        again = run(small_study(), directory)
    assert (again.batches_loaded, again.batches_run) == (3, 0)  # no batch file deleted or redone
    assert csv(again.table) == finished[1]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # rebuilt: a third run is quiet
        third = run(small_study(), directory)
    assert (third.batches_loaded, third.batches_run) == (3, 0)


def test_a_manifest_without_a_readable_fingerprint_runs_its_batches_again(tmp_path, finished):
    directory = copy(finished[0], tmp_path / "study")
    (directory / MANIFEST_NAME).write_bytes(b"\x00\xff garbage")
    with pytest.warns(StudyResumeWarning) as caught:
        again = run(small_study(), directory)
    kinds = {type(w.message) for w in caught}
    assert kinds == {StudyManifestWarning, StudyResumeWarning}
    assert (again.batches_loaded, again.batches_run) == (0, 3)
    assert csv(again.table) == finished[1]


def test_a_damaged_manifest_of_another_study_is_still_refused(tmp_path, finished):
    directory = copy(finished[0], tmp_path / "study")
    manifest = directory / MANIFEST_NAME
    manifest.write_text(manifest.read_text()[:120])  # truncated, its fingerprint intact
    other = small_study(duration=2 * DURATION)
    with pytest.raises(StudyDirectoryError, match="holds another study") as caught:
        run(other, directory)
    assert caught.value.owner == small_study().fingerprint()


# ------------------------------------------------------------------------------ read-only


WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND


@pytest.fixture
def read_only(monkeypatch: pytest.MonkeyPatch) -> Callable[[Path], list[str]]:
    """Make a directory refuse every write as a read-only mount does (EROFS); the attempts."""

    def install(directory: Path) -> list[str]:
        attempts: list[str] = []
        inside = str(directory.resolve())

        def refusing(name: str, real: Callable[..., Any], writes: Callable[..., bool]) -> None:
            def call(*args: Any, **kwargs: Any) -> Any:
                if str(Path(args[0]).resolve()).startswith(inside) and writes(*args):
                    attempts.append(f"{name} {args[0]}")
                    raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(args[0]))
                return real(*args, **kwargs)

            monkeypatch.setattr(os, name, call)

        refusing("open", os.open, lambda path, flags, *rest: bool(flags & WRITE_FLAGS))
        for name in ("replace", "rename", "unlink", "mkdir", "rmdir"):
            refusing(name, getattr(os, name), lambda *args: True)
        return attempts

    return install


def test_a_finished_study_reloads_from_a_read_only_directory_without_writing(
    tmp_path, finished, read_only
):
    directory = copy(finished[0], tmp_path / "study")
    (directory / ".batch-00001.csv.4242.0123456789ab.part").write_text("a killed writer's")
    attempts = read_only(directory)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = run(small_study(), directory)
    assert (again.batches_loaded, again.batches_run) == (3, 0)
    assert csv(again.table) == finished[1]
    assert attempts == [f"open {directory / 'study.lock'}"]  # the one write tried: the lock


def test_a_damaged_manifest_in_a_read_only_directory_is_rebuilt_in_memory(
    tmp_path, finished, read_only
):
    directory = copy(finished[0], tmp_path / "study")
    manifest = directory / MANIFEST_NAME
    damaged = manifest.read_text()[:-5]
    manifest.write_text(damaged)
    read_only(directory)
    with pytest.warns(StudyManifestWarning, match="in memory: the directory is read-only"):
        again = run(small_study(), directory)
    assert csv(again.table) == finished[1]
    assert manifest.read_text() == damaged


def test_an_unfinished_study_in_a_read_only_directory_is_refused_by_name(
    tmp_path, finished, read_only
):
    directory = copy(finished[0], tmp_path / "study")
    (directory / "batch-00002.csv").unlink()
    read_only(directory)
    with pytest.raises(StudyDirectoryError, match=r"cannot be written \(Read-only file system\)"):
        run(small_study(), directory)
    with pytest.raises(StudyDirectoryError, match=r"1 of 3 batches .* \(batches \[2\]"):
        run(small_study(), directory)
