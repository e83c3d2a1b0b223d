"""Result files are whole or refused: atomic saves, checked headers, and mutated files."""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from _mutations import damage_bytes
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

import ctkit
from ctkit.result import ResultFileError, SimulationResult

FloatArray = NDArray[np.float64]
ARRAYS = ("t", "q", "v", "tau", "tau_cmd", "q_ref", "v_ref", "a_ref", "error", "disturbance")
META = ("dt", "joint_names", "robot", "controller", "integrator", "status", "message")


def sample_result(steps: int = 41) -> SimulationResult:
    """A result with awkward values: NaN (both signs), ±inf, -0.0, tiny and huge numbers."""
    rng = np.random.default_rng(15)

    def block(*shape: int) -> np.ndarray:
        return rng.normal(size=(steps, *shape)) * 10.0 ** rng.integers(
            -12, 12, size=(steps, *shape)
        )

    q = block(2)
    if steps > 3:
        q[1, 0], q[2, 1], q[3, 0] = np.nan, -np.nan, -0.0
        q[3, 1] = np.inf
    return SimulationResult(
        t=np.arange(steps) * 0.01,
        q=q,
        v=block(2),
        tau=block(2),
        tau_cmd=block(2),
        q_ref=block(2),
        v_ref=block(2),
        a_ref=block(2),
        error=block(2),
        disturbance=block(2),
        signals={"gain": block(2, 3), "phase": block()},
        dt=0.01,
        joint_names=["shoulder", "elbow"],
        robot="planar2dof",
        controller="ComputedTorque(kp=100, kd=20)",
        integrator="rk4",
        torque_limit=np.array([5.0, 1.0 / 3.0]),
        status="diverged",
        message='stopped at t = 0.4 s: "|q| > 1e4", comma, new\nline, ζ',
    )


def assert_same(loaded: SimulationResult, original: SimulationResult) -> None:
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(original, name), name)
        assert getattr(loaded, name).shape == getattr(original, name).shape
    assert loaded.signals.keys() == original.signals.keys()
    for name, value in original.signals.items():
        assert loaded.signals[name].shape == value.shape
        np.testing.assert_array_equal(loaded.signals[name], value, name)
    for name in META:
        assert getattr(loaded, name) == getattr(original, name), name
    np.testing.assert_array_equal(loaded.torque_limit, original.torque_limit)


@pytest.fixture(scope="module")
def original() -> SimulationResult:
    return sample_result()


@pytest.fixture(scope="module")
def saved(original: SimulationResult, tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    directory = tmp_path_factory.mktemp("saved")
    return {
        suffix: original.save(directory / f"run{suffix}").read_bytes()
        for suffix in (".npz", ".csv")
    }


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_awkward_values_round_trip_exactly(tmp_path, original, suffix):
    assert_same(SimulationResult.load(original.save(tmp_path / f"run{suffix}")), original)
    empty = sample_result(steps=0)  # a run that failed at its first sample
    assert_same(SimulationResult.load(empty.save(tmp_path / f"empty{suffix}")), empty)


# ------------------------------------------------------------------------------ the cases


def test_a_csv_cut_at_a_row_boundary_is_refused(tmp_path, saved):
    lines = saved[".csv"].split(b"\n")
    path = tmp_path / "cut.csv"
    path.write_bytes(b"\n".join(lines[:20]) + b"\n")  # header, names and 18 of 41 rows
    with pytest.raises(ResultFileError, match="18 rows but the header says 41 samples"):
        SimulationResult.load(path)


def test_a_csv_with_an_extra_column_is_refused(tmp_path, saved):
    lines = saved[".csv"].rstrip(b"\n").split(b"\n")
    edited = [lines[0], lines[1] + b",extra"] + [line + b",1" for line in lines[2:]]
    path = tmp_path / "extra.csv"
    path.write_bytes(b"\n".join(edited) + b"\n")
    with pytest.raises(ResultFileError, match=r"extra \['extra'\]"):
        SimulationResult.load(path)


def test_an_npz_whose_arrays_disagree_with_its_header_is_refused(tmp_path, saved):
    with np.load(io.BytesIO(saved[".npz"])) as archive:
        arrays = {key: archive[key] for key in archive.files}
    arrays["q"] = arrays["q"][:10]
    np.savez(tmp_path / "short.npz", **arrays)
    with pytest.raises(
        ResultFileError, match=r"'q' has shape \(10, 2\), the header says \(41, 2\)"
    ):
        SimulationResult.load(tmp_path / "short.npz")


@pytest.mark.parametrize("cut", [0.1, 0.5, 0.99])
def test_a_truncated_npz_is_a_result_file_error(tmp_path, saved, cut):
    data = saved[".npz"]
    path = tmp_path / "truncated.npz"
    path.write_bytes(data[: int(cut * len(data))])
    with pytest.raises(ResultFileError, match="truncated, damaged or not a ctkit result"):
        SimulationResult.load(path)


def test_an_edited_value_is_caught_by_the_checksum(tmp_path, original):
    path = original.save(tmp_path / "run.npz")
    with np.load(path) as archive:
        arrays = {key: archive[key] for key in archive.files}
    arrays["tau"] = arrays["tau"].copy()
    arrays["tau"][7, 1] += 1e-9
    np.savez(path, **arrays)
    with pytest.raises(ResultFileError, match="checksum"):
        SimulationResult.load(path)


# ------------------------------------------------------------------------------ atomic save


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_an_interrupted_save_leaves_the_previous_file_whole(
    tmp_path, monkeypatch, original, suffix
):
    path = original.save(tmp_path / f"run{suffix}")
    before = path.read_bytes()

    def crash(handle, *args, **kwargs):  # type: ignore[no-untyped-def]
        handle.write(b"PK\x03\x04 half an archive" if suffix == ".npz" else "0.0,1.0,")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed" if suffix == ".npz" else "savetxt", crash)
    with pytest.raises(OSError, match="No space left"):
        sample_result(steps=5).save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no temporary left


def test_save_refuses_arrays_without_one_row_per_sample(tmp_path, original):
    broken = sample_result()
    broken.q = broken.q[:10]
    with pytest.raises(ctkit.InvalidParameterError, match="expected 41 rows"):
        broken.save(tmp_path / "broken.npz")
    assert not (tmp_path / "broken.npz").exists()


# ------------------------------------------------------------------------------ formats


def _save_first_format(result: SimulationResult, path: Path) -> None:
    """Write ``result`` as ctkit 0.1 wrote ``ctkit-result/1`` (no sample count, no checksum)."""
    meta = {name: getattr(result, name) for name in META}
    meta["format"] = "ctkit-result/1"
    meta["torque_limit"] = None if result.torque_limit is None else result.torque_limit.tolist()
    meta["shapes"] = {name: list(getattr(result, name).shape[1:]) for name in ARRAYS}
    meta["signal_shapes"] = {name: list(a.shape[1:]) for name, a in result.signals.items()}
    arrays = {name: getattr(result, name) for name in ARRAYS}
    arrays.update({f"signal:{name}": value for name, value in result.signals.items()})
    if path.suffix == ".npz":
        np.savez_compressed(path, __meta__=np.array(json.dumps(meta)), **arrays)
        return
    columns = [a.reshape(len(result.t), -1) for a in arrays.values()]
    np.savetxt(
        path,
        np.column_stack(columns),
        delimiter=",",
        fmt="%.17g",
        header=json.dumps(meta) + "\nnames",
    )


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_files_of_the_first_format_still_load_with_their_shapes_checked(tmp_path, original, suffix):
    path = tmp_path / f"old{suffix}"
    _save_first_format(original, path)
    assert_same(SimulationResult.load(path), original)


def test_a_file_of_the_first_format_with_inconsistent_arrays_is_refused(tmp_path):
    inconsistent = sample_result()
    inconsistent.q = inconsistent.q[:10]
    _save_first_format(inconsistent, tmp_path / "old.npz")
    with pytest.raises(ResultFileError, match="'q' has shape"):
        SimulationResult.load(tmp_path / "old.npz")


def test_a_file_of_a_newer_format_names_the_formats_this_ctkit_reads(tmp_path, saved):
    text = saved[".csv"].replace(b"ctkit-result/2", b"ctkit-result/3", 1)
    (tmp_path / "future.csv").write_bytes(text)
    with pytest.raises(ResultFileError, match=r"format 'ctkit-result/3', expected one of"):
        SimulationResult.load(tmp_path / "future.csv")


@dataclass
class WithWrench(SimulationResult):
    """A result with one more sampled array, as a later ctkit might add."""

    wrench: FloatArray = field(default_factory=lambda: np.zeros((0, 6)))


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_a_new_array_field_is_saved_and_loaded_with_the_rest(tmp_path, original, suffix):
    fields = {name: getattr(original, name) for name in (*ARRAYS, *META, "signals", "torque_limit")}
    extended = WithWrench(**fields, wrench=np.arange(41 * 6.0).reshape(41, 6))
    loaded = WithWrench.load(extended.save(tmp_path / f"wrench{suffix}"))
    assert isinstance(loaded, WithWrench)
    assert_same(loaded, original)
    np.testing.assert_array_equal(loaded.wrench, extended.wrench)
    # a file saved before the field existed loads with its default; the other way is refused
    older = WithWrench.load(original.save(tmp_path / f"older{suffix}"))
    assert older.wrench.shape == (0, 6)
    assert_same(older, original)
    with pytest.raises(ResultFileError, match=r"\['wrench'\] are not fields of SimulationResult"):
        SimulationResult.load(tmp_path / f"wrench{suffix}")


# ------------------------------------------------------------------------------ properties

CSV_MUTATIONS = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 1.0), st.just(0)),
    st.tuples(st.just("flip"), st.floats(0.0, 1.0), st.integers(1, 255)),
    st.tuples(st.just("field"), st.floats(0.0, 1.0), st.integers(0, 7)),
    st.tuples(st.just("column"), st.floats(0.0, 1.0), st.integers(0, 2)),
    st.tuples(st.just("rows"), st.floats(0.0, 1.0), st.integers(0, 2)),
)
GARBAGE = [b"", b"nan", b"-nan", b"inf", b"1e309", b"x", b"0", b"-0"]


def mutate_csv(data: bytes, mutation: tuple[str, float, int]) -> bytes:
    kind, where, value = mutation
    damaged = damage_bytes(data, kind, where, value)
    if damaged is not None:
        return damaged
    lines = data.rstrip(b"\n").split(b"\n")
    row = min(int(where * len(lines)), len(lines) - 1)
    if kind == "rows":  # a row removed, doubled, or two rows swapped
        body = max(row, 2)
        if value == 0:
            del lines[body]
        elif value == 1:
            lines.insert(body, lines[body])
        else:
            other = 2 if body != 2 else 3
            lines[body], lines[other] = lines[other], lines[body]
        return b"\n".join(lines) + b"\n"
    fields = lines[row].split(b",")
    column = min(value, len(fields) - 1)
    if kind == "field":  # one field replaced by garbage or another number's text
        fields[column] = GARBAGE[value]
    elif value == 0:  # a column added
        fields.append(b"1.0")
    elif value == 1:  # a column removed
        del fields[column]
    else:  # two columns swapped
        fields[0], fields[-1] = fields[-1], fields[0]
    lines[row] = b",".join(fields)
    return b"\n".join(lines) + b"\n"


NPZ_MUTATIONS = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 1.0), st.just(0)),
    st.tuples(st.just("flip"), st.floats(0.0, 1.0), st.integers(1, 255)),
    st.tuples(st.just("array"), st.floats(0.0, 1.0), st.integers(0, 4)),
)


def mutate_npz(data: bytes, mutation: tuple[str, float, int]) -> bytes:
    kind, where, value = mutation
    if kind != "array":
        return mutate_csv(data, (kind, where, value))
    with np.load(io.BytesIO(data)) as archive:
        arrays = {key: archive[key] for key in archive.files}
    names = sorted(key for key in arrays if key != "__meta__")
    name = names[min(int(where * len(names)), len(names) - 1)]
    array = arrays[name]
    if value == 0:  # rows dropped
        arrays[name] = array[: len(array) // 2]
    elif value == 1:  # a value changed
        changed = array.astype(np.float64).copy()
        changed.flat[0] = changed.flat[0] + 1.0 if np.isfinite(changed.flat[0]) else 0.0
        arrays[name] = changed
    elif value == 2:  # an array removed
        del arrays[name]
    elif value == 3:  # a foreign array added
        arrays["foreign"] = np.zeros(3)
    else:  # a lower precision
        arrays[name] = array.astype(np.float32)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for key, values in arrays.items():
            with archive.open(f"{key}.npy", "w") as member:
                np.lib.format.write_array(member, np.asanyarray(values), allow_pickle=False)
    return buffer.getvalue()


PROPERTY = settings(
    max_examples=60,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)


def _exact_or_refused(path: Path, original: SimulationResult) -> str:
    try:
        loaded = SimulationResult.load(path)
    except ResultFileError:
        return "refused"
    assert_same(loaded, original)  # never a changed or shorter result
    return "exact"


@PROPERTY
@given(mutation=CSV_MUTATIONS)
def test_any_mutation_of_a_csv_result_loads_exactly_or_is_refused(
    tmp_path_factory, original, saved, mutation
):
    path = tmp_path_factory.mktemp("csv") / "run.csv"
    path.write_bytes(mutate_csv(saved[".csv"], mutation))
    outcome = _exact_or_refused(path, original)
    if path.read_bytes() != saved[".csv"] and mutation[0] in ("truncate", "rows", "column"):
        assert outcome == "refused"


@PROPERTY
@given(mutation=NPZ_MUTATIONS)
def test_any_mutation_of_an_npz_result_loads_exactly_or_is_refused(
    tmp_path_factory, original, saved, mutation
):
    path = tmp_path_factory.mktemp("npz") / "run.npz"
    path.write_bytes(mutate_npz(saved[".npz"], mutation))
    outcome = _exact_or_refused(path, original)
    if mutation[0] in ("truncate", "array") and path.read_bytes() != saved[".npz"]:
        assert outcome == "refused"


def test_a_csv_refuses_column_names_it_could_not_split_back(tmp_path):
    import ctkit
    from ctkit.controllers import Controller

    class Odd(Controller):
        nv = 2
        signal_names = ("a,b",)

        def compute(self, t, q, v, ref):  # type: ignore[no-untyped-def]
            return np.zeros(2)

        def signals(self):  # type: ignore[no-untyped-def]
            return {"a,b": np.zeros(1)}

    lab = ctkit.load_robot("planar2dof")
    result = ctkit.simulate(lab, Odd(), ctkit.trajectory.SetPoint([0.0, 0.0]), 0.01)
    with pytest.raises(ctkit.InvalidParameterError, match=r"save as \.npz"):
        result.save(tmp_path / "odd.csv")
    assert not list(tmp_path.iterdir())  # nothing half-written
    loaded = ctkit.SimulationResult.load(result.save(tmp_path / "odd.npz"))
    np.testing.assert_array_equal(loaded.signals["a,b"], result.signals["a,b"])
