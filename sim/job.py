"""One run of the simulated experiment: both robots in one world, both logs written."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "STOP_POLL_TICKS",
    "Job",
    "JobResult",
    "ProgressFn",
    "RunsInterruptedError",
    "base_pose_in",
    "plate_duration",
    "run_job",
    "session_duration",
]

#: A running session checks the shared stop event every this many servo ticks (0.1 s).
STOP_POLL_TICKS = 50


class RunsInterruptedError(Exception):
    """The runs were interrupted (SIGINT: ``exit_code`` 130, SIGTERM: 143)."""

    def __init__(self, exit_code: int = 130) -> None:
        super().__init__("interrupted" if exit_code == 130 else "terminated")
        self.exit_code = exit_code


@dataclass(frozen=True)
class Job:
    """One simulation run (picklable: it crosses into a worker process)."""

    config_path: str | list[str] | None  #: the config file(s) (None: all defaults)
    scenario: str  #: scenario name (for file names and the table)
    estimator: str  #: "ial", "rgd", "rgd-re", "rgd-n", "fusion"
    overrides: tuple[str, ...]  #: scenario overrides, then the user's --set overrides
    out_dir: str  #: where the two logs go
    duration: float | None = None  #: follow duration override [s] (None: the config's)
    index: int = 0  #: position in the job list (progress reporting)


@dataclass
class JobResult:
    """What one run reports back."""

    job: Job
    log_path: str | None  #: the follower's log
    plate_log_path: str | None  #: the plate robot's log
    exit_code: int  #: 0: completed
    message: str  #: the session's one-line result
    plate_message: str  #: the plate script's one-line result
    sim_time: float  #: world time simulated [s]
    wall_time: float  #: wall time of the closed-loop run [s] (world building excluded)
    ticks: int  #: follower servo ticks
    setup_time: float = 0.0  #: wall time to build the world and drivers [s]
    cpu_time: float = math.nan  #: CPU time of this process during the run [s] (all threads)
    plate_status: str = "stopped"  #: PlateStatus value at the end ("stopped": with the session)

    @property
    def cpu_realtime_factor(self) -> float:
        """Simulated seconds per CPU second (the speed on an otherwise idle core)."""
        return self.sim_time / self.cpu_time if self.cpu_time > 0 else math.inf

    @property
    def ok(self) -> bool:
        """The follower's session completed and the plate robot never faulted."""
        return self.exit_code == 0 and self.plate_status in ("stopped", "finished")

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf


ProgressFn = Callable[[int, float, float], None]  # (job index, done [s], total [s])


def plate_duration(cfg: Any) -> float:
    """Plate motion time [s] covering the follower's whole servo session (upper bound)."""
    task = cfg.task
    approach = task.approach_max_distance / task.approach_speed
    retract = task.retract_distance / task.retract_speed
    return (approach + task.settle_duration + task.follow_duration + retract
            + cfg.plate.ramp_in + cfg.plate.ramp_out + 1.0)


def base_pose_in(sim: Any, robot: str, reference: str) -> tuple[float, ...]:
    """Pose (6,) [m, rad rotvec] of ``robot``'s base frame in ``reference``'s base frame, from
    the ``sim:`` section's ``base_pose_world`` of both (the simulated cell's calibration)."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    poses = {r.name: np.asarray(r.base_pose_world, dtype=float) for r in sim.robots}
    a, b = poses[robot], poses[reference]
    R_b = Rotation.from_rotvec(b[3:])
    p = R_b.inv().apply(a[:3] - b[:3])
    rv = (R_b.inv() * Rotation.from_rotvec(a[3:])).as_rotvec()
    return tuple(float(v) for v in (*p, *rv))


def session_duration(cfg: Any) -> float:
    """Expected servo time of the follower [s] (for progress): settle + follow + retract."""
    task = cfg.task
    return task.settle_duration + task.follow_duration + task.retract_distance / task.retract_speed


def run_job(
    job: Job,
    progress: ProgressFn | None = None,
    stop_event: Any = None,
    handle_signals: bool = False,
    on_start: Callable[[Any], None] | None = None,
) -> JobResult:
    """Run one estimator in one scenario, both robots in one world; write both logs.

    ``stop_event`` (anything with ``is_set()``, e.g. a multiprocessing Event): when set, the
    session stops within :data:`STOP_POLL_TICKS` ticks as on SIGINT. ``handle_signals``: let
    SIGINT / SIGTERM stop the session (main thread only). ``on_start``: called with the servo
    loop before its first phase (``run_session``'s hook; e.g. the live view).
    """
    from ur_surface.loop import run_session

    cell = _set_up(job, progress, stop_event)
    t_world0 = cell.world.t
    t_run = time.perf_counter()
    cpu_run = time.process_time()
    try:
        result = run_session(
            cell.cfg, cell.follower, log_dir=cell.out, log_name=cell.stem, on_tick=cell.on_tick,
            on_start=on_start, stop=cell.stop, handle_signals=handle_signals,
            meta={"scenario": job.scenario, "role": "follower",
                  "world": "ur_surface_sim.experiment"},
        )
    finally:
        wall = time.perf_counter() - t_run
        cpu = time.process_time() - cpu_run
        plate_log_path = _end_plate(cell.runner, cell.cfg)
        cell.follower.close()
        cell.plate_driver.close()
    if progress is not None:
        progress(job.index, cell.total, cell.total)
    return JobResult(
        job=job, log_path=str(result.log_path) if result.log_path else None,
        plate_log_path=str(plate_log_path), exit_code=result.exit_code, message=result.message,
        plate_message=cell.runner.message or cell.runner.status.value,
        plate_status=cell.runner.status.value, sim_time=cell.world.t - t_world0,
        wall_time=wall, cpu_time=cpu, ticks=result.ticks, setup_time=cell.setup_time,
    )


@dataclass
class _Cell:
    """One run's simulated cell, ready to run: its world, both robots' drivers, the hooks."""

    cfg: Any  #: the run's config (:func:`_job_config`)
    out: Path  #: where both logs go
    stem: str  #: the follower's log name (``<scenario>_<estimator>``)
    world: Any  #: the World both robots live in
    follower: Any  #: the follower's MockDriver (it advances the world)
    plate_driver: Any  #: the plate robot's MockDriver
    runner: Any  #: the plate robot's PlateRunner (its log started)
    total: float  #: expected servo time of the follower [s] (progress)
    stop: Any  #: the session's StopRequest
    on_tick: Callable[[Any], None]  #: the follower loop's per-tick hook (:func:`_lock_step`)
    setup_time: float  #: wall time to build all this [s]


def _set_up(job: Job, progress: ProgressFn | None, stop_event: Any) -> _Cell:
    """Build the run's cell: config, out folder, world, drivers, the plate's runner, the hook."""
    from ur_surface.loop import StopRequest
    from ur_surface_sim.mock_driver import MockDriver
    from ur_surface_sim.world import World

    t_setup = time.perf_counter()
    cfg = _job_config(job)
    out = Path(job.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{job.scenario}_{job.estimator}"
    world = World(cfg.sim)
    servo = cfg.robot.servo_settings()
    follower = MockDriver(world, "follower", servo)
    plate_driver = MockDriver(world, "plate", servo, advance_world=False)
    runner = _plate_runner(job, cfg, plate_driver, out / f"{stem}_plate")
    total = session_duration(cfg)
    stop = StopRequest()
    on_tick = _lock_step(job, runner, total, progress, stop_event, stop)
    return _Cell(cfg, out, stem, world, follower, plate_driver, runner, total, stop, on_tick,
                 setup_time=time.perf_counter() - t_setup)


def _job_config(job: Job) -> Any:
    """The run's config: the file(s), the overrides, the plate's motion sized to the session."""
    from ur_surface.config import load_config

    overrides = list(job.overrides)
    if job.duration is not None:
        overrides.append(f"task.follow_duration={job.duration}")
    cfg = load_config(job.config_path, overrides, estimator=job.estimator)
    return dataclasses.replace(cfg, plate=dataclasses.replace(
        cfg.plate, duration=plate_duration(cfg),
        base_pose_follower=base_pose_in(cfg.sim, "plate", "follower"),
    ))


def _plate_runner(job: Job, cfg: Any, driver: Any, log_stem: Path) -> Any:
    """The plate robot's runner on ``driver``, with its log (started) at ``log_stem``."""
    from ur_surface.config import dump_yaml
    from ur_surface.log import LogWriter
    from ur_surface.plate import PLATE_LOG_COLUMNS, PlateRunner

    plate_log = LogWriter(
        log_stem,
        PLATE_LOG_COLUMNS,
        config_yaml=dump_yaml(cfg),
        meta={"role": "plate", "scenario": job.scenario, "estimator": job.estimator,
              "base_pose_follower": list(cfg.plate.base_pose_follower)},
        ring_rows=cfg.log.ring_rows,
        flush_interval=cfg.log.flush_interval,
    ).start()
    return PlateRunner(driver, cfg.plate, log=plate_log, limits=cfg.limits)


def _lock_step(job: Job, runner: Any, total: float, progress: ProgressFn | None,
               stop_event: Any, stop: Any) -> Callable[[Any], None]:
    """The follower loop's per-tick hook: the plate's tick, the stop poll, the progress."""
    from ur_surface.faults import FaultCode
    from ur_surface.phases import Phase

    state = {"t0": math.nan, "next": 0.0}
    report_every = max(total / 100.0, 0.05)

    def on_tick(loop: Any) -> None:
        runner.step()  # the plate robot's tick, in lock step with the follower's
        if stop_event is not None and loop.ticks % STOP_POLL_TICKS == 0 and stop_event.is_set():
            stop.request(FaultCode.INTERRUPTED)
        if progress is None or loop.phase < Phase.SETTLE:
            return
        t = loop.state.timestamp
        if math.isnan(state["t0"]):
            state["t0"] = t
        done = t - state["t0"]
        if done >= state["next"]:
            state["next"] = done + report_every
            progress(job.index, min(done, total), total)

    return on_tick


def _end_plate(runner: Any, cfg: Any) -> Path:
    """End the plate's motion with the follower's session and close its log; the log's path."""
    # the plate's motion is sized to outlast the follower's session: end it with the session
    runner.stop(f"stopped with the follower's session after {runner.tick * runner.period:.2f}"
                f" s of {cfg.plate.duration:.2f} s of plate motion")
    return runner.log.close(
        {"status": runner.status.value, "message": runner.message, "ticks": runner.tick}
    )
