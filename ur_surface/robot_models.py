"""UR's published arm figures: DH tables, joint limits, joint speed limits, reach (data only).

UR publishes standard (distal) Denavit-Hartenberg parameters per joint i (Universal Robots,
"DH parameters for calculations of kinematics and dynamics"):
``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, with ``alpha = (pi/2, 0, 0, pi/2,
-pi/2, 0)`` for every model. Joint limits: every e-series joint turns +-2 pi (UR datasheets);
the elbow is limited to +-pi here, as on the arm, where beyond that the links collide. Joint
speed limits [rad/s] and reach [m] are the datasheets'.

This is the one home of the figures: the reach checks (:mod:`ur_surface.kinematics`,
:mod:`ur_surface.preflight`) and the simulated arms of the mock and the fake controller
(``ur_surface_sim.plant``) read them from here. No pinocchio, no numpy: importing it is cheap
(the config loader does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["DEFAULT_MODEL", "MODEL_NAMES", "UR_MODELS", "URModel", "dashboard_name", "ur_model"]

_PI = math.pi
_ALPHA = (_PI / 2, 0.0, 0.0, _PI / 2, -_PI / 2, 0.0)
_Q_LIM = (2 * _PI, 2 * _PI, _PI, 2 * _PI, 2 * _PI, 2 * _PI)


@dataclass(frozen=True)
class URModel:
    """One arm's published figures.

    DH ``a``, ``d`` [m] (alpha is common), joint limits [rad], joint speed limits [rad/s], reach
    [m] (datasheet).
    """

    name: str
    a: tuple[float, ...]
    d: tuple[float, ...]
    qd_max: tuple[float, ...]
    reach: float
    alpha: tuple[float, ...] = _ALPHA
    q_max: tuple[float, ...] = _Q_LIM

    @property
    def q_min(self) -> tuple[float, ...]:
        """Lower joint limits (6,) [rad]."""
        return tuple(-v for v in self.q_max)


def _deg(*v: float) -> tuple[float, ...]:
    return tuple(math.radians(x) for x in v)


#: the models ``robot.model`` can name
UR_MODELS: dict[str, URModel] = {
    m.name: m
    for m in (
        URModel("ur3e", (0.0, -0.24355, -0.2132, 0.0, 0.0, 0.0),
                (0.15185, 0.0, 0.0, 0.13105, 0.08535, 0.0921),
                _deg(180, 180, 180, 360, 360, 360), 0.5),
        URModel("ur5e", (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0),
                (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996),
                _deg(180, 180, 180, 180, 180, 180), 0.85),
        URModel("ur10e", (0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0),
                (0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655),
                _deg(120, 120, 180, 180, 180, 180), 1.3),
        URModel("ur16e", (0.0, -0.4784, -0.36, 0.0, 0.0, 0.0),
                (0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655),
                _deg(120, 120, 180, 180, 180, 180), 0.9),
        URModel("ur20", (0.0, -0.862, -0.7287, 0.0, 0.0, 0.0),
                (0.2363, 0.0, 0.0, 0.201, 0.1593, 0.1543),
                _deg(120, 120, 150, 210, 210, 210), 1.75),
        URModel("ur30", (0.0, -0.637, -0.5037, 0.0, 0.0, 0.0),
                (0.2363, 0.0, 0.0, 0.201, 0.1593, 0.1543),
                _deg(120, 120, 150, 210, 210, 210), 1.3),
    )
}
MODEL_NAMES = tuple(UR_MODELS)
DEFAULT_MODEL = "ur5e"  #: robot.model when the config does not say


def ur_model(name: str) -> URModel:
    """The published figures of ``name`` (ValueError naming the known models otherwise)."""
    try:
        return UR_MODELS[name.lower()]
    except KeyError:
        known = ", ".join(MODEL_NAMES)
        raise ValueError(f"unknown robot model {name!r} (known: {known})") from None


def dashboard_name(name: str) -> str:
    """The dashboard's answer to ``get robot model`` for arm ``name``.

    ``UR5`` for the UR5e (the e-series answer has no e), ``UR20`` for the UR20.
    """
    return ur_model(name).name.upper().removesuffix("E")
