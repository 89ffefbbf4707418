"""The whole servo-loop tick for ``tools/bench.py``: a stand-in driver and the tick cases.

``tick``: the FOLLOW tick of :func:`ur_surface.loop.run_session` on :class:`BenchDriver` (the
arm tracks every servoL target exactly, a flat surface pushes back), the log writer thread
running; ``live.tick`` the same with the live view on and a client subscribed;
``driver.bench`` the stand-in driver's own per-tick calls. ``--paced`` (:data:`PACED`) paces
the loop at 500 Hz as on a robot; unpaced, ticks run back to back.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import tempfile
import time

import numpy as np
from bench_cases import CASES, PAPER_YAML, REPO, Case, case

from ur_surface.config import load_config
from ur_surface.drivers.base import Driver, RobotState, ServoSettings

TICK_TARGET_US = (50.0, 150.0)  #: whole tick median, p99 [us]


class BenchDriver(Driver):
    """An unpaced in-process stand-in arm for timing the loop (not a simulator).

    The TCP tracks every servoL target exactly (pose = last target; linear speed = its
    difference over one period, angular speed 0); a flat surface at ``surface_z`` [m] (outward
    normal +z) pushes back with ``stiffness`` [N/m] on penetration, reported as the wrench the
    environment exerts on the tool (UR's ``actual_TCP_force`` convention), plus F/T noise
    (0.05 N, 0.005 Nm; a prepared pool, so a live sensor is never bit-identical). Controller
    time advances one period per read. ``wait_period`` returns at once, or, ``paced``, at the
    end of the period (the drivers' own sleep-then-spin wait, as the mock's); :attr:`t0_ns`
    is the start of the current period [ns, ``time.perf_counter_ns``].
    """

    def __init__(self, servo: ServoSettings, surface_z: float, stiffness: float = 5000.0,
                 paced: bool = False):
        super().__init__(servo)
        self.paced = paced
        self.t0_ns = 0
        self._dt = servo.period
        self._z0 = surface_z
        self._k = stiffness
        self._t = 0.0
        self._pose = np.zeros(6)
        self._prev_xyz = (0.0, 0.0, 0.0)
        self._bias = 0.0
        rng = np.random.default_rng(7)
        noise = rng.normal(size=(4096, 6)) * [0.05, 0.05, 0.05, 0.005, 0.005, 0.005]
        self._noise = noise.tolist()  # rows as lists of floats: one cheap assignment a tick
        self._k_noise = 0

    def _read_state(self, out: RobotState) -> None:
        self._t += self._dt
        out.timestamp = self._t
        k = self._k_noise = (self._k_noise + 1) & 4095
        pose = self._pose
        out.tcp_pose_base[:] = pose
        x, y, z = pose[:3].tolist()
        px, py, pz = self._prev_xyz
        self._prev_xyz = (x, y, z)
        inv = 1.0 / self._dt
        out.tcp_speed_base[:] = ((x - px) * inv, (y - py) * inv, (z - pz) * inv, 0.0, 0.0, 0.0)
        f = self._noise[k]
        depth = self._z0 - z
        fz = f[2] + (self._k * depth if depth > 0.0 else 0.0) - self._bias
        out.tcp_force_base[:] = (f[0], f[1], fz, f[3], f[4], f[5])

    def _servo_l(self, target_pose_base: np.ndarray) -> bool:
        self._pose[:] = target_pose_base
        return True

    def _move_l(self, pose_base, speed, acceleration) -> bool:
        self._pose[:] = pose_base
        self._prev_xyz = tuple(float(c) for c in pose_base[:3])
        return True

    def _zero_ft_sensor(self) -> None:
        depth = self._z0 - float(self._pose[2])
        self._bias = self._k * depth if depth > 0.0 else 0.0

    def _init_period(self) -> float:
        self.t0_ns = t0 = time.perf_counter_ns()
        return t0 * 1e-9

    def _wait_period(self, t_start: float) -> None:
        if self.paced:
            super()._wait_period(t_start)
        # unpaced: the next tick starts at once

    def _servo_stop(self, deceleration: float) -> None:
        pass

    def _set_tcp(self, tcp_offset_flange) -> None:
        pass

    def _kick_watchdog(self) -> None:
        pass

    def _stop_script(self) -> None:
        pass

    def _disconnect(self) -> None:
        pass


@case("driver.bench", "BenchDriver's own per-tick calls (read_state, servo_l, watchdog)")
def _drv(calls):
    drv = BenchDriver(ServoSettings(), surface_z=0.21)
    drv.move_l(np.array([0.45, 0.0, 0.208, math.pi, 0.0, 0.0]))
    state, target = RobotState(), np.array([0.45, 0.0, 0.208, math.pi, 0.0, 0.0])

    def call(i):
        drv.init_period()
        drv.read_state(state)
        drv.servo_l(target)
        drv.kick_watchdog()
        drv.wait_period()

    return call


def time_tick(calls: int, live: bool = False) -> np.ndarray:
    """ns per FOLLOW tick of a real :func:`run_session` on :class:`BenchDriver`.

    Unpaced (the default) a tick is the time between two calls of the loop's ``on_tick`` hook
    (the ticks run back to back). Paced (``PACED[0]``, ``--paced``) the loop runs at 500 Hz
    and a tick is the time from the start of its period to its ``on_tick`` hook (read ...
    log commit; the wait for the next period excluded); the log's ``period_us`` and
    ``deadline_miss`` go to ``TICK_EXTRA["period_us"]``.

    ``live``: with the live view on (:mod:`ur_surface.live`: its server on 127.0.0.1, a free
    port, and its thread publishing at 50 Hz) and a Foxglove client subscribed to every topic
    in a child process (``tests/foxglove_client.py``), so messages are really encoded and sent.
    """
    from ur_surface.loop import run_session
    from ur_surface.phases import Phase

    period = 1.0 / 500.0
    with tempfile.TemporaryDirectory(prefix="ur_surface_bench_") as tmp:
        cfg = load_config(
            PAPER_YAML,
            [f"task.follow_duration={(calls + 1) * period}", "task.settle_duration=0.2",
             "task.retract_distance=0.0", f"log.directory={tmp}", "log.name=bench"],
            estimator=TICK_ESTIMATOR[0],
        )
        start_z = cfg.task.start_pose_base[2]
        paced = PACED[0]
        driver = BenchDriver(cfg.robot.servo_settings(), surface_z=start_z - 0.003, paced=paced)
        stamps = np.zeros(calls + 2, dtype=np.int64)
        count = [0]
        clock = time.perf_counter_ns
        follow = Phase.FOLLOW

        def on_tick(loop) -> None:
            if loop.phase is follow:
                k = count[0]
                if k < len(stamps):
                    stamps[k] = clock() - driver.t0_ns if paced else clock()
                    count[0] = k + 1

        with _live_view(live) as view:
            on_start = None if view is None else view.attach_to_loop
            result = run_session(cfg, driver, on_tick=on_tick, on_start=on_start,
                                 handle_signals=False)
        if result.fault:
            raise RuntimeError(f"bench run failed: {result.message}")
        log = np.load(result.log_path)["ticks"]
        follow_rows = log["phase"] == int(Phase.FOLLOW)
        compute = log["compute_us"][follow_rows]
        TICK_EXTRA["compute_us"] = (float(np.median(compute)), float(np.percentile(compute, 99)))
        period_us = log["period_us"][follow_rows]
        TICK_EXTRA["period_us"] = (float(np.median(period_us)), float(np.max(period_us)),
                                   int(np.count_nonzero(log["deadline_miss"][follow_rows])))
        TICK_EXTRA["dropped_rows"] = result.dropped_rows
        TICK_EXTRA["rows"] = len(log)
        TICK_EXTRA["realtime"] = result.realtime
    n = count[0]
    return stamps[1:n] if paced else np.diff(stamps[:n])


class _LiveBench:
    """``live.tick``'s live view: server, publishing thread, a subscribed client process."""

    def __init__(self) -> None:
        import subprocess

        from ur_surface.live import LiveView

        self.view = LiveView("127.0.0.1", 0)
        self.client = subprocess.Popen(
            [sys.executable, "-m", "tests.foxglove_client", self.view.url, "600"],
            cwd=REPO, stdout=subprocess.PIPE, text=True)
        time.sleep(1.0)  # connected and subscribed before the loop starts

    def attach_to_loop(self, loop) -> None:
        self.view.attach(loop.writer)
        self.t_attach = time.monotonic()

    def close(self) -> None:
        self.view.close()  # the client sees the server go and prints what it received
        wall = time.monotonic() - getattr(self, "t_attach", time.monotonic())
        out, _ = self.client.communicate(timeout=30)
        counts = json.loads(out or "{}")
        TICK_EXTRA["live"] = (self.view.published, counts.get("/tcp_pose", 0))
        TICK_EXTRA.setdefault("live_cpu", []).append(
            (self.view.cpu_time, wall, self.view.published, self.view.server_cpu_time,
             self.view.skipped))


@contextlib.contextmanager
def _live_view(on: bool):
    if not on:
        yield None
        return
    bench = _LiveBench()
    try:
        yield bench
    finally:
        bench.close()


TICK_EXTRA: dict[str, object] = {}
#: pace the tick cases at 500 Hz (--paced)
PACED: list[bool] = [False]
#: the estimator of the tick case (--estimator; None: the config file's)
TICK_ESTIMATOR: list[str | None] = [None]

CASES["tick"] = Case(
    "tick",
    lambda calls: (lambda i: None),
    "whole FOLLOW tick of ur_surface.loop incl. log commit, via run_session + BenchDriver",
    timer=time_tick,
)
CASES["live.tick"] = Case(
    "live.tick",
    lambda calls: (lambda i: None),
    "the tick with --live on: live server publishing at 50 Hz, a client subscribed",
    timer=lambda calls: time_tick(calls, live=True),
)
