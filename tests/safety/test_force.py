"""ur_surface.safety.force: the soft and hard force limits and the force back-off."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.safety._support import (
    PERIOD,
)
from ur_surface.faults import FaultCode
from ur_surface.safety import (
    ForceBackoff,
    ForceMonitor,
    LimitsConfig,
)


def test_force_monitor_soft_and_hard():
    lim = LimitsConfig(force_soft=20.0, force_hard=40.0)
    fm = ForceMonitor(lim)
    n_hat = np.array([0.0, 0.0, 1.0])
    w = np.zeros(6)
    w[2] = 10.0
    assert fm.check(w, n_hat) == (FaultCode.NONE, False)
    assert fm.normal_force == pytest.approx(10.0)
    w[:3] = [15.0, 15.0, 0.0]  # |f| = 21.2 N sideways: the magnitude counts
    assert fm.check(w, n_hat) == (FaultCode.NONE, True)
    assert fm.force_norm == pytest.approx(math.hypot(15.0, 15.0))
    w[:3] = [0.0, 0.0, -40.0]
    assert fm.check(w, n_hat) == (FaultCode.FORCE_HARD_LIMIT, True)
    w[0] = float("nan")
    assert fm.check(w, n_hat)[0] is FaultCode.NONFINITE_FORCE


def test_force_backoff_ramps_down_and_back():
    lim = LimitsConfig(backoff_rate=100.0, backoff_min_fraction=0.5)
    bo = ForceBackoff(lim, PERIOD)  # 0.2 N per tick
    f_d = 10.0
    assert bo.update(False, f_d) == f_d and not bo.active
    values = [bo.update(True, f_d) for _ in range(40)]
    assert values[0] == pytest.approx(f_d - 0.2)
    assert np.all(np.diff(values) <= 0.0)
    assert values[-1] == pytest.approx(5.0)  # floor: backoff_min_fraction * f_d
    assert bo.active
    up = [bo.update(False, f_d) for _ in range(30)]
    assert np.all(np.diff(up) >= 0.0)
    assert up[-1] == f_d and not bo.active
    bo.update(True, f_d)
    bo.reset()
    assert not bo.active
