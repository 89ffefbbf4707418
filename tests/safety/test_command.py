"""ur_surface.safety.command: the servoL command limiter and the overrun counter."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.safety._support import (
    PERIOD,
    START_POSE,
    make_limiter,
)
from ur_surface.faults import FaultCode
from ur_surface.safety import (
    CommandLimiter,
    LimitsConfig,
    OverrunCounter,
)


def test_small_target_passes_unchanged():
    _, cl = make_limiter()
    target = START_POSE.copy()
    target[0] += 1e-4
    out = np.zeros(6)
    assert cl.limit(target, START_POSE, out) is FaultCode.NONE
    np.testing.assert_array_equal(out, target)
    assert not cl.clamped


def test_translation_step_is_clamped_never_jumps():
    lim, cl = make_limiter()
    max_step = min(lim.max_step_translation, lim.max_tcp_speed * PERIOD)
    target = START_POSE.copy()
    target[:3] += [0.03, -0.02, 0.01]
    out = np.zeros(6)
    prev = START_POSE.copy()
    direction = (target[:3] - START_POSE[:3]) / np.linalg.norm(target[:3] - START_POSE[:3])
    for _ in range(200):
        actual = prev.copy()  # a robot that follows exactly
        assert cl.limit(target, actual, out) is FaultCode.NONE
        step = out[:3] - prev[:3]
        assert np.linalg.norm(step) <= max_step + 1e-12
        if np.linalg.norm(target[:3] - prev[:3]) > max_step:
            assert cl.clamped
            np.testing.assert_allclose(step / np.linalg.norm(step), direction, atol=1e-9)
        prev[:] = out
    np.testing.assert_allclose(out, target, atol=1e-12)
    assert not cl.clamped


def test_rotation_step_is_clamped_along_the_shortest_arc():
    lim, cl = make_limiter()
    max_rot = min(lim.max_step_rotation, lim.max_tcp_angular_speed * PERIOD)
    R0 = Rotation.from_rotvec(START_POSE[3:])
    R_target = Rotation.from_rotvec([0.0, 0.2, 0.0]) * R0
    target = START_POSE.copy()
    target[3:] = R_target.as_rotvec()
    out = np.zeros(6)
    prev = START_POSE.copy()
    for _ in range(150):
        assert cl.limit(target, prev, out) is FaultCode.NONE
        step = (Rotation.from_rotvec(out[3:]) * Rotation.from_rotvec(prev[3:]).inv()).magnitude()
        assert step <= max_rot + 1e-9
        # the command stays on the geodesic from R0 to R_target
        d0 = (Rotation.from_rotvec(out[3:]) * R0.inv()).magnitude()
        d1 = (R_target * Rotation.from_rotvec(out[3:]).inv()).magnitude()
        assert d0 + d1 == pytest.approx(0.2, abs=1e-9)
        # representation stays near the target's (no flip of the rotation vector near pi)
        assert np.linalg.norm(out[3:] - target[3:]) < 1.0
        prev[:] = out
    assert (R_target * Rotation.from_rotvec(out[3:]).inv()).magnitude() < 1e-9


@pytest.mark.parametrize(
    ("move", "code"),
    [
        ({"target": [0.0, 0.0, -0.25], "workspace_min": (-1.0, -1.0, 0.2999)},
         FaultCode.WORKSPACE),
        ({"actual": [0.0, 0.0, -0.25], "workspace_min": (-1.0, -1.0, 0.1)}, FaultCode.WORKSPACE),
        ({"actual": [0.06, 0.0, 0.0]}, FaultCode.DEVIATION),
    ],
)
def test_position_faults_keep_the_last_command(move, code):
    changes = {k: v for k, v in move.items() if k.startswith("workspace")}
    _, cl = make_limiter(**changes)
    target = START_POSE.copy()
    actual = START_POSE.copy()
    target[:3] += move.get("target", [0.0, 0.0, 0.0])
    actual[:3] += move.get("actual", [0.0, 0.0, 0.0])
    out = np.full(6, 7.0)
    result = CommandLimiter.limit(cl, target, actual, out)
    assert result is code
    np.testing.assert_array_equal(out, START_POSE)
    np.testing.assert_array_equal(cl.last_command, START_POSE)


def test_rotation_deviation_and_tilt():
    _, cl = make_limiter(max_tilt=0.3, max_rotation_deviation=0.2)
    out = np.zeros(6)
    actual = START_POSE.copy()
    actual[3:] = (Rotation.from_rotvec([0.25, 0.0, 0.0]) * Rotation.from_rotvec(
        START_POSE[3:])).as_rotvec()
    assert cl.limit(START_POSE, actual, out) is FaultCode.DEVIATION
    # tilt: walk the command away; the actual pose follows exactly
    _, cl = make_limiter(max_tilt=0.3)
    target = START_POSE.copy()
    target[3:] = (Rotation.from_rotvec([0.0, 0.5, 0.0]) * Rotation.from_rotvec(
        START_POSE[3:])).as_rotvec()
    prev = START_POSE.copy()
    codes = []
    for _ in range(400):
        code = cl.limit(target, prev, out)
        codes.append(code)
        if code:
            break
        assert cl.tilt <= 0.3
        prev[:] = out
    assert codes[-1] is FaultCode.TILT
    assert cl.tilt > 0.3
    # a rotation about the tool z-axis is not a tilt
    _, cl = make_limiter(max_tilt=0.05)
    spin = START_POSE.copy()
    spin[3:] = (Rotation.from_rotvec(START_POSE[3:]) * Rotation.from_rotvec(
        [0.0, 0.0, 0.005])).as_rotvec()
    assert cl.limit(spin, START_POSE, out) is FaultCode.NONE
    assert cl.tilt < 1e-9


def test_nonfinite_target_is_never_written():
    _, cl = make_limiter()
    out = np.zeros(6)
    for bad in (float("nan"), float("inf")):
        target = START_POSE.copy()
        target[4] = bad
        assert cl.limit(target, START_POSE, out) is FaultCode.NONFINITE_COMMAND
        np.testing.assert_array_equal(out, START_POSE)


def test_limiter_reset_checks_the_start_pose():
    cl = CommandLimiter(LimitsConfig(), PERIOD)
    out = np.zeros(6)
    assert cl.limit(START_POSE, START_POSE, out) is FaultCode.NONFINITE_COMMAND  # before reset
    bad = START_POSE.copy()
    bad[0] = float("nan")
    assert cl.reset(bad) is FaultCode.NONFINITE_POSE
    far = START_POSE.copy()
    far[0] = 5.0
    assert cl.reset(far) is FaultCode.WORKSPACE
    assert cl.check_workspace(far) is FaultCode.WORKSPACE
    assert cl.check_workspace(START_POSE) is FaultCode.NONE
    with pytest.raises(ValueError, match="period"):
        CommandLimiter(LimitsConfig(), 0.0)


def test_overruns_in_a_row():
    oc = OverrunCounter(LimitsConfig(max_consecutive_overruns=3))
    assert oc.tick(True) is FaultCode.NONE
    assert oc.tick(True) is FaultCode.NONE
    assert oc.tick(False) is FaultCode.NONE  # the run is broken
    assert oc.tick(True) is FaultCode.NONE
    assert oc.tick(True) is FaultCode.NONE
    assert oc.tick(True) is FaultCode.DEADLINE_OVERRUNS
    assert oc.total == 5
    oc.reset()
    assert oc.total == 0 and oc.consecutive == 0
