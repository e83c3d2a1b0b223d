"""Study directories under faults: owners, races, damaged batches, killed parents, bad schedulers.

Fault injection (SIGKILL at random instants, a second study interleaved, racing interpreters)
runs the benchmark ``benchmarks/bench_study_faults.py`` in quick mode; the memory figure is
``benchmarks/bench_study_memory.py``'s.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _benchmarks import load_benchmark
from _mutations import damage_bytes
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ctkit
from ctkit import InvalidParameterError
from ctkit.atomic import atomic_writer, remove_temporaries, write_text
from ctkit.study import (
    SchedulerConnectionError,
    Study,
    StudyDirectoryError,
    StudyResumeWarning,
    StudyTable,
    grid,
    run_study,
)
from ctkit.study.dask_backend import parse_scheduler_address
from ctkit.study.store import LOCK_NAME, MANIFEST_NAME, StudyStore

DURATION = 0.03  # [s]: 30 control periods


def study_a(**options: Any) -> Study:
    settings_: dict[str, Any] = {"batch_size": 2, "initial_error": 0.05}
    settings_.update(options)
    return Study(
        "planar2dof",
        grid(payload=[0.0, 0.5, 1.0], controller=["exact CT", "nominal CT"]),
        DURATION,
        **settings_,
    )


def study_b() -> Study:
    return study_a(initial_error=0.1)


def quick(study: Study, directory: Path | None = None) -> Any:
    return run_study(study, directory=directory, progress=False, threads=1)


def csv_bytes(table: StudyTable) -> bytes:
    return table.to_csv_text().encode()


@pytest.fixture(scope="module")
def fresh() -> bytes:
    """Study A's table, uninterrupted and without a directory."""
    return csv_bytes(quick(study_a()).table)


# ------------------------------------------------------------------------------ ownership


def test_a_directory_in_use_refuses_another_study_naming_the_owner(tmp_path):
    owner = study_a()
    store = StudyStore.open(tmp_path, owner, owner.batches())
    try:
        assert (tmp_path / LOCK_NAME).is_file()
        with pytest.raises(StudyDirectoryError, match="in use by another study") as refused:
            quick(study_b(), tmp_path)
        assert refused.value.owner == owner.fingerprint()
        assert refused.value.pid == os.getpid()
        assert refused.value.directory == tmp_path
        assert owner.fingerprint() in str(refused.value)
        with pytest.raises(StudyDirectoryError, match="already running") as twice:
            quick(study_a(), tmp_path)
        assert twice.value.owner == owner.fingerprint()
        assert not list(tmp_path.glob("batch-*"))  # neither refused run wrote anything
    finally:
        store.close()
    # released: the owner resumes; the other study is refused by the manifest's fingerprint
    assert (tmp_path / LOCK_NAME).read_bytes() == b""
    quick(study_a(), tmp_path)
    with pytest.raises(StudyDirectoryError, match="holds another study") as other:
        quick(study_b(), tmp_path)
    assert other.value.owner == owner.fingerprint()


def test_a_killed_owner_releases_the_directory_and_its_stale_record_is_ignored(tmp_path):
    code = (
        "import sys, time\n"
        "from ctkit.study.store import DirectoryLock\n"
        "from pathlib import Path\n"
        "lock = DirectoryLock(Path(sys.argv[1]))\n"
        "assert lock.acquire()\n"
        "lock.record({'fingerprint': 'dead', 'pid': __import__('os').getpid(), "
        "'host': __import__('socket').gethostname()})\n"
        "print('locked', flush=True)\n"
        "time.sleep(60)\n"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", code, str(tmp_path / LOCK_NAME)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        assert holder.stdout is not None
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(StudyDirectoryError, match="fingerprint 'dead'"):
            quick(study_a(), tmp_path)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.communicate()
    assert "dead" in (tmp_path / LOCK_NAME).read_text()  # the record a SIGKILL leaves behind
    assert quick(study_a(), tmp_path).batches_run == 3  # the lock died with its process


def test_temporary_files_are_unique_and_a_failed_write_leaves_the_old_file(tmp_path):
    target = tmp_path / "file.txt"
    write_text(target, "old")

    def interrupted() -> None:
        with atomic_writer(target, "w") as handle:
            handle.write("partial new content")
            raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        interrupted()
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]
    with atomic_writer(target, "w") as first, atomic_writer(target, "w") as second:
        assert first.name != second.name  # two writers never share a temporary file
        first.write("first")
        second.write("second")
    assert target.read_text() == "first"  # the outer block ends last
    stale = tmp_path / f".batch-00000.csv.999.abcdef{'.part'}"
    stale.write_text("killed writer")
    assert remove_temporaries(tmp_path) == [stale]


def test_a_killed_writer_s_temporary_file_is_cleared_by_the_next_owner(tmp_path):
    quick(study_a(), tmp_path)
    stale = tmp_path / ".batch-00001.csv.4242.0123456789ab.part"
    stale.write_text("half a batch")
    assert quick(study_a(), tmp_path).batches_loaded == 3
    assert not stale.exists()


# ------------------------------------------------------------------------------ resume


def _cut_at_a_row(path: Path) -> None:
    lines = path.read_bytes().split(b"\r\n")
    path.write_bytes(b"\r\n".join(lines[:2]) + b"\r\n")  # the header and the first row


def _edit_a_value(path: Path) -> None:
    header, first, rest = path.read_bytes().split(b"\r\n", 2)
    fields = first.split(b",")
    fields[-1] = repr(float(fields[-1]) * 1.5 + 1.0).encode()
    path.write_bytes(b"\r\n".join([header, b",".join(fields), rest]))


DAMAGES = {
    "missing": (lambda path: path.unlink(), "missing"),
    "invalid UTF-8": (lambda path: path.write_bytes(b"\xff\xfe" + path.read_bytes()), "altered"),
    "cut at a row": (_cut_at_a_row, "truncated"),
    "edited value": (_edit_a_value, "altered"),
}


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_a_damaged_batch_is_run_again_and_the_warning_says_which_and_why(tmp_path, fresh, damage):
    quick(study_a(), tmp_path)
    change, reason = DAMAGES[damage]
    change(tmp_path / "batch-00001.csv")
    with pytest.warns(StudyResumeWarning, match=f"batch-00001.csv: {reason}") as caught:
        again = quick(study_a(), tmp_path)
    assert caught[0].message.reasons.keys() == {1}  # type: ignore[union-attr]
    assert (again.batches_loaded, again.batches_run) == (2, 1)
    assert list(again.batches_rerun) == [1]
    assert reason in again.batches_rerun[1]
    assert csv_bytes(again.table) == fresh
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # repaired: nothing to report any more
        assert quick(study_a(), tmp_path).batches_loaded == 3


def test_a_batch_written_but_not_recorded_is_run_again(tmp_path, fresh):
    quick(study_a(), tmp_path)
    manifest = json.loads((tmp_path / MANIFEST_NAME).read_text())
    del manifest["finished"]["2"]  # killed between writing the batch and recording it
    (tmp_path / MANIFEST_NAME).write_text(json.dumps(manifest))
    with pytest.warns(StudyResumeWarning, match="batch-00002.csv: written but not recorded"):
        again = quick(study_a(), tmp_path)
    assert (again.batches_loaded, again.batches_run) == (2, 1)
    assert csv_bytes(again.table) == fresh


def test_a_directory_of_the_previous_format_is_adopted_by_content(tmp_path, fresh):
    quick(study_a(), tmp_path)
    manifest = json.loads((tmp_path / MANIFEST_NAME).read_text())
    recorded = manifest.pop("finished")
    manifest["format"] = "ctkit-study/2"
    (tmp_path / MANIFEST_NAME).write_text(json.dumps(manifest))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        resumed = quick(study_a(), tmp_path)
    assert (resumed.batches_loaded, resumed.batches_run) == (3, 0)
    assert csv_bytes(resumed.table) == fresh
    upgraded = json.loads((tmp_path / MANIFEST_NAME).read_text())
    assert upgraded["format"] == "ctkit-study/3"
    assert upgraded["finished"] == recorded


BATCH_MUTATIONS = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 1.0), st.just(0)),
    st.tuples(st.just("flip"), st.floats(0.0, 1.0), st.integers(1, 255)),
    st.tuples(st.just("field"), st.floats(0.0, 1.0), st.integers(0, 5)),
    st.tuples(st.just("column"), st.floats(0.0, 1.0), st.integers(0, 1)),
)


def _mutate_csv(data: bytes, mutation: tuple[str, float, int], separator: bytes) -> bytes:
    kind, where, value = mutation
    damaged = damage_bytes(data, kind, where, value)
    if damaged is not None:
        return damaged
    lines = data.split(separator)
    row = min(int(where * len(lines)), len(lines) - 1)
    fields = lines[row].split(b",")
    if kind == "field":  # a field replaced by another text
        garbage = [b"", b"nan", b"1e309", b'"x"', b"0", b"-0"][value]
        fields[min(value, len(fields) - 1)] = garbage
    elif value == 0:  # a column added to the row
        fields.append(b"1.0")
    else:  # a column removed from the row
        fields = fields[:-1]
    lines[row] = b",".join(fields)
    return separator.join(lines)


@pytest.fixture(scope="module")
def saved_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("study")
    quick(study_a(), directory)
    return directory


@settings(
    max_examples=25,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(mutation=BATCH_MUTATIONS, batch=st.integers(0, 2))
def test_any_mutation_of_a_batch_file_resumes_to_the_same_table(
    saved_study, fresh, tmp_path_factory, mutation, batch
):
    directory = tmp_path_factory.mktemp("mutated")
    for path in saved_study.iterdir():
        (directory / path.name).write_bytes(path.read_bytes())
    path = directory / f"batch-{batch:05d}.csv"
    original = path.read_bytes()
    path.write_bytes(_mutate_csv(original, mutation, b"\r\n"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = quick(study_a(), directory)
    assert csv_bytes(again.table) == fresh
    changed = path.read_bytes() != original or again.batches_run > 0
    assert again.batches_run == (1 if changed else 0)
    if again.batches_run:
        assert any(isinstance(w.message, StudyResumeWarning) for w in caught)


MANIFEST_EDITS = ("drop record", "checksum", "size", "robot", "fingerprint", "batches", "format")


def _edit_manifest(content: dict[str, Any], edit: str, batch: int) -> None:
    """One edit of a manifest's JSON, on batch ``batch``'s record where it has one."""
    record = content["finished"][str(batch)]
    if edit == "drop record":
        del content["finished"][str(batch)]
    elif edit == "checksum":
        record["sha256"] = "0" * 64
    elif edit == "size":
        record["bytes"] += 1
    elif edit == "robot":
        content["robot"] = "not read back"
    elif edit == "fingerprint":
        content["fingerprint"] = "0123456789abcdef"
    elif edit == "batches":
        content["batches"] = content["batches"][::-1]
    else:
        content["format"] = "ctkit-study/1"


@settings(
    max_examples=25,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    mutation=st.one_of(
        BATCH_MUTATIONS,
        st.tuples(st.sampled_from(MANIFEST_EDITS), st.floats(0.0, 1.0), st.integers(0, 2)),
    )
)
def test_any_mutation_of_the_manifest_resumes_to_the_same_table_or_is_refused(
    saved_study, fresh, tmp_path_factory, mutation
):
    directory = tmp_path_factory.mktemp("manifest")
    for path in saved_study.iterdir():
        (directory / path.name).write_bytes(path.read_bytes())
    manifest = directory / MANIFEST_NAME
    if mutation[0] in MANIFEST_EDITS:
        content = json.loads(manifest.read_text())
        _edit_manifest(content, mutation[0], mutation[2])
        manifest.write_text(json.dumps(content))
    else:
        manifest.write_bytes(_mutate_csv(manifest.read_bytes(), mutation, b","))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StudyResumeWarning)
        try:
            again = quick(study_a(), directory)
        except StudyDirectoryError:
            return  # refused by name: not this study's manifest any more
    assert csv_bytes(again.table) == fresh


# ------------------------------------------------------------------------------ faults


def test_fault_injection_kills_interleavings_and_races_never_mix(tmp_path):
    faults = load_benchmark("bench_study_faults")
    counts = faults.Counts()
    faults.inject(rounds=1, trials=5, seed=15, work=tmp_path, counts=counts)
    faults.race(times=1, work=tmp_path, counts=counts)
    print(counts)
    assert counts.failures == []
    assert (counts.mixes, counts.unexpected) == (0, 0)
    assert counts.kills >= 1  # the instants are drawn around the run: most land inside it
    assert counts.trials == 5
    assert counts.races == 2
    assert counts.refused >= 1  # a different study into the race's directory at least


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


PARENT_SCRIPT = """
import os, sys
from pathlib import Path
from ctkit.controllers import ComputedTorque
from ctkit.study import Study, grid, run_study

def marking_ct(setup):
    (Path(os.environ["MARKERS"]) / str(os.getpid())).touch()
    return ComputedTorque(setup.nominal, setup.kp, setup.kd)

if __name__ == "__main__":
    study = Study("planar2dof", grid(payload=[0.0, 0.5, 1.0, 1.5], controller="m"), 60.0,
                  controllers={"m": marking_ct}, batch_size=1)
    run_study(study, processes=2, progress=False)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_worker_processes_and_the_resource_tracker_die_with_a_killed_parent(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(PARENT_SCRIPT)
    markers = tmp_path / "markers"
    markers.mkdir()
    parent = subprocess.Popen(
        [sys.executable, str(script)], cwd=tmp_path, env={**os.environ, "MARKERS": str(markers)}
    )
    try:
        deadline = time.monotonic() + 60
        while len(list(markers.iterdir())) < 2:  # both workers are simulating
            assert parent.poll() is None, "the study ended before its workers started"
            assert time.monotonic() < deadline, "the workers did not start"
            time.sleep(0.05)
        workers = {int(p.name) for p in markers.iterdir()}
        children = set(_children(parent.pid))
        assert workers <= children  # and, on CPython, the resource tracker
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait()
    deadline = time.monotonic() + 5.0
    while any(_running(pid) for pid in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    alive = [pid for pid in children if _running(pid)]
    for pid in alive:  # do not leave them behind if the test fails
        os.kill(pid, signal.SIGKILL)
    assert alive == [], f"{len(alive)} of {len(children)} children outlived their parent"


# ------------------------------------------------------------------------------ Dask


def test_a_scheduler_address_is_parsed_or_refused_by_name():
    assert parse_scheduler_address("tcp://10.0.0.5:8786") == ("tcp", "10.0.0.5", 8786)
    assert parse_scheduler_address("10.0.0.5") == ("tcp", "10.0.0.5", 8786)
    assert parse_scheduler_address("tls://[::1]:9000") == ("tls", "::1", 9000)
    assert parse_scheduler_address("inproc://1.2.3.4/5/6") == ("inproc", "1.2.3.4/5/6", None)
    for bad in ("tcp://host:port", "tcp://host:0", "tcp://host:70000", "http://x:1", "", 3):
        with pytest.raises(InvalidParameterError, match="scheduler"):
            parse_scheduler_address(bad)


def test_a_closed_scheduler_port_fails_fast_with_a_named_error(tmp_path):
    pytest.importorskip("dask.distributed")
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]  # closed once the socket is
    started = time.perf_counter()
    with pytest.raises(SchedulerConnectionError, match="connection refused") as refused:
        run_study(study_a(), scheduler=f"tcp://127.0.0.1:{port}", progress=False)
    assert time.perf_counter() - started < 5.0
    assert refused.value.address == f"tcp://127.0.0.1:{port}"
    assert isinstance(refused.value, ctkit.CtkitError)
    with pytest.raises(InvalidParameterError, match="port 'x'"):
        run_study(study_a(), scheduler="tcp://127.0.0.1:x", directory=tmp_path, progress=False)
    assert not (tmp_path / MANIFEST_NAME).exists()  # refused before touching the directory


# ------------------------------------------------------------------------------ memory


def test_a_streamed_study_s_peak_memory_does_not_grow_with_its_scenarios():
    memory = load_benchmark("bench_study_memory")
    small, large = memory.measure((300, 2400), 0.01)
    assert (small["rows"], large["rows"]) == (300, 2400)
    growth = (large["study_peak"] - small["study_peak"]) / (2400 - 300)
    print(f"peak RSS {small['peak_rss'] / 2**20:.1f} / {large['peak_rss'] / 2**20:.1f} MiB")
    # the table returned at the end costs ~350 B a scenario; rows kept as dicts cost ~2 KiB
    assert growth < 1024, f"{growth:.0f} bytes more peak memory per scenario"


def _concatenate_by_rows(tables: list[StudyTable]) -> StudyTable:
    """What concatenate did before it went column by column: rows, sorted, from_rows."""
    rows = [row for table in tables for row in table.rows()]
    if rows and all("scenario" in row for row in rows):
        rows.sort(key=lambda row: row["scenario"])
    return StudyTable.from_rows(rows)


def test_study_tables_concatenate_column_by_column_as_rows_would():
    a = StudyTable.from_rows(
        [{"scenario": 2.0, "x": 1.0, "name": "p"}, {"scenario": 4.0, "x": 2.0, "name": "q"}]
    )
    b = StudyTable.from_rows([{"scenario": 3.0, "y": 3.0, "name": 4.0}])
    c = StudyTable.from_rows([{"scenario": 0.0, "w": 5.0}, {"scenario": 2.0, "w": 6.0}])
    empty = StudyTable({"z": np.array([], dtype=np.float64)})
    unsorted = [StudyTable.from_rows([{"x": 1.0}]), StudyTable.from_rows([{"y": 1.0}])]
    for tables in ([a, empty, b, c], [c, b, a], [a], [], unsorted):
        joined, expected = StudyTable.concatenate(tables), _concatenate_by_rows(tables)
        assert list(joined.columns) == list(expected.columns)
        assert csv_bytes(joined) == csv_bytes(expected)
        for name in expected.columns:
            assert joined[name].dtype == expected[name].dtype


def test_the_new_errors_pickle_with_their_attributes(tmp_path):

    errors = [
        StudyDirectoryError("in use", tmp_path, "0123456789abcdef", 42),
        SchedulerConnectionError("tcp://127.0.0.1:1", "connection refused"),
    ]
    for error in errors:
        copy = pickle.loads(pickle.dumps(error))
        assert type(copy) is type(error)
        assert str(copy) == str(error)
        assert vars(copy) == vars(error)
    assert errors[0].owner == "0123456789abcdef"
    assert errors[0].pid == 42
    assert errors[1].address == "tcp://127.0.0.1:1"


def test_a_manifest_key_that_is_a_digit_but_not_a_number_is_ignored_not_raised(tmp_path):
    import json

    first = run_study(study_a(), directory=tmp_path, progress=False)
    manifest = tmp_path / "manifest.json"
    saved = json.loads(manifest.read_text())
    saved["finished"]["²"] = {"sha256": "0" * 64, "bytes": 1}  # "²".isdigit(), int("²") raises
    manifest.write_text(json.dumps(saved))
    again = run_study(study_a(), directory=tmp_path, progress=False)
    assert again.table.to_csv_text() == first.table.to_csv_text()
