"""Command-line errors are usage errors, reported before any work: ``ctkit ...`` as a user runs it.

Each case runs ``python -m ctkit`` in a fresh folder and checks the exit status (2), the usage of
the right (sub)command and the error on stderr, and that no work started: nothing on stdout (the
demo prints the robot's end effector as soon as it has loaded it) and nothing written. Where a
case gives an unknown robot too, the error named is the earlier check's: the options are checked
before the robot is looked up, let alone loaded.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ctkit.demo import run_demo
from ctkit.exceptions import InvalidParameterError

ROOT = Path(__file__).resolve().parents[1]
DEMO_USAGE = "usage: ctkit demo [-h]"
TOP_USAGE = "usage: ctkit [-h] [--version] COMMAND"


def ctkit(folder: Path, *arguments: str) -> subprocess.CompletedProcess[str]:
    """Run the command line in ``folder`` (the environment's ctkit, no progress bars)."""
    return subprocess.run(
        [sys.executable, "-m", "ctkit", *arguments],
        cwd=folder,
        env={**os.environ, "MPLBACKEND": "Agg", "CTKIT_PROGRESS": "0"},
        capture_output=True,
        text=True,
        timeout=120,
    )


def assert_usage_error(run: subprocess.CompletedProcess[str], usage: str, error: str) -> None:
    assert run.returncode == 2, run.stderr
    assert run.stdout == "", "work started before the error"
    assert run.stderr.startswith(usage), run.stderr
    assert f"ctkit: error: {error}" in run.stderr, run.stderr
    assert "Traceback" not in run.stderr


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """A fresh working folder holding a file ``taken`` (not a folder) and a copy of README.md."""
    (tmp_path / "taken").write_text("not a folder")
    (tmp_path / "README.md").write_text((ROOT / "README.md").read_text())
    return tmp_path


def written(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()} - {"taken", "README.md"}


@pytest.mark.parametrize(
    ("out", "error"),
    [
        ("taken", "argument --out: taken: it is a file, not a folder"),
        ("taken/figures", "argument --out: taken/figures: taken is a file, not a folder"),
    ],
)
def test_an_out_that_cannot_be_a_folder_is_refused_first(folder, out, error):
    run = ctkit(folder, "demo", "--robot", "no_such_robot", "--out", out)
    assert_usage_error(run, DEMO_USAGE, error)
    assert (folder / "taken").read_text() == "not a folder"
    assert written(folder) == set()


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc (Linux)")
def test_an_out_in_a_folder_nothing_can_be_written_into_is_refused(folder):
    run = ctkit(folder, "demo", "--out", "/proc/ctkit-output")
    error = "argument --out: /proc/ctkit-output: cannot write into /proc"
    assert_usage_error(run, DEMO_USAGE, error)


def test_bench_checks_its_out_before_timing_anything(folder):
    run = ctkit(folder, "bench", "--quick", "--out", "taken")
    assert_usage_error(run, "usage: ctkit bench", "argument --out: taken: it is a file")


@pytest.mark.parametrize(
    ("arguments", "error"),
    [
        (["--duration", "0"], "argument --duration: must be > 0 [s], got 0: a run has at least 2"),
        (["--duration", "-1"], "argument --duration: must be > 0 [s], got -1"),
        (["--dt", "nan"], "argument --dt: must be a finite number, got nan"),
        (["--dt", "fast"], "argument --dt: expected a number, got 'fast'"),
        (
            ["--dt", "5", "--duration", "1"],
            "argument --dt: the control period (5 s) is longer than --duration (1 s): the run "
            "would be its first sample only, and it needs at least 2",
        ),
        (["--speed", "0"], "argument --speed: must be > 0"),
    ],
)
def test_run_length_errors_name_the_option_and_come_before_the_robot(folder, arguments, error):
    run = ctkit(folder, "demo", "--robot", "no_such_robot", *arguments, "--out", "out")
    assert_usage_error(run, DEMO_USAGE, error)
    assert "dt = " not in run.stderr  # the simulator's parameter name, not the option
    assert written(folder) == set()


@pytest.mark.parametrize(("dt", "duration"), [("0.5", "0.5"), ("0.7", "1")])
def test_a_run_of_two_samples_passes_the_argument_checks(folder, dt, duration):
    # --dt = --duration (t = 0, 0.5) or round(1/0.7) + 1 = 2 samples: the next check, the robot
    # lookup, is the one that fails
    run = ctkit(folder, "demo", "--robot", "no_such_robot", "--dt", dt, "--duration", duration)
    assert run.returncode == 2
    assert "ctkit: error: unknown robot 'no_such_robot'" in run.stderr
    assert "usage:" not in run.stderr


@pytest.mark.parametrize(
    ("arguments", "usage", "error"),
    [
        (
            ["demo", "--robot", "README.md", "--out", "out"],
            DEMO_USAGE,
            "argument --robot: README.md is not a robot file: the root element is",
        ),
        (
            ["demo", "--robot", ".", "--out", "out"],
            DEMO_USAGE,
            "argument --robot: . is a folder, not a robot file",
        ),
        (
            ["inspect", "README.md"],
            "usage: ctkit inspect",
            "argument ROBOT: README.md is not a robot file",
        ),
    ],
)
def test_an_existing_file_that_is_not_a_robot_is_said_so(folder, arguments, usage, error):
    run = ctkit(folder, *arguments)
    assert_usage_error(run, usage, error)
    assert "unknown robot" not in run.stderr
    assert written(folder) == set()


@pytest.mark.parametrize(
    ("arguments", "usage"),
    [
        (["demo", "--durration", "1", "--out", "out"], DEMO_USAGE),
        (["inspect", "panda", "--chian", "x"], "usage: ctkit inspect"),
        (["--bogus", "demo"], TOP_USAGE),
    ],
)
def test_an_unknown_option_prints_the_usage_of_its_command(folder, arguments, usage):
    run = ctkit(folder, *arguments)
    unknown = next(a for a in arguments if a.startswith("--"))
    assert_usage_error(run, usage, f"unrecognized arguments: {unknown}")
    if usage != TOP_USAGE:
        assert TOP_USAGE not in run.stderr


def test_run_demo_checks_its_folder_and_duration_before_loading_the_robot(tmp_path):
    (tmp_path / "taken").write_text("")
    with pytest.raises(InvalidParameterError, match=r"out_dir = .*taken'?: it is a file, not a"):
        run_demo("no_such_robot", tmp_path / "taken")
    with pytest.raises(InvalidParameterError, match=r"duration = 0\.0: must be > 0"):
        run_demo("no_such_robot", tmp_path / "out", duration=0.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]
