"""The paper's experiment (Sec. V, Fig. 3) in simulation: a plate robot and a follower, one world.

One run = one estimator in one scenario:

- one :class:`ur_surface_sim.world.World` built from the config's ``sim:`` section, holding both
  arms;
- the **plate robot** is driven by the plate script, :class:`ur_surface.plate.PlateRunner`,
  through its own :class:`ur_surface_sim.mock_driver.MockDriver` (the same calls as on hardware);
- the **follower** runs the servo loop, :func:`ur_surface.loop.run_session`, through another
  MockDriver on the same world;
- lock step: the loop's per-tick hook runs one :meth:`PlateRunner.step` after each follower tick
  (before the follower's driver advances the world by one period), so both robots are commanded
  once per 2 ms world step, as two controllers at 500 Hz would be;
- two logs per run: the follower's (``<scenario>_<estimator>.npz``, with the world's true normal
  at the contact point) and the plate robot's (``<scenario>_<estimator>_plate.npz``).

Scenarios (:data:`SCENARIOS`) are config overrides on top of the config file: ``paper`` is the
printed experiment (circle r = 50 mm at 0.05 Hz, 60 s); ``fast`` the same circle at 0.5 Hz. The
gradient estimators adapt at a rate ~ ``gamma |v|^2``, so Table I's gains behave very differently
at the two path speeds; ``ur-surface sim`` reports both.

Runs are independent processes (``jobs`` at a time, spawn start method), each reporting its
progress through a queue to a progress bar on stderr. Ctrl-C / SIGTERM: :func:`run_jobs` sets
a shared event that every running session polls (every :data:`STOP_POLL_TICKS` ticks) and stops
on, like a signal would stop it (arm stopped, log closed); queued runs do not start; then
:class:`RunsInterruptedError` is raised.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ur_surface_sim.job import (
    STOP_POLL_TICKS,
    Job,
    JobResult,
    ProgressFn,
    RunsInterruptedError,
    base_pose_in,
    plate_duration,
    run_job,
    session_duration,
)
from ur_surface_sim.parallel import ProgressBar, default_jobs, run_jobs

#: one run lives in :mod:`ur_surface_sim.job`, many in :mod:`ur_surface_sim.parallel`;
#: both are re-exported here
__all__ = [
    "DEFAULT_ESTIMATORS",
    "PAPER_ESTIMATORS",
    "SCENARIOS",
    "STOP_POLL_TICKS",
    "Job",
    "JobResult",
    "ProgressBar",
    "ProgressFn",
    "RunsInterruptedError",
    "Scenario",
    "base_pose_in",
    "default_jobs",
    "make_jobs",
    "plate_duration",
    "run_job",
    "run_jobs",
    "session_duration",
]


@dataclass(frozen=True)
class Scenario:
    """One experiment variant: config overrides (``key.path=value``) on the config file."""

    name: str
    doc: str
    overrides: tuple[str, ...] = ()
    paper_values: bool = field(
        default=True, metadata={"doc": "compare with the paper's Table III when printing"}
    )


#: The scenarios of ``ur-surface sim``; ``all`` runs every one.
SCENARIOS: dict[str, Scenario] = {
    "paper": Scenario(
        "paper",
        "the printed experiment: circle r = 50 mm at 0.05 Hz (15.7 mm/s)",
        ("task.path.circle.radius=0.05", "task.path.circle.frequency=0.05"),
    ),
    "fast": Scenario(
        "fast",
        "the same circle at 0.5 Hz (157 mm/s, 10x the printed speed, 100x gamma |v|^2)",
        ("task.path.circle.radius=0.05", "task.path.circle.frequency=0.5"),
    ),
}

#: The paper's three estimators, in Table III's order.
PAPER_ESTIMATORS: tuple[str, ...] = ("ial", "rgd", "rgd-re")
#: What ``ur-surface sim`` runs by default: the paper's three, then the two additions
#: (``rgd-n``: speed-normalised RGD; ``fusion``: force-velocity fusion), beside them.
DEFAULT_ESTIMATORS: tuple[str, ...] = (*PAPER_ESTIMATORS, "rgd-n", "fusion")


def make_jobs(
    config_path: str | list[str] | None,
    scenarios: Sequence[str],
    out_dir: str | Path,
    estimators: Sequence[str] = PAPER_ESTIMATORS,
    overrides: Sequence[str] = (),
    duration: float | None = None,
) -> list[Job]:
    """One job per (scenario, estimator); logs under ``out_dir/<scenario>/``."""
    jobs = []
    for name in scenarios:
        sc = SCENARIOS[name]
        for est in estimators:
            jobs.append(Job(
                config_path=config_path,
                scenario=name,
                estimator=est,
                overrides=(*sc.overrides, *overrides),
                out_dir=str(Path(out_dir) / name),
                duration=duration,
                index=len(jobs),
            ))
    return jobs
