"""Fault injection on study directories: SIGKILLed runs, a second study interleaved, races.

Usage::

    python benchmarks/bench_study_faults.py [--quick] [--rounds R] [--trials T] [--races N]
                                            [--seed S] [--json PATH]

Two short lab-arm studies (``planar2dof``, 12 scenarios in batches of one) that differ only in
their duration, so in their fingerprint: A (0.1 s) and B (0.06 s). Each is first run once,
uninterrupted, for its reference table (the SHA-256 of its CSV text).

**Kills.** Each round starts from an empty directory and runs T trials into it: a trial starts
study A (or B, one time in four) in a fresh interpreter — and, one time in three, the other study
at the same moment — then sends SIGKILL to the first at a random instant (before, during or after
its batches) and lets the second finish. The round ends with a run of A and then of B to
completion. Every run that completes must return its study's reference table byte for byte (else
it is counted as a *mix*); every other run must be killed or refused with
``StudyDirectoryError`` (else it is an *unexpected* failure); and at the end of each round exactly
one of the two studies owns the directory.

**Races.** N times, two interpreters are released at the same instant into one empty directory:
two different studies (never both accepted), and the same study twice (both accepted only one
after the other, the second loading every batch).

The counts (kills, trials, mixes, unexpected, refused, resumes reported) are printed; mixes and
unexpected failures must be 0.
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

DURATIONS = {"A": 0.1, "B": 0.06}  # [s]: two studies, two fingerprints
RACE_DURATION = 0.4  # [s]: long enough for two racing runs to overlap
REFUSED = 3  # exit status of a run refused with StudyDirectoryError
OTHER_CTKIT_ERROR = 4


def make_study(duration: float) -> Any:
    """The study: 6 payloads x 2 controllers on the lab arm, one scenario per batch."""
    from ctkit.study import Study, grid

    return Study(
        "planar2dof",
        grid(payload=[0.0, 0.4, 0.8, 1.2, 1.6, 2.0], controller=["exact CT", "nominal CT"]),
        duration,
        initial_error=0.05,
        batch_size=1,
    )


def run_child(duration: float, directory: Path, start_at: float | None) -> int:
    """The body of one run (a fresh interpreter): print what it returned, exit with its outcome."""
    import hashlib

    from ctkit.exceptions import CtkitError
    from ctkit.study import StudyDirectoryError, run_study

    study = make_study(duration)
    if start_at is not None:
        time.sleep(max(0.0, start_at - time.time()))
    started = time.time()
    try:
        result = run_study(study, directory=directory, progress=False, threads=1)
    except StudyDirectoryError as exc:
        print(json.dumps({"refused": str(exc)}))
        return REFUSED
    except CtkitError as exc:
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}))
        return OTHER_CTKIT_ERROR
    print(
        json.dumps(
            {
                "sha256": hashlib.sha256(_csv_bytes(result.table, directory)).hexdigest(),
                "loaded": result.batches_loaded,
                "run": result.batches_run,
                "rerun": len(getattr(result, "batches_rerun", {})),
                "start": started,
                "end": time.time(),
            }
        )
    )
    return 0


def _csv_bytes(table: Any, directory: Path) -> bytes:
    """The table's CSV bytes (through a file with a ctkit older than ``to_csv_text``)."""
    if hasattr(table, "to_csv_text"):
        return str(table.to_csv_text()).encode()
    path = directory.parent / f"{directory.name}.{os.getpid()}.table.csv"
    table.to_csv(path)
    data = path.read_bytes()
    path.unlink()
    return data


def _start(name: str, directory: Path, start_at: float | None = None) -> subprocess.Popen[str]:
    command = [sys.executable, __file__, "--child", str(DURATIONS.get(name, name)), str(directory)]
    if start_at is not None:
        command += ["--start-at", repr(start_at)]
    return subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )


@dataclass
class Counts:
    """What the fault injection did and saw."""

    rounds: int = 0
    trials: int = 0
    runs: int = 0
    kills: int = 0
    completed: int = 0
    refused: int = 0
    resumes_reported: int = 0
    mixes: int = 0
    unexpected: int = 0
    races: int = 0
    race_both_accepted: int = 0
    failures: list[str] = field(default_factory=list)


def _outcome(
    process: subprocess.Popen[str], name: str, references: dict[str, str], counts: Counts
) -> dict[str, Any] | None:
    """Wait for a run and count its outcome; its report when it completed."""
    out, err = process.communicate(timeout=120)
    counts.runs += 1
    if process.returncode == -signal.SIGKILL:
        return None
    report = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
    if process.returncode == REFUSED:
        counts.refused += 1
        return None
    if process.returncode != 0:
        counts.unexpected += 1
        counts.failures.append(f"study {name}: exit {process.returncode}: {report} {err[-2000:]}")
        return None
    counts.completed += 1
    if "StudyResumeWarning" in err:
        counts.resumes_reported += 1
    if report["sha256"] != references[name]:
        counts.mixes += 1
        counts.failures.append(f"study {name} returned another table: {report}")
    return report


def references(work: Path) -> tuple[dict[str, str], float]:
    """Each study's uninterrupted table's SHA-256, and the longest run's wall time [s]."""
    found, longest = {}, 0.0
    for name in DURATIONS:
        started = time.perf_counter()
        process = _start(name, work / f"reference-{name}")
        out, err = process.communicate(timeout=120)
        longest = max(longest, time.perf_counter() - started)
        if process.returncode != 0:
            raise RuntimeError(f"the reference run of study {name} failed:\n{err}")
        found[name] = json.loads(out.strip().splitlines()[-1])["sha256"]
    return found, longest


def inject(rounds: int, trials: int, seed: int, work: Path, counts: Counts) -> Counts:
    """The kills: ``rounds`` directories, ``trials`` killed (or interleaved) runs into each."""
    rng = random.Random(seed)
    tables, wall = references(work)
    for round_index in range(rounds):
        directory = work / f"round-{round_index}"
        counts.rounds += 1
        for _ in range(trials):
            counts.trials += 1
            first = "B" if rng.random() < 0.25 else "A"
            second = "A" if first == "B" else "B"
            processes = [(first, _start(first, directory))]
            if rng.random() < 1 / 3:
                processes.append((second, _start(second, directory)))
            time.sleep(rng.uniform(0.3, 1.1) * wall)
            if processes[0][1].poll() is None:
                processes[0][1].send_signal(signal.SIGKILL)
                counts.kills += 1
            for name, process in processes:
                _outcome(process, name, tables, counts)
        owners = [name for name in "AB" if _outcome(_start(name, directory), name, tables, counts)]
        if len(owners) != 1:
            counts.unexpected += 1
            counts.failures.append(f"round {round_index}: studies {owners} completed at the end")
        shutil.rmtree(directory, ignore_errors=True)
    return counts


def race(times: int, work: Path, counts: Counts) -> Counts:
    """Two runs released at one instant into one empty directory, ``times`` times each way."""
    for index in range(times):
        pairs: list[tuple[str, str]] = [("A", "B"), ("A", "A")]
        for pair in pairs:
            counts.races += 1
            directory = work / f"race-{index}-{''.join(pair)}"
            start_at = time.time() + 1.0  # both interpreters are ready by then
            duration = str(RACE_DURATION)
            names = [duration if name == "A" else str(RACE_DURATION / 2) for name in pair]
            processes = [_start(name, directory, start_at) for name in names]
            reports = []
            for process in processes:
                out, err = process.communicate(timeout=120)
                counts.runs += 1
                if process.returncode == REFUSED:
                    counts.refused += 1
                elif process.returncode == 0:
                    counts.completed += 1
                    reports.append(json.loads(out.strip().splitlines()[-1]))
                else:
                    counts.unexpected += 1
                    counts.failures.append(f"race {pair}: exit {process.returncode}: {err[-2000:]}")
            if len(reports) == 2:
                counts.race_both_accepted += 1
                first, second = sorted(reports, key=lambda report: report["start"])
                sequential = first["end"] <= second["start"] and second["run"] == 0
                if pair[0] != pair[1] or not sequential:
                    counts.mixes += 1
                    counts.failures.append(f"race {pair}: both accepted: {reports}")
            shutil.rmtree(directory, ignore_errors=True)
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 round of 6 trials, 1 race")
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--trials", type=int, default=10, help="per round")
    parser.add_argument("--races", type=int, default=5)
    parser.add_argument("--seed", type=int, default=15)
    parser.add_argument("--json", type=Path, help="also write the counts here")
    parser.add_argument("--child", nargs=2, metavar=("DURATION", "DIR"), help=argparse.SUPPRESS)
    parser.add_argument("--start-at", type=float, help=argparse.SUPPRESS)
    options = parser.parse_args(argv)
    if options.child:
        duration, directory = options.child
        return run_child(float(duration), Path(directory), options.start_at)
    rounds, trials, races = (
        (1, 6, 1) if options.quick else (options.rounds, options.trials, options.races)
    )
    counts = Counts()
    work = Path(tempfile.mkdtemp(prefix="ctkit-study-faults-"))
    try:
        inject(rounds, trials, options.seed, work, counts)
        race(races, work, counts)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    summary = asdict(counts)
    failures = summary.pop("failures")
    print(" ".join(f"{key}={value}" for key, value in summary.items()))
    for failure in failures:
        print("FAILURE:", failure)
    if options.json is not None:
        options.json.write_text(json.dumps(asdict(counts), indent=1))
    return 0 if counts.mixes == 0 and counts.unexpected == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
