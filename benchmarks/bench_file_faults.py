"""Fault injection on result files: SIGKILL during ``save``, then save again; count temporaries.

Usage::

    python benchmarks/bench_file_faults.py [--quick] [--rounds R] [--writers W] [--samples N]
                                           [--seed S] [--json PATH]

Each round starts W fresh interpreters that save one result (N samples of a 6-joint arm, a few
megabytes as ``.npz``) over and over to the same target, and sends each a SIGKILL at a random
instant, most of them in the middle of a save. After each round the target must load whole
(:meth:`ctkit.SimulationResult.load`, checksummed), and the temporaries (``.run.npz.*.part``)
left in the directory are counted. After the last round one more save, from this process,
writes the target again; the temporaries are counted before and after it.

A killed writer's temporary stays until the next write to that target: each round's writers
remove the earlier rounds' (their writers are dead), and the final save removes the last round's,
so ``temporaries_after`` must be 0 and ``target_whole`` must equal ``rounds`` (ctkit 0.x kept
every one: 39 files, 73 MB after 40 kills in the probe that found it).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

TARGET = "run.npz"
SUFFIX = ".part"


def make_result(samples: int) -> Any:
    """A result of ``samples`` samples of random data, 6 joints (no simulation needed)."""
    import numpy as np

    from ctkit import SimulationResult

    rng = np.random.default_rng(15)

    def block() -> Any:
        return rng.normal(size=(samples, 6))

    return SimulationResult(
        t=np.arange(samples, dtype=np.float64) * np.float64(1e-3),
        q=block(),
        v=block(),
        tau=block(),
        tau_cmd=block(),
        q_ref=block(),
        v_ref=block(),
        a_ref=block(),
        error=block(),
        disturbance=block(),
        signals={},
        dt=1e-3,
        joint_names=[f"j{i}" for i in range(6)],
        robot="bench",
        controller="none",
        integrator="rk4",
    )


def run_child(directory: Path, samples: int) -> int:
    """Save the result to ``directory/run.npz`` until killed (a fresh interpreter)."""
    result = make_result(samples)
    print("ready", flush=True)
    while True:
        result.save(directory / TARGET)


@dataclass
class Counts:
    """What the fault injection did and saw."""

    rounds: int = 0
    kills: int = 0
    killed_mid_save: int = 0
    target_whole: int = 0
    temporaries_before: int = 0
    bytes_before: int = 0
    temporaries_after: int = 0
    bytes_after: int = 0
    save_seconds: float = 0.0
    failures: list[str] = field(default_factory=list)


def temporaries(directory: Path) -> list[Path]:
    return sorted(p for p in directory.iterdir() if p.name.endswith(SUFFIX))


def _start(directory: Path, samples: int) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, __file__, "--child", str(directory), str(samples)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )


def inject(rounds: int, writers: int, samples: int, seed: int, work: Path) -> Counts:
    """``rounds`` rounds of ``writers`` killed savers, then one more save; the counts."""
    from ctkit import SimulationResult

    rng = random.Random(seed)
    counts = Counts()
    result = make_result(samples)
    started = time.perf_counter()
    result.save(work / TARGET)
    counts.save_seconds = time.perf_counter() - started
    for _ in range(rounds):
        counts.rounds += 1
        children = [_start(work, samples) for _ in range(writers)]
        for child in children:
            assert child.stdout is not None
            if child.stdout.readline().strip() != "ready":
                counts.failures.append(f"a writer did not start: {child.communicate()[1][-2000:]}")
        for child in rng.sample(children, len(children)):
            time.sleep(rng.uniform(0.3, 1.7) * counts.save_seconds)
            child.send_signal(signal.SIGKILL)
            child.wait(timeout=60)
            counts.kills += 1
            if any(f".{child.pid}." in p.name for p in temporaries(work)):
                counts.killed_mid_save += 1
        for child in children:
            child.communicate(timeout=60)
        try:
            SimulationResult.load(work / TARGET)
        except Exception as exc:  # the finding this benchmark would report
            counts.failures.append(f"round {counts.rounds}: the target does not load: {exc}")
        else:
            counts.target_whole += 1
    left = temporaries(work)
    counts.temporaries_before = len(left)
    counts.bytes_before = sum(p.stat().st_size for p in left)
    result.save(work / TARGET)
    left = temporaries(work)
    counts.temporaries_after = len(left)
    counts.bytes_after = sum(p.stat().st_size for p in left)
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 round of 2 writers, small files")
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--writers", type=int, default=4, help="killed writers per round")
    parser.add_argument("--samples", type=int, default=20_000, help="samples of the result")
    parser.add_argument("--seed", type=int, default=15)
    parser.add_argument("--json", type=Path, help="also write the counts here")
    parser.add_argument("--child", nargs=2, metavar=("DIR", "SAMPLES"), help=argparse.SUPPRESS)
    options = parser.parse_args(argv)
    if options.child:
        return run_child(Path(options.child[0]), int(options.child[1]))
    rounds, writers, samples = (
        (1, 2, 5_000) if options.quick else (options.rounds, options.writers, options.samples)
    )
    work = Path(tempfile.mkdtemp(prefix="ctkit-file-faults-"))
    try:
        counts = inject(rounds, writers, samples, options.seed, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    summary = asdict(counts)
    failures = summary.pop("failures")
    print(
        " ".join(
            f"{key}={value:.3g}" if isinstance(value, float) else f"{key}={value}"
            for key, value in summary.items()
        )
    )
    for failure in failures:
        print("FAILURE:", failure)
    if options.json is not None:
        options.json.write_text(json.dumps(asdict(counts), indent=1))
    whole = counts.target_whole == counts.rounds
    return 0 if whole and counts.temporaries_after == 0 and not failures else 1


if __name__ == "__main__":
    raise SystemExit(main())
