"""Parameter studies at scale: sweeps of scenarios in lockstep batches, locally or on Dask.

::

    from ctkit.study import Study, grid, run_study

    study = Study("panda", grid(payload=[0, 1, 2, 3], controller=["exact CT", "nominal CT"]), 2.0)
    result = run_study(study, directory="ctkit-output/payload-study")
    result.table.to_csv("payload.csv")
    result.table.plot("payload", path="payload.png")

The loop as it runs on the bench goes into a study as into ``simulate``: ``Study(...,
sensors=ctkit.sensing.Sensors(...), delay=d, friction=...)``, or swept per scenario with
``grid(delay=[0, 1, 2], bits=[12, 14, 16])``; each scenario's noise has its own seed, derived
from the sensors' seed and its index (:func:`scenario_noise_seed`).

A directory is owned by one run at a time (a second run into it is refused with
:class:`StudyDirectoryError`), its files are written atomically and checksummed, and a rerun
resumes from the finished batches, running again any found damaged (:mod:`ctkit.study.store`).
"""

from ctkit.study.dask_backend import MissingDependencyError, SchedulerConnectionError
from ctkit.study.runner import (
    StudyDirectoryError,
    StudyError,
    StudyResult,
    StudyResumeWarning,
    run_batch,
    run_study,
)
from ctkit.study.spec import (
    DEFAULT_CONTROLLERS,
    ControllerFactory,
    ScenarioSetup,
    Study,
    exact_ct,
    nominal_ct,
    nominal_ct_pid,
    scenario_noise_seed,
)
from ctkit.study.store import StudyManifestWarning
from ctkit.study.sweep import BENCH_PARAMETERS, PARAMETERS, grid, random_sample
from ctkit.study.table import StudyTable, StudyTableError

__all__ = [
    "BENCH_PARAMETERS",
    "DEFAULT_CONTROLLERS",
    "PARAMETERS",
    "ControllerFactory",
    "MissingDependencyError",
    "ScenarioSetup",
    "SchedulerConnectionError",
    "Study",
    "StudyDirectoryError",
    "StudyError",
    "StudyManifestWarning",
    "StudyResult",
    "StudyResumeWarning",
    "StudyTable",
    "StudyTableError",
    "exact_ct",
    "grid",
    "nominal_ct",
    "nominal_ct_pid",
    "random_sample",
    "run_batch",
    "run_study",
    "scenario_noise_seed",
]
