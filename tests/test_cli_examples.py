"""Every entry point runs headless: the ``ctkit`` command line, the demo, and the examples."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ctkit.cli import main
from ctkit.demo import run_demo
from ctkit.result import SimulationResult

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.py") if not p.name.startswith("_"))
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
METRIC_LABELS = ("RMS error [rad]", "settling time [s]", "peak |torque| [N·m]")


def headless_env() -> dict[str, str]:
    return {**os.environ, "MPLBACKEND": "Agg"}


def assert_png(path: Path) -> None:
    assert path.is_file(), path
    data = path.read_bytes()
    assert len(data) > len(PNG_MAGIC), path
    assert data.startswith(PNG_MAGIC), path


# ---------------------------------------------------------------------- ctkit demo


def test_cli_demo_on_lab_arm_prints_metrics_and_writes_figure_and_result(tmp_path, capsys):
    assert main(["demo", "--duration", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for label in METRIC_LABELS:
        assert label in out
    assert "joint1" in out
    assert "joint2" in out
    assert_png(tmp_path / "demo_planar2dof.png")
    saved = SimulationResult.load(tmp_path / "demo_planar2dof.npz")
    assert saved.robot == "planar2dof"
    assert saved.status == "completed"
    assert saved.duration == pytest.approx(1.0)
    assert len(saved.t) == 1001
    assert np.isfinite(saved.tau).all()


def test_cli_demo_on_panda_writes_figure_and_result(tmp_path, capsys):
    assert main(["demo", "--robot", "panda", "--duration", "0.3", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for label in METRIC_LABELS:
        assert label in out
    assert "panda_joint1" in out
    assert_png(tmp_path / "demo_panda.png")
    saved = SimulationResult.load(tmp_path / "demo_panda.npz")
    assert saved.duration == pytest.approx(0.3)
    assert saved.error.shape == (301, 7)
    assert np.isfinite(saved.error).all()


def test_cli_robots_lists_the_registered_robots(capsys):
    assert main(["robots"]) == 0
    names = {line.split()[0] for line in capsys.readouterr().out.splitlines() if line.strip()}
    assert {"planar2dof", "panda", "ur5"} <= names


def test_cli_unknown_robot_exits_2_and_names_the_valid_robots_on_stderr(tmp_path, capsys):
    status = main(["demo", "--robot", "no_such_robot", "--duration", "0.1", "--out", str(tmp_path)])
    assert status == 2
    captured = capsys.readouterr()
    assert "no_such_robot" in captured.err
    for name in ("planar2dof", "panda", "ur5"):
        assert name in captured.err
    assert captured.out == ""
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("option", [["--duration", "-1"], ["--dt", "0"]])
def test_cli_invalid_parameter_exits_2_with_an_error_message(tmp_path, capsys, option):
    assert main(["demo", *option, "--out", str(tmp_path)]) == 2
    assert "ctkit: error:" in capsys.readouterr().err


def test_cli_without_a_command_prints_the_help(capsys):
    # (issue 16: bare `ctkit` prints its help, where it used to be a usage error with status 2)
    assert main([]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: ctkit")
    for command in ("demo", "inspect", "robots", "bench"):
        assert command in out


def test_cli_version_is_the_installed_distributions(capsys):
    from importlib.metadata import version

    import ctkit

    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"ctkit {version('ctkit')}"
    assert ctkit.__version__ == version("ctkit")


def test_cli_demo_help_shows_every_default_and_the_page(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    for default in (
        "(default: planar2dof)",
        "(default: ctkit-output)",
        "(default: 10.0)",
        "(default: 0.001)",
        "(default: 1.0)",
        "(default: 0.0)",
    ):
        assert default in out
    assert "HTML replay" in out
    assert "`ctkit robots` lists them" in out


def test_cli_diverged_demo_saves_the_partial_result_and_says_where(tmp_path, capsys):
    assert main(["demo", "--dt", "5", "--out", str(tmp_path), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "ctkit: error: simulation of 'planar2dof' diverged" in err
    assert ".result" not in err  # an attribute means nothing on a command line
    saved = tmp_path / "demo_planar2dof_diverged.npz"
    assert str(saved) in err
    partial = SimulationResult.load(saved)
    assert partial.status == "diverged"
    assert len(partial.t) == 2
    assert partial.t[-1] == 5.0
    assert (tmp_path / "demo_planar2dof_diverged.png").stat().st_size > 0


def test_cli_view_does_not_wait_for_a_browser_unless_asked(tmp_path, capsys, monkeypatch):
    import time
    import webbrowser

    monkeypatch.setattr(webbrowser, "open", lambda *args, **kwargs: False)  # no browser here
    start = time.monotonic()
    code = main(["demo", "--view", "--duration", "0.2", "--out", str(tmp_path), "--no-progress"])
    assert code == 0
    assert time.monotonic() - start < 25.0  # it used to wait 30 s for a browser
    out = capsys.readouterr().out
    assert out.count("http://127.0.0.1") == 1


def run_headless(command: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        command, capture_output=True, text=True, timeout=120, env=headless_env(), check=False
    )


def test_python_dash_m_ctkit_robots_runs_in_a_subprocess():
    done = run_headless([sys.executable, "-m", "ctkit", "robots"])
    assert done.returncode == 0, done.stderr
    for name in ("planar2dof", "panda", "ur5"):
        assert name in done.stdout


def test_ctkit_console_script_runs_robots():
    script = Path(sys.executable).parent / "ctkit"
    if not script.is_file():
        pytest.skip("the ctkit console script is not installed next to this interpreter")
    done = run_headless([str(script), "robots"])
    assert done.returncode == 0, done.stderr
    assert "planar2dof" in done.stdout


# ---------------------------------------------------------------------- the demo's default run


def test_default_demo_reproduces_the_lab_tracking_result(tmp_path):
    output = run_demo(out_dir=tmp_path)
    result = output.result
    assert result.robot == "planar2dof"
    assert result.status == "completed"
    assert result.duration == pytest.approx(10.0)
    # q2 = 0.1 cos(πt) from q(0) = 0: joint 2 starts 0.1 rad off, joint 1 on the reference
    assert result.error[0] == pytest.approx([0.0, 0.1], abs=1e-12)
    late = result.t >= 2.0 - 1e-12
    rms_late = np.sqrt(np.mean(result.error[late] ** 2, axis=0))
    assert rms_late[1] < 1e-3
    assert rms_late[0] < 1e-3
    assert np.isfinite(result.tau).all()
    assert np.isfinite(result.tau_cmd).all()
    assert output.figure == tmp_path / "demo_planar2dof.png"
    assert_png(output.figure)
    assert output.saved == tmp_path / "demo_planar2dof.npz"
    assert output.saved.is_file()
    assert output.metrics.max_abs_error[1] == pytest.approx(0.1, abs=1e-9)


# ---------------------------------------------------------------------- examples


def test_examples_are_discovered():
    assert EXAMPLES, f"no example scripts found in {ROOT / 'examples'}"


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_quick_and_writes_a_png(tmp_path, script):
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, str(script), "--quick", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env=headless_env(),
        check=False,
    )
    assert done.returncode == 0, f"{script.name} failed:\n{done.stdout}\n{done.stderr}"
    figures = sorted(out.glob("*.png"))
    assert figures, f"{script.name} wrote no PNG into {out}:\n{done.stdout}"
    for figure in figures:
        assert_png(figure)
