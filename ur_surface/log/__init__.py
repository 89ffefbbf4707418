"""The run log: one row per servo tick, written off the hot path, complete on every way out.

Format (``docs/design.md``, "ur_surface.log"): a log is one ``.npz`` file with

- ``ticks``: a structured array, one row per tick, scalar columns; vectors are flattened to
  ``name_0..name_k`` (``tcp_pose_base_0..5``); float columns float64, codes int32, flags bool;
- ``config``: the resolved configuration as YAML text (0-d string array);
- ``versions``: JSON text, package versions (python, numpy, scipy, pin, ur-rtde, ur-surface);
- ``meta``: JSON text (start time, estimator, driver, exit reason, fault, dropped rows, ...).

``np.load(path)["ticks"]`` is all numpy needs; ``pandas.DataFrame(np.load(path)["ticks"])``
gives a table. :func:`load_log` returns a :class:`RunLog`.

While running, a background thread appends the committed rows to ``<stem>.journal.npy``, a
valid ``.npy`` file at every moment: rows are appended first, then the fixed-width header's row
count is rewritten, so a process killed at any instant leaves a readable journal whose header
never counts a partial row. The ``<stem>.journal.json`` sidecar holds config, versions and meta.
:meth:`LogWriter.close` (normal end, exception, signal) converts them into ``<stem>.npz`` and
removes them. If the interpreter exits without :meth:`LogWriter.close` (an uncaught exception
outside the loop's handlers), an ``atexit`` hook appends the rows still in the ring, so the
journal holds every row handed in; only a hard kill (SIGKILL, ``os._exit``, power loss) loses
the rows of the last flush interval. In the journal every column is float64 (so the ring
buffer's bytes are written unchanged); :func:`load_log` casts the codes and flags back (a code
never written reads -1, a flag never written False).

Hot path: the loop fills the preallocated staging row :attr:`LogWriter.row` (through views
:meth:`LogWriter.view` / indices :meth:`LogWriter.index`) and calls :meth:`LogWriter.commit`,
which copies it into the next ring slot: no allocation, no lock, no I/O. When the ring is full
(the writer thread starved), the row is dropped and counted (:attr:`LogWriter.dropped`,
reported in ``meta`` and the run summary).

Columns of a servo-loop log (:data:`TICK_COLUMNS`; units SI, frames in the names):

=============================  ===  ==========================================================
column                         n    meaning
=============================  ===  ==========================================================
t                              1    controller timestamp [s] (RobotState.timestamp)
host_time                      1    host wall clock time.time() [s] (aligns two robots' logs)
phase                          1    :class:`ur_surface.phases.Phase` code
fault                          1    :class:`ur_surface.safety.FaultCode` (0 = none)
controller_status              1    :class:`ur_surface.controller.ControllerStatus` code
estimator_status               1    :class:`ur_surface.estimators.UpdateStatus` code
backoff                        1    soft force limit active: backing off along n_hat (flag)
tcp_pose_base                  6    measured TCP pose [m, rad rotvec], base frame
tcp_speed_base                 6    measured TCP twist [m/s, rad/s], base frame
wrench_ext_base                6    wrench of the environment on the tool [N, Nm], base axes
ft_raw_wrench                  6    raw F/T reading, not compensated nor zeroed [N, Nm]; NaN: none
speed_scaling                  1    the robot's speed scaling (slider x safety) [-], 1 = full
contact_velocity_base          3    contact-point velocity p_c_dot, eq. 2 [m/s], base
normal_est                     3    estimated outward normal n_hat (unit), base
excitation                     1    the estimator's excitation measure (see the estimator)
normal_true                    3    true outward normal (unit), base; NaN when unknown
desired_pose_base              6    desired pose from the path x_d, R_d [m, rad rotvec], base
compliant_pose_base            6    admittance output x_c, R_c [m, rad rotvec], base
command_pose_base              6    servoL target actually sent, after limits [m, rad], base
path_normal_base               3    normal of the plane the desired path lies in (unit), base
dt                             1    dt used by estimator and admittance [s] (clamped period)
compute_us                     1    compute time from read to send [us]
period_us                      1    measured period since the previous tick [us]
deadline_miss                  1    the previous period overran its deadline (flag)
=============================  ===  ==========================================================
"""

from ur_surface.log.columns import (
    TICK_COLUMNS,
    Column,
    flat_names,
    journal_dtype,
    package_versions,
    typed_dtype,
)
from ur_surface.log.journal import CONVERT_CHUNK_ROWS
from ur_surface.log.reader import RunLog, load_log
from ur_surface.log.writer import LogWriter

__all__ = [
    "CONVERT_CHUNK_ROWS",
    "TICK_COLUMNS",
    "Column",
    "LogWriter",
    "RunLog",
    "flat_names",
    "journal_dtype",
    "load_log",
    "package_versions",
    "typed_dtype",
]
