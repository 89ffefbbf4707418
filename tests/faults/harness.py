"""Shared machinery of the fault-injection matrix: a recording driver, a mock run, the checks.

Every test of the matrix runs the real servo loop (:func:`ur_surface.loop.run_session`) on the
in-process mock (:class:`ur_surface_sim.mock_driver.MockDriver`) wrapped in a
:class:`RecordingDriver`, which records every call the loop makes (which tick, what it sent).
Faults are injected into the simulated world (:mod:`ur_surface_sim.faults`) by an ``on_tick`` hook
at a
chosen tick of a chosen phase, so a test does not depend on how long a phase lasts; the fault
fires on the world's next step, so the first sample that shows it is the next tick's.

:func:`check_safe_stop` asserts what every fault must get:

- the log is complete up to the fault: one row per servo tick, none dropped, ``fault`` zero on
  every row before the detection tick and the fault's code on it (the last row); ``meta``
  carries the fault and the message;
- no motion command (servoL, moveL) after the detection;
- servoStop is issued within the tick of detection (before any further read or tick starts),
  then stopScript;
- the exit status and the message name the fault.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ur_surface.config import Config, load_config
from ur_surface.drivers.base import Driver, RobotState
from ur_surface.faults import FaultCode
from ur_surface.log import RunLog, load_log
from ur_surface.loop import ServoLoop, SessionResult, run_session
from ur_surface.phases import Phase
from ur_surface_sim.mock_driver import MockDriver
from ur_surface_sim.params import FaultParams
from ur_surface_sim.world import World

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "config" / "paper.yaml"

#: overrides that keep a mock run short (the matrix injects its faults in approach / settle)
FAST = (
    "task.settle_duration=0.6",
    "task.follow_duration=0.3",
    "task.retract_distance=0.0",
    "robot.realtime.priority=0",  # never ask for SCHED_FIFO in tests
)

MOTION = ("servo_l", "move_l")


@dataclass
class Event:
    """One driver call: ``name``, the servo tick it happened in (-1: before the first), data."""

    name: str
    tick: int
    data: Any = None
    ok: bool | None = None


class RecordingDriver(Driver):
    """Wraps a driver and records every call (see :class:`Event`).

    ``paced`` overrides the inner driver's flag as the loop sees it (so deadline misses count on
    an unpaced mock). ``reject_servo_from`` (tick index): from that tick on, servoL is not
    forwarded and returns False, as a controller whose program stopped answers.
    ``announce_tick``: print ``servoing tick N`` on stdout at that tick (subprocess tests);
    -1: print ``moving`` when moveL starts.
    ``freeze_force_from`` (tick index): from that tick on the force reading repeats the one
    read then (a frozen sensor behind a live clock).
    """

    def __init__(self, inner: Driver, *, paced: bool | None = None,
                 reject_servo_from: int | None = None, announce_tick: int | None = None,
                 freeze_force_from: int | None = None) -> None:
        super().__init__(inner.servo)
        self.inner = inner
        self.paced = bool(getattr(inner, "paced", True)) if paced is None else paced
        self.reject_servo_from = reject_servo_from
        self.announce_tick = announce_tick
        self.freeze_force_from = freeze_force_from
        self._frozen_force: np.ndarray | None = None
        self.events: list[Event] = []
        self.tick = -1  #: servo tick index (init_period calls - 1)

    def _rec(self, name: str, data: Any = None) -> Event:
        e = Event(name, self.tick, data)
        self.events.append(e)
        return e

    # per tick
    def _init_period(self) -> float:
        self.tick += 1
        self._rec("tick")
        if self.tick == self.announce_tick:  # tells a parent process we are servoing
            print(f"servoing tick {self.tick}", flush=True)
        return self.inner.init_period()

    def _wait_period(self, t_start: float) -> None:
        self.inner.wait_period()

    def _read_state(self, out: RobotState) -> None:
        self._rec("read")
        self.inner.read_state(out)
        if self.freeze_force_from is not None and self.tick >= self.freeze_force_from:
            if self._frozen_force is None:
                self._frozen_force = out.tcp_force_base.copy()
            out.tcp_force_base[:] = self._frozen_force

    def _servo_l(self, target_pose_base: np.ndarray) -> bool:
        e = self._rec("servo_l", np.array(target_pose_base, dtype=float))
        if self.reject_servo_from is not None and self.tick >= self.reject_servo_from:
            e.ok = False
            return False
        e.ok = self.inner.servo_l(target_pose_base)
        return e.ok

    def _kick_watchdog(self) -> None:
        self._rec("kick_watchdog")
        self.inner.kick_watchdog()

    def _read_truth(self, normal_base_out: np.ndarray) -> bool:
        return self.inner.read_truth(normal_base_out)

    # set-up and stopping
    def _move_l(self, pose_base: np.ndarray, speed: float, acceleration: float) -> bool:
        e = self._rec("move_l", np.array(pose_base, dtype=float))
        if self.announce_tick == -1:
            print("moving", flush=True)
        e.ok = self.inner.move_l(pose_base, speed, acceleration)
        return e.ok

    def _zero_ft_sensor(self) -> None:
        self._rec("zero_ft_sensor")
        self.inner.zero_ft_sensor()

    def _set_tcp(self, tcp_offset_flange: np.ndarray) -> None:
        self._rec("set_tcp")
        self.inner.set_tcp(tcp_offset_flange)

    def _servo_stop(self, deceleration: float) -> None:
        self._rec("servo_stop", deceleration)
        self.inner.servo_stop(deceleration)

    def _stop_script(self) -> None:
        self._rec("stop_script")
        self.inner._stop_script()

    def _disconnect(self) -> None:
        self._rec("disconnect")
        self.inner.close()

    # views
    def commands(self) -> list[Event]:
        """The servoL calls, in order."""
        return [e for e in self.events if e.name == "servo_l"]

    def names(self) -> list[str]:
        return [e.name for e in self.events]

    def to_json(self) -> dict:
        """The record as plain data (a subprocess hands it to its test)."""
        return {"tick": self.tick, "events": [
            [e.name, e.tick, None if e.data is None else np.asarray(e.data).tolist(), e.ok]
            for e in self.events]}

    @classmethod
    def from_json(cls, data: dict) -> RecordingDriver:
        """A stand-in holding a record read back (no inner driver)."""
        rec = cls.__new__(cls)
        rec.tick = data["tick"]
        rec.events = [Event(n, t, None if v is None else np.asarray(v), ok)
                      for n, t, v, ok in data["events"]]
        return rec


class Injector:
    """``on_tick`` hook: inject ``fault`` into the world at tick ``at_tick`` of ``phase``.

    :attr:`tick` is the loop tick after which it was injected (the next tick's sample is the
    first to show it). ``extra`` (optional) is called with the loop every tick.
    """

    def __init__(self, world: World, phase: Phase | None, at_tick: int,
                 fault: FaultParams | None, extra=None) -> None:
        self.world = world
        self.phase = phase
        self.at_tick = at_tick
        self.fault = fault
        self.extra = extra
        self.tick: int | None = None
        self._n = 0

    def __call__(self, loop: ServoLoop) -> None:
        if self.extra is not None:
            self.extra(loop)
        if self.tick is not None or self.fault is None or loop.phase != self.phase:
            return
        if self._n == self.at_tick:
            self.world.inject(dataclasses.replace(self.fault, t=self.world.t))
            self.tick = loop.ticks - 1
        self._n += 1


@dataclass
class Run:
    """What one mock run left behind."""

    config: Config
    result: SessionResult
    driver: RecordingDriver
    world: World
    log: RunLog
    injected_tick: int | None
    extra: dict = field(default_factory=dict)

    @property
    def ticks(self) -> np.ndarray:
        return self.log.ticks

    @property
    def detection_tick(self) -> int:
        """Index of the first log row with a fault code (-1: none)."""
        nz = np.flatnonzero(self.log.ticks["fault"])
        return int(nz[0]) if nz.size else -1

    def phase_of_row(self, i: int) -> Phase:
        return Phase(int(self.log.ticks["phase"][i]))


def make_config(*overrides: str) -> Config:
    return load_config(PAPER, [*FAST, *overrides])


def run_mock(tmp_path: Path, *overrides: str, fault: FaultParams | None = None,
             phase: Phase | None = Phase.SETTLE, at_tick: int = 50, extra=None,
             paced: bool | None = None, reject_servo_from: int | None = None,
             freeze_force_from: int | None = None, config: Config | None = None) -> Run:
    """One session on the mock; ``fault`` injected at tick ``at_tick`` of ``phase``."""
    cfg = config if config is not None else make_config(*overrides)
    world = World(cfg.sim)
    if fault is not None and fault.kind == "delay":
        world.link("follower").record_history = True  # as if scheduled from the start
    inner = MockDriver(world, "follower", cfg.robot.servo_settings(), paced=False)
    driver = RecordingDriver(inner, paced=paced, reject_servo_from=reject_servo_from,
                             freeze_force_from=freeze_force_from)
    inj = Injector(world, phase, at_tick, fault, extra)
    with driver:
        result = run_session(cfg, driver, log_dir=tmp_path, log_name="run", on_tick=inj,
                             handle_signals=False)
    assert result.log_path is not None
    return Run(cfg, result, driver, world, load_log(result.log_path), inj.tick)


#: faults detected at the end of a tick, after its command was sent (the overrun counter)
END_OF_TICK = ("DEADLINE_OVERRUNS", "LOG_FAILED")


def check_safe_stop(run: Run, code: int, exit_code: int = 1) -> int:
    """The checks every fault gets (module docstring); returns the detection tick."""
    res, log, drv = run.result, run.log, run.driver
    ticks = log.ticks
    # exit status and message
    assert res.fault == int(code), res.message
    assert res.exit_code == exit_code, res.message
    assert code.name in res.message, res.message
    assert res.message.startswith("stopped in phase "), res.message
    # nothing moves after the detection (in the last tick, d); servoStop within that tick
    d = drv.tick
    ev = drv.events
    first_of_d = next(i for i, e in enumerate(ev) if e.name == "tick" and e.tick == d)
    after = ev[first_of_d:]
    names = [e.name for e in after]
    assert "servo_stop" in names, names
    i_stop = names.index("servo_stop")
    sent = [e for e in after if e.name in MOTION]
    refused = [e for e in sent if e.name == "servo_l" and e.ok is not True]
    if sent and (code.name in ("SERVO_REJECTED", "CONNECTION_LOST") or refused):
        # the refused (False) or failed (raised: ok None) servoL is the detection itself (a
        # refusal is named by the stop behind it when the state shows one: PROGRAM_STOPPED...)
        assert len(sent) == 1 and sent[0].ok is not True, [(e.name, e.ok) for e in sent]
    elif code.name in END_OF_TICK:  # this tick's command went out before the detection
        assert all(after.index(e) < i_stop for e in sent) and len(sent) <= 1
    else:
        assert not sent, f"motion command after detection: {[e.name for e in sent]}"
    # no further tick; after the stop only state reads (a rejected servoL's cause, see
    # ur_surface.loop.session._rejection_cause)
    assert "tick" not in names[1:] and names[:i_stop].count("read") <= 1, names
    assert not [n for n in names[i_stop:] if n in MOTION], names
    assert all(e.tick == d for e in after[: i_stop + 1])
    assert "stop_script" in names[i_stop:], names
    for e in drv.commands():  # every command ever sent was finite
        assert np.all(np.isfinite(e.data))
    # the log is complete up to the fault: one row per tick, the fault on the last one
    assert log.complete
    assert res.dropped_rows == 0 and log.meta["dropped_rows"] == 0
    assert len(ticks) == res.ticks == d + 1, (len(ticks), res.ticks, d)
    assert log.meta["fault"] == int(code) and log.meta["message"] == res.message
    t = ticks["t"]
    assert np.all(np.isfinite(t)) and np.all(np.diff(t[:d]) >= 0.0)  # up to the fault
    assert not ticks["fault"][:d].any(), f"fault logged before the stop: {run.detection_tick}"
    # the last row holds what its tick saw: a refused servoL is SERVO_REJECTED there, and the
    # run's fault (the meta's) names the stop found behind it after the arm was stopped
    seen = {int(code), int(FaultCode.SERVO_REJECTED)} if refused else {int(code)}
    assert ticks["fault"][d] in seen, f"the last row's fault is {ticks['fault'][d]}"
    return d


def latency(run: Run) -> int:
    """Ticks from the injection to the detection (1: detected on the first sample showing it)."""
    assert run.injected_tick is not None, "the fault was never injected"
    return run.detection_tick - run.injected_tick


def fault(kind: str, **kw: Any) -> FaultParams:
    return FaultParams(kind=kind, **kw)


def finite_rows(a: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(a)))


NAN = math.nan
