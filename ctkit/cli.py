"""The ``ctkit`` command line: ``demo``, ``inspect``, ``robots``, ``bench`` and ``identify``."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from ctkit.benchmark.run import CHAIN_SIZES, DEFAULT_ROBOTS
from ctkit.exceptions import CtkitError, InvalidParameterError, RobotLoadError, SimulationError

if TYPE_CHECKING:
    from ctkit.demo import DemoOutput
    from ctkit.model import RobotModel
    from ctkit.sim.progress import SampleCallback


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
        "--chain",
        default=None,
        metavar="NAME",
        help="for a file with several arms, the chain to drive (its first own joint, as "
        "`ctkit inspect` lists them); the other chains' joints are locked",
    )
    parser.add_argument(
        "--lenient",
        action="store_true",
        help="load physically inconsistent inertias with warnings (strict=False)",
    )


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors print its (sub)command's usage, then return status 2.

    ``error`` raises :class:`_UsageError`, which :func:`main` prints as ``ctkit: error: ...``
    and turns into exit status 2, like every other command-line error of ctkit. The
    subcommands' parsers are of this class too (argparse builds them with the parent's).
    """

    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        raise _UsageError(message)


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

    parser = _Parser(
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
    demo.add_argument(
        "--duration", type=_duration, default=10.0, help="simulated time [s], at least --dt"
    )
    demo.add_argument("--dt", type=_positive, default=1e-3, help="control period [s]")
    demo.add_argument(
        "--view",
        action="store_true",
        help="also watch the run live in a browser (meshcat on 127.0.0.1), then replay it",
    )
    demo.add_argument(
        "--wait",
        type=_non_negative,
        default=0.0,
        metavar="SECONDS",
        help="with --view: wait this long for a browser to connect before simulating",
    )
    demo.add_argument(
        "--speed", type=_positive, default=1.0, help="--view replay speed [x real time]"
    )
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
        "bench_batch.json and bench_batch.png) and the batch of every family at B = 256 against "
        "its law's floor (bench_family_batch.json)",
    )
    bench.add_argument(
        "--gallery",
        action="store_true",
        help="also run the gallery's examples (quick) and report which of their runs take the "
        "compiled kernel (bench_gallery.json)",
    )
    bench.add_argument(
        "--out",
        default="ctkit-output",
        help="folder for bench.json, bench_scaling.png and bench_closed_loop_scaling.png",
    )
    _identify_parser(commands)
    for command in commands.choices.values():  # errors print the usage of their own command
        command.set_defaults(command_parser=command)
    return parser


def _duration(text: str) -> float:
    """``--duration``: a finite number of seconds > 0 (a run has at least 2 samples)."""
    value = _number(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(
            f"must be > 0 [s], got {text}: a run has at least 2 samples, t = 0 and t = --dt"
        )
    return value


def _positive(text: str) -> float:
    """An option's value as a finite float > 0 (argparse's ``type``: a bad one is a usage error)."""
    value = _number(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _non_negative(text: str) -> float:
    """An option's value as a finite float >= 0."""
    value = _number(text)
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    return value


def _parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    """Parse and check the command line before any work.

    An error (:class:`_UsageError`, status 2) is reported as argparse reports one (``usage`` and
    ``error:`` on stderr), with the usage of the command it belongs to: an unknown option after
    ``demo`` is ``demo``'s. The values argparse cannot check alone are checked here, before
    anything loads: the output folder first (a file, or a folder ctkit cannot write into), then
    ``--dt`` against ``--duration`` (a run needs at least 2 samples), then a robot path that is
    not a robot file.
    """
    args, unknown = parser.parse_known_args(argv)
    command: argparse.ArgumentParser | None = getattr(args, "command_parser", None)
    if unknown:
        before = args.command is None or argv.index(unknown[0]) < argv.index(args.command)
        owner = parser if before or command is None else command
        owner.error(f"unrecognized arguments: {' '.join(unknown)}")
    if command is None:
        return args
    if getattr(args, "out", None) is not None:
        from ctkit.demo import check_output_folder

        try:
            check_output_folder(args.out, "--out")
        except InvalidParameterError as exc:
            command.error(f"argument --out: {args.out}: {exc.requirement}")
    if args.command == "demo" and args.dt > args.duration:
        command.error(
            f"argument --dt: the control period ({args.dt:g} s) is longer than --duration "
            f"({args.duration:g} s): the run would be its first sample only, and it needs at "
            "least 2 (t = 0 and t = --dt); shorten --dt or lengthen --duration"
        )
    if args.command in ("demo", "inspect"):
        _check_robot_file(command, "--robot" if args.command == "demo" else "ROBOT", args.robot)
    return args


def _check_robot_file(command: argparse.ArgumentParser, option: str, robot: str) -> None:
    """Refuse an existing path that is not a robot file (a folder, a README) as a usage error.

    A registered name, or a path that does not exist, is left to ``load_robot`` (whose error
    lists the names).
    """
    from ctkit.formats import detect_format
    from ctkit.robots import list_robots

    path = Path(robot).expanduser()
    if robot in list_robots() or not path.exists():
        return
    if path.is_dir():
        command.error(
            f"argument {option}: {robot} is a folder, not a robot file: give a URDF, xacro or "
            "MJCF file, or a robot name (`ctkit robots` lists them)"
        )
    try:
        detect_format(path)
    except RobotLoadError as exc:
        command.error(f"argument {option}: {robot} is not a robot file: {exc.reason}")
    except OSError as exc:
        command.error(f"argument {option}: cannot read {robot}: {exc.strerror or exc}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = _parser()
    try:
        args = _parse(parser, sys.argv[1:] if argv is None else list(argv))
    except _UsageError as exc:
        print(f"ctkit: error: {exc}", file=sys.stderr)
        return 2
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
def _identify_parser(commands: argparse._SubParsersAction[_Parser]) -> None:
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
            chain=args.chain,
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
    out, quick = Path(args.out), ["--quick"] if args.quick else []
    status = 0
    if args.batch:
        from ctkit.benchmark import family_batch, lockstep

        options = ["--json", str(out / "bench_batch.json"), "--plot", str(out / "bench_batch.png")]
        status = lockstep.main([*quick, *options])
        print()
        status = status or family_batch.main(
            [*quick, "--json", str(out / "bench_family_batch.json")]
        )
    if args.gallery:
        from ctkit.benchmark import gallery

        print()
        status = status or gallery.main(["--json", str(out / "bench_gallery.json")])
    return status
