"""One simulated UR arm (``robot.model``): servoL / moveL / servoStop, joint limits, status.

:class:`SimArm` is the per-robot command and state API that both doors into the world use: the
in-process :class:`ur_surface_sim.mock_driver.MockDriver` and the protocol-level fake controller
(``ur_surface_sim.fake_controller``). Commands mirror the URScript / ur_rtde calls (``servo_l``,
``servo_stop``, ``move_l``, ``zero_ft_sensor``, ``set_tcp``, ``set_watchdog``,
``kick_watchdog``, ``stop_script``); the state is what an RTDE output recipe can ask for, in
:attr:`SimArm.reported` (an :class:`ArmState`, after injected faults) and :attr:`SimArm.state`
(the truth, before faults).

Motion model (per world step ``dt``, :meth:`SimArm.step_motion`):

1. servoL target pose -> target joints ``q_cmd`` by one warm-started damped-least-squares
   step of the pinocchio model (a few more when the target jumped); the IK residual beyond
   ``reach_tolerance`` -> **protective stop** (never a clamp). A ``q_cmd`` outside the joint
   limits -> protective stop.
2. The lookahead filter: two cascaded first-order lags in joint space, each with time constant
   ``T / 2`` where ``T = lookahead_factor * lookahead_time + gain_factor / gain``: stage one is
   ``target_q``, stage two ``actual_q``. The arm is stiff-position controlled: contact forces do
   not deflect it (the environment model is the compliant part, :mod:`ur_surface_sim.contact`).
3. ``actual_qd`` is the exact rate of the discrete trajectory; joint speed above ``qd_max`` ->
   protective stop. ``actual_TCP_pose`` is FK(actual_q), ``actual_TCP_speed`` is J(q) qd: pose,
   speed, q and qd are consistent by construction.

The speed slider (:meth:`SimArm.set_speed_slider`, RTDE ``speed_scaling``) scales the time of
the program's motions as UR's time scaling does: moveL's profile runs at ``fraction`` of its
speed, servoL's lag is ``T / fraction`` (an assumption: UR does not publish how its servo
interpolation is scaled; what is documented is that every motion of the program slows down).

Stops (servoStop, protective / safeguard / e-stop, watchdog) decelerate the joint motion so that
the TCP slows at the given Cartesian deceleration, then hold.
"""

from __future__ import annotations

from ur_surface_sim.plant.arm import SimArm
from ur_surface_sim.plant.motion import ArmMotion
from ur_surface_sim.plant.state import ARM_STATE_FIELDS, ArmState, Motion, SafetyMode

__all__ = ["ARM_STATE_FIELDS", "ArmMotion", "ArmState", "Motion", "SafetyMode", "SimArm"]
