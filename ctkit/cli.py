"""The ``ctkit`` command line: ``ctkit demo``, ``ctkit robots`` and ``ctkit bench``."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ctkit.benchmark.run import CHAIN_SIZES, DEFAULT_ROBOTS
from ctkit.exceptions import CtkitError

if TYPE_CHECKING:
    from ctkit.demo import DemoOutput
    from ctkit.model import RobotModel
    from ctkit.progress import SampleCallback


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ctkit", description="Model-based robot-arm control.")
    commands = parser.add_subparsers(dest="command", required=True)
    demo = commands.add_parser(
        "demo", help="computed torque (PD, ζ = 1, ωn = 10) on a robot; metrics, figure, result"
    )
    demo.add_argument("--robot", default="planar2dof", help="robot name or URDF path")
    demo.add_argument("--out", default="ctkit-output", help="output folder [%(default)s]")
    demo.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    demo.add_argument("--dt", type=float, default=1e-3, help="control period [s]")
    demo.add_argument(
        "--view",
        action="store_true",
        help="watch the run live in a browser (meshcat on 127.0.0.1), then replay it",
    )
    demo.add_argument("--speed", type=float, default=1.0, help="--view replay speed [x real time]")
    demo.add_argument("--no-progress", action="store_true", help="no progress bars")
    commands.add_parser("robots", help="list the robot names load_robot accepts")
    bench = commands.add_parser(
        "bench", help="time the dynamics and a closed loop, ctkit vs raw Pinocchio; table + JSON"
    )
    bench.add_argument("--quick", action="store_true", help="a smoke run of a few seconds")
    bench.add_argument(
        "--robot",
        dest="robots",
        nargs="+",
        metavar="NAME",
        default=list(DEFAULT_ROBOTS),
        help=f"robots with nq == nv (default: {' '.join(DEFAULT_ROBOTS)})",
    )
    bench.add_argument(
        "--chains",
        nargs="*",
        type=int,
        metavar="N",
        default=list(CHAIN_SIZES),
        help="joints of the generated serial chains of the scaling curve (default: "
        f"{' '.join(map(str, CHAIN_SIZES))}; none for no scaling section)",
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
        help="folder for bench.json and bench_scaling.png [%(default)s]",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "robots":
            from ctkit.robots import list_robots, robot_spec

            for name in list_robots():
                print(f"{name:<12} {robot_spec(name).description}")
            return 0
        if args.command == "bench":
            return _bench(args)
        start = time.perf_counter()
        output = _view_demo(args) if args.view else _demo(args, args.robot)
        elapsed = time.perf_counter() - start
    except CtkitError as exc:
        print(f"ctkit: error: {exc}", file=sys.stderr)
        return 2
    result = output.result
    print(f"{result.robot}: {result.controller}")
    print(
        f"{len(result.t)} samples, dt = {result.dt:g} s, {result.duration:g} s simulated "
        f"({result.integrator}); load, simulation, figure, result and page took {elapsed:.2f} s"
    )
    print(output.metrics.table())
    print(f"figure: {output.figure}")
    print(f"result: {output.saved}")
    print(f"page: {output.page}")
    return 0


def _demo(
    args: argparse.Namespace, robot: str | RobotModel, callback: SampleCallback | None = None
) -> DemoOutput:
    from ctkit.demo import run_demo

    progress = False if args.no_progress else None
    return run_demo(
        robot, args.out, duration=args.duration, dt=args.dt, callback=callback, progress=progress
    )


def _view_demo(args: argparse.Namespace) -> DemoOutput:
    """The demo watched live: open the viewer, follow the simulation, replay it at --speed."""
    from ctkit.robots import load_robot
    from ctkit.viewer import LiveViewer

    arm = load_robot(args.robot)
    with LiveViewer(arm, open_browser=True) as viewer:
        print(f"viewer: {viewer.url}", flush=True)
        if not viewer.wait_for_browser(30.0):
            print("viewer: no browser connected in 30 s; open the address above", flush=True)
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
        from ctkit.benchmark import batch

        out = Path(args.out)
        options = ["--json", str(out / "bench_batch.json"), "--plot", str(out / "bench_batch.png")]
        return batch.main(["--quick", *options] if args.quick else options)
    return 0
