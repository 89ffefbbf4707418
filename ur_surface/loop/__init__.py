"""The 500 Hz servo loop: the run's phases and one tick of named steps, on any driver.

Phases (:class:`Phase`, logged per tick in ``phase``):

1. ``MOVE_TO_START`` -- ``move_l`` to ``task.start_pose_base`` (blocking);
2. ``ZERO_FT`` -- rest ``task.zero_ft_rest``, then zero the F/T sensor (the tool is in free space);
3. ``APPROACH`` -- servoL stream along the start tool's +z at ``task.approach_speed`` until the
   contact force along the tool axis reaches ``task.contact_force_threshold`` on
   ``task.contact_confirm_ticks`` ticks in a row (fault ``NO_CONTACT`` after
   ``task.approach_max_distance``); at contact the force-vs-travel slope is checked against
   ``controller.position.d_contact`` and the servo delay (fault ``CONTACT_UNSTABLE``,
   :mod:`ur_surface.identify.stability`; the path's lead ahead of servoL's lag is
   :mod:`ur_surface.feedforward`);
4. ``SETTLE`` -- the adaptive admittance at the path's start point for ``task.settle_duration``
   (the force rises to ``f_d``);
5. ``FOLLOW`` -- the adaptive admittance along the path for ``task.follow_duration``;
6. ``RETRACT`` -- servoL stream along the estimated outward normal by ``task.retract_distance``;
7. ``DONE`` -- servo stop. On a fault the loop stops the arm at once (``FAULT``); motion is
   never resumed.

One follow tick, top to bottom (:meth:`ServoLoop._control_tick`)::

    read -> guard sample -> contact velocity (eq. 2) -> force limits -> estimate
         -> align orientation (Alg. 1) and gains (Alg. 2) -> admittance (eq. 16)
         -> limits -> servo_l -> kick watchdog -> log -> (hook) -> wait period

Timing: ``dt`` for the estimator and the admittance is the measured sample spacing (controller
timestamps), clamped to ``controller.dt_clamp`` times the nominal period; the host period
(``period_us``), the compute time from read to send (``compute_us``) and deadline misses (host
period above ``(1 + robot.deadline_tolerance)`` times nominal, counted only on a paced driver)
are logged every tick; ``limits.max_consecutive_overruns`` misses in a row is a fault. During the
servo phases the garbage collector is frozen and disabled, and SCHED_FIFO / CPU affinity are
requested when the driver is paced (granted or not, reported in ``meta.realtime``).

The package: :mod:`~ur_surface.loop.servo` (:class:`ServoLoop`, the phases and ticks),
:mod:`~ur_surface.loop.steps` (the per-tick steps), :mod:`~ur_surface.loop.session`
(:func:`run_session`), :mod:`~ur_surface.loop.signals`, :mod:`~ur_surface.loop.realtime`.

Entry point: :func:`run_session` (the ``run`` command and the simulation use it). For two
robots in one world (the paper's experiment), pass ``on_tick``: it is called once per servo tick
after logging and before waiting for the period (e.g. the plate robot's
``PlateRunner.step``), so the plate script runs in lock step with the follower.
"""

from __future__ import annotations

from ur_surface.faults import LoopFault, describe, exit_status
from ur_surface.loop.realtime import realtime_section
from ur_surface.loop.servo import ServoLoop, TickHook
from ur_surface.loop.session import SessionResult, log_stem, run_session
from ur_surface.loop.signals import StopInterrupt, StopRequest, handle_stop_signals
from ur_surface.phases import Phase

__all__ = [
    "LoopFault",
    "Phase",
    "ServoLoop",
    "SessionResult",
    "StopInterrupt",
    "StopRequest",
    "TickHook",
    "describe_fault",
    "fault_exit_status",
    "handle_stop_signals",
    "log_stem",
    "realtime_section",
    "run_session",
]

#: the old names of :func:`ur_surface.faults.describe` / :func:`~ur_surface.faults.exit_status`
describe_fault = describe
fault_exit_status = exit_status
