"""Position and quaternion-orientation admittance: eq. 16 and the paper's ref. [21].

Sign convention (the one place it is stated; ``docs/design.md`` agrees):

- The controller takes ``wrench_ext_base`` (6,) [N, Nm]: the wrench the **environment exerts on
  the tool**, in base axes, at the TCP. UR's ``actual_TCP_force`` is that wrench
  (payload-compensated, zeroed by ``zeroFtSensor``); ``config robot.force_sign`` (+1 default)
  maps a driver's ``tcp_force_base`` to it. Pressing the tool down onto a table therefore reads
  ``wrench_ext_base[2] > 0`` (the table pushes the tool up).
- ``n_hat`` is the outward surface normal; the tool presses into the surface along ``-n_hat``,
  and the desired force the tool applies is ``f_d = -f_desired * n_hat`` [N].
- Eq. 16's force error is ``f_e = f_d - f_c`` with ``f_c = -wrench_ext[:3]`` (the force the
  tool applies), i.e. ``f_e = f_d + wrench_ext[:3]``; the torque error is
  ``mu_e = mu_d + wrench_ext[3:]`` with ``mu_d = 0`` (:func:`wrench_error` builds both).
  In steady contact ``wrench_ext[:3] = f_desired * n_hat`` and ``f_e = 0``; a positive ``f_e``
  moves the compliant frame along ``f_e`` (the robot yields to the environment).

State (all base frame): the position offset ``x_e = x_c - x_d`` (3,) [m] and its rate
``xd_e`` [m/s]; the orientation offset ``R_e = R_c R_d^T`` held as a unit quaternion
``q_e = (eps, eta)`` (scalar-last) and its angular velocity ``omega_e`` [rad/s]
(``dR_e/dt = S(omega_e) R_e``). The compliant pose is ``x_c = x_d + x_e``, ``R_c = R_e R_d``.

Dynamics:

- position, eq. 16: ``Mp xdd_e + Dp xd_e + Kp x_e = f_e``;
- orientation (Caccavale, Natale, Siciliano, Villani, "Six-DOF impedance control based on
  angle/axis representations", IEEE T-RA 1999, the quaternion-based rotational impedance):
  ``Mo omegad_e + Do omega_e + 2 E(eta, eps)^T Ko eps = mu_e``, ``E = eta I - S(eps)``,
  ``eps_dot = 1/2 E omega_e``, ``eta_dot = -1/2 eps^T omega_e``. For a symmetric ``Ko`` the
  elastic torque is the gradient of ``V = 2 eps^T Ko eps`` (``= k (1 - cos angle)`` for
  ``Ko = k I``), so the orientation admittance is passive like the position one. Here the
  offset and all gains are in base axes (the gains are aligned to ``n_hat`` in the base frame by
  Algorithm 2); Caccavale's form in the desired frame is the same with ``eps^d = R_d^T eps``,
  ``mu^d = R_d^T mu``, ``K^d = R_d^T K R_d``.

``Mp, Dp, Mo, Do`` are positive definite and ``Kp, Ko`` positive semidefinite (3, 3) matrices,
full, and may change every tick (they are re-aligned to the normal each tick).
:meth:`Admittance.step_aligned` takes the same gains in Algorithm 2's form instead (the normal
and the free/contact values; about half the cost, and no matrices to align).

Integrator (one :meth:`Admittance.step` per tick, step ``h = dt``, wrench held constant over
the step): the trapezoidal rule (Newmark average acceleration; Tustin), second order and
A-stable, so the stiff damping poles of Table II (``d/m`` = 200/s position, 600/s orientation)
are stable at any rate:

- position: ``(M + h/2 D + h^2/4 K) v1 = (M - h/2 D - h^2/4 K) v0 + h (f_e - K x0)``,
  ``x1 = x0 + h/2 (v0 + v1)`` (exact trapezoidal rule for the linear eq. 16);
- orientation: the same with ``K x0`` replaced by the elastic torque ``2 E^T Ko eps`` at the
  start of the step (linearly implicit: the stiffness is linearised at small angles, where it is
  ``Ko theta``), then ``q1 = Exp(h/2 (omega0 + omega1)) * q0`` on the unit quaternions
  (left-multiplied, renormalised). Accuracy: second order (the trapezoidal rule) at small
  offsets, where the elastic torque is linear; first order in ``h`` at large offsets, where
  ``Ko`` stands in for the torque's true Jacobian (``tests/test_admittance.py``: 6.7e-3 rad
  worst error over a 64 deg transient with coupled gains at 500 Hz); rest points are exact.

A fast mode with pole ``p`` is mapped to ``(1 - h p/2)/(1 + h p/2)``: below ``h p = 2`` it decays
monotonically (Table II at 500 Hz: 0.4 and 1.2); above (e.g. the orientation at 125 Hz) it
decays with alternating sign, still stable. Quaternion sign continuity: ``q_e`` is never
re-derived from a matrix; it moves by small left-multiplied increments (scalar part ``> 0``), so
it changes continuously and never flips hemisphere between ticks (the elastic torque is in any
case the same for ``q`` and ``-q``).

A step with a non-finite input, a bad ``dt`` or a singular ``M + h/2 D + h^2/4 K`` is refused: it
returns a status, the state is left exactly as it was, and the loop must treat it as a fault.

Per tick: the step works on Python floats (faster than numpy on 3x3 matrices) and allocates no
arrays; the state is held as tuples of floats. :meth:`Admittance.step_aligned_floats` and
:meth:`Admittance.compliant_pose_floats` are the float-only path of the servo loop (the
constants of the trapezoidal system, which depend only on ``dt`` and the gains, are prepared
once per ``dt`` and gain set, not every tick); the array properties (``x_e`` ... ``R_e``) are
read-only copies built when read.
"""

from ur_surface.admittance.model import Admittance, AdmittanceStatus
from ur_surface.admittance.rates import wrench_error

__all__ = ["Admittance", "AdmittanceStatus", "wrench_error"]
