"""The payload a simulated controller compensates, against the tool the arm really carries.

Every :class:`ur_surface_sim.plant.SimArm` has one (:attr:`SimArm.payload`): its installation
payload, what ``setPayload`` changes and RTDE's ``payload`` / ``payload_cog`` report. The fake
controller adds its gravity effects to the F/T reading (below); the mock only reports it (its
reading carries no gravity).

A UR controller subtracts the gravity of the *configured* payload (``setPayload(mass, cog)`` or
the installation's) from the F/T reading it reports as ``actual_TCP_force``; ``ft_raw_wrench`` is
the reading without that compensation. When the configured payload is not the real tool, the
difference leaks into ``actual_TCP_force`` as a force that changes with the tool's orientation
(the e-series sensor is zeroed by ``zeroFtSensor``, which removes the leak at the pose where it
is called, not as the tool tilts afterwards).

:class:`Payload` adds both effects to the sim arm's reading (which models contact, noise and
bias but no gravity): wrench at the TCP, base axes, gravity ``-9.80665 m/s^2`` along the world z
(the arm's base may be mounted tilted in the world). ``ft_raw_wrench`` carries the full weight of
the real tool, in the same base axes as ``actual_TCP_force`` (a simplification: a real UR reports
it in its own sensor frame).
"""

from __future__ import annotations

import numpy as np

G = 9.80665  #: [m/s^2] standard gravity
INSTALLED_MASS = 1.0  #: [kg] the simulated tool, and the installation's payload
INSTALLED_COG_FLANGE = (0.0, 0.0, 0.05)  #: [m] its centre of gravity, flange frame


class Payload:
    """Real tool (mass [kg], centre of gravity in the flange frame [m]) and the compensated one.

    By default the installation is right: the compensated payload equals the real tool, the
    simulated cell's 1.0 kg at 5 cm along the flange z (:data:`INSTALLED_MASS`,
    :data:`INSTALLED_COG_FLANGE`).
    """

    def __init__(self, real_mass: float | None = None, real_cog_flange=None) -> None:
        real_mass = INSTALLED_MASS if real_mass is None else real_mass
        real_cog_flange = INSTALLED_COG_FLANGE if real_cog_flange is None else real_cog_flange
        self.real_mass = float(real_mass)
        self.real_cog_flange = np.array(real_cog_flange, dtype=float)
        self.mass = self.real_mass  #: compensated mass [kg] (RTDE ``payload``)
        self.cog_flange = self.real_cog_flange.copy()  #: compensated CoG [m] (``payload_cog``)
        self._leak_at_zero = np.zeros(6)
        self._leak = np.zeros(6)
        self._w = np.zeros(6)

    def set_real(self, mass: float, cog_flange) -> None:
        """The tool the arm carries (a fake option: what the user mounted)."""
        self.real_mass = float(mass)
        self.real_cog_flange[:] = cog_flange

    def set_compensated(self, mass: float, cog_flange) -> None:
        """``setPayload``: the controller compensates this from now on (a zero CoG keeps the
        current one, as ur_rtde's script does)."""
        self.mass = float(mass)
        cog = np.asarray(cog_flange, dtype=float)
        if np.any(cog != 0.0):
            self.cog_flange[:] = cog

    def gravity_wrench(self, arm, mass: float, cog_flange: np.ndarray, out: np.ndarray) -> None:
        """The weight of ``mass`` at ``cog_flange`` as a wrench at the TCP, base axes (6,)."""
        R_bw = arm.M_base_world.rotation  # base axes in the world
        f = R_bw.T @ np.array([0.0, 0.0, -G * mass])
        p_cog = arm.flange_base.act(cog_flange)
        r = p_cog - np.asarray(arm.tcp_pose_base[:3])
        out[:3] = f
        out[3:] = np.cross(r, f)

    def zero(self, arm) -> None:
        """zeroFtSensor: the leak at this pose is removed from later readings."""
        self._leak_of(arm, self._leak_at_zero)

    def _leak_of(self, arm, out: np.ndarray) -> None:
        self.gravity_wrench(arm, self.real_mass, self.real_cog_flange, out)
        self.gravity_wrench(arm, self.mass, self.cog_flange, self._w)
        out -= self._w

    def apply(self, arm, tcp_force_base: np.ndarray, ft_raw_wrench: np.ndarray) -> None:
        """Add the uncompensated weight to one reading (both (6,), in place)."""
        self._leak_of(arm, self._leak)
        tcp_force_base += self._leak
        tcp_force_base -= self._leak_at_zero
        self.gravity_wrench(arm, self.real_mass, self.real_cog_flange, self._w)
        ft_raw_wrench += self._w
