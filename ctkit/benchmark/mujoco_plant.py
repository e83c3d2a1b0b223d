"""The MuJoCo plant's step cost next to ctkit's plant step, and the loop's overhead around MuJoCo.

On one robot (the Panda in ``ctkit bench``), RK4 at h = dt = 1 ms, interleaved
(:func:`~ctkit.benchmark.timing.interleave`), per control step [µs]:

* ctkit's plant step (the Python stepper of :func:`~ctkit.sim.steppers.make_stepper`, RK4);
* the MuJoCo plant's step (:meth:`ctkit.mujoco.plant.MujocoRun.stepper`: write q, q̇, τ, one
  ``mj_step``, read q, q̇);
* the bare ``mj_step`` on the same ``MjData``;
* ``simulate(MujocoPlant, ComputedTorque, ...)`` per step (ctkit's Python loop around MuJoCo) and
  the bare loop it does (``qfrc_applied = compute(...)``; ``mj_step``) per step; their ratio is
  the loop's overhead around MuJoCo's step and the controller (the issue's target: < 1.5); and
  the bare loop logging what ``simulate`` logs (the state, the torque, the controller's
  signals), whose ratio leaves ctkit's checks and the stepper's own work.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ctkit.benchmark.timing import Settings, Stats, interleave
from ctkit.controllers import ComputedTorque
from ctkit.model import RobotModel
from ctkit.sim.plant import Plant
from ctkit.sim.serial import simulate
from ctkit.sim.steppers import make_stepper
from ctkit.trajectory import JointSample, Sinusoid

__all__ = ["MujocoPlantTiming", "bench_mujoco_plant", "mujoco_table"]


@dataclass(frozen=True)
class MujocoPlantTiming:
    """The step costs of one robot [µs per control step] (see the module).

    Attributes:
        robot: the robot's name.
        ctkit_step: ctkit's plant step.
        mujoco_step: the MuJoCo plant's step.
        bare_mj_step: ``mj_step`` alone.
        loop: ctkit's loop around MuJoCo, per step.
        bare_loop: the bare loop (controller + ``mj_step``), per step.
        logged_loop: the bare loop logging what ``simulate`` logs (state, torque, the
            controller's signals), per step.
        overhead: ``loop / bare_loop``, the median over the rounds of their ratio.
        logged_overhead: ``loop / logged_loop``.
    """

    robot: str
    ctkit_step: Stats
    mujoco_step: Stats
    bare_mj_step: Stats
    loop: Stats
    bare_loop: Stats
    logged_loop: Stats
    overhead: float
    logged_overhead: float


def bench_mujoco_plant(robot: RobotModel, settings: Settings) -> MujocoPlantTiming:
    """Time the steps and loops of the module on ``robot`` (RK4, h = dt = 1 ms)."""
    import mujoco  # type: ignore[import-untyped]

    from ctkit.mujoco.plant import MujocoPlant, MujocoRun

    dt = 1e-3
    plant = MujocoPlant(robot, integrator="RK4", timestep=dt)
    q = robot.home() + 0.1
    v = np.full(robot.nv, 0.1)
    tau = np.asarray(robot.gravity(q))
    x = np.zeros(0)
    ours = make_stepper(Plant.of(robot), "rk4", dt, 1)
    run = MujocoRun(plant, 2, q, v)
    theirs = run.stepper(dt, 1)
    m, d = plant.mj_model, run.data
    d.qpos[plant.qpos_index] = q
    steps = interleave(
        [
            functools.partial(ours, 0.0, q, v, x, tau),
            functools.partial(theirs, 0.0, q, v, x, tau),
            functools.partial(mujoco.mj_step, m, d),
        ],
        warmup=settings.warmup,
        batch_ns=settings.batch_ns,
        repeats=settings.repeats,
    )
    duration = max(settings.duration, 0.05)
    count = round(duration / dt) + 1
    reference = Sinusoid(0.2, 2.0, offset=robot.home())

    def loop() -> None:
        simulate(plant, ComputedTorque(robot, 100.0, 20.0), reference, duration, progress=False)

    sample = reference.sample(np.arange(count) * dt)
    bare_data = mujoco.MjData(m)
    qi, di = plant.qpos_index, plant.dof_index

    def bare() -> None:
        law = ComputedTorque(robot, 100.0, 20.0)
        mujoco.mj_resetData(m, bare_data)
        bare_data.qpos[qi] = sample.q[0]
        law.reset(0.0, sample.q[0].copy(), np.zeros(robot.nv))
        applied, qpos, qvel = bare_data.qfrc_applied, bare_data.qpos, bare_data.qvel
        for k in range(count):
            ref = JointSample(sample.q[k], sample.v[k], sample.a[k])
            applied[di] = law.compute(k * dt, qpos[qi], qvel[di], ref)
            mujoco.mj_step(m, bare_data)

    def logged() -> None:  # the bare loop, logging what simulate logs (state, torque, signals)
        law = ComputedTorque(robot, 100.0, 20.0)
        mujoco.mj_resetData(m, bare_data)
        bare_data.qpos[qi] = sample.q[0]
        law.reset(0.0, sample.q[0].copy(), np.zeros(robot.nv))
        applied, qpos, qvel = bare_data.qfrc_applied, bare_data.qpos, bare_data.qvel
        state = np.empty((count, robot.nq + robot.nv))
        torque = np.empty((count, robot.nv))
        logs = {name: np.empty((count, robot.nv)) for name in law.signal_names}
        for k in range(count):
            state[k, : robot.nq] = qpos[qi]
            state[k, robot.nq :] = qvel[di]
            ref = JointSample(sample.q[k], sample.v[k], sample.a[k])
            torque[k] = applied[di] = law.compute(k * dt, qpos[qi], qvel[di], ref)
            values = law.signals()
            for name, log in logs.items():
                log[k] = values[name]
            mujoco.mj_step(m, bare_data)

    loops = interleave(
        [loop, bare, logged],
        warmup=2,
        batch_ns=settings.batch_ns,
        repeats=max(3, settings.loop_repeats // 4),
        units=count,
    )
    return MujocoPlantTiming(
        robot.name,
        steps.stats[0],
        steps.stats[1],
        steps.stats[2],
        loops.stats[0],
        loops.stats[1],
        loops.stats[2],
        loops.ratio(0, 1),
        loops.ratio(0, 2),
    )


def mujoco_table(timing: MujocoPlantTiming) -> str:
    """The timing as a text table."""
    rows = [
        ("ctkit plant step (Python RK4)", timing.ctkit_step),
        ("MuJoCo plant step (write, mj_step, read)", timing.mujoco_step),
        ("bare mj_step (RK4)", timing.bare_mj_step),
        ("simulate(MujocoPlant, CT) per step", timing.loop),
        ("bare loop (CT compute + mj_step) per step", timing.bare_loop),
        ("bare loop logging state, torque, signals", timing.logged_loop),
    ]
    lines = [
        f"MuJoCo plant on {timing.robot} (RK4, h = dt = 1 ms; median per step [µs], IQR)",
        *(f"  {name:<44} {s.median_us:9.2f}  ({s.iqr_us:.2f})" for name, s in rows),
        f"  ctkit's loop over the bare loop: {timing.overhead:.2f}× (target < 1.5×); over the "
        f"bare loop that logs as it does: {timing.logged_overhead:.2f}×",
    ]
    return "\n".join(lines)
