"""Shared helpers of the safety tests."""

from __future__ import annotations

import math

import numpy as np

from ur_surface.drivers.base import RobotState
from ur_surface.faults import FaultCode
from ur_surface.safety import (
    CommandLimiter,
    LimitsConfig,
    SampleGuard,
)

PERIOD = 0.002
START_POSE = np.array([0.4, -0.1, 0.3, math.pi, 0.0, 0.0])  # tool pointing down


def make_state(t: float = 1.0, pose=START_POSE) -> RobotState:
    s = RobotState()
    s.timestamp = t
    s.tcp_pose_base[:] = pose
    s.tcp_force_base[:] = [0.5, -0.2, 10.0, 0.01, 0.02, 0.0]
    s.tcp_speed_base[:] = [0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    s.q[:] = [0.0, -1.5, 1.5, -1.5, -1.5, 0.0]
    return s


class Stream:
    """A clean sample stream with an advancing timestamp."""

    def __init__(self, limits=None):
        self.lim = limits or LimitsConfig()
        self.guard = SampleGuard(self.lim)
        self.raw = make_state()
        self.out = RobotState()
        assert self.guard.reset(self.raw) is FaultCode.NONE

    def step(self, **vectors):
        self.raw.timestamp += PERIOD
        for name, value in vectors.items():
            getattr(self.raw, name)[:] = value
        return self.guard.check(self.raw, self.out)


def make_limiter(**changes):
    lim = LimitsConfig(**changes)
    cl = CommandLimiter(lim, PERIOD)
    assert cl.reset(START_POSE) is FaultCode.NONE
    return lim, cl
