"""The ``ctkit`` command line: ``demo``, ``inspect``, ``robots``, ``bench`` and ``identify``."""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ctkit.benchmark.run import CHAIN_SIZES, DEFAULT_ROBOTS
from ctkit.exceptions import CtkitError, SimulationError

if TYPE_CHECKING:
    from ctkit.demo import DemoOutput
    from ctkit.model import RobotModel
    from ctkit.progress import SampleCallback


def _robot_options(parser: argparse.ArgumentParser) -> None:
    """The options of ``load_robot`` shared by ``demo`` and ``inspect``."""
    parser.add_argument(
        "--ee-frame", default=None, help="end-effector frame (default: the main chain's tip)"
    )
    locks = parser.add_mutually_exclusive_group()
    locks.add_argument(
        "--lock",
        nargs="+",
        metavar="JOINT",
        default=None,
        help="lock exactly these joints (default: the detected gripper joints)",
    )
    locks.add_argument(
        "--no-lock", action="store_true", help="lock no joint (keep the grippers free)"
    )
    parser.add_argument(
        "--package-dir",
        dest="package_dirs",
        action="append",
        default=[],
        metavar="DIR",
        help="folder searched for package:// paths and $(find pkg) (repeatable)",
    )
    parser.add_argument(
        "--xacro-arg",
        dest="xacro_args",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an argument of a xacro file (repeatable)",
    )
    parser.add_argument(
        "--lenient",
        action="store_true",
        help="load physically inconsistent inertias with warnings (strict=False)",
    )


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's help ends with its default, except flags and options without one."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if "%(default)" in text or default is None or default is False or default == []:
            return text
        if default == argparse.SUPPRESS:
            return text
        return super()._get_help_string(action) or text


def _parser() -> argparse.ArgumentParser:
    from ctkit import __version__

    parser = argparse.ArgumentParser(
        prog="ctkit",
        description="ctkit: model-based robot-arm control on top of Pinocchio. Start with "
        "`ctkit demo`; bring your own robot with `ctkit inspect FILE`.",
        formatter_class=_HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"ctkit {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = commands.add_parser(
        "demo",
        help="computed torque on a robot: metrics, figure, saved result and HTML replay",
        description="Computed torque with a PD outer loop (ζ = 1, ωn = 10 rad/s) tracks the lab "
        "report's reference pattern on a robot, about its home and inside its joint limits. "
        "Prints the metrics and writes, into --out, the figure (demo_ROBOT.png), the saved "
        "result (demo_ROBOT.npz) and a self-contained HTML replay with the plots "
        "(demo_ROBOT.html, opens offline in any browser).",
        formatter_class=_HelpFormatter,
    )
    demo.add_argument(
        "--robot",
        default="planar2dof",
        help="a robot name (`ctkit robots` lists them) or the path of a URDF, xacro or MJCF file",
    )
    demo.add_argument("--out", default="ctkit-output", help="output folder")
    demo.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    demo.add_argument("--dt", type=float, default=1e-3, help="control period [s]")
    demo.add_argument(
        "--view",
        action="store_true",
        help="also watch the run live in a browser (meshcat on 127.0.0.1), then replay it",
    )
    demo.add_argument(
        "--wait",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="with --view: wait this long for a browser to connect before simulating",
    )
    demo.add_argument("--speed", type=float, default=1.0, help="--view replay speed [x real time]")
    demo.add_argument("--no-progress", action="store_true", help="no progress bars")
    _robot_options(demo)
    inspect = commands.add_parser(
        "inspect",
        help="what ctkit understands of a robot: tree, joints, limits, masses, end effector, "
        "locks, warnings (run this first on your own robot)",
        formatter_class=_HelpFormatter,
    )
    inspect.add_argument(
        "robot", metavar="ROBOT", help="a robot name or the path of a URDF, xacro or MJCF file"
    )
    _robot_options(inspect)
    commands.add_parser("robots", help="list the robot names load_robot accepts")
    bench = commands.add_parser(
        "bench",
        help="time the dynamics and a closed loop, ctkit vs raw Pinocchio and a C++ loop; "
        "table + JSON",
        formatter_class=_HelpFormatter,
    )
    bench.add_argument("--quick", action="store_true", help="a smoke run of a few seconds")
    bench.add_argument(
        "--robot",
        dest="robots",
        nargs="+",
        metavar="NAME",
        default=list(DEFAULT_ROBOTS),
        help="robots with nq == nv",
    )
    bench.add_argument(
        "--chains",
        nargs="*",
        type=int,
        metavar="N",
        default=list(CHAIN_SIZES),
        help="joints of the generated serial chains of the scaling curves, per call and closed "
        "loop (none: neither)",
    )
    bench.add_argument("--no-memory", action="store_true", help="skip the 60 s memory run")
    bench.add_argument(
        "--batch",
        action="store_true",
        help="also time lockstep batch simulation (µs per scenario-step against B; "
        "bench_batch.json and bench_batch.png)",
    )
    bench.add_argument(
        "--out",
        default="ctkit-output",
        help="folder for bench.json, bench_scaling.png and bench_closed_loop_scaling.png",
    )
    _identify_parser(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        if args.command == "robots":
            from ctkit.robots import list_robots, robot_spec

            for name in list_robots():
                print(f"{name:<12} {robot_spec(name).description}")
            return 0
        if args.command == "bench":
            return _bench(args)
        if args.command == "identify":
            return _identify(args)
        start = time.perf_counter()
        arm, notes = _load(args, args.robot)
        if args.command == "inspect":
            try:
                print(arm.describe(), flush=True)
            except BrokenPipeError:  # `ctkit inspect ... | head`: the reader has what it wanted
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        _print_choices(arm, notes)
        try:
            output = _view_demo(args, arm) if args.view else _demo(args, arm)
        except SimulationError as failed:
            return _report_failed_demo(args, failed)
        elapsed = time.perf_counter() - start
    except (CtkitError, _UsageError) as exc:
        print(f"ctkit: error: {exc}", file=sys.stderr)
        return 2
    from ctkit.plotting import short_description

    result = output.result
    print(f"{result.robot}: {short_description(result.controller)}")
    print(
        f"{len(result.t)} samples, dt = {result.dt:g} s, {result.duration:g} s simulated "
        f"({result.integrator}, {result.engine} loop); load, simulation, figure, result and page "
        f"took {elapsed:.2f} s"
    )
    print(output.metrics.table())
    print(f"figure: {output.figure}")
    print(f"result: {output.saved}")
    print(f"page: {output.page}" if output.page else "page: not written (the warning says why)")
    return 0


# ---------------------------------------------------------------- ctkit identify (issue 28)
def _identify_parser(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``identify`` subcommand's options."""
    identify = commands.add_parser(
        "identify",
        help="identify a robot's inertial parameters and friction from a logged run; "
        "base parameters, fit and held-out torque prediction as tables",
        description="Reads a log (CSV with a header row of column names, npz, or a ctkit "
        "result file), estimates the velocities and accelerations it lacks (zero-phase "
        "Butterworth filter and central differences), finds the base parameters, fits them "
        "by weighted least squares with viscous and Coulomb friction, and builds a physically "
        "consistent model. Prints the base parameters with their standard deviations and the "
        "torque prediction errors of the identified and the file's model.",
        formatter_class=_HelpFormatter,
    )
    identify.add_argument("log", metavar="LOG", help="the log: .csv or .npz")
    identify.add_argument(
        "--robot", required=True, help="a robot name or the path of a URDF, xacro or MJCF file"
    )
    identify.add_argument(
        "--columns",
        nargs="+",
        metavar="ROLE=NAME[,NAME...]",
        default=[],
        help="the log's column names per role t, q, tau, v, a (one name for a vector means "
        "NAME[0], NAME[1], ...; default: ctkit's names t, q, tau, v)",
    )
    identify.add_argument(
        "--validate",
        metavar="LOG2",
        default=None,
        help="a held-out log (same columns) to predict (default: the log itself, in-sample)",
    )
    identify.add_argument(
        "--cutoff",
        type=float,
        default=None,
        help="filter cutoff [Hz] (default: 20 × the measured excitation bandwidth)",
    )
    identify.add_argument(
        "--friction",
        nargs="*",
        choices=("viscous", "coulomb"),
        default=["viscous", "coulomb"],
        help="friction terms to fit",
    )
    identify.add_argument(
        "--held-torque",
        action="store_true",
        help="the torques were held over each sample period (a zero-order-hold command)",
    )
    _robot_options(identify)


def _identify(args: argparse.Namespace) -> int:
    """``ctkit identify LOG --robot FILE``: identify, then print the tables."""
    from dataclasses import replace

    from ctkit.identification.fit import identify
    from ctkit.identification.recording import read_recording

    arm, notes = _load(args, args.robot)
    for note in notes:
        print(f"warning: {note}")
    columns: dict[str, str | list[str]] | None = None
    if args.columns:
        columns = {}
        for item in args.columns:
            role, sep, names = item.partition("=")
            if not sep or not role or not names:
                raise _UsageError(f"--columns {item!r}: expected ROLE=NAME[,NAME...]")
            split = [name.strip() for name in names.split(",")]
            columns[role.strip()] = split[0] if len(split) == 1 else split
    logs = [args.log] + ([args.validate] if args.validate else [])
    recordings = [read_recording(log, columns, dof=arm.nv) for log in logs]
    if args.held_torque:
        recordings = [replace(r, held=True) for r in recordings]
    result = identify(arm, recordings[0], friction=args.friction, cutoff=args.cutoff)
    print(f"{arm.name}: identified from {args.log}")
    print(result.table())
    held_out = recordings[-1]
    print(f"\n{'held-out log ' + args.validate if args.validate else 'in-sample (no --validate)'}")
    print(result.validate(held_out, cutoff=args.cutoff).table())
    return 0


def _demo(
    args: argparse.Namespace, robot: RobotModel, callback: SampleCallback | None = None
) -> DemoOutput:
    from ctkit.demo import run_demo

    progress = False if args.no_progress else None
    return run_demo(
        robot, args.out, duration=args.duration, dt=args.dt, callback=callback, progress=progress
    )


def _load(args: argparse.Namespace, robot: str) -> tuple[RobotModel, list[str]]:
    """Load ``robot`` with the command's options; return it and the load's warnings."""
    from ctkit.exceptions import GripperLockWarning, RobotLoadWarning
    from ctkit.robots import load_robot

    xacro_args: dict[str, str] = {}
    for item in args.xacro_args:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise _UsageError(f"--xacro-arg {item!r}: expected NAME=VALUE")
        xacro_args[key] = value
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RobotLoadWarning)
        arm = load_robot(
            robot,
            ee_frame=args.ee_frame,
            locked_joints=() if args.no_lock else args.lock,
            package_dirs=args.package_dirs,
            xacro_args=xacro_args or None,
            strict=not args.lenient,
        )
    return arm, [
        str(w.message)
        for w in caught
        if issubclass(w.category, RobotLoadWarning)
        and not issubclass(w.category, GripperLockWarning)  # printed as "locked joints:"
    ]


def _print_choices(arm: RobotModel, notes: Sequence[str]) -> None:
    """Say which end effector and locked joints the demo uses, and the load's warnings."""
    described = arm.describe()
    print(f"end effector: {arm.ee_frame} ({described.ee_reason})")
    print(
        f"locked joints: {', '.join(described.locked_joints) or 'none'} ({described.lock_reason})"
    )
    for note in notes:
        print(f"warning: {note}")


def _report_failed_demo(args: argparse.Namespace, failed: SimulationError) -> int:
    """A demo whose simulation stopped: save what it computed, say where, exit with status 1."""
    reason = str(failed).split("; the result up to", 1)[0]
    print(f"ctkit: error: {reason}", file=sys.stderr)
    partial = failed.result
    if partial is None or len(partial.t) == 0:
        print("ctkit: nothing was computed, so nothing was saved", file=sys.stderr)
        return 1
    folder = Path(args.out)
    stem = f"demo_{partial.robot}_{partial.status}"
    saved = partial.save(folder / f"{stem}.npz")
    figure = folder / f"{stem}.png"
    partial.plot(figure, title=f"{partial.robot}: {partial.status} at t = {partial.t[-1]:g} s")
    print(
        f"ctkit: the run up to t = {partial.t[-1]:g} s ({len(partial.t)} samples) is saved in "
        f"{saved} (figure: {figure}); `SimulationResult.load` reads it",
        file=sys.stderr,
    )
    return 1


class _UsageError(Exception):
    """A command-line value that argparse cannot check itself."""


def _view_demo(args: argparse.Namespace, arm: RobotModel) -> DemoOutput:
    """The demo watched live: open the viewer, follow the simulation, replay it at --speed."""
    from ctkit.viewer import LiveViewer

    with LiveViewer(arm, open_browser=True) as viewer:
        print(f"viewer: {viewer.url}", flush=True)
        if args.wait > 0 and not viewer.wait_for_browser(args.wait):
            print(f"viewer: no browser connected in {args.wait:g} s; simulating", flush=True)
        output = _demo(args, arm, viewer.follow())
        viewer.replay(output.result, speed=args.speed)
        if sys.stdin is not None and sys.stdin.isatty():
            input("viewer: press Enter to stop it ")
    return output


def _bench(args: argparse.Namespace) -> int:
    from ctkit.benchmark import run_benchmark, write_outputs

    report = run_benchmark(
        args.robots,
        quick=args.quick,
        chain_sizes=args.chains,
        memory=not args.no_memory,
        echo=lambda table: print(table, end="\n\n", flush=True),
    )
    for path in write_outputs(report, args.out):
        print(f"wrote {path}")
    if args.batch:
        from ctkit.benchmark import lockstep

        out = Path(args.out)
        options = ["--json", str(out / "bench_batch.json"), "--plot", str(out / "bench_batch.png")]
        return lockstep.main(["--quick", *options] if args.quick else options)
    return 0
