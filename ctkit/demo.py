"""The demo: computed torque with a PD outer loop (ζ = 1, ωn = 10 rad/s) on any robot.

It tracks the lab's reference and writes its metrics, figure and saved result.

On the lab arm the reference is the lab report's q1 = 0.1 sin(πt), q2 = 0.1 cos(πt) from q(0) = 0;
on another arm it is the same pattern about the arm's home configuration: joint j follows
θ_home,j + A_j sin(πt + φ_j), φ_j alternating 0 and π/2, starting at rest at home, with
A_j = 0.1 rad, less where the joint's limits are nearer (so the reference stays inside them).
"""

from __future__ import annotations

import os
import tempfile
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ctkit import simulate
from ctkit._validation import FloatArray, require_positive
from ctkit.controllers import ComputedTorque
from ctkit.exceptions import InvalidParameterError, RobotLoadError, RobotLoadWarning
from ctkit.gains import pd_gains
from ctkit.model import RobotModel
from ctkit.result import Metrics, SimulationResult
from ctkit.robots import load_robot
from ctkit.sim.progress import SampleCallback
from ctkit.trajectory import Sinusoid


@dataclass(frozen=True)
class DemoOutput:
    """What the demo produced.

    Attributes:
        result: the simulation result.
        metrics: its metrics over the whole run.
        figure: the PNG figure's path.
        saved: the saved result's path (``.npz``).
        page: the HTML replay's path (:func:`ctkit.viewer.export_html`), or ``None`` (not
            asked for, or not written: a ``RobotLoadWarning`` says why).
    """

    result: SimulationResult
    metrics: Metrics
    figure: Path
    saved: Path
    page: Path | None = None


def check_output_folder(path: str | os.PathLike[str], name: str = "out_dir") -> Path:
    """The folder a run will write into, checked before the run: one ctkit can write into.

    ``path`` is an existing folder, or a path whose nearest existing parent is a folder; that
    folder must let ctkit create an entry (probed with a temporary folder, removed at once, so
    nothing is left behind on success or failure).

    Args:
        path: the output folder (created later, by the writers, if it does not exist).
        name: the parameter's name in the error.

    Raises:
        InvalidParameterError: ``path`` or one of its parents is a file, or the folder cannot be
            written into (read-only, no permission, no such file system).
    """
    folder = Path(path).expanduser()
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        where = "it" if existing == folder else str(existing)
        raise InvalidParameterError(name, os.fspath(path), f"{where} is a file, not a folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".ctkit-", dir=existing))
    except OSError as exc:
        raise InvalidParameterError(
            name, os.fspath(path), f"cannot write into {existing}: {exc.strerror or exc}"
        ) from None
    return folder


REFERENCE_ROOM = 0.9
"""The fraction of the room between home and the nearer limit the demo's reference may use [-]."""


def reference_amplitudes(robot: RobotModel, amplitude: float = 0.1) -> FloatArray:
    """Per-joint amplitudes of the demo's reference, sized to each joint's range [rad or m].

    A_j = min(amplitude, ρ · min(θ_home,j − l_j, u_j − θ_home,j)) with ρ =
    :data:`REFERENCE_ROOM`, so θ_home,j ± A_j stays inside the limits [l_j, u_j]; ``amplitude``
    for continuous and unbounded joints.

    Args:
        robot: the arm.
        amplitude: the largest amplitude [rad or m], >= 0.
    """
    amplitude = require_positive(amplitude, "amplitude", strict=False)
    amplitudes = np.full(robot.nv, amplitude)
    model, home = robot.model, robot.home()
    for index in range(1, model.njoints):
        joint = model.joints[index]
        if joint.nq != 1 or joint.nv != 1:
            continue
        lower = float(model.lowerPositionLimit[joint.idx_q])
        upper = float(model.upperPositionLimit[joint.idx_q])
        if not (np.isfinite(lower) and np.isfinite(upper)) or upper - lower > 1e10:
            continue
        room = min(home[joint.idx_q] - lower, upper - home[joint.idx_q])
        amplitudes[joint.idx_v] = min(amplitude, REFERENCE_ROOM * max(room, 0.0))
    return amplitudes


def lab_reference(robot: RobotModel, amplitude: float = 0.1, omega: float = np.pi) -> Sinusoid:
    """The lab report's reference pattern about ``robot``'s home configuration.

    θ_d,j(t) = θ_home,j + A_j · sin(omega t + φ_j), with φ_j = 0 for even j and π/2 for odd
    j (so the lab arm gets q1 = 0.1 sin(πt), q2 = 0.1 cos(πt)), and A_j =
    :func:`reference_amplitudes` (``amplitude``, less where a joint's limits are nearer), so
    the reference stays inside the joint limits.

    Args:
        robot: the arm.
        amplitude: the largest amplitude [rad or m].
        omega: the angular frequency [rad/s].
    """
    offset = robot.difference(robot.neutral(), robot.home())
    phase = np.where(np.arange(robot.nv) % 2 == 0, 0.0, np.pi / 2)
    return Sinusoid(reference_amplitudes(robot, amplitude), omega, phase=phase, offset=offset)


def run_demo(
    robot: str | os.PathLike[str] | RobotModel = "planar2dof",
    out_dir: str | os.PathLike[str] = "ctkit-output",
    *,
    duration: float = 10.0,
    dt: float = 1e-3,
    omega_n: float = 10.0,
    zeta: float = 1.0,
    page: bool = True,
    callback: SampleCallback | None = None,
    progress: bool | None = None,
    ee_frame: str | None = None,
    locked_joints: Sequence[str] | None = None,
    lock_grippers: bool = True,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    xacro_args: Mapping[str, object] | None = None,
) -> DemoOutput:
    """Run computed torque with a PD outer loop on ``robot``; write its figure, result and page.

    Args:
        robot: a robot name, a URDF path, or a loaded robot.
        out_dir: the output folder (created if needed).
        duration: simulated time [s].
        dt: control period [s].
        omega_n: natural frequency of the error dynamics [rad/s].
        zeta: damping ratio of the error dynamics.
        page: also write the HTML replay (``demo_<robot>.html``, next to the figure).
        callback: passed to :func:`ctkit.simulate` (called once per sample).
        progress: progress bars for the simulation and the page; ``None``: on a terminal.
        ee_frame: passed to :func:`ctkit.load_robot` (for a name or a path).
        locked_joints: passed to :func:`ctkit.load_robot`.
        lock_grippers: passed to :func:`ctkit.load_robot`.
        package_dirs: passed to :func:`ctkit.load_robot`.
        xacro_args: passed to :func:`ctkit.load_robot`.

    Raises:
        InvalidParameterError: ``out_dir`` is not a folder ctkit can write into, or ``duration``
            is not > 0 (both checked before the robot loads).
    """
    folder = check_output_folder(out_dir)
    duration = require_positive(duration, "duration")
    arm = (
        robot
        if isinstance(robot, RobotModel)
        else load_robot(
            robot,
            ee_frame=ee_frame,
            locked_joints=locked_joints,
            lock_grippers=lock_grippers,
            package_dirs=package_dirs,
            xacro_args=xacro_args,
        )
    )
    gains = pd_gains(omega_n, zeta, dof=arm.nv)
    controller = ComputedTorque(arm, gains.kp, gains.kd)
    result = simulate(
        arm,
        controller,
        lab_reference(arm),
        duration,
        dt=dt,
        q0=arm.home(),
        callback=callback,
        progress=progress,
    )
    stem = f"demo_{arm.name}"
    title = f"{arm.name}: computed torque, PD outer loop, ζ = {zeta:g}, ωn = {omega_n:g} rad/s"
    figure = folder / f"{stem}.png"
    result.plot(figure, title=title)
    saved = result.save(folder / f"{stem}.npz")
    html = None
    if page:
        from ctkit.viewer import export_html

        try:
            html = export_html(result, folder / f"{stem}.html", title=title, progress=progress).path
        except RobotLoadError as exc:  # (a mesh the page needs): the run and its files stand
            warnings.warn(
                f"{arm.name}: the HTML replay was not written: {exc}",
                RobotLoadWarning,
                stacklevel=2,
            )
    return DemoOutput(result, result.metrics(), figure, saved, html)
