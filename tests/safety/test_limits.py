"""ur_surface.safety.limits: the limits' defaults, field documentation and range checks; every
fault code's message and exit status.
"""

from __future__ import annotations

import dataclasses

import pytest

from ur_surface.faults import FaultCode, describe, exit_status
from ur_surface.safety import (
    LimitsConfig,
)


def test_defaults_validate_and_every_field_is_documented():
    lim = LimitsConfig()
    lim.validate()
    for f in dataclasses.fields(lim):
        assert f.metadata["unit"], f.name
        assert len(f.metadata["doc"]) > 10, f.name
        if not isinstance(f.default, tuple):
            assert f.metadata["min"] <= f.default <= f.metadata["max"], f.name
    assert lim.force_soft < lim.force_hard


def test_limits_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        LimitsConfig().force_hard = 1e9  # type: ignore[misc]


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"force_soft": 60.0, "force_hard": 50.0}, r"^force_soft: must be below force_hard"),
        ({"workspace_min": (0.0, 0.0, 1.0), "workspace_max": (1.0, 1.0, 0.5)},
         r"^workspace_min: z must be below"),
        ({"force_hard": float("nan")}, r"^force_hard: expected a finite number"),
        ({"force_hard": -1.0}, r"^force_hard: expected a value in"),
        ({"hold_ticks": 2.5}, r"^hold_ticks: expected an integer"),
        ({"hold_ticks": True}, r"^hold_ticks: expected an integer"),
        ({"max_tcp_speed": "fast"}, r"^max_tcp_speed: expected a number"),
        ({"max_step_translation": 0.0}, r"^max_step_translation: expected a value in"),
        ({"workspace_max": (1.0, 1.0)}, r"^workspace_max: expected 3 numbers"),
        ({"workspace_min": (0.0, float("inf"), 0.0)}, r"^workspace_min: expected a finite"),
        ({"max_tilt": 4.0}, r"^max_tilt: expected a value in"),
    ],
)
def test_validate_names_the_field(changes, match):
    with pytest.raises(ValueError, match=match):
        LimitsConfig(**changes).validate()


def test_every_code_has_a_message_and_an_exit_status():
    for code in FaultCode:
        text = describe(code)
        assert text.startswith(code.name + ": ")
        assert len(text) > len(code.name) + 8
    assert exit_status(FaultCode.NONE) == 0
    assert exit_status(FaultCode.CONNECTION_LOST) == 3
    assert exit_status(FaultCode.INTERRUPTED) == 130
    assert exit_status(FaultCode.TERMINATED) == 143
    assert exit_status(FaultCode.PROTECTIVE_STOP) == 1
    assert exit_status(int(FaultCode.FORCE_HARD_LIMIT)) == 1
    assert not FaultCode.NONE and FaultCode.SPIKE_FORCE
